//! The `eyetone` command line: parses arguments, calls the library and maps
//! errors to exit codes (0 success, 1 bad input or a failed check, 2 usage
//! error). Everything else is in `src/cli/` and the library.

mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    cli::system::fixed_mmap_threshold();
    cli::system::quiet_panics();
    let parsed = match cli::args::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    // A panic outside the library's stages is a bug: one line, no backtrace.
    let ran = std::panic::catch_unwind(|| cli::run(parsed)).unwrap_or_else(|p| {
        let text =
            p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned());
        Err(anyhow::anyhow!("internal error (a bug, please report it): {}", text.unwrap_or_default()))
    });
    match ran {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let said = cli::errors::message(&e);
            eprintln!("eyetone: error: {said}");
            // A cause the message already quotes (an I/O error's text after
            // the file's name) is not said twice.
            let mut said = said;
            for cause in e.chain().skip(1) {
                let text = cause.to_string();
                if !said.contains(&text) {
                    eprintln!("  caused by: {text}");
                }
                said = text;
            }
            let usage = e.downcast_ref::<eyetone::Error>().is_some_and(|e| e.is_usage());
            ExitCode::from(if usage { 2 } else { 1 })
        }
    }
}
