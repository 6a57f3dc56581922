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

/// `--help` of `fleetkb hub follow`.
pub const FOLLOW_HELP: &str = "\
Serves like `hub serve` (every option of it applies), and keeps --fleet in
step with the same fleet on the upstream hub, over git's smart HTTP protocol
and the upstream's event stream. On first start the fleet's repository is
copied from the upstream (the fleet file here needs the same graph base).

  --replica  reads are answered here; writes are refused with 421
             read_replica naming the upstream. Main follows the upstream's
             within a fetch of each commit (polled every --poll seconds
             while the event stream is down).
  --site     robots push here (the normal merge); the site's commits are
             pushed to the upstream as the --token's member (robot or
             operator there), from a durable outbox, so while the link is
             down the site keeps working and catches up when it returns.
             The upstream's main is merged back; clashes are conflicts on
             both hubs, closed here when resolved upstream. A patch the
             upstream refuses for good (a 4xx about the patch) is set
             aside (GET /fleets/{fleet}/follow lists it) and the next ones
             go on. No member here may be named `upstream`.

The token may be given in FLEETKB_UPSTREAM_TOKEN instead of --token (so it
stays out of the process list).

Example:
  fleetkb hub follow --replica --upstream https://kb.example.org --fleet lab --data ./replica-data

Exit codes:
  0  stopped by SIGINT or SIGTERM after finishing every queued write
  2  bad usage, no token, or the hub cannot start (as `hub serve`), or the
     fleet cannot be copied from the upstream, or its repository is not a
     copy of that upstream's (a site)";

#[derive(Debug, Subcommand)]
pub enum HubCommand {
    /// Serve the fleets' repositories, sync, conflicts and SPARQL over HTTP.
    #[command(after_help = SERVE_HELP)]
    Serve(ServeArgs),
    /// Serve, and keep one fleet in step with another hub: a read replica or a site hub.
    #[command(after_help = FOLLOW_HELP)]
    Follow(FollowArgs),
}

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("role").required(true).args(["replica", "site"])))]
pub struct FollowArgs {
    /// The upstream hub's base URL (the fleet is at {URL}/fleets/{fleet}).
    #[arg(long, value_name = "URL")]
    pub upstream: String,
    /// The fleet to follow (the same name on both hubs).
    #[arg(long)]
    pub fleet: String,
    /// A member's token on the upstream (else FLEETKB_UPSTREAM_TOKEN).
    #[arg(long)]
    pub token: Option<String>,
    /// Serve the fleet as a read replica of the upstream.
    #[arg(long)]
    pub replica: bool,
    /// Serve the fleet as a site hub whose commits go upstream.
    #[arg(long)]
    pub site: bool,
    /// Seconds between fetches of the upstream while its event stream is
    /// down (every 30 s while it is up).
    #[arg(long, default_value_t = 1)]
    pub poll: u64,
    /// Seconds a fetch waits on a silent upstream (each read or write)
    /// before it fails and is retried.
    #[arg(long, default_value_t = 30)]
    pub timeout: u64,
    #[command(flatten)]
    pub serve: ServeArgs,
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
    /// Longest literal or IRI an item may hold, in bytes, on every write
    /// (Turtle, RDF Patch, SPARQL Update, resolutions; more: 413
    /// item_too_large). Agents hold items up to 1 MiB and skip larger ones
    /// (saying so), so raise it only if robots need not hold them.
    #[arg(long, default_value_t = fleetkb_core::limits::DEFAULT_MAX_LITERAL_BYTES)]
    pub max_literal: usize,
    /// Longest a SPARQL query or update may run, in seconds (then 503 query_timeout).
    #[arg(long, default_value_t = 30)]
    pub query_timeout: u64,
    /// Most rows or triples a SPARQL result may hold (more: 400 bad_request).
    #[arg(long, default_value_t = 100_000)]
    pub max_results: usize,
    /// Most solutions an ORDER BY may sort, or an update's WHERE may give
    /// (more: 400 bad_request); both are held in memory whole.
    #[arg(long, default_value_t = 1_000_000)]
    pub max_sorted: usize,
    /// Most connections served at once; when all are taken the longest-idle
    /// one is closed, and when none is idle /healthz still answers and other
    /// requests get 503 unavailable. Keep it below `ulimit -n`.
    #[arg(long, default_value_t = 512)]
    pub max_connections: usize,
    /// Longest wait, in seconds, for a request's headers (then the
    /// connection is closed).
    #[arg(long, default_value_t = 10)]
    pub header_timeout: u64,
    /// Seconds a connection may sit with no request in flight before it is
    /// closed.
    #[arg(long, default_value_t = 60)]
    pub idle_timeout: u64,
    /// Longest gap, in seconds, between a request body's bytes (then 408
    /// request_timeout); also the grace period before --min-body-rate applies.
    #[arg(long, default_value_t = 10)]
    pub body_timeout: u64,
    /// Slowest average rate, in bytes per second, a request body may arrive at
    /// after --body-timeout seconds (then 408 request_timeout).
    #[arg(long, default_value_t = 1024)]
    pub min_body_rate: u64,
    /// Most writes (pushes, edits, resolutions) waiting for a fleet's writer;
    /// more are refused with 503 unavailable and Retry-After.
    #[arg(long, default_value_t = 1024)]
    pub write_queue: usize,
    /// How often, in seconds, to check the fleets folder for changed files
    /// and reload them; 0: only on SIGHUP.
    #[arg(long, default_value_t = 2)]
    pub reload_poll: u64,
}

/// The log filter: `RUST_LOG`, else `info`; plus `reasonable=off` unless
/// `RUST_LOG` names that crate. `reasonable` logs an ERROR line naming
/// nothing for every conclusion about a literal it drops (~119 a pass for
/// SOMA); the hub reports those once per item instead (`infer.rs`).
fn log_filter(rust_log: Option<&str>) -> tracing_subscriber::EnvFilter {
    use tracing_subscriber::EnvFilter;
    let given = rust_log.map(str::trim).filter(|v| !v.is_empty());
    let mut directives = given.unwrap_or("info").to_owned();
    if !directives.contains("reasonable") {
        directives.push_str(",reasonable=off");
    }
    EnvFilter::try_new(&directives).unwrap_or_else(|_| EnvFilter::new("info,reasonable=off"))
}

pub(crate) fn init_logging() {
    let filter = log_filter(std::env::var("RUST_LOG").ok().as_deref());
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
        HubCommand::Serve(args) => run_hub(args, None),
        HubCommand::Follow(args) => {
            let token = match args
                .token
                .or_else(|| std::env::var("FLEETKB_UPSTREAM_TOKEN").ok())
                .filter(|t| !t.trim().is_empty())
            {
                Some(t) => t,
                None => {
                    return super::fail(
                        2,
                        "hub follow needs the upstream member's token: --token or FLEETKB_UPSTREAM_TOKEN",
                    );
                }
            };
            let follow = fleetkb_hub::follow::FollowOptions {
                upstream: args.upstream,
                fleet: args.fleet,
                token,
                mode: if args.replica {
                    fleetkb_hub::follow::Mode::Replica
                } else {
                    fleetkb_hub::follow::Mode::Site
                },
                poll: std::time::Duration::from_secs(args.poll.max(1)),
                timeout: std::time::Duration::from_secs(args.timeout.max(1)),
            };
            run_hub(args.serve, Some(follow))
        }
    }
}

/// `hub serve`, or `hub follow` with `follow`.
fn run_hub(args: ServeArgs, follow: Option<fleetkb_hub::follow::FollowOptions>) -> ExitCode {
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
        limits: fleetkb_core::limits::InputLimits::with_max_literal_bytes(args.max_literal),
        sparql: fleetkb_hub::sparql::SparqlLimits {
            query_timeout: std::time::Duration::from_secs(args.query_timeout),
            max_results: args.max_results,
            max_sorted: args.max_sorted,
        },
        connections: fleetkb_hub::connections::ConnLimits {
            max_connections: args.max_connections,
            header_timeout: std::time::Duration::from_secs(args.header_timeout),
            idle_timeout: std::time::Duration::from_secs(args.idle_timeout),
            body_timeout: std::time::Duration::from_secs(args.body_timeout),
            min_body_rate: args.min_body_rate,
        },
        write_queue: args.write_queue,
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
        follow,
    };
    match runtime.block_on(serve_with(options, extras, ready, shutdown_signal())) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => super::fail(2, e),
    }
}
