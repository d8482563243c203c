//! The command line over the library: arguments (`args`), one file per
//! command, the progress bar and what the binary asks of the system.

pub(crate) mod args;
pub(crate) mod errors;
mod farm;
mod flicker;
mod map;
mod progress;
pub(crate) mod system;

use args::{Cli, Command};

/// Runs the parsed command.
pub(crate) fn run(cli: Cli) -> anyhow::Result<()> {
    match &cli.command {
        Command::Map(a) => map::run(a),
        Command::Flicker(a) => flicker::flicker(a).map(|_| ()),
        Command::Check(c) => flicker::check(c),
        Command::Analyze(a) => farm::analyze(a),
        Command::Plan(a) => farm::plan(a),
        Command::Render(a) => farm::render(a),
        Command::Report(a) => flicker::report(a),
    }
}
