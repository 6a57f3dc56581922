//! `diff` and `apply`: applying the diff of two datasets to the first gives
//! the second, changes apply in order, and blank nodes of a patch get the
//! same skolem IRIs as the same triples ingested as a file.

use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::patch::{Change, Dataset, Op, Patch, apply, diff};
use fleetkb_core::rdf_input::RdfSyntax;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

const GENID: &str = "https://kb.example.org/demo/.well-known/genid/";
const PUT: &str = "https://kb.example.org/demo/actions/put";

fn changes(text: &str) -> Vec<Change> {
    Patch::parse(text).expect("valid patch").changes
}

fn graph(ttl: &str) -> CanonicalGraph {
    CanonicalGraph::parse(ttl.as_bytes(), RdfSyntax::Turtle, GENID).expect("valid turtle")
}

#[test]
fn changes_apply_in_order_and_absent_deletes_are_no_ops() {
    let old: Dataset = [(PUT.to_owned(), graph("<http://x/s> <http://x/p> 1 ."))].into();
    let out = apply(
        &old,
        &changes(&format!(
            "TX .\n\
             A <http://x/s> <http://x/p> 2 <{PUT}> .\n\
             D <http://x/s> <http://x/p> 2 <{PUT}> .\n\
             D <http://x/s> <http://x/p> 99 <{PUT}> .\n\
             D <http://x/s> <http://x/p> 1 <{PUT}> .\n\
             A <http://x/s> <http://x/p> 1 <{PUT}> .\n\
             A <http://x/s> <http://x/p> 3 <{PUT}> .\n\
             TC .\n"
        )),
        GENID,
    );
    assert_eq!(out[PUT], graph("<http://x/s> <http://x/p> 1, 3 ."));
}

#[test]
fn a_graph_left_empty_disappears() {
    let other = "https://kb.example.org/demo/objects/cup";
    let old: Dataset = [
        (PUT.to_owned(), graph("<http://x/s> <http://x/p> 1 .")),
        (other.to_owned(), graph("<http://x/c> <http://x/p> 1 .")),
    ]
    .into();
    let out = apply(
        &old,
        &changes(&format!("D <http://x/s> <http://x/p> 1 <{PUT}> .")),
        GENID,
    );
    assert!(!out.contains_key(PUT));
    assert_eq!(out[other], old[other]);
}

#[test]
fn patch_blank_nodes_match_file_ingest_and_are_stable() {
    let patch = format!(
        "A <{PUT}> <https://w3id.org/fleetkb#parameter> _:p <{PUT}> .\n\
         A _:p <https://w3id.org/fleetkb#name> \"object\" <{PUT}> .\n\
         A <{PUT}> <https://w3id.org/fleetkb#parameter> _:q <{PUT}> .\n\
         A _:q <https://w3id.org/fleetkb#name> \"target\" <{PUT}> .\n"
    );
    let out = apply(&Dataset::new(), &changes(&patch), GENID);
    let file = graph(&format!(
        "<{PUT}> <https://w3id.org/fleetkb#parameter> [ <https://w3id.org/fleetkb#name> \"object\" ] , [ <https://w3id.org/fleetkb#name> \"target\" ] ."
    ));
    assert_eq!(out[PUT], file);
    // Relabelled, the same patch gives the same IRIs.
    let relabelled = patch.replace("_:p", "_:zz").replace("_:q", "_:p");
    assert_eq!(apply(&Dataset::new(), &changes(&relabelled), GENID), out);
    // A label means one node per graph: the same label in another graph is
    // another node there, and a D naming it deletes what its A added.
    let other = "https://kb.example.org/demo/actions/take";
    let two = format!(
        "{patch}A _:p <https://w3id.org/fleetkb#name> \"object\" <{other}> .\n\
         D _:q <https://w3id.org/fleetkb#name> \"target\" <{PUT}> .\n\
         D _:unknown <https://w3id.org/fleetkb#name> \"target\" <{PUT}> .\n"
    );
    let out2 = apply(&Dataset::new(), &changes(&two), GENID);
    assert_eq!(out2[PUT].len(), 3);
    assert_eq!(out2[other].len(), 1);
    assert!(!out2[PUT].to_ntriples().contains("_:"));
}

#[test]
fn diff_lists_deletions_then_additions_per_graph_in_order() {
    let a = "https://kb.example.org/demo/actions/a";
    let b = "https://kb.example.org/demo/actions/b";
    let old: Dataset = [
        (a.to_owned(), graph("<http://x/s> <http://x/p> 1, 2 .")),
        (b.to_owned(), graph("<http://x/s> <http://x/p> 1 .")),
    ]
    .into();
    let new: Dataset = [
        (a.to_owned(), graph("<http://x/s> <http://x/p> 2, 3 .")),
        (
            "https://kb.example.org/demo/actions/c".to_owned(),
            graph("<http://x/s> <http://x/p> 5 ."),
        ),
    ]
    .into();
    let text = Patch {
        changes: diff(&old, &new),
        ..Patch::default()
    }
    .to_text();
    let int = "^^<http://www.w3.org/2001/XMLSchema#integer>";
    assert_eq!(
        text,
        format!(
            "TX .\n\
             D <http://x/s> <http://x/p> \"1\"{int} <{a}> .\n\
             A <http://x/s> <http://x/p> \"3\"{int} <{a}> .\n\
             D <http://x/s> <http://x/p> \"1\"{int} <{b}> .\n\
             A <http://x/s> <http://x/p> \"5\"{int} <https://kb.example.org/demo/actions/c> .\n\
             TC .\n"
        )
    );
    assert!(diff(&old, &old).is_empty());
}

/// A random dataset: up to four graphs of up to eight triples from a small
/// pool, so that old and new overlap.
fn arb_dataset() -> impl Strategy<Value = Dataset> {
    let triple = (0..3u8, 0..2u8, 0..6u8);
    prop::collection::btree_map(
        (0..4u8).prop_map(|g| format!("https://kb.example.org/demo/actions/g{g}")),
        prop::collection::vec(triple, 1..8),
        0..4,
    )
    .prop_map(|m| {
        m.into_iter()
            .map(|(g, ts)| {
                let ttl: String = ts
                    .iter()
                    .map(|(s, p, o)| match o {
                        0..3 => format!("<http://x/s{s}> <http://x/p{p}> <http://x/o{o}> .\n"),
                        3 => format!("<http://x/s{s}> <http://x/p{p}> \"v\\\"{o}\"@en .\n"),
                        _ => format!("<http://x/s{s}> <http://x/p{p}> {o} .\n"),
                    })
                    .collect();
                (g, graph(&ttl))
            })
            .collect()
    })
}

#[test]
fn apply_of_diff_gives_the_new_dataset() {
    let config = Config {
        cases: 300,
        failure_persistence: None,
        ..Config::default()
    };
    TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
        .run(&(arb_dataset(), arb_dataset()), |(old, new)| {
            let changes = diff(&old, &new);
            prop_assert_eq!(&apply(&old, &changes, GENID), &new);
            // Through the text form as well.
            let text = Patch {
                changes,
                ..Patch::default()
            }
            .to_text();
            let parsed = Patch::parse(&text).expect("written patches parse");
            prop_assert_eq!(apply(&old, &parsed.changes, GENID), new);
            prop_assert!(
                parsed
                    .changes
                    .iter()
                    .all(|c| c.op == Op::Add || c.op == Op::Delete)
            );
            Ok(())
        })
        .expect("apply(old, diff(old, new)) == new");
}
