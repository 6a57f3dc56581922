//! The `fleetkb` binary: thin glue from the command line (SPEC.md section 8)
//! to the core, hub and agent libraries.
//!
//! Only this crate reads arguments, the environment and the terminal; the
//! libraries get plain values. Exit codes are part of the contract: see each
//! command's module.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cmd;

/// A knowledge-sharing hub for robot fleets.
#[derive(Debug, Parser)]
#[command(name = "fleetkb", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run or manage the hub.
    #[command(subcommand)]
    Hub(cmd::hub::HubCommand),
    /// Manage member tokens.
    #[command(subcommand)]
    Token(cmd::token::TokenCommand),
    /// Three-way merge of one item's files; usable as a git merge driver.
    Merge(cmd::merge::MergeArgs),
    /// Validate one item file against its kind's shapes.
    Check(cmd::check::CheckArgs),
    /// The robot-side agent: local knowledge base, sync, assessment.
    #[command(subcommand)]
    Agent(cmd::agent::AgentCommand),
    /// The fleet story end to end on an embedded hub with three robots.
    Demo(cmd::demo::DemoArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Hub(c) => cmd::hub::run(c),
        Command::Token(c) => cmd::token::run(c),
        Command::Merge(a) => cmd::merge::run(a),
        Command::Check(a) => cmd::check::run(a),
        Command::Agent(c) => cmd::agent::run(c),
        Command::Demo(a) => cmd::demo::run(a),
    }
}
