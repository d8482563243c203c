//! Any bytes through the decoders alone (headers, offsets, chunks: the
//! surface that takes hostile bytes), fast enough for millions of runs.
//! A panic or a sanitizer error is a finding; so is an abort, which is why
//! DWA chunk sizes are checked before the `exr` crate sees them.
#![no_main]

use eyetone::ReadOptions;
use eyetone::internals::input::decode_frame;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    // Frames up to 256 MB, as --memory-limit would refuse larger ones
    // from the header (the fuzzer runs under a 2 GB RSS limit).
    let opts = ReadOptions { memory_limit_bytes: Some(256 << 20), ..ReadOptions::default() };
    if let Ok(frame) = decode_frame(data, Path::new("fuzz-case"), Some(1), &opts) {
        let n = frame.width * frame.height;
        assert!(frame.rgb.iter().all(|p| p.len() == n));
        assert!(frame.alpha.as_ref().is_none_or(|a| a.len() == n && a.iter().all(|v| (0.0..=1.0).contains(v))));
    }
});
