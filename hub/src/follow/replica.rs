//! A read replica: main fast-forwarded to the upstream's within a fetch of
//! each commit event (polling while the event stream is down).

use super::FollowOptions;
use super::upstream::Link;
use crate::http::Hub;
use std::sync::Arc;

/// Keeps the fleet in step with the upstream until the task is dropped.
pub async fn run(hub: Arc<Hub>, options: FollowOptions) {
    let Some(fleet) = hub.fleets.get(&options.fleet) else {
        tracing::error!(fleet = %options.fleet, "the followed fleet is not open on this hub");
        return;
    };
    let link = Link::new(options);
    let listener = tokio::spawn(link.clone().listen());
    let mut failing = false;
    loop {
        tokio::select! {
            () = link.changed.notified() => {}
            () = tokio::time::sleep(link.poll_interval()) => {}
        }
        let round = async {
            let refs = link.fetch(fleet.path().to_owned()).await?;
            Ok::<_, super::upstream::LinkError>(fleet.adopt(refs.as_hub_refs()).await?)
        };
        match round.await {
            Ok(outcome) => {
                if failing {
                    tracing::info!(fleet = %fleet.config.name, "the upstream is reachable again");
                    failing = false;
                }
                if outcome.changed {
                    tracing::debug!(fleet = %fleet.config.name, head = %outcome.head, "fast-forwarded to the upstream");
                }
            }
            Err(e) => {
                if !failing {
                    tracing::warn!(fleet = %fleet.config.name, error = %e, "cannot follow the upstream; retrying");
                }
                failing = true;
            }
        }
        if *hub.stopping.borrow() {
            break;
        }
    }
    listener.abort();
}
