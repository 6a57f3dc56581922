//! `fleetkb hub serve`: load the fleets, open their repositories, listen,
//! and shut down gracefully.
//!
//! On SIGTERM or Ctrl-C the listener stops accepting, in-flight requests
//! (including pushes waiting for their durable acknowledgement) finish, event
//! streams end, and each fleet's writer drains its queue before the process
//! exits; nothing acknowledged is ever left unwritten.
//!
//! While it runs, `hub serve` reloads the fleet folder on SIGHUP and when a
//! file in it changes (polled, see [`ServeExtras`]): see [`crate::reload`].

use crate::config::{ConfigError, load_fleets, uses_demo_tokens};
use crate::fleet::{FleetError, FleetOptions};
use crate::http::Hub;
use crate::reload::Fingerprint;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// What `hub serve` needs.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    pub listen: String,
    pub data: PathBuf,
    pub fleets: PathBuf,
    pub max_body: usize,
    /// What an item may hold (`--max-literal`), on every write path.
    pub limits: fleetkb_core::limits::InputLimits,
    /// Time and size limits of SPARQL queries and updates.
    pub sparql: crate::sparql::SparqlLimits,
    /// Connection, header and body limits ([`crate::connections`]).
    pub connections: crate::connections::ConnLimits,
    /// Most writes waiting for a fleet's writer ([`crate::supervisor`]).
    pub write_queue: usize,
}

/// What `hub serve` may be given beyond [`ServeOptions`]: when the fleet
/// folder is reloaded, and where loading reports progress. The default
/// (what [`serve`] uses, e.g. for the demo's embedded hub) never reloads
/// and leaves SIGHUP alone.
#[derive(Debug, Clone, Default)]
pub struct ServeExtras {
    /// How often the fleet folder is checked for changed files; `None`:
    /// never polled.
    pub reload_poll: Option<Duration>,
    /// Reload on SIGHUP (which then no longer ends the process).
    pub reload_on_sighup: bool,
    /// Where loading the fleets at start (and opening a new one) reports.
    pub progress: fleetkb_core::progress::Reporter,
    /// `hub follow`: the fleet kept in step with an upstream hub.
    pub follow: Option<crate::follow::FollowOptions>,
}

/// Why the hub could not start or run.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(
        "no fleet configured in {0} (make one with `fleetkb token new --fleet F --create-fleet ...`)"
    )]
    NoFleets(PathBuf),
    #[error(transparent)]
    Fleet(#[from] FleetError),
    #[error("cannot listen on {addr}: {source}")]
    Listen {
        addr: String,
        source: std::io::Error,
    },
    #[error("server: {0}")]
    Serve(std::io::Error),
    /// `hub follow` cannot start following (named fleet and upstream).
    #[error(transparent)]
    Follow(#[from] crate::follow::FollowError),
}

/// Resolves when SIGTERM or Ctrl-C arrives.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = term => {},
    }
}

/// Runs the hub until `stop` resolves; `ready` gets the bound address
/// first thing (the CLI prints it for scripts and tests).
pub async fn serve(
    options: ServeOptions,
    ready: impl FnOnce(SocketAddr),
    stop: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), ServeError> {
    serve_with(options, ServeExtras::default(), ready, stop).await
}

#[cfg(unix)]
type Hangup = Option<tokio::signal::unix::Signal>;
#[cfg(not(unix))]
type Hangup = Option<std::convert::Infallible>;

/// Listens for SIGHUP from now on; its default action (ending the process)
/// is replaced, so this runs before the hub says it is ready.
fn listen_hangup() -> Hangup {
    #[cfg(unix)]
    {
        tokio::signal::unix::signal(tokio::signal::unix::SignalKind::hangup())
            .map_err(|e| tracing::warn!(error = %e, "cannot listen for SIGHUP; fleet files reload only by polling"))
            .ok()
    }
    #[cfg(not(unix))]
    None
}

/// Resolves at the next SIGHUP (never, where there are no signals).
async fn hangup(signal: &mut Hangup) {
    match signal {
        #[cfg(unix)]
        Some(s) => {
            s.recv().await;
        }
        _ => std::future::pending::<()>().await,
    }
}

/// [`serve`] with [`ServeExtras`].
pub async fn serve_with(
    options: ServeOptions,
    extras: ServeExtras,
    ready: impl FnOnce(SocketAddr),
    stop: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), ServeError> {
    // Taken before the files are read, so a change made while the fleets
    // load is seen by the first poll.
    let mut fingerprint = Fingerprint::of(&options.fleets);
    let configs = load_fleets(&options.fleets)?;
    if configs.is_empty() {
        return Err(ServeError::NoFleets(options.fleets.clone()));
    }
    // The data folder's lock comes first: `hub follow`'s first-start copy
    // of its fleet writes there, and must not while another hub runs on it.
    let (data, fleets, follow) = (options.data.clone(), configs.clone(), extras.follow.clone());
    let lock = tokio::task::spawn_blocking(move || {
        std::fs::create_dir_all(&data).map_err(|source| {
            FleetError::Repo(crate::repo::RepoError::Io {
                path: data.clone(),
                source,
            })
        })?;
        let lock = crate::repo::DataLock::acquire(&data).map_err(FleetError::Repo)?;
        if let Some(follow) = follow {
            crate::follow::prepare(&data, &fleets, &follow)?;
        }
        Ok::<_, ServeError>(lock)
    })
    .await
    .map_err(|e| ServeError::Serve(std::io::Error::other(e)))??;
    let listener = tokio::net::TcpListener::bind(&options.listen)
        .await
        .map_err(|source| ServeError::Listen {
            addr: options.listen.clone(),
            source,
        })?;
    let addr = listener.local_addr().map_err(ServeError::Serve)?;
    let demo: Vec<String> = configs
        .iter()
        .filter(|f| uses_demo_tokens(f))
        .map(|f| f.name.to_string())
        .collect();
    let data = options.data.clone();
    let max_body = options.max_body;
    let fleet_options = FleetOptions {
        progress: extras.progress.clone(),
        limits: options.limits,
        queue: options.write_queue,
        ..FleetOptions::default()
    };
    let mut hub = tokio::task::spawn_blocking(move || {
        Hub::open_locked(lock, configs, &data, max_body, fleet_options)
    })
    .await
    .map_err(|e| ServeError::Serve(std::io::Error::other(e)))??;
    hub.sparql.limits = options.sparql;
    let hub = Arc::new(hub);
    let follower = extras.follow.clone().map(|f| {
        if f.mode == crate::follow::Mode::Replica {
            hub.replicas.insert(&f.fleet, &f.upstream);
        }
        tokio::spawn(crate::follow::run(Arc::clone(&hub), f))
    });
    let mut sighup = if extras.reload_on_sighup {
        listen_hangup()
    } else {
        None
    };
    ready(addr);
    if !addr.ip().is_loopback() && !demo.is_empty() {
        tracing::warn!(
            fleets = ?demo,
            %addr,
            "serving fleets that use the published demo tokens beyond loopback: anyone can read and write them; mint new tokens with `fleetkb token new`"
        );
    }
    tracing::info!(%addr, fleets = hub.fleets.len(), "hub listening");
    let sweeper = {
        let hub = Arc::clone(&hub);
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(Duration::from_secs(1));
            loop {
                tick.tick().await;
                let hub = Arc::clone(&hub);
                let _ = tokio::task::spawn_blocking(move || {
                    for f in hub.fleets.values() {
                        if let Err(e) = f.expire_live() {
                            tracing::error!(fleet = %f.config.name, error = %e, "live graph expiry failed");
                        }
                    }
                })
                .await;
            }
        })
    };
    let watcher = {
        let hub = Arc::clone(&hub);
        let dir = options.fleets.clone();
        let poll = extras.reload_poll;
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(poll.unwrap_or(Duration::from_secs(3600)));
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            loop {
                let why = tokio::select! {
                    () = hangup(&mut sighup) => "SIGHUP",
                    _ = tick.tick() => {
                        if poll.is_none() {
                            continue;
                        }
                        let d = dir.clone();
                        let now = tokio::task::spawn_blocking(move || Fingerprint::of(&d))
                            .await
                            .unwrap_or_default();
                        if now == fingerprint {
                            continue;
                        }
                        fingerprint = now;
                        "a fleet file changed"
                    }
                };
                tracing::info!(folder = %dir.display(), "reloading fleet files: {why}");
                let (h, d) = (Arc::clone(&hub), dir.clone());
                let taken = tokio::task::spawn_blocking(move || {
                    let before = Fingerprint::of(&d);
                    h.reload(&d);
                    before
                })
                .await;
                if let Ok(before) = taken {
                    fingerprint = before;
                }
            }
        })
    };
    let stopping = hub.stopping.clone();
    let result = crate::connections::serve(
        listener,
        Arc::clone(&hub),
        options.connections,
        async move {
            stop.await;
            tracing::info!("shutting down: finishing in-flight requests");
            stopping.send_replace(true);
        },
    )
    .await;
    sweeper.abort();
    watcher.abort();
    if let Some(f) = follower {
        f.abort();
    }
    let closing = Arc::clone(&hub);
    let _ = tokio::task::spawn_blocking(move || closing.shutdown()).await;
    tracing::info!("hub stopped");
    result.map_err(ServeError::Serve)
}
