//! Placeholder

pub mod kb;
