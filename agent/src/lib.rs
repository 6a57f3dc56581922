//! The robot-side fleetkb agent: the local knowledge base with per-agent
//! models (`kb`), robot platforms from URDF plus profile (`platform`), and
//! situation assessment of world snapshots into per-agent symbolic models
//! (`assess`), dialogue and grounding of what people say (`dialogue`),
//! the agent as a service (`service`: the KB-API socket, background sync,
//! the folder's owner lock), and execution (`exec`: requests to skills,
//! the simulated executor, experiences, shared plans).
//!
//! Assessment and platforms are pure computation over values the caller
//! passes in (a parsed world, a platform folder path); they do no network
//! I/O and never touch the knowledge base, so they can be tested and
//! benchmarked in isolation. The knowledge base owns the robot's KB folder:
//! nothing else writes there.

pub mod assess;
pub mod dialogue;
pub mod exec;
mod fsio;
pub mod kb;
pub mod platform;
pub mod service;
pub mod sync;
pub mod watch;
