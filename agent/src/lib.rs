//! The robot-side fleetkb agent: robot platforms (URDF plus profile), situation
//! assessment of world snapshots into per-agent symbolic models, and (in
//! their own modules) the local knowledge base and the sync client.
//!
//! Assessment and platforms are pure computation over values the caller
//! passes in (a parsed world, a platform folder path); they do no network
//! I/O and never touch the agent's store, so they can be tested and
//! benchmarked in isolation.

pub mod assess;
pub mod platform;
