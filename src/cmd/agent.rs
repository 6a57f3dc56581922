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
        AgentCommand::Assess(args) => assess(&args),
    }
}

/// Reads the world, assesses it and prints N-Quads; exit 2 names the file
/// and the problem.
fn assess(args: &AssessArgs) -> ExitCode {
    use fleetkb_agent::assess::{Thresholds, World, assess, write_nquads};
    use fleetkb_agent::platform::PlatformLibrary;
    let file = args.world.display();
    let text = match std::fs::read_to_string(&args.world) {
        Ok(t) => t,
        Err(e) => return super::fail(2, format!("agent assess: {file}: cannot read: {e}")),
    };
    let world = match World::from_json(&text) {
        Ok(w) => w,
        Err(e) => return super::fail(2, format!("agent assess: {file}: {e}")),
    };
    let platforms = PlatformLibrary::new(&args.robots);
    let assessment = match assess(&world, &platforms, &Thresholds::default()) {
        Ok(a) => a,
        Err(e) => return super::fail(2, format!("agent assess: {file}: {e}")),
    };
    let quads = match assessment.quads() {
        Ok(q) => q,
        Err(e) => return super::fail(2, format!("agent assess: {file}: {e}")),
    };
    let stdout = std::io::stdout();
    match write_nquads(std::io::BufWriter::new(stdout.lock()), &quads) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => super::fail(2, format!("agent assess: writing the output: {e}")),
    }
}
