//! `fleetkb token new`: mint a member token and add the member to its fleet.

use clap::{Args, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Subcommand)]
pub enum TokenCommand {
    /// Print a fresh token and add the member (with its SHA-256) to the fleet file.
    New(NewArgs),
}

#[derive(Debug, Args)]
pub struct NewArgs {
    #[arg(long)]
    pub fleet: String,
    #[arg(long)]
    pub id: String,
    /// robot, operator or reader.
    #[arg(long)]
    pub role: String,
    /// Platform folder under robots/ (robots only).
    #[arg(long)]
    pub platform: Option<String>,
    #[arg(long, default_value = "./fleets")]
    pub fleets: PathBuf,
}

pub fn run(command: TokenCommand) -> ExitCode {
    match command {
        TokenCommand::New(_) => super::fail(2, "token new: not built yet"),
    }
}
