//! The `fleetkb` command line ([docs/reference/cli.md](../docs/reference/cli.md)): thin glue from arguments
//! to the core, hub and agent libraries, kept in a library so that tests can
//! check that documented invocations still parse (`tests/readme_commands.rs`).
//!
//! Only this crate reads arguments, the environment and the terminal; the
//! libraries get plain values. Exit codes are part of the contract: every
//! command's `--help` ends with an `Example:` and an `Exit codes:` block
//! (`tests/cli_help.rs` checks that each is there and that each example
//! parses).

pub use clap::Parser;
use clap::Subcommand;
use std::process::ExitCode;

pub mod cmd;
pub mod demo;
pub mod progress;

/// A knowledge-sharing hub for robot fleets.
#[derive(Debug, Parser)]
#[command(name = "fleetkb", version, about, long_about = None, after_help = ROOT_HELP)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

const ROOT_HELP: &str = "\
Example:
  fleetkb demo
  fleetkb hub serve --fleets ./fleets --data ./fleetkb-data

Exit codes (every command):
  0  success
  1  what the command checked does not hold (a conflict, a violation, a failed demo check)
  2  bad input or usage
  3  a needed server (the hub) cannot be reached

Reference: docs/reference/cli.md";

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run or manage the hub.
    #[command(subcommand, after_help = cmd::hub::GROUP_HELP)]
    Hub(cmd::hub::HubCommand),
    /// Manage member tokens.
    #[command(subcommand, after_help = cmd::token::GROUP_HELP)]
    Token(cmd::token::TokenCommand),
    /// Three-way merge of one item's files; usable as a git merge driver.
    #[command(after_help = cmd::merge::HELP)]
    Merge(cmd::merge::MergeArgs),
    /// Validate one item file against its kind's shapes.
    #[command(after_help = cmd::check::HELP)]
    Check(cmd::check::CheckArgs),
    /// The robot-side agent: local knowledge base, sync, assessment.
    #[command(subcommand, after_help = cmd::agent::GROUP_HELP)]
    Agent(cmd::agent::AgentCommand),
    /// The fleet story end to end on an embedded hub with three robots.
    #[command(after_help = cmd::demo::HELP)]
    Demo(cmd::demo::DemoArgs),
    /// Robot platforms and URDFs: what the loader makes of them.
    #[command(subcommand, after_help = cmd::robot::GROUP_HELP)]
    Robot(cmd::robot::RobotCommand),
}

/// Makes a closed standard output end the process quietly, as a shell
/// expects of `fleetkb ... | head`: Rust ignores SIGPIPE, so `println!`
/// to a pipe whose reader has gone panics ("failed printing to stdout:
/// Broken pipe") with a backtrace. That one panic exits with 141 (what a
/// shell reports for a process ended by SIGPIPE) and prints nothing; any
/// other panic is reported as before.
pub fn quiet_on_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
}

/// Runs one parsed invocation and returns its exit code.
pub fn run(cli: Cli) -> ExitCode {
    match cli.command {
        Command::Hub(c) => cmd::hub::run(c),
        Command::Token(c) => cmd::token::run(c),
        Command::Merge(a) => cmd::merge::run(a),
        Command::Check(a) => cmd::check::run(a),
        Command::Agent(c) => cmd::agent::run(c),
        Command::Demo(a) => cmd::demo::run(a),
        Command::Robot(c) => cmd::robot::run(c),
    }
}
