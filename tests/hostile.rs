//! Issue 17: hostile input never takes the process down. DWA chunks whose
//! size counters the `exr` crate would trust (and abort on, allocating
//! petabytes) are refused with a message naming the file.

mod util;
use std::path::Path;
use util::*;

fn corpus(rel: &str) -> Option<Vec<u8>> {
    std::fs::read(root().join("../shared/corpus").join(rel)).ok()
}

#[test]
fn the_dwa_mutant_that_aborted_is_refused_naming_the_file() {
    let Some(mut bytes) = corpus("exrs/dwa_csc/y_ry_by_dwaa.exr") else {
        eprintln!("skipped: ../shared/corpus is not here");
        return;
    };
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
    for rel in ["exrs/dwa_csc/y_ry_by_dwaa.exr", "exrs/compression_methods/f16/dwab.exr"] {
        let Some(bytes) = corpus(rel) else { continue };
        let path = Path::new(rel);
        let (mut ok, mut refused) = (0, 0);
        for at in 300..1300.min(bytes.len()) {
            for v in [0x01u8, 0x7f, 0xff] {
                let mut b = bytes.clone();
                b[at] = v;
                match eyetone::input::decode_frame(&b, path, Some(1), &Default::default()) {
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
