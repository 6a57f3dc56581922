//! The follower's side of the link to the upstream hub: its event stream
//! (reconnected with backoff), git fetches, and pushes of RDF Patches.

use super::FollowOptions;
use crate::index::PushOutcome;
use crate::repo::fetch::UpstreamRefs;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use tokio::sync::Notify;

/// Why a round with the upstream did not complete.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The upstream cannot be reached or failed (network, 5xx): retried.
    #[error("the upstream {url} is unreachable: {message}")]
    Unreachable { url: String, message: String },
    /// The upstream refused the request (4xx); [`refuses_for_good`] tells
    /// whether resending it can ever help.
    #[error("the upstream {url} refused the request: {status} {body}")]
    Refused {
        url: String,
        status: u16,
        body: String,
    },
    #[error(transparent)]
    Fleet(#[from] crate::fleet::FleetError),
}

/// Whether a 4xx answer to a push refuses that patch for good: resending
/// the same bytes cannot help (a malformed, invalid or too large patch).
/// Not so for 408 and 429 (try later), nor for the answers that concern
/// every patch alike rather than this one (401 and 403: the token; 404:
/// the fleet; 421: the upstream is a replica): the outbox waits for the
/// operator to fix the link instead of setting every patch aside.
pub fn refuses_for_good(status: u16) -> bool {
    (400..500).contains(&status) && !matches!(status, 401 | 403 | 404 | 407 | 408 | 421 | 425 | 429)
}

/// A follower's record of its rounds: the first failure after a success
/// is logged as a warning (not every retry), the first success after it
/// as info.
#[derive(Debug, Default)]
pub struct Rounds {
    failing: bool,
}

impl Rounds {
    /// Logs a round's result as described; the value when it succeeded.
    pub fn report<T>(
        &mut self,
        fleet: &str,
        result: Result<T, LinkError>,
        while_down: &str,
    ) -> Option<T> {
        match result {
            Ok(v) => {
                if std::mem::take(&mut self.failing) {
                    tracing::info!(fleet, "the upstream answers again; caught up");
                }
                Some(v)
            }
            Err(e) => {
                if !std::mem::replace(&mut self.failing, true) {
                    tracing::warn!(fleet, error = %e, "cannot sync with the upstream; {while_down}");
                }
                None
            }
        }
    }
}

/// The longest the event stream may be silent before it is taken for
/// dead (the hub sends a keep-alive comment every 15 s).
const SILENT: Duration = Duration::from_secs(45);

/// The connection to the upstream of one followed fleet.
#[derive(Debug, Clone)]
pub struct Link {
    pub options: FollowOptions,
    client: reqwest::Client,
    /// Whether the event stream is up (then polling slows down).
    pub connected: Arc<AtomicBool>,
    /// Signalled on every upstream event and every (re)connection.
    pub changed: Arc<Notify>,
}

impl Link {
    pub fn new(options: FollowOptions) -> Link {
        let client = reqwest::Client::builder()
            .connect_timeout(Duration::from_secs(5))
            .build()
            .unwrap_or_default();
        Link {
            options,
            client,
            connected: Arc::new(AtomicBool::new(false)),
            changed: Arc::new(Notify::new()),
        }
    }

    /// How long to wait for an event before fetching anyway.
    pub fn poll_interval(&self) -> Duration {
        if self.connected.load(Ordering::Acquire) {
            Duration::from_secs(30).max(self.options.poll)
        } else {
            self.options.poll
        }
    }

    /// The fleet's git URL on the upstream.
    pub fn git_url(&self) -> String {
        self.options.url("/git")
    }

    /// Fetches the upstream's main and robot refs into `repo` (blocking
    /// libgit2 work, off the executor).
    pub async fn fetch(&self, repo: PathBuf) -> Result<UpstreamRefs, LinkError> {
        let (url, token) = (self.git_url(), self.options.token.clone());
        let u = url.clone();
        tokio::task::spawn_blocking(move || crate::repo::fetch::fetch(&repo, &u, &token))
            .await
            .map_err(|e| LinkError::Unreachable {
                url: url.clone(),
                message: e.to_string(),
            })?
            .map_err(|e| LinkError::Unreachable {
                url,
                message: e.to_string(),
            })
    }

    /// Pushes an RDF Patch to the upstream's `POST /changes`.
    pub async fn push(&self, patch: String) -> Result<PushOutcome, LinkError> {
        let url = self.options.url("/changes");
        let unreachable = |e: reqwest::Error| LinkError::Unreachable {
            url: url.clone(),
            message: e.to_string(),
        };
        let response = self
            .client
            .post(&url)
            .bearer_auth(&self.options.token)
            .header("content-type", "application/rdf-patch")
            .timeout(Duration::from_secs(60))
            .body(patch)
            .send()
            .await
            .map_err(unreachable)?;
        let status = response.status();
        let body = response.text().await.map_err(unreachable)?;
        if status.is_server_error() || matches!(status.as_u16(), 408 | 429) {
            return Err(LinkError::Unreachable {
                url,
                message: format!("{status} {body}"),
            });
        }
        if !status.is_success() {
            return Err(LinkError::Refused {
                url,
                status: status.as_u16(),
                body,
            });
        }
        serde_json::from_str(&body).map_err(|e| LinkError::Unreachable {
            url,
            message: format!("an answer that is not a push outcome ({e}): {body}"),
        })
    }

    /// Listens to the upstream's events for ever, signalling
    /// [`Link::changed`] on each one and on each (re)connection; reconnects
    /// with a doubling pause (100 ms up to 5 s) while it cannot.
    pub async fn listen(self) {
        let url = self.options.url("/events");
        let mut pause = Duration::from_millis(100);
        loop {
            match self.stream(&url).await {
                Ok(()) => {
                    tracing::info!(upstream = %url, "the upstream's event stream ended; reconnecting");
                    pause = Duration::from_millis(100);
                }
                Err(e) => {
                    tracing::debug!(upstream = %url, error = %e, "no event stream from the upstream");
                }
            }
            self.connected.store(false, Ordering::Release);
            tokio::time::sleep(pause).await;
            pause = (pause * 2).min(Duration::from_secs(5));
        }
    }

    /// One connection to the event stream, until it ends or falls silent.
    async fn stream(&self, url: &str) -> Result<(), String> {
        // An upstream that accepts the connection and never answers must
        // not hold the listener: the answer's head comes within SILENT.
        let send = self
            .client
            .get(url)
            .bearer_auth(&self.options.token)
            .header("accept", "text/event-stream")
            .send();
        let mut response = tokio::time::timeout(SILENT, send)
            .await
            .map_err(|_| "no answer for 45 s".to_owned())?
            .map_err(|e| e.to_string())?;
        if !response.status().is_success() {
            return Err(format!("answered {}", response.status()));
        }
        self.connected.store(true, Ordering::Release);
        // Whatever happened while it was down is fetched now.
        self.changed.notify_one();
        let mut line = Vec::new();
        loop {
            let chunk = match tokio::time::timeout(SILENT, response.chunk()).await {
                Err(_) => return Err("silent for 45 s".into()),
                Ok(Err(e)) => return Err(e.to_string()),
                Ok(Ok(None)) => return Ok(()),
                Ok(Ok(Some(c))) => c,
            };
            for b in chunk {
                if b == b'\n' {
                    if line.starts_with(b"event:") {
                        self.changed.notify_one();
                    }
                    line.clear();
                } else {
                    line.push(b);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::refuses_for_good;

    #[test]
    fn only_answers_about_the_patch_itself_set_it_aside() {
        let cases = [
            (400, true),
            (409, true),
            (413, true),
            (415, true),
            (422, true),
            (401, false),
            (403, false),
            (404, false),
            (408, false),
            (421, false),
            (429, false),
            (500, false),
            (503, false),
            (201, false),
        ];
        for (status, expected) in cases {
            assert_eq!(refuses_for_good(status), expected, "{status}");
        }
    }
}
