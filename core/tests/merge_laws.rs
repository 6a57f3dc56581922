//! Property tests of the merge laws: merging an unchanged side gives the
//! other side, equal sides give themselves, and swapping ours and theirs
//! gives the same result (and the same kinds of conflict reasons).

use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::merge::{ItemMerge, MergeRules, merge_item};
use oxigraph::model::{Literal, NamedNode, Triple};
use proptest::prelude::*;
use std::collections::HashSet;

const FUNCTIONAL: &str = "http://x/functional";

/// A universe of 16 triples over two subjects; bit i of a mask selects
/// triple i. Half use a functional property so that conflicts arise.
fn graph(mask: u16) -> CanonicalGraph {
    let triples = (0..16).filter(|i| mask & (1 << i) != 0).map(|i| {
        let subject = NamedNode::new_unchecked(format!("http://x/s{}", i % 2));
        let predicate = if i % 4 < 2 {
            FUNCTIONAL
        } else {
            "http://x/plain"
        };
        Triple::new(
            subject,
            NamedNode::new_unchecked(predicate),
            Literal::from(i64::from(i / 4)),
        )
    });
    CanonicalGraph::from_triples(triples, "http://x/.well-known/genid/")
}

fn merge(b: u16, o: u16, t: u16) -> ItemMerge {
    let functional: HashSet<String> = [FUNCTIONAL.to_owned()].into();
    let rules = MergeRules {
        functional: &functional,
        validate: None,
    };
    merge_item(
        None,
        Some(&graph(b)),
        Some(&graph(o)),
        Some(&graph(t)),
        &rules,
    )
}

fn as_item(mask: u16) -> Option<CanonicalGraph> {
    Some(graph(mask)).filter(|g| !g.is_empty())
}

fn reason_codes(m: &ItemMerge) -> Option<Vec<&'static str>> {
    match m {
        ItemMerge::Clean(_) => None,
        ItemMerge::Conflict { reasons, .. } => {
            let mut codes: Vec<_> = reasons.iter().map(|r| r.code()).collect();
            codes.sort_unstable();
            Some(codes)
        }
    }
}

proptest! {
    #[test]
    fn unchanged_ours_takes_theirs(b: u16, t: u16) {
        prop_assert_eq!(merge(b, b, t), ItemMerge::Clean(as_item(t)));
    }

    #[test]
    fn unchanged_theirs_takes_ours(b: u16, o: u16) {
        prop_assert_eq!(merge(b, o, b), ItemMerge::Clean(as_item(o)));
    }

    #[test]
    fn identical_sides_are_taken_once(b: u16, x: u16) {
        prop_assert_eq!(merge(b, x, x), ItemMerge::Clean(as_item(x)));
    }

    #[test]
    fn swapping_sides_gives_the_same_result(b: u16, o: u16, t: u16) {
        let (ot, to) = (merge(b, o, t), merge(b, t, o));
        match (&ot, &to) {
            (ItemMerge::Clean(x), ItemMerge::Clean(y)) => prop_assert_eq!(x, y),
            _ => prop_assert_eq!(reason_codes(&ot), reason_codes(&to)),
        }
    }

    #[test]
    fn a_clean_merge_keeps_every_change_of_both_sides(b: u16, o: u16, t: u16) {
        if let ItemMerge::Clean(merged) = merge(b, o, t) {
            let merged = merged.unwrap_or_default();
            let (gb, go, gt) = (graph(b), graph(o), graph(t));
            for added in go.minus(&gb).into_iter().chain(gt.minus(&gb)) {
                prop_assert!(merged.contains_line(added));
            }
            for removed in gb.minus(&go).into_iter().chain(gb.minus(&gt)) {
                prop_assert!(!merged.contains_line(removed));
            }
        }
    }
}
