//! `fleetkb hub serve`: run the hub ([docs/reference/cli.md](../../docs/reference/cli.md)).
//!
//! Prints `listening on http://ADDR` on stdout before anything else once
//! the port is bound and every fleet is loaded, so scripts and tests can
//! wait for it; logs go to stderr (`RUST_LOG` filters, `FLEETKB_LOG=json`
//! for JSON lines), coloured only when stderr is a terminal, which also
//! shows each fleet's loading progress. Fleet files are reloaded on SIGHUP
//! and when they change (`--reload-poll`).

use clap::{Args, Subcommand};
use fleetkb_hub::server::{ServeExtras, ServeOptions, serve_with, shutdown_signal};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;

/// `--help` of `fleetkb hub`.
pub const GROUP_HELP: &str = "\
Example:
  fleetkb hub serve --fleets ./fleets --data ./fleetkb-data

Exit codes: those of the subcommand; 2 for bad usage.";

/// `--help` of `fleetkb hub serve`.
pub const SERVE_HELP: &str = "\
The first line on stdout is `listening on http://ADDR` once the port is bound
and every fleet is loaded; logs go to stderr (RUST_LOG filters, FLEETKB_LOG=json
for JSON lines). SIGINT or SIGTERM finishes queued writes and stops.

Example:
  fleetkb hub serve --listen 127.0.0.1:7878 --data ./fleetkb-data --fleets ./fleets

Exit codes:
  0  stopped by SIGINT or SIGTERM after finishing every queued write
  2  bad usage, or the hub cannot start: an invalid fleet file (named), no fleet
     configured, a repository that cannot be opened, the address is taken";

#[derive(Debug, Subcommand)]
pub enum HubCommand {
    /// Serve the fleets' repositories, sync, conflicts and SPARQL over HTTP.
    #[command(after_help = SERVE_HELP)]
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
    /// How often, in seconds, to check the fleets folder for changed files
    /// and reload them; 0: only on SIGHUP.
    #[arg(long, default_value_t = 2)]
    pub reload_poll: u64,
}

pub(crate) fn init_logging() {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        // Colour codes only for a person at a terminal, never in a file.
        .with_ansi(std::io::stderr().is_terminal());
    let _ = if std::env::var("FLEETKB_LOG").as_deref() == Ok("json") {
        builder.json().try_init()
    } else {
        builder.try_init()
    };
}

pub fn run(command: HubCommand) -> ExitCode {
    match command {
        HubCommand::Serve(args) => {
            init_logging();
            let runtime = match tokio::runtime::Runtime::new() {
                Ok(r) => r,
                Err(e) => return super::fail(2, format!("cannot start the runtime: {e}")),
            };
            let options = ServeOptions {
                listen: args.listen,
                data: args.data,
                fleets: args.fleets,
                max_body: args.max_body,
                sparql: fleetkb_hub::sparql::SparqlLimits {
                    query_timeout: std::time::Duration::from_secs(args.query_timeout),
                    max_results: args.max_results,
                },
            };
            let ready = |addr| {
                let mut out = std::io::stdout();
                let _ = writeln!(out, "listening on http://{addr}");
                let _ = out.flush();
            };
            let extras = ServeExtras {
                reload_poll: (args.reload_poll > 0)
                    .then(|| std::time::Duration::from_secs(args.reload_poll)),
                reload_on_sighup: true,
                progress: crate::progress::stderr_reporter(),
            };
            match runtime.block_on(serve_with(options, extras, ready, shutdown_signal())) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => super::fail(2, e),
            }
        }
    }
}
