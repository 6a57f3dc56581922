//! `fleetkb hub follow`: a fleet kept in step with the same fleet on
//! another hub, its upstream (SPEC section 12), over git's smart HTTP
//! protocol and the upstream's event stream; no protocol of our own.
//!
//! Two modes ([`Mode`]):
//!
//! - a **read replica** ([`replica`]) fast-forwards its main to the
//!   upstream's after each commit event (and by polling while the stream is
//!   down), answers every read locally, and refuses every write with 421
//!   `read_replica` naming the upstream ([`refuse_writes`]);
//! - a **site hub** ([`site`]) takes its robots' pushes itself (the normal
//!   merge) and forwards its own commits upstream as a member pushing RDF
//!   Patches with stable ids, from a durable outbox ([`state`]), so a link
//!   that is down only delays them; it merges the upstream's main back
//!   through the normal merge, where a clash is a conflict record at the
//!   site, as the upstream records its own.
//!
//! [`status`] serves what the follower is doing at
//! `GET /fleets/{fleet}/follow`.
//!
//! On both, the hub's writer thread stays the only writer of main: the
//! replica's fast-forward is a writer job ([`crate::writer::Job::Adopt`]),
//! and the site's merge of the upstream is a push.

pub mod adopt;
pub mod replica;
pub mod site;
pub mod state;
pub mod status;
pub mod upstream;

pub use status::routes;

use crate::http::{ApiError, AppState};
use axum::extract::{Request, State};
use axum::http::{Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::collections::HashMap;
use std::sync::RwLock;
use std::time::Duration;

/// What the followed fleet is on this hub.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Reads served locally, writes refused with the upstream's address.
    Replica,
    /// Robots push here; commits travel upstream, the upstream's come back.
    Site,
}

/// What `hub follow` follows.
#[derive(Debug, Clone)]
pub struct FollowOptions {
    /// The upstream hub's base URL (`https://cloud.example.org`).
    pub upstream: String,
    /// The fleet, named the same on both hubs.
    pub fleet: String,
    /// A member's token on the upstream (read for a replica; robot or
    /// operator for a site, which pushes as that member).
    pub token: String,
    pub mode: Mode,
    /// How often the upstream is fetched while its event stream is down.
    pub poll: Duration,
    /// The longest a fetch waits on a silent upstream (each read or write
    /// of its connection) before it fails and is retried.
    pub timeout: Duration,
}

impl FollowOptions {
    /// `{upstream}/fleets/{fleet}{rest}`.
    pub fn url(&self, rest: &str) -> String {
        format!(
            "{}/fleets/{}{rest}",
            self.upstream.trim_end_matches('/'),
            self.fleet
        )
    }
}

/// The fleets this hub serves as read replicas, with their upstream.
#[derive(Debug, Default)]
pub struct Replicas(RwLock<HashMap<String, String>>);

impl Replicas {
    /// Marks `fleet` a replica of `upstream` (a hub's base URL).
    pub fn insert(&self, fleet: &str, upstream: &str) {
        self.0
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .insert(fleet.to_owned(), upstream.trim_end_matches('/').to_owned());
    }

    fn upstream_of(&self, fleet: &str) -> Option<String> {
        self.0
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .get(fleet)
            .cloned()
    }
}

/// Whether a request writes: any method but GET and HEAD, except the two
/// POSTs that only read (a SPARQL query, git's `upload-pack`).
fn writes(method: &Method, rest: &str) -> bool {
    if matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS) {
        return false;
    }
    !(*method == Method::POST && (rest == "sparql" || rest.starts_with("git/")))
}

/// Refuses a write to a read-replica fleet, once the token is checked (401,
/// 403 as anywhere): 421 `read_replica`, with the
/// upstream's base URL in `details[0].upstream` and the URL to send the
/// request to in the message. Nothing is changed.
pub async fn refuse_writes(State(hub): State<AppState>, req: Request, next: Next) -> Response {
    let path = req.uri().path();
    if let Some(rest) = path.strip_prefix("/fleets/")
        && let Some((fleet, rest)) = rest.split_once('/')
        && writes(req.method(), rest)
        && let Some(upstream) = hub.replicas.upstream_of(fleet)
    {
        // The token and the fleet are checked first, as on every endpoint.
        if let Err(e) = crate::http::authorize(&hub, req.headers(), fleet, crate::http::Need::Read)
        {
            return e.into_response();
        }
        let mut e = ApiError::new(
            StatusCode::MISDIRECTED_REQUEST,
            "read_replica",
            format!(
                "fleet {fleet} on this hub is a read replica of {upstream}: send this write to {upstream}/fleets/{fleet}/{rest}"
            ),
        );
        e.details
            .push(serde_json::json!({ "upstream": upstream, "fleet": fleet }));
        return e.into_response();
    }
    next.run(req).await
}

/// Why `hub follow` cannot start following.
#[derive(Debug, thiserror::Error)]
pub enum FollowError {
    #[error(
        "hub follow: fleet {0} is not configured here; add its fleet file (with the upstream's graph base) to the fleets folder"
    )]
    NoFleet(String),
    #[error(
        "hub follow: fleet {0} has a member named `upstream`, the id a site hub's merges of its upstream are made as; rename that member"
    )]
    ReservedMember(String),
    #[error("hub follow: cannot copy fleet {fleet} from {url}: {source}")]
    Copy {
        fleet: String,
        url: String,
        source: Box<crate::repo::RepoError>,
    },
    #[error(
        "hub follow: fleet {fleet}'s repository {} is not a site copy of {upstream} (it has its own history, or follows another upstream); move it away to start the site afresh from the upstream", path.display()
    )]
    NotACopy {
        fleet: String,
        path: std::path::PathBuf,
        upstream: String,
    },
    #[error(transparent)]
    Fleet(#[from] crate::fleet::FleetError),
}

/// How long a fetch may take to connect to the upstream.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

/// Before the hub opens its fleets, with the data folder's lock held (the
/// caller takes it first): sets the fetches' timeouts, makes the followed
/// fleet's repository
/// a copy of the upstream's when it has no main yet (so it opens on the
/// upstream's history rather than seeding its own), and for a site hub
/// starts or checks its state.
pub fn prepare(
    data: &std::path::Path,
    configs: &[crate::config::FleetConfig],
    options: &FollowOptions,
) -> Result<(), FollowError> {
    let config = configs
        .iter()
        .find(|c| c.name.as_str() == options.fleet)
        .ok_or_else(|| FollowError::NoFleet(options.fleet.clone()))?;
    if options.mode == Mode::Site
        && config
            .members
            .iter()
            .any(|m| m.id.as_str() == site::UPSTREAM_MEMBER)
    {
        return Err(FollowError::ReservedMember(options.fleet.clone()));
    }
    crate::repo::fetch::set_timeouts(CONNECT_TIMEOUT, options.timeout);
    let path = data.join(format!("{}.git", options.fleet));
    let url = options.url("/git");
    let copy_err = |source| FollowError::Copy {
        fleet: options.fleet.clone(),
        url: url.clone(),
        source: Box::new(source),
    };
    std::fs::create_dir_all(data).map_err(|source| {
        copy_err(crate::repo::RepoError::Io {
            path: data.to_owned(),
            source,
        })
    })?;
    let copied = crate::repo::fetch::bootstrap(&path, &url, &options.token).map_err(copy_err)?;
    if let Some(main) = copied {
        tracing::info!(fleet = %options.fleet, upstream = %options.upstream, %main, "copied the fleet from its upstream");
    }
    if options.mode == Mode::Site {
        match (state::SiteState::load(&path)?, copied) {
            (Some(s), _) if s.upstream == options.upstream => {}
            (None, Some(main)) => {
                state::SiteState::start(&options.upstream, &main.to_string()).save(&path)?
            }
            _ => {
                return Err(FollowError::NotACopy {
                    fleet: options.fleet.clone(),
                    path,
                    upstream: options.upstream.clone(),
                });
            }
        }
    }
    Ok(())
}

/// Runs the follower of `options` on a running hub until the hub stops.
pub async fn run(hub: std::sync::Arc<crate::http::Hub>, options: FollowOptions) {
    match options.mode {
        Mode::Replica => replica::run(hub, options).await,
        Mode::Site => site::run(hub, options).await,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_writes_are_refused_on_a_replica_and_reads_by_post_pass() {
        let cases = [
            (Method::GET, "items", false),
            (Method::HEAD, "log", false),
            (Method::POST, "sparql", false),
            (Method::POST, "git/git-upload-pack", false),
            (Method::POST, "changes", true),
            (Method::POST, "update", true),
            (Method::POST, "conflicts/c1/resolve", true),
            (Method::PUT, "items/action/a1", true),
            (Method::DELETE, "items/action/a1", true),
            (Method::PUT, "live/r1", true),
            (Method::POST, "store", true),
        ];
        for (method, rest, expected) in cases {
            assert_eq!(writes(&method, rest), expected, "{method} {rest}");
        }
    }
}
