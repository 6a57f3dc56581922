//! Canonical N-Triples: byte-exact lines, the fast path for repository
//! files, and skolemization that is stable, faithful and terminates.

#[path = "../benches/canonical.rs"]
mod bench;

use fleetkb_core::canonical::{CanonicalGraph, line_of};
use fleetkb_core::rdf_input::{RdfSyntax, parse_triples};
use oxigraph::model::{BlankNode, Literal, NamedNode, NamedOrBlankNode, Term, Triple};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::collections::BTreeSet;

const GENID: &str = "https://kb.example.org/demo/.well-known/genid/";

fn canon(ttl: &str) -> CanonicalGraph {
    let triples = parse_triples(ttl.as_bytes(), RdfSyntax::Turtle, None).expect("valid turtle");
    CanonicalGraph::from_triples(triples, GENID)
}

/// The distinct skolem IRIs of a graph.
fn skolems(g: &CanonicalGraph) -> BTreeSet<String> {
    g.lines()
        .iter()
        .flat_map(|l| l.split(' '))
        .filter(|w| w.starts_with(&format!("<{GENID}")))
        .map(str::to_owned)
        .collect()
}

/// A deterministic property-test runner: fixed seed, no persistence files.
fn runner(cases: u32) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
}

#[test]
fn the_benchmark_runs_in_smoke_mode() {
    let figures = bench::run(2_000);
    assert!(figures.len() >= 6);
    assert!(figures.iter().all(|f| f.triples > 0));
}

#[test]
fn lines_are_byte_identical_to_oxrdf_display() {
    let text = prop_oneof![
        "[a-z \"\\\\]{0,8}",
        any::<String>(),
        "[\u{0}-\u{20}\u{7f}\u{fffe}\u{ffff}é]{0,6}",
    ];
    let literal = (text, 0..3u8).prop_map(|(s, kind)| match kind {
        0 => Literal::new_simple_literal(s),
        1 => Literal::new_language_tagged_literal_unchecked(s, "en-gb"),
        _ => Literal::new_typed_literal(s, NamedNode::new_unchecked("http://x/dt")),
    });
    runner(500)
        .run(&literal, |l| {
            let t = Triple::new(
                NamedNode::new_unchecked("http://x/s"),
                NamedNode::new_unchecked("http://x/p"),
                l,
            );
            prop_assert_eq!(line_of(&t), format!("{t} ."));
            // The fast path of parse_ntriples reads the line back to itself,
            // and oxigraph's parser agrees on what it means.
            let text = format!("{}\n", line_of(&t));
            let read = CanonicalGraph::parse_ntriples(&text, GENID).expect("our own line");
            prop_assert_eq!(read.lines(), &[line_of(&t)][..]);
            let parsed = parse_triples(text.as_bytes(), RdfSyntax::NTriples, None).expect("valid");
            prop_assert_eq!(&parsed, &vec![t.clone()]);
            // Non-canonical spellings of the same triple land on the same line.
            let spaced = format!("{}   <http://x/p>\t{} .\n", t.subject, t.object);
            prop_assert_eq!(
                CanonicalGraph::parse_ntriples(&spaced, GENID).expect("valid"),
                read
            );
            Ok(())
        })
        .expect("lines match Display");
}

#[test]
fn canonical_text_takes_the_fast_path_and_anything_else_is_canonicalized() {
    let g = canon(
        "@prefix x: <http://x/> . x:b x:p \"b\\n\" , 2 . x:a x:p \"é\"@fr , x:o . x:a x:q [ x:r 1 ] .",
    );
    let text = g.to_ntriples();
    assert_eq!(CanonicalGraph::parse_ntriples(&text, GENID), Ok(g.clone()));
    // Unsorted, duplicated, spaced, commented, escaped differently, blank
    // nodes: all valid N-Triples that read to the same canonical graph.
    let mut lines: Vec<&str> = text.lines().collect();
    lines.reverse();
    let variants = [
        lines.join("\n"),
        format!("{text}{}", lines[0]),
        text.replace("> <", ">   <"),
        format!("# a comment\n{text}"),
        text.replace('é', "\\u00E9"),
        text.replace(" .\n", ".\n"),
        text.trim_end().to_string(),
        text.replace("b\\n", "b\\u000A"),
        text.replace("@fr", "@FR"),
        text.replace(
            "\"b\\n\"",
            "\"b\\n\"^^<http://www.w3.org/2001/XMLSchema#string>",
        ),
    ];
    for v in &variants[8..] {
        assert_ne!(v, &text, "the variant changes the text");
    }
    for v in &variants {
        assert_eq!(
            CanonicalGraph::parse_ntriples(v, GENID).as_ref(),
            Ok(&g),
            "{v}"
        );
    }
    let blank = "<http://x/a> <http://x/q> _:z .\n_:z <http://x/r> \"1\"^^<http://www.w3.org/2001/XMLSchema#integer> .\n";
    let from_blank = CanonicalGraph::parse_ntriples(blank, GENID).expect("valid");
    assert_eq!(skolems(&from_blank), skolems(&g));
    // Bad lines name their place.
    let err = CanonicalGraph::parse_ntriples(
        "<http://x/a> <http://x/p> <http://x/o> .\n<http://x/a> <http://x/p> \"open .\n",
        GENID,
    )
    .expect_err("unterminated literal");
    assert_eq!(err.position.map(|p| p.0), Some(2), "{err}");
    assert!(err.message.starts_with("N-Triples"), "{err}");
}

#[test]
fn different_blank_nodes_never_merge() {
    // Siblings that differ only far down a chain stay apart: the refinement
    // runs to a stable partition, not a fixed number of rounds.
    let chain = |leaf: u32| {
        let mut s = String::new();
        for _ in 0..12 {
            s.push_str("[ x:n ");
        }
        s.push_str(&leaf.to_string());
        for _ in 0..12 {
            s.push_str(" ]");
        }
        s
    };
    let g = canon(&format!(
        "@prefix x: <http://x/> . x:a x:p {} , {} .",
        chain(1),
        chain(2)
    ));
    assert_eq!(skolems(&g).len(), 24);
    assert_eq!(g.len(), 2 + 2 * 12);
    // Two nodes of one component never merge, even when indistinguishable.
    let g = canon("@prefix x: <http://x/> . x:a x:p [ x:q _:m ] , [ x:q _:m ] .");
    assert_eq!(skolems(&g).len(), 3);
    assert_eq!(g.len(), 4);
    // Whole components that are identical are one lean node.
    let g = canon("@prefix x: <http://x/> . x:a x:p [ x:q 1 ] , [ x:q 1 ] .");
    assert_eq!(g.len(), 2);
    // Different neighbourhoods, one hop away.
    let g = canon("@prefix x: <http://x/> . x:a x:p [ x:q 1 ] . x:b x:p [ x:q 1 ] .");
    assert_eq!(skolems(&g).len(), 2);
}

#[test]
fn cycles_of_blank_nodes_terminate_and_keep_their_shape() {
    let g = canon("_:a <http://x/p> _:b . _:b <http://x/p> _:a .");
    assert_eq!(g.len(), 2);
    assert_eq!(skolems(&g).len(), 2);
    let g = canon("_:a <http://x/p> _:a .");
    assert_eq!(g.len(), 1);
    assert_eq!(skolems(&g).len(), 1);
    // A ring of 300: fully symmetric, so individualization must break it.
    let ring: String = (0..300)
        .map(|i| format!("_:n{i} <http://x/next> _:n{} .\n", (i + 1) % 300))
        .collect();
    let g = canon(&ring);
    assert_eq!(g.len(), 300);
    assert_eq!(skolems(&g).len(), 300);
    assert!(!g.to_ntriples().contains("_:"));
    // Relabelled and rotated, the ring canonicalizes to the same file.
    let rotated: String = (0..300)
        .map(|i| {
            format!(
                "_:m{} <http://x/next> _:m{} .\n",
                (i + 7) % 300,
                (i + 8) % 300
            )
        })
        .collect();
    assert_eq!(canon(&rotated), g);
}

#[test]
fn skolem_iris_are_stable_across_runs_and_machines() {
    // Pinned: a change here renames every skolem IRI in every repository.
    let g = canon(
        "@prefix kb: <https://w3id.org/fleetkb#> . <http://x/put> kb:parameter [ kb:name \"object\" ] .",
    );
    let b = format!("<{GENID}06c86c900360d6026c9852656ec47ba0>");
    assert_eq!(
        g.to_ntriples(),
        format!(
            "<http://x/put> <https://w3id.org/fleetkb#parameter> {b} .\n{b} <https://w3id.org/fleetkb#name> \"object\" .\n"
        )
    );
}

/// A small random graph over blank nodes b0..bn and a few IRIs and literals.
fn small_graph() -> impl Strategy<Value = Vec<(u8, u8, u8)>> {
    prop::collection::vec((0..8u8, 0..3u8, 0..10u8), 0..14)
}

fn build(edges: &[(u8, u8, u8)], label: impl Fn(u8) -> String) -> Vec<Triple> {
    edges
        .iter()
        .map(|&(s, p, o)| {
            let subject: NamedOrBlankNode = if s < 6 {
                BlankNode::new_unchecked(label(s)).into()
            } else {
                NamedNode::new_unchecked(format!("http://x/s{s}")).into()
            };
            let object: Term = match o {
                0..6 => BlankNode::new_unchecked(label(o)).into(),
                6..8 => NamedNode::new_unchecked(format!("http://x/o{o}")).into(),
                _ => Literal::from(i64::from(o)).into(),
            };
            Triple::new(
                subject,
                NamedNode::new_unchecked(format!("http://x/p{p}")),
                object,
            )
        })
        .collect()
}

#[test]
fn canonical_form_ignores_blank_labels_and_triple_order() {
    let case = (small_graph(), any::<u64>());
    runner(400)
        .run(&case, |(edges, seed)| {
            let first = CanonicalGraph::from_triples(build(&edges, |b| format!("b{b}")), GENID);
            // Another labelling and another order of the same graph.
            let mut shuffled = edges.clone();
            let len = shuffled.len().max(1) as u64;
            shuffled.rotate_left((seed % len) as usize);
            shuffled.reverse();
            let second = CanonicalGraph::from_triples(
                build(&shuffled, |b| {
                    format!("z{}", (u64::from(b) * 5 + seed) % 97)
                }),
                GENID,
            );
            prop_assert_eq!(&first, &second);
            prop_assert!(!first.to_ntriples().contains("_:"));
            // Skolemization never merges two nodes of one component, so a
            // graph whose blank nodes are connected keeps its triple count.
            Ok(())
        })
        .expect("canonical form is label-independent");
}
