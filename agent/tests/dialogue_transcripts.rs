//! The seeds' dialogues as golden transcripts (seed 001 Dialogs, seed 002
//! learning by dialogue, seed 000 "X is like Y"), plus dialogues of the
//! same kinds with other words: every line of the robot's answers, the
//! facts it stated and the model each went into, the orders it grounded
//! and the items it staged. The format is in
//! `fixtures/dialogue/README.md`; each file is one conversation on a fresh
//! knowledge base with the bundled ontology.

use fleetkb_agent::dialogue::{Dialogue, Reply};
use fleetkb_agent::kb::{Kb, KbConfig, ManualClock, ModelId, Profile};
use fleetkb_agent::platform::PlatformLibrary;
use fleetkb_agent::watch;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{FleetId, ItemId, ItemKind, ItemRef, MemberId};
use fleetkb_core::rdf_input::{RdfSyntax, parse_triples};
use std::path::{Path, PathBuf};
use std::sync::Arc;

const BASE: &str = "https://kb.example.org/demo/";
const KB_NS: &str = "https://w3id.org/fleetkb#";

fn fresh_kb() -> (tempfile::TempDir, Kb) {
    let dir = tempfile::tempdir().expect("temp dir");
    let config = KbConfig::new(
        "http://127.0.0.1:7878",
        FleetId::new("demo").expect("fleet"),
        MemberId::new("jido").expect("robot"),
    );
    Kb::create(dir.path(), &config).expect("create kb");
    let kb = Kb::open(dir.path(), Arc::new(ManualClock::new(0))).expect("open kb");
    (dir, kb)
}

/// A statement's terms in full IRIs, as the reply's triples print.
fn full(stmt: &str) -> String {
    stmt.split_whitespace()
        .map(|t| {
            if let Some(l) = t.strip_prefix("kb:") {
                format!("<{KB_NS}{l}>")
            } else if let Some(l) = t.strip_prefix("rdfs:") {
                format!("<http://www.w3.org/2000/01/rdf-schema#{l}>")
            } else if let Some(l) = t.strip_prefix("owl:") {
                format!("<http://www.w3.org/2002/07/owl#{l}>")
            } else if let Some(l) = t.strip_prefix("prov:") {
                format!("<http://www.w3.org/ns/prov#{l}>")
            } else if t == "a" {
                "<http://www.w3.org/1999/02/22-rdf-syntax-ns#type>".to_owned()
            } else if let Some(r) = t.strip_prefix('<')
                && !r.contains(':')
            {
                format!("<{BASE}{r}")
            } else {
                t.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn stage(kb: &mut Kb, kind: &str, id: &str, turtle: &str, at: &str) {
    let doc = format!(
        "@prefix kb: <{KB_NS}> . @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> . \
         @prefix owl: <http://www.w3.org/2002/07/owl#> . @prefix a: <{BASE}actions/> . {turtle}"
    );
    let triples = parse_triples(doc.as_bytes(), RdfSyntax::Turtle, None)
        .unwrap_or_else(|e| panic!("{at}: {e}"));
    let kind: ItemKind = kind.parse().unwrap_or_else(|_| panic!("{at}: kind {kind}"));
    let graph = CanonicalGraph::from_triples(triples, &kb.config().graph_base.genid_prefix());
    kb.stage_put(kind, &ItemId::new(id).expect("id"), graph)
        .unwrap_or_else(|e| panic!("{at}: {e}"));
}

/// Plays one transcript; panics naming the file and line that failed.
fn play(path: &Path) {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("?")
        .to_owned();
    let text = std::fs::read_to_string(path).expect("read transcript");
    let (_dir, mut kb) = fresh_kb();
    let mut dialogue = Dialogue::new();
    let mut reply: Option<Reply> = None;
    let mut next_line = 0;
    let check_done = |reply: &Option<Reply>, next: usize, at: &str| {
        if let Some(r) = reply {
            assert_eq!(
                next,
                r.lines.len(),
                "{at}: the robot said more than the transcript lists: {:?}",
                &r.lines[next..]
            );
        }
    };
    for (n, line) in text.lines().enumerate() {
        let at = format!("{name}:{}", n + 1);
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if let Some(rest) = line.strip_prefix("fact ") {
            let (model, stmt) = rest.split_once(": ").expect("fact MODEL: S P O");
            kb.add(
                &ModelId::new(model).expect("model"),
                &[stmt],
                Profile::LongTerm,
            )
            .unwrap_or_else(|e| panic!("{at}: {e}"));
        } else if let Some(rest) = line.strip_prefix("stage ") {
            let (head, turtle) = rest.split_once(": ").expect("stage KIND ID: TURTLE");
            let (kind, id) = head.split_once(' ').expect("stage KIND ID");
            stage(&mut kb, kind, id, turtle, &at);
        } else if let Some(rest) = line.strip_prefix('>') {
            check_done(&reply, next_line, &at);
            let (lang, rest) = rest.split_once(' ').expect("> SPEAKER: TEXT");
            let lang = if lang.is_empty() { "en" } else { lang };
            let (speaker, said) = rest.split_once(": ").expect("> SPEAKER: TEXT");
            let r = dialogue
                .say(&mut kb, speaker, said, lang)
                .unwrap_or_else(|e| panic!("{at}: {e}"));
            reply = Some(r);
            next_line = 0;
        } else if let Some(rest) = line.strip_prefix("watch ") {
            check_done(&reply, next_line, &at);
            let (speaker, file) = rest.split_once(": ").expect("watch SPEAKER: FILE");
            let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
            let path = dir.join("tests/fixtures/watch").join(file);
            let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{at}: {e}"));
            let seq = watch::read_jsonl(&text, file).unwrap_or_else(|e| panic!("{at}: {e}"));
            let platforms = PlatformLibrary::new(dir.join("../robots"));
            let params = watch::WatchParams::default();
            let obs =
                watch::observe(&seq, &platforms, &params).unwrap_or_else(|e| panic!("{at}: {e}"));
            reply = Some(
                dialogue
                    .watched(&mut kb, speaker, &obs, &params.matcher)
                    .unwrap_or_else(|e| panic!("{at}: {e}")),
            );
            next_line = 0;
        } else if let Some(rest) = line.strip_prefix("ask-name ") {
            check_done(&reply, next_line, &at);
            let (speaker, object) = rest.split_once(": ").expect("ask-name SPEAKER: <OBJECT>");
            let object = full(object);
            let iri = object.trim_start_matches('<').trim_end_matches('>');
            let term = oxigraph::model::Term::NamedNode(
                oxigraph::model::NamedNode::new(iri).expect("iri"),
            );
            reply = Some(
                dialogue
                    .ask_name(&mut kb, speaker, &term, "en")
                    .unwrap_or_else(|e| panic!("{at}: {e}")),
            );
            next_line = 0;
        } else if let Some(expected) = line.strip_prefix("< ") {
            let r = reply
                .as_ref()
                .expect("an answer line before anything was said");
            assert!(
                next_line < r.lines.len(),
                "{at}: expected the robot to say {expected:?}; it said only {:?}",
                r.lines
            );
            assert_eq!(r.lines[next_line], expected, "{at}: the robot's answer");
            next_line += 1;
        } else if let Some(rest) = line.strip_prefix("+ ") {
            let (model, stmt) = rest.split_once(": ").expect("+ MODEL: S P O");
            let r = reply.as_ref().expect("a reply");
            let want = full(stmt);
            let stated: Vec<String> = r
                .stated
                .iter()
                .filter(|s| s.model.as_str() == model)
                .map(|s| {
                    format!(
                        "{} {} {}",
                        s.triple.subject, s.triple.predicate, s.triple.object
                    )
                })
                .collect();
            assert!(
                stated.contains(&want),
                "{at}: expected {want} stated into {model}; stated there: {stated:#?}"
            );
            let m = ModelId::new(model).expect("model");
            assert!(
                kb.exists(&m, &[stmt]).expect("exists"),
                "{at}: {model} does not hold {stmt}"
            );
        } else if let Some(rest) = line.strip_prefix("- ") {
            let (model, stmt) = rest.split_once(": ").expect("- MODEL: S P O");
            let m = ModelId::new(model).expect("model");
            assert!(
                !kb.exists(&m, &[stmt]).expect("exists"),
                "{at}: {model} holds {stmt}"
            );
        } else if let Some(rest) = line.strip_prefix("order ") {
            let r = reply.as_ref().expect("a reply");
            let mut parts = rest.split_whitespace();
            let action = full(parts.next().expect("order ACTION"));
            let roles: Vec<(String, String)> = parts
                .map(|p| {
                    let (role, holder) = p.split_once('=').expect("ROLE=HOLDER");
                    (full(role), full(holder))
                })
                .collect();
            let found = r.orders.iter().any(|o| {
                format!("<{}>", o.action.as_str()) == action
                    && roles.iter().all(|(role, holder)| {
                        o.roles.iter().any(|b| {
                            format!("<{}>", b.role.as_str()) == *role
                                && b.holder.to_string() == *holder
                        })
                    })
            });
            assert!(
                found,
                "{at}: expected order {action} {roles:?}; got {:#?}",
                r.orders
            );
        } else if let Some(item) = line.strip_prefix("staged ") {
            let r = reply.as_ref().expect("a reply");
            let have: Vec<String> = r.staged.iter().map(ToString::to_string).collect();
            assert!(
                have.iter().any(|h| h == item),
                "{at}: expected {item} staged; staged: {have:?}"
            );
        } else if let Some(rest) = line.strip_prefix("holds ") {
            let (item, stmt) = rest.split_once(": ").expect("holds KIND/ID: S P O");
            let (kind, id) = item.split_once('/').expect("KIND/ID");
            let r = ItemRef::new(kind.parse().expect("kind"), ItemId::new(id).expect("id"));
            let graph = kb
                .item(&r)
                .unwrap_or_else(|| panic!("{at}: no item {item}"));
            let want = format!("{} .", full(stmt));
            let lines: Vec<String> = graph.to_ntriples().lines().map(str::to_owned).collect();
            assert!(
                lines.contains(&want),
                "{at}: {item} lacks {want}; it holds {lines:#?}"
            );
        } else {
            panic!("{at}: unreadable transcript line {line:?}");
        }
    }
    check_done(&reply, next_line, &format!("{name}:end"));
}

fn transcripts() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/dialogue");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("fixtures")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "txt"))
        .collect();
    files.sort();
    files
}

/// Every transcript plays as written (a failure names its file and line;
/// `TRANSCRIPT=name` plays one).
#[test]
fn every_golden_transcript_plays_line_for_line() {
    let only = std::env::var("TRANSCRIPT").ok();
    let mut failed = Vec::new();
    for path in transcripts() {
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("?")
            .to_owned();
        if only.as_ref().is_some_and(|o| !name.contains(o.as_str())) {
            continue;
        }
        if let Err(e) = std::panic::catch_unwind(|| play(&path)) {
            let msg = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                .unwrap_or_default();
            failed.push(msg);
        }
    }
    assert!(
        failed.is_empty(),
        "{} transcript(s) failed:\n{}",
        failed.len(),
        failed.join("\n\n")
    );
}
