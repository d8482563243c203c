//! The `eyetone` command line: parses arguments, calls the library and maps
//! errors to exit codes (0 success, 1 bad input or a failed check, 2 usage
//! error). Everything else is in `src/cli/` and the library.

mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    cli::system::fixed_mmap_threshold();
    let parsed = match cli::args::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match cli::run(parsed) {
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
