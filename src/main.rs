//! The `fleetkb` binary; everything but argument parsing lives in the library.

use fleetkb::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    fleetkb::run(fleetkb::Cli::parse())
}
