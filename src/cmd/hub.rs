//! `fleetkb hub serve`: run the hub.

use clap::{Args, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Subcommand)]
pub enum HubCommand {
    /// Serve the fleets' repositories, sync, conflicts and SPARQL over HTTP.
    Serve(ServeArgs),
}

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:7878")]
    pub listen: String,
    /// Folder holding one git repository per fleet.
    #[arg(long, default_value = "./fleetkb-data")]
    pub data: PathBuf,
    /// Folder of fleet configurations (`{fleet}.toml`).
    #[arg(long, default_value = "./fleets")]
    pub fleets: PathBuf,
    /// Largest request body accepted, in bytes.
    #[arg(long, default_value_t = 16 * 1024 * 1024)]
    pub max_body: usize,
    /// Longest a SPARQL query or update may run, in seconds (then 503 query_timeout).
    #[arg(long, default_value_t = 30)]
    pub query_timeout: u64,
    /// Most rows or triples a SPARQL result may hold (more: 400 bad_request).
    #[arg(long, default_value_t = 100_000)]
    pub max_results: usize,
}

pub fn run(command: HubCommand) -> ExitCode {
    match command {
        HubCommand::Serve(_) => super::fail(2, "hub serve: not built yet"),
    }
}
