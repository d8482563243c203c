//! Hostile input never takes the process down: damaged headers, chunk
//! tables and DWA size counters are refused with a message naming the file.

mod util;
use std::path::Path;
use util::*;

/// A DWA file shipped in `tests/data/real` (byte for byte from the exrs
/// test suite, see its SOURCES.md).
fn shipped(name: &str) -> Vec<u8> {
    let path = root().join("tests/data/real").join(name);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn the_dwa_mutant_that_aborted_is_refused_naming_the_file() {
    let mut bytes = shipped("y_ry_by_dwaa.exr");
    bytes[418] = 0x01;
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("mutant.exr");
    std::fs::write(&input, &bytes).unwrap();
    let out =
        eyetone(&["map", input.to_str().unwrap(), "-o", d.path().join("o.png").to_str().unwrap(), "-q"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("mutant.exr") && err.contains("DWA chunk"), "{err}");
}

#[test]
fn single_byte_mutants_of_dwa_files_decode_or_are_refused() {
    // Every byte of the first kilobyte past the header, set to three values
    // that make sizes absurd: an abort here would take the test down.
    for rel in ["y_ry_by_dwaa.exr", "dwab.exr"] {
        let bytes = shipped(rel);
        let path = Path::new(rel);
        let (mut ok, mut refused) = (0, 0);
        for at in 300..1300.min(bytes.len()) {
            for v in [0x01u8, 0x7f, 0xff] {
                let mut b = bytes.clone();
                b[at] = v;
                match eyetone::internals::input::decode_frame(&b, path, Some(1), &Default::default()) {
                    Ok(_) => ok += 1,
                    Err(e) => {
                        assert!(e.to_string().contains(rel), "{e}");
                        refused += 1;
                    }
                }
            }
        }
        eprintln!("{rel}: {ok} mutants decoded, {refused} refused");
        assert!(refused > 0);
    }
}

#[test]
fn a_tiny_file_declaring_a_huge_frame_is_refused_before_allocating() {
    let d = tempfile::tempdir().unwrap();
    // 65 bytes of Radiance header declaring 16384 x 16384 and one byte of data.
    let hdr = d.path().join("huge.hdr");
    let mut b = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 16384 +X 16384\n".to_vec();
    b.resize(65, 2);
    std::fs::write(&hdr, &b).unwrap();
    // A small EXR whose windows are patched to 16384 x 16384: its chunk
    // table is the small frame's.
    let exr = d.path().join("huge.exr");
    write_exr(&exr, 8, 8, |_, _| (1.0, 1.0, 1.0));
    let mut e = std::fs::read(&exr).unwrap();
    for name in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = e.windows(name.len()).position(|w| w == name).unwrap() + name.len() + 4;
        e[at + 8..at + 12].copy_from_slice(&16383i32.to_le_bytes());
        e[at + 12..at + 16].copy_from_slice(&16383i32.to_le_bytes());
    }
    std::fs::write(&exr, &e).unwrap();
    for input in [&hdr, &exr] {
        let out =
            eyetone(&["map", input.to_str().unwrap(), "-o", d.path().join("o.png").to_str().unwrap(), "-q"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.contains(&*input.file_name().unwrap().to_string_lossy()), "{err}");
    }
    let peak = children_peak_rss();
    assert!(peak < 100 << 20, "peak {} MB", peak >> 20);
    eprintln!("peak resident memory of the runs: {} MB", peak >> 20);
}

#[test]
fn frames_over_the_memory_limit_are_refused_from_their_header() {
    let d = tempfile::tempdir().unwrap();
    // A fuzzing find: a 10 x 20 data window in a 1 x 150994926 display
    // window, under the pixel limit; it needed 2.9 GB before the budget
    // (the estimate: 2.1 GB, over a 2 GB limit; the default, half the
    // machine's memory, may admit it).
    let found = root().join("tests/data/fuzz/display-window-1x150994926.exr");
    let (f, o) = (found.to_str().unwrap(), d.path().join("o.png"));
    let out = eyetone(&["map", f, "-o", o.to_str().unwrap(), "-q", "--memory-limit", "2000"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("memory limit") && err.contains("--memory-limit"), "{err}");
    // A second: a data window far larger than the display window.
    let found = root().join("tests/data/fuzz/data-window-over-budget.exr");
    let (f, o) = (found.to_str().unwrap(), d.path().join("p.png"));
    let out = eyetone(&["map", f, "-o", o.to_str().unwrap(), "-q", "--memory-limit", "2000"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    // A legal frame over a budget set low, refused the same way; and mapped under a larger one.
    let frame = seq("blink").replace("%04d", "0001");
    let o = d.path().join("b.png");
    let out = eyetone(&["map", &frame, "-o", o.to_str().unwrap(), "-q", "--memory-limit", "1"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("160 x 90 frame"));
    eyetone_ok(&["map", &frame, "-o", o.to_str().unwrap(), "-q", "--memory-limit", "64"]);
    let peak = children_peak_rss();
    assert!(peak < 100 << 20, "peak {} MB", peak >> 20);
}

/// A fuzzing find (decode-only target): a 1.5 KB DWAA file whose damaged
/// header makes the largest block 3.2 GB and whose one chunk declares
/// 1,836,016,384 bytes. The `exr` crate reserved that much before reading
/// the chunk (1.8 GB peak); the chunk sizes are now checked first.
#[test]
fn a_chunk_declaring_more_bytes_than_the_file_holds_is_refused_before_reading() {
    let d = tempfile::tempdir().unwrap();
    let found = root().join("tests/data/fuzz/chunk-declares-1836016384-bytes.exr");
    // Its 8,345,848 × 1 frame is over the default budget (acuity's column
    // taps): a budget that admits it leaves the chunk check to refuse it.
    let (f, o) = (found.to_str().unwrap(), d.path().join("o.png"));
    let out = eyetone(&["map", f, "-o", o.to_str().unwrap(), "-q", "--memory-limit", "100000"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("chunk-declares-1836016384-bytes.exr") && err.contains("declares 1836016384 bytes"),
        "{err}"
    );
    let peak = children_peak_rss();
    assert!(peak < 100 << 20, "peak {} MB", peak >> 20);
}

/// A fuzzing find (decode-only target): chunk offsets near `usize::MAX`
/// overflowed the chunk-size check's arithmetic (a panic, caught, but a
/// panic is a bug). Refused with a message instead, in the decoder alone.
#[test]
fn a_chunk_offset_near_the_top_of_memory_is_refused_without_a_panic() {
    let found = root().join("tests/data/fuzz/chunk-offset-overflow.exr");
    let bytes = std::fs::read(&found).unwrap();
    let opts = eyetone::ReadOptions::default();
    // The decoders' panics are caught and reported as "decoder failed"
    // (tests/robust.rs); this file must be refused for what it is.
    let err =
        eyetone::internals::input::decode_frame(&bytes, &found, Some(1), &opts).unwrap_err().to_string();
    assert!(!err.contains("decoder failed") && !err.contains("with overflow"), "{err}");
    assert!(err.contains("chunk-offset-overflow.exr"), "{err}");
}

/// A fuzzing find (decode-only target, from the four-block PIZ seed): a
/// PIZ block whose Huffman stream holds bits past its last value. Decoded
/// together with two other blocks, its values were all in after the fast
/// loop and one symbol more was read: an index out of bounds (a panic,
/// caught, but a panic is a bug). The block now fails alone, and the
/// `exr` crate has its say.
#[test]
fn a_piz_block_with_bits_past_its_values_decodes_without_a_panic() {
    let found = root().join("tests/data/fuzz/piz-values-done-before-the-stream.exr");
    let bytes = std::fs::read(&found).unwrap();
    let opts = eyetone::ReadOptions::default();
    match eyetone::internals::input::decode_frame(&bytes, &found, Some(1), &opts) {
        Ok(frame) => assert_eq!((frame.width, frame.height), (40, 100)),
        Err(e) => assert!(!e.to_string().contains("decoder failed"), "{e}"),
    }
}
