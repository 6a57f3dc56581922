//! The `fleetkb` binary; everything but argument parsing lives in the library.

use fleetkb::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    fleetkb::quiet_on_broken_pipe();
    fleetkb::run(fleetkb::Cli::parse())
}
