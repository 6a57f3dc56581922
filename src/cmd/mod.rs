//! One module per top-level subcommand; each exposes its clap arguments and
//! a `run` that maps outcomes to exit codes.

pub mod agent;
pub mod agent_do;
pub mod chat;
pub mod check;
pub mod demo;
pub mod hub;
mod item_file;
pub mod merge;
pub mod robot;
pub mod serve;
pub mod token;
pub mod watch;

use std::process::ExitCode;

/// Prints an error the way every command does and returns its exit code.
pub fn fail(code: u8, message: impl std::fmt::Display) -> ExitCode {
    eprintln!("fleetkb: {message}");
    ExitCode::from(code)
}
