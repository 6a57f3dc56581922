//! `POST /do` (SPEC section 11): a request run by the simulated executor
//! on a world snapshot, against the service's one knowledge base; the
//! world after it is then taken in as a snapshot, so the models, the
//! events and the live graph show the result.

use super::{Service, ServiceError};
use crate::assess::World;
use crate::exec::{ActRequest, Acted, act};

impl Service {
    /// Runs `request` in `world_json` (world JSON text); experiences are
    /// staged for the next sync.
    pub fn act(&self, world_json: &str, request: &ActRequest) -> Result<Acted, ServiceError> {
        let world = World::from_json(world_json).map_err(|e| ServiceError::World(e.to_string()))?;
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs() as i64);
        let acted = {
            let mut kb = self.kb()?;
            act(&mut kb, world, &self.platforms, request, now).map_err(|e| match e {
                crate::exec::ExecError::Kb(k) => ServiceError::Kb(k),
                other => ServiceError::Bad(other.to_string()),
            })?
        };
        self.assess_world(&acted.world.to_string())?;
        Ok(acted)
    }
}
