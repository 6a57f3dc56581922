//! fleetkb's RDF Patch reader and writer held to Apache Jena's, the reference
//! implementation, through files Jena wrote and verdicts Jena gave
//! (`fixtures/patch/jena/`, made by `JenaPatchFixtures.java` there with
//! Jena's `jena-rdfpatch` 4.7.0; its README gives the commands).
//!
//! - Every patch Jena's writer wrote reads here, to the same dataset Jena
//!   gets when it applies it (`written/*.nq`, dumped by Jena).
//! - Every patch of `fixtures/patch/{good,bad}` and every patch fleetkb's own
//!   writer makes of the good ones (`jena/ours/`) has Jena's verdict in
//!   `verdicts.txt`: what Jena refuses is refused here too, with no
//!   exception; what Jena accepts is accepted here, to the same number of
//!   quads, except for the few refusals listed in [`STRICTER_THAN_JENA`],
//!   each with its reason (docs/rdf-patch.md says the same).
//!
//! `FLEETKB_BLESS=1` rewrites `jena/ours/` from the good fixtures; Jena's
//! verdicts must then be taken again with the generator.

use fleetkb_core::patch::{Op, Patch};
use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::{GraphName, Quad, Term};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/patch");

/// Patches Jena accepts that fleetkb refuses, and why. Everything else Jena
/// accepts must read here.
const STRICTER_THAN_JENA: &[(&str, &str)] = &[
    (
        "header_after_change.patch",
        "a header after data is ambiguous to apply",
    ),
    (
        "header_after_data.patch",
        "a header after data is ambiguous to apply",
    ),
    (
        "id_not_iri.patch",
        "H id names the patch and must be an IRI",
    ),
    (
        "previous_not_iri.patch",
        "H prev names a commit and must be an IRI",
    ),
    (
        "second_id.patch",
        "a second H id makes the patch's name ambiguous",
    ),
    (
        "literal_graph.patch",
        "a literal cannot name a graph in an RDF dataset",
    ),
    (
        "literal_subject.patch",
        "a literal cannot be a subject in an RDF dataset",
    ),
    (
        "relative_iri.patch",
        "a relative IRI has no base to resolve against",
    ),
    (
        "quoted_triple.patch",
        "an item graph holds plain triples, not RDF-star",
    ),
    (
        "long_string.patch",
        "no RDF Patch writer emits triple-quoted strings; rows stay on one line",
    ),
    (
        "unclosed_tx.patch",
        "a patch that ends inside a transaction may be truncated",
    ),
    (
        "prefix_graph_literal.patch",
        "a prefix's graph must be an IRI",
    ),
    (
        "prefixed_subject.patch",
        "Jena reads ex:s as the IRI <ex>: the patch would mean something else there",
    ),
    (
        "prefixed_undeclared.patch",
        "Jena reads ex:s as the IRI <ex>: the patch would mean something else there",
    ),
];

#[derive(Debug, PartialEq, Eq)]
enum Verdict {
    Accept { quads: usize },
    Refuse { why: String },
}

/// Jena's verdicts, by file name: `ACCEPT name quads=N` or
/// `REFUSE read|apply name message`.
fn jena_verdicts() -> BTreeMap<String, Verdict> {
    let text = std::fs::read_to_string(format!("{FIXTURES}/jena/verdicts.txt")).expect("verdicts");
    let mut out = BTreeMap::new();
    for line in text
        .lines()
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
    {
        let mut words = line.splitn(4, ' ');
        let verdict = match words.next() {
            Some("ACCEPT") => {
                let name = words.next().expect("name");
                let quads = words
                    .next()
                    .and_then(|q| q.strip_prefix("quads="))
                    .and_then(|q| q.parse().ok())
                    .expect("quads=N");
                (name, Verdict::Accept { quads })
            }
            Some("REFUSE") => {
                let stage = words.next().expect("read or apply");
                let name = words.next().expect("name");
                let why = format!("{stage}: {}", words.next().unwrap_or_default());
                (name, Verdict::Refuse { why })
            }
            other => panic!("verdicts.txt: bad line {line:?} ({other:?})"),
        };
        assert!(
            out.insert(verdict.0.to_owned(), verdict.1).is_none(),
            "verdicts.txt: {} twice",
            verdict.0
        );
    }
    out
}

fn patches_in(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "patch"))
        .collect();
    files.sort();
    files
}

fn name_of(p: &Path) -> String {
    p.file_name().expect("name").to_string_lossy().into_owned()
}

/// The dataset a patch leaves when applied to an empty one, as sorted
/// N-Quads lines with blank nodes written `_:_` (labels are the writer's).
fn applied(p: &Patch) -> Vec<String> {
    let mut set = BTreeSet::new();
    for c in &p.changes {
        let line = quad_line(&c.quad);
        match c.op {
            Op::Add => set.insert(line),
            Op::Delete => set.remove(&line),
        };
    }
    set.into_iter().collect()
}

fn quad_line(q: &Quad) -> String {
    let term = |t: Term| match t {
        Term::BlankNode(_) => "_:_".to_owned(),
        other => other.to_string(),
    };
    let mut line = format!(
        "{} {} {}",
        term(q.subject.clone().into()),
        q.predicate,
        term(q.object.clone())
    );
    match &q.graph_name {
        GraphName::NamedNode(g) => line.push_str(&format!(" {g}")),
        GraphName::BlankNode(_) => line.push_str(" _:_"),
        GraphName::DefaultGraph => {}
    }
    line
}

/// The dataset Jena's dump holds, in the same form.
fn jena_dataset(nq: &Path) -> Vec<String> {
    let text = std::fs::read(nq).expect("dump");
    let mut lines: Vec<String> = RdfParser::from_format(RdfFormat::NQuads)
        .for_slice(&text)
        .map(|q| quad_line(&q.expect("Jena's N-Quads")))
        .collect();
    lines.sort();
    lines
}

#[test]
fn patches_jena_wrote_read_to_the_dataset_jena_applies() {
    let written = patches_in(Path::new(&format!("{FIXTURES}/jena/written")));
    assert!(written.len() >= 4, "{} Jena-written patches", written.len());
    for path in written {
        let name = name_of(&path);
        let text = std::fs::read_to_string(&path).expect("patch");
        let patch = Patch::parse(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let expected = jena_dataset(&path.with_extension("nq"));
        assert_eq!(applied(&patch), expected, "{name}");
    }
}

#[test]
fn the_jena_written_push_keeps_its_headers() {
    let text =
        std::fs::read_to_string(format!("{FIXTURES}/jena/written/push.patch")).expect("fixture");
    let p = Patch::parse(&text).expect("Jena's patch");
    assert_eq!(
        p.id.as_deref(),
        Some("urn:uuid:6f1c3a52-8d0e-4b7a-9c2f-1e5d7a9b3c40")
    );
    assert_eq!(
        p.prev.as_deref(),
        Some("urn:fleetkb:commit:0123456789abcdef0123456789abcdef01234567")
    );
    let headers_only =
        std::fs::read_to_string(format!("{FIXTURES}/jena/written/headers_only.patch"))
            .expect("fixture");
    let p = Patch::parse(&headers_only).expect("Jena's patch");
    assert!(p.changes.is_empty());
    assert_eq!(p.headers, vec![("createdBy".into(), "\"jena\"".into())]);
}

/// fleetkb's writer output of every good fixture, as Jena was asked about it.
#[test]
fn what_fleetkb_writes_is_what_jena_was_shown() {
    let ours = PathBuf::from(format!("{FIXTURES}/jena/ours"));
    let bless = std::env::var_os("FLEETKB_BLESS").is_some();
    if bless {
        std::fs::create_dir_all(&ours).expect("folder");
    }
    for path in patches_in(Path::new(&format!("{FIXTURES}/good"))) {
        let text = std::fs::read_to_string(&path).expect("fixture");
        let written = Patch::parse(&text).expect("good fixture").to_text();
        let target = ours.join(format!("ours_{}", name_of(&path)));
        if bless {
            std::fs::write(&target, &written).expect("write");
        }
        let shown = std::fs::read_to_string(&target)
            .unwrap_or_else(|e| panic!("{}: {e} (FLEETKB_BLESS=1 writes it)", target.display()));
        assert_eq!(
            written,
            shown,
            "the writer changed; bless and take Jena's verdicts again ({})",
            target.display()
        );
    }
}

#[test]
fn fleetkb_refuses_what_jena_refuses_and_reads_what_it_accepts() {
    let verdicts = jena_verdicts();
    let stricter: BTreeMap<_, _> = STRICTER_THAN_JENA.iter().copied().collect();
    let mut seen = 0;
    for dir in ["good", "bad", "jena/written", "jena/ours"] {
        for path in patches_in(Path::new(&format!("{FIXTURES}/{dir}"))) {
            let name = name_of(&path);
            let text = std::fs::read_to_string(&path).expect("patch");
            let jena = verdicts
                .get(&name)
                .unwrap_or_else(|| panic!("{dir}/{name}: no Jena verdict in verdicts.txt"));
            let ours = Patch::parse(&text);
            match (jena, &ours) {
                (Verdict::Refuse { why }, Ok(_)) => {
                    panic!("{dir}/{name}: Jena refuses it ({why}) but fleetkb reads it")
                }
                (Verdict::Refuse { .. }, Err(_)) => {}
                (Verdict::Accept { quads }, Ok(p)) => {
                    assert!(
                        !stricter.contains_key(name.as_str()),
                        "{dir}/{name} is listed as refused but reads"
                    );
                    assert_eq!(
                        applied(p).len(),
                        *quads,
                        "{dir}/{name}: quads after applying"
                    );
                }
                (Verdict::Accept { .. }, Err(e)) => {
                    assert!(
                        stricter.contains_key(name.as_str()),
                        "{dir}/{name}: Jena accepts it, fleetkb refuses it ({e}) and no reason is listed"
                    );
                }
            }
            seen += 1;
        }
    }
    assert_eq!(
        seen,
        verdicts.len(),
        "verdicts.txt names files that are gone"
    );
}
