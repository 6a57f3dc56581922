//! `fleetkb agent ...`: the robot's local knowledge base and its tools.

use clap::{Args, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Subcommand)]
pub enum AgentCommand {
    /// Situation assessment of one world snapshot; N-Quads on stdout.
    Assess(AssessArgs),
}

#[derive(Debug, Args)]
pub struct AssessArgs {
    /// The world snapshot (JSON, SPEC.md section 7).
    #[arg(long)]
    pub world: PathBuf,
    /// Folder of robot platforms.
    #[arg(long, default_value = "./robots")]
    pub robots: PathBuf,
}

pub fn run(command: AgentCommand) -> ExitCode {
    match command {
        AgentCommand::Assess(_) => super::fail(2, "agent assess: not built yet"),
    }
}
