//! The bundled ontology (`ontology/*.ttl`): its triples, the items the hub
//! seeds a fleet with, and the facts the merge needs (functional properties).
//!
//! STUB: interface fixed, implementation owned by the semantics work.

use crate::canonical::CanonicalGraph;
use crate::ids::ItemId;
use std::collections::HashSet;

/// The parsed bundled ontology.
#[derive(Debug, Default)]
pub struct Ontology {
    functional: HashSet<String>,
}

impl Ontology {
    /// The ontology shipped in `ontology/`, parsed once.
    pub fn bundled() -> &'static Ontology {
        static ONTOLOGY: std::sync::OnceLock<Ontology> = std::sync::OnceLock::new();
        ONTOLOGY.get_or_init(Ontology::default)
    }

    /// IRIs of the properties declared `owl:FunctionalProperty`.
    pub fn functional_properties(&self) -> &HashSet<String> {
        &self.functional
    }

    /// The ontology as `ontology` items, one per bundled file.
    pub fn items(&self) -> Vec<(ItemId, CanonicalGraph)> {
        Vec::new()
    }
}
