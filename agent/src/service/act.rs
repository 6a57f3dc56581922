//! `POST /do` (SPEC section 11): a request run by the simulated executor
//! on a world snapshot, against the service's one knowledge base; the
//! world after it is then taken in as a snapshot, so the models, the
//! events and the live graph show the result.
//!
//! The service keeps the last snapshot it received (`POST /world`, or the
//! world after an execution), so a request without a world acts in it. A
//! shared plan that reaches a person's step is kept under a run id and
//! answered with the step it waits for; `POST /do/{run}/done` closes that
//! step with the person's "done" and goes on. `POST /say` with `"do":
//! true` executes the orders the dialogue grounded for the robot.

use super::{Service, ServiceError};
use crate::assess::World;
use crate::exec::{ActRequest, Acted, ExecError, PendingPlan, Started};
use fleetkb_core::vocab::kb;
use std::collections::BTreeMap;

/// Plans waiting for a person at most, oldest dropped first.
const MAX_RUNS: usize = 64;

/// What the service keeps between requests for execution.
#[derive(Debug, Default)]
pub(super) struct Acting {
    /// The last world snapshot (world JSON text).
    world: Option<String>,
    /// Plans waiting for a person, by run id.
    runs: BTreeMap<u64, PendingPlan>,
    /// The last run id given.
    last_run: u64,
}

fn now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64)
}

fn exec_error(e: ExecError) -> ServiceError {
    match e {
        ExecError::Kb(k) => ServiceError::Kb(k),
        other => ServiceError::Bad(other.to_string()),
    }
}

impl Service {
    /// Keeps `text` as the last world snapshot.
    pub(super) fn keep_world(&self, text: &str) {
        if let Ok(mut a) = self.acting.lock() {
            a.world = Some(text.to_owned());
        }
    }

    /// The world a request acts in: the one it brings, else the last one
    /// the service received.
    fn world_for(&self, world_json: Option<&str>) -> Result<World, ServiceError> {
        let text = match world_json {
            Some(t) => t.to_owned(),
            None => self
                .acting
                .lock()
                .map_err(|_| ServiceError::Stopping)?
                .world
                .clone()
                .ok_or_else(|| {
                    ServiceError::Bad(
                        "no world to act in: send a \"world\" snapshot in the request or POST /world first".into(),
                    )
                })?,
        };
        World::from_json(&text).map_err(|e| ServiceError::World(e.to_string()))
    }

    /// Takes in the world after execution and keeps a waiting plan.
    fn settle(&self, started: Started) -> Result<Acted, ServiceError> {
        let Started { mut acted, pending } = started;
        self.assess_world(&acted.world.to_string())?;
        if let Some(p) = pending {
            let mut a = self.acting.lock().map_err(|_| ServiceError::Stopping)?;
            a.last_run += 1;
            let id = a.last_run;
            a.runs.insert(id, p);
            while a.runs.len() > MAX_RUNS {
                a.runs.pop_first();
            }
            acted.run = Some(format!("run-{id}"));
        }
        if !acted.experiences.is_empty() {
            self.shared.sync.changed();
        }
        Ok(acted)
    }

    /// Runs `request` in `world_json` (world JSON text), or in the last
    /// snapshot when it is `None`; experiences are staged for the next
    /// sync.
    pub fn act(
        &self,
        world_json: Option<&str>,
        request: &ActRequest,
    ) -> Result<Acted, ServiceError> {
        let world = self.world_for(world_json)?;
        let started = {
            let mut kb = self.kb()?;
            crate::exec::start(&mut kb, world, &self.platforms, request, now())
                .map_err(exec_error)?
        };
        self.settle(started)
    }

    /// `person` is done with the step run `run` waits for: the plan goes
    /// on in `world_json` (the world after their step), or in the last
    /// snapshot. `done` answers for later steps in advance. An unknown
    /// run, or a step that is not that person's, changes nothing.
    pub fn done(
        &self,
        run: &str,
        person: &str,
        world_json: Option<&str>,
        done: &[i64],
    ) -> Result<Acted, ServiceError> {
        let id = run
            .strip_prefix("run-")
            .and_then(|n| n.parse::<u64>().ok())
            .ok_or_else(|| ServiceError::Bad(format!("no run `{run}` waits for anyone")))?;
        let world = self.world_for(world_json)?;
        let pending = {
            let a = self.acting.lock().map_err(|_| ServiceError::Stopping)?;
            a.runs
                .get(&id)
                .cloned()
                .ok_or_else(|| ServiceError::Bad(format!("no run `{run}` waits for anyone")))?
        };
        let started = {
            let mut kb = self.kb()?;
            crate::exec::resume(
                &mut kb,
                world,
                &self.platforms,
                pending,
                person,
                done,
                now(),
            )
            .map_err(exec_error)?
        };
        if let Ok(mut a) = self.acting.lock() {
            a.runs.remove(&id);
        }
        self.settle(started)
    }

    /// The requests `POST /do` takes for the orders of a dialogue reply
    /// (its JSON) that the robot is to perform.
    pub fn order_requests(&self, reply: &serde_json::Value) -> Vec<ActRequest> {
        let me = self.kb().map(|kb| kb.me().to_string()).unwrap_or_default();
        let orders = reply["orders"].as_array().cloned().unwrap_or_default();
        orders
            .iter()
            .filter(|o| {
                let p = o["performer"].as_str().unwrap_or("");
                p.is_empty() || p.rsplit(['/', '#']).next() == Some(me.as_str())
            })
            .map(|o| {
                let role = |r: &str| {
                    o["roles"].as_array().and_then(|roles| {
                        roles
                            .iter()
                            .find(|b| b["role"] == r)
                            .and_then(|b| b["holder"].as_str().map(str::to_owned))
                    })
                };
                ActRequest {
                    action: o["action"].as_str().map(str::to_owned),
                    object: role(kb::ACTS_ON_OBJECT),
                    location: role(kb::LOCATION),
                    ..ActRequest::default()
                }
            })
            .collect()
    }
}
