//! `fleetkb agent serve` (SPEC section 9): takes the KB folder's lock,
//! opens the knowledge base, starts `fleetkb_agent::service::Service`
//! (KB-API socket, background sync) and serves its local HTTP API
//! (`http`) until SIGINT or SIGTERM; plus `client`, through which the
//! other `agent` commands given the same `--kb` go through a running
//! service instead of opening the folder.
//!
//! Prints `kb-api listening on ADDR` and then `listening on http://ADDR`
//! on stdout once both are bound, so scripts and tests can wait for them.

pub mod client;
pub mod http;

use clap::Args;
use fleetkb_agent::kb::{Kb, SystemClock};
use fleetkb_agent::service::{Holder, KbLock, Service, ServiceOptions};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

/// `--help` of `fleetkb agent serve`.
pub const HELP: &str = "\
Holds the KB folder exclusively (another `agent serve` is refused with this
one's pid; `agent query`, `put`, `rm`, `status` and `sync` given the same --kb
go through this service), keeps the knowledge base in memory, answers the
KB-API socket of the ORO / KnowledgeCore family (PyPI `pykb` works unchanged)
and a local HTTP API (docs/agent.md, \"The agent as a service\"), and syncs in
the background. stdout gets `kb-api listening on ADDR`, then
`listening on http://ADDR`; SIGINT or SIGTERM stops it, staged changes kept.

Example:
  fleetkb agent serve --kb ./kb --listen 127.0.0.1:7879 --kb-api 127.0.0.1:6969

Exit codes:
  0  stopped by SIGINT or SIGTERM; every staged change and model fact is on disk
  2  bad usage, an unusable knowledge base, a folder another process holds (its
     pid on stderr), an address that is taken, or an invalid --world snapshot";

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// The knowledge base folder.
    #[arg(long)]
    pub kb: PathBuf,
    /// Address of the local HTTP API.
    #[arg(long, default_value = "127.0.0.1:7879")]
    pub listen: String,
    /// Address of the KB-API socket (pykb's default port is 6969).
    #[arg(long, default_value = "127.0.0.1:6969")]
    pub kb_api: String,
    /// A world snapshot to assess into the models at start.
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// Folder of robot platforms [default: ./robots; when it does not
    /// exist, the platforms built into fleetkb].
    #[arg(long)]
    pub robots: Option<PathBuf>,
    /// Longest time between two background syncs, in seconds; 0: sync only
    /// on staged changes, hub commits and `POST /sync`.
    #[arg(long, default_value_t = 5)]
    pub sync_every: u64,
}

pub fn run(args: &ServeArgs) -> ExitCode {
    super::hub::init_logging();
    if !args.kb.join("kb.toml").exists() {
        return super::fail(
            2,
            format!(
                "agent serve: {} is not a fleetkb knowledge base (no kb.toml); make one with `fleetkb agent init`",
                args.kb.display()
            ),
        );
    }
    let holder = Holder::serving();
    let lock = match KbLock::acquire(&args.kb, &holder) {
        Ok(l) => l,
        Err(e) => return super::fail(2, format!("agent serve: {e}")),
    };
    let progress = crate::progress::stderr_reporter();
    let mut kb = match Kb::open(&args.kb, Arc::new(SystemClock)) {
        Ok(k) => k,
        Err(e) => return super::fail(2, format!("agent serve: {e}")),
    };
    kb.set_progress(progress);
    // Held until the end: the built-in platforms live in this folder.
    let mut built_in = None;
    let robots = match &args.robots {
        Some(dir) => dir.clone(),
        None if std::path::Path::new("robots").is_dir() => PathBuf::from("robots"),
        None => match super::agent::built_in_platforms() {
            Ok(dir) => {
                let path = dir.path().join("robots");
                built_in = Some(dir);
                path
            }
            Err(e) => return super::fail(2, format!("agent serve: {e:#}")),
        },
    };
    let options = ServiceOptions {
        kb_api: Some(args.kb_api.clone()),
        sync_every: (args.sync_every > 0).then(|| Duration::from_secs(args.sync_every)),
        robots,
        ..ServiceOptions::default()
    };
    let service = match Service::start(kb, lock, options) {
        Ok(s) => Arc::new(s),
        Err(e) => return super::fail(2, format!("agent serve: {e}")),
    };
    if let Some(world) = &args.world {
        let text = match std::fs::read_to_string(world) {
            Ok(t) => t,
            Err(e) => {
                return super::fail(
                    2,
                    format!("agent serve: {}: cannot read: {e}", world.display()),
                );
            }
        };
        if let Err(e) = service.assess_world(&text) {
            return super::fail(2, format!("agent serve: {}: {e}", world.display()));
        }
    }
    let runtime = match tokio::runtime::Runtime::new() {
        Ok(r) => r,
        Err(e) => return super::fail(2, format!("cannot start the runtime: {e}")),
    };
    let served = runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(&args.listen)
            .await
            .map_err(|e| format!("--listen {}: {e}", args.listen))?;
        let addr = listener.local_addr().map_err(|e| e.to_string())?;
        service.set_listen(addr).map_err(|e| e.to_string())?;
        let mut out = std::io::stdout();
        if let Some(api) = service.kb_api_addr() {
            let _ = writeln!(out, "kb-api listening on {api}");
        }
        let _ = writeln!(out, "listening on http://{addr}");
        let _ = out.flush();
        axum::serve(listener, http::app(service.clone()))
            .with_graceful_shutdown(fleetkb_hub::server::shutdown_signal())
            .await
            .map_err(|e| e.to_string())
    });
    // SSE streams may still hold the service for a moment.
    runtime.shutdown_timeout(Duration::from_secs(2));
    let stopped = match Arc::try_unwrap(service) {
        Ok(s) => s.shutdown().map_err(|e| e.to_string()),
        Err(shared) => {
            drop(shared);
            Ok(())
        }
    };
    drop(built_in);
    match served.and(stopped) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => super::fail(2, format!("agent serve: {e}")),
    }
}
