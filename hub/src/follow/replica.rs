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
    let mut rounds = super::upstream::Rounds::default();
    loop {
        tokio::select! {
            () = link.changed.notified() => {}
            () = tokio::time::sleep(link.poll_interval()) => {}
        }
        let round = async {
            let refs = link.fetch(fleet.path().to_owned()).await?;
            Ok::<_, super::upstream::LinkError>(fleet.adopt(refs.as_hub_refs()).await?)
        };
        let name = fleet.config.name.as_str();
        if let Some(outcome) = rounds.report(name, round.await, "retrying")
            && outcome.changed
        {
            tracing::debug!(fleet = name, head = %outcome.head, "fast-forwarded to the upstream");
        }
        if *hub.stopping.borrow() {
            break;
        }
    }
    listener.abort();
}
