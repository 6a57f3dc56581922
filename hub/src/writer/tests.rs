//! The writer's logic against both storages: the same jobs on the git
//! repository and on the in-memory one give the same answers, the same
//! commit ids and the same refs (the git ids are computed alike); a flush
//! that fails answers every job of its batch with the failure and leaves
//! the working index as published.

use super::*;
use crate::auth::Caller;
use crate::config::Role;
use crate::index::{MainEntry, PushOutcome};
use crate::repo::{Author, MemStorage, RepoWriter, open_or_init, read_refs};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{FleetId, GraphBase, ItemRef, MemberId};
use git2::Oid;
use std::collections::HashSet;
use tokio::sync::oneshot;

const BASE: &str = "https://kb.example.org/f/";

fn clock() -> i64 {
    1_700_000_000
}

fn caller(member: &str, role: Role) -> Caller {
    Caller {
        fleet: FleetId::new("f").expect("fleet id"),
        member: MemberId::new(member).expect("member id"),
        role,
    }
}

fn item(id: &str) -> ItemRef {
    ItemRef::parse("experiences", id).expect("item")
}

fn graph(lines: &[&str]) -> CanonicalGraph {
    let base = GraphBase::new(BASE).expect("base");
    let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
    CanonicalGraph::parse_ntriples(&text, &base.genid_prefix()).expect("N-Triples")
}

/// One triple `<x:s> <x:p> "o"`.
fn t(s: &str, o: &str) -> String {
    format!("<http://x/{s}> <http://x/p> \"{o}\" .")
}

/// A main with one commit holding item `e1` (two triples); its id and blob.
fn seed(st: &mut dyn Storage) -> (Index, Oid, Oid) {
    let blob = st
        .blob(
            graph(&[&t("a", "1"), &t("b", "1")])
                .to_ntriples()
                .as_bytes(),
        )
        .expect("blob");
    let empty = st.empty_tree().expect("empty tree");
    let tree = st
        .update_tree(empty, &[(item("e1").repo_path(), Some(blob))])
        .expect("tree");
    let author = Author {
        name: "fleetkb-hub".into(),
        email: "hub@fleetkb.invalid".into(),
        time: clock(),
    };
    let id = st.commit(tree, &[], &author, "seed\n").expect("commit");
    let mut ix = Index::default();
    ix.push_main(MainEntry {
        id,
        tree,
        author: "fleetkb-hub".into(),
        items: vec![(item("e1"), Some(blob))],
    });
    (ix, id, blob)
}

/// A push job and the receiver of its answer.
fn push_job(
    member: &str,
    patch: &str,
    prev: Oid,
    items: Vec<PushedItem>,
) -> (Job, oneshot::Receiver<Result<PushOutcome, FleetError>>) {
    let (reply, rx) = oneshot::channel();
    let job = Job::Push(PushJob {
        caller: caller(member, Role::Robot),
        patch_id: patch.into(),
        digest: format!("digest-{patch}"),
        prev,
        items,
        reply,
    });
    (job, rx)
}

fn pushed(id: &str, base: Option<Oid>, lines: &[&str]) -> PushedItem {
    PushedItem {
        item: item(id),
        base,
        theirs: Some(graph(lines)),
        added: lines.len() as u64,
        removed: 0,
    }
}

/// Applies the jobs as one batch, makes it durable and answers them (the
/// answers are published without a store or index here).
fn commit_batch<S: Storage>(w: &mut Writer<S>, cx: &Ctx<'_>, jobs: Vec<Job>) {
    let batch = w.apply(cx, jobs);
    w.make_durable(&batch).expect("durable");
    for r in batch.replies {
        r.send(None);
    }
}

/// What one storage answered: the outcomes of every push in order, the
/// edit's commit, and the refs after the last flush.
#[derive(Debug, PartialEq)]
struct Run {
    pushes: Vec<Result<PushOutcome, String>>,
    edit: Result<String, String>,
    refs: BTreeMap<String, Oid>,
}

/// Runs the same jobs in two batches: a fast-forward push, a push on the
/// old head (a merge), the same patch again, an edit of another item; then
/// a push on the old head that changes the item the first one changed.
fn scenario<S: Storage>(mut storage: S, refs_after: impl Fn(&S) -> BTreeMap<String, Oid>) -> Run {
    let base = GraphBase::new(BASE).expect("base");
    let cx = Ctx::new("f", &base, clock, HashSet::new);
    let (ix, seed_id, seed_blob) = seed(&mut storage);
    let mut w = Writer::new(storage, ix);
    let mut answers = Vec::new();

    let (j1, r1) = push_job(
        "r1",
        "p1",
        seed_id,
        vec![pushed("e1", Some(seed_blob), &[&t("a", "1"), &t("b", "2")])],
    );
    let (j2, r2) = push_job(
        "r2",
        "p2",
        seed_id,
        vec![pushed("e2", None, &[&t("c", "1")])],
    );
    let (j3, r3) = push_job(
        "r2",
        "p2",
        seed_id,
        vec![pushed("e2", None, &[&t("c", "1")])],
    );
    let (reply, mut re) = oneshot::channel();
    let edit = Job::Edit(EditJob {
        caller: caller("op", Role::Operator),
        items: vec![(item("e3"), Some(graph(&[&t("d", "1")])))],
        expect: Vec::new(),
        message: "operator edit".into(),
        reply,
    });
    commit_batch(&mut w, &cx, vec![j1, j2, j3, edit]);
    for mut rx in [r1, r2, r3] {
        answers.push(rx.try_recv().expect("answered").map_err(|e| e.to_string()));
    }
    let edit = re
        .try_recv()
        .expect("answered")
        .map(|c| c.commit)
        .map_err(|e| e.to_string());

    let (j4, r4) = push_job(
        "r3",
        "p4",
        seed_id,
        vec![pushed("e1", Some(seed_blob), &[&t("a", "3")])],
    );
    commit_batch(&mut w, &cx, vec![j4]);
    let mut r4 = r4;
    answers.push(r4.try_recv().expect("answered").map_err(|e| e.to_string()));
    Run {
        pushes: answers,
        edit,
        refs: refs_after(&w.storage),
    }
}

#[test]
fn the_same_jobs_give_the_same_commits_in_git_and_in_memory() {
    let mem = scenario(MemStorage::default(), |m| m.refs().clone());
    let dir = tempfile::tempdir().expect("temp dir");
    let (repo, _) = open_or_init(&dir.path().join("f.git")).expect("repository");
    let git = scenario(RepoWriter::new(&repo).expect("writer"), |_| {
        read_refs(&crate::repo::open(&dir.path().join("f.git")).expect("open")).expect("refs")
    });
    assert_eq!(mem, git);
    // What the jobs did, read off either run.
    let p = &mem.pushes;
    let first = p[0].as_ref().expect("fast-forward");
    assert!(!first.merged && first.commit == first.head);
    let second = p[1].as_ref().expect("merge");
    assert!(second.merged && second.conflicts.is_empty());
    assert_eq!(
        p[2], p[1],
        "the same patch again is answered from its record"
    );
    assert!(mem.edit.is_ok());
    let last = p[3].as_ref().expect("push on the old head");
    assert!(last.merged);
    assert_eq!(mem.refs.len(), 4, "main and three robots: {:?}", mem.refs);
}

#[test]
fn a_batch_that_cannot_be_made_durable_answers_every_job_with_the_failure_and_changes_nothing() {
    let base = GraphBase::new(BASE).expect("base");
    let cx = Ctx::new("f", &base, clock, HashSet::new);
    let mut storage = MemStorage::default();
    let (ix, seed_id, seed_blob) = seed(&mut storage);
    let published = ix.clone();
    let seeded = BTreeMap::from([(MAIN_REF.to_owned(), seed_id)]);
    storage.flush(&seeded).expect("the seed is durable");
    storage.fail_flush = true;
    let mut w = Writer::new(storage, ix);
    let (j1, mut r1) = push_job(
        "r1",
        "p1",
        seed_id,
        vec![pushed("e1", Some(seed_blob), &[&t("a", "9")])],
    );
    let (j2, mut r2) = push_job(
        "r2",
        "p2",
        seed_id,
        vec![pushed("e2", None, &[&t("c", "1")])],
    );
    let batch = w.apply(&cx, vec![j1, j2]);
    let e = w.make_durable(&batch).expect_err("the flush fails");
    w.fail(batch, &e, published);
    for rx in [&mut r1, &mut r2] {
        assert!(matches!(rx.try_recv(), Ok(Err(FleetError::DiskFull))));
    }
    assert_eq!(w.working.head_id(), Some(seed_id));
    assert_eq!(w.storage.flushes(), 1);
    assert_eq!(w.storage.refs(), &seeded);
    // The same push once the disk has room is applied, not answered as done.
    w.storage.fail_flush = false;
    let (j1, mut r1) = push_job(
        "r1",
        "p1",
        seed_id,
        vec![pushed("e1", Some(seed_blob), &[&t("a", "9")])],
    );
    commit_batch(&mut w, &cx, vec![j1]);
    let done = r1.try_recv().expect("answered").expect("applied");
    assert_ne!(done.head, seed_id.to_string());
    assert_eq!(
        w.storage.refs().get(MAIN_REF).map(|o| o.to_string()),
        Some(done.head)
    );
}

/// Pushes of `lines` for item `id` on `prev` (one item each).
fn push_on(
    w: &mut Writer<RepoWriter<'_>>,
    cx: &Ctx<'_>,
    member: &str,
    patch: &str,
    prev: Oid,
    id: &str,
    lines: &[&str],
) -> PushOutcome {
    let base = w.working.item_at(prev, &item(id));
    let (job, mut rx) = push_job(member, patch, prev, vec![pushed(id, base, lines)]);
    commit_batch(w, cx, vec![job]);
    rx.try_recv().expect("answered").expect("pushed")
}

#[test]
fn an_index_extended_by_each_fast_forward_equals_one_rebuilt_from_the_whole_history() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("f.git");
    let (repo, _) = open_or_init(&path).expect("repository");
    let base = GraphBase::new(BASE).expect("base");
    // `x:p` is functional: two sides setting it differently clash.
    let functional = || HashSet::from(["http://x/p".to_owned()]);
    let cx = Ctx::new("f", &base, clock, functional);
    let mut storage = RepoWriter::new(&repo).expect("writer");
    let (ix, seed_id, _) = seed(&mut storage);
    let mut w = Writer::new(storage, ix);
    let snapshot = |w: &Writer<RepoWriter<'_>>| {
        let mut r = BTreeMap::new();
        r.insert(MAIN_REF.to_owned(), w.working.head_id().expect("head"));
        for (robot, c) in &w.working.robots {
            r.insert(robot_ref(robot), *c);
        }
        r
    };
    let mut refs = vec![snapshot(&w)];
    w.storage.flush(&refs[0]).expect("seed durable");
    // A fast-forward, a merge of a push on an old head (a side commit), a
    // clash on the functional property (a conflict record), its
    // resolution, and a run of pushes in one step.
    push_on(&mut w, &cx, "r1", "p1", seed_id, "e1", &[&t("a", "2")]);
    refs.push(snapshot(&w));
    push_on(&mut w, &cx, "r2", "p2", seed_id, "e2", &[&t("c", "1")]);
    refs.push(snapshot(&w));
    let clash = push_on(&mut w, &cx, "r3", "p3", seed_id, "e1", &[&t("a", "3")]);
    assert_eq!(clash.conflicts.len(), 1, "the push clashes: {clash:?}");
    refs.push(snapshot(&w));
    let (reply, mut re) = oneshot::channel();
    let resolve = Job::Resolve(ResolveJob {
        caller: caller("op", Role::Operator),
        id: clash.conflicts[0].clone(),
        // The resolution is validated: a whole experience.
        take: Take::Edited(graph(&[
            "<http://x/a> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <https://w3id.org/fleetkb#Situation> .",
            "<http://x/a> <https://w3id.org/fleetkb#skill> <https://w3id.org/fleetkb#grasp> .",
            "<http://x/a> <https://w3id.org/fleetkb#performedBy> <http://x/robot> .",
            "<http://x/a> <https://w3id.org/fleetkb#participant> <http://x/cup> .",
            "<http://x/a> <https://w3id.org/fleetkb#outcome> <https://w3id.org/fleetkb#Success> .",
            "<http://x/a> <http://www.w3.org/ns/prov#generatedAtTime> \"2023-11-14T22:13:20Z\"^^<http://www.w3.org/2001/XMLSchema#dateTime> .",
        ])),
        message: Some("edited".into()),
        if_match: None,
        reply,
    });
    commit_batch(&mut w, &cx, vec![resolve]);
    re.try_recv().expect("answered").expect("resolved");
    refs.push(snapshot(&w));
    let head = w.working.head_id().expect("head");
    push_on(&mut w, &cx, "r1", "p5", head, "e3", &[&t("d", "1")]);
    push_on(&mut w, &cx, "r2", "p6", head, "e4", &[&t("e", "1")]);
    push_on(&mut w, &cx, "r3", "p7", seed_id, "e5", &[&t("f", "1")]);
    refs.push(snapshot(&w));

    let mut extended = crate::history::build_index(&repo, &refs[0]).expect("first index");
    for (step, r) in refs.iter().enumerate().skip(1) {
        let x = crate::history::extend(&repo, &extended, r)
            .expect("extends")
            .unwrap_or_else(|| panic!("step {step} is a plain extension"));
        for u in &x.updates {
            u.apply(&mut extended);
        }
        let rebuilt = crate::history::build_index(&repo, r).expect("rebuilt");
        assert_eq!(extended, rebuilt, "step {step}");
    }
    assert_eq!(extended.conflicts.len(), 1);
    assert_eq!(
        extended
            .conflicts
            .values()
            .next()
            .map(|c| c.record.state.as_str()),
        Some("resolved")
    );
}
