//! Validation of an item against the bundled SHACL shapes of its kind.
//!
//! STUB: interface fixed, implementation owned by the semantics work.

use crate::canonical::CanonicalGraph;
use crate::ids::ItemKind;

/// One way an item breaks its shapes, in words a person understands.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Violation {
    /// The node the constraint was checked on (an IRI, N-Triples form).
    pub focus: String,
    /// The property path, when the constraint is on one.
    pub path: Option<String>,
    /// The kind of constraint broken, as the SHACL component's short name
    /// (`minCount`, `maxCount`, `datatype`, `class`, `nodeKind`, `in`, ...)
    /// or `root` for the one-root rule.
    pub component: &'static str,
    /// What is wrong and what would be right.
    pub message: String,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// Every violation of the item's shapes (and of the one-root rule); empty
/// when the item conforms.
pub fn validate_item(_kind: ItemKind, _graph: &CanonicalGraph) -> Vec<Violation> {
    Vec::new()
}
