//! Crash safety of the KB's batched sync writes (`apply_pulled`,
//! `clear_staged`): a journal torn at any byte leaves the KB as it was, a
//! complete one is replayed at open, twice is harmless, and a bad journal
//! is a clear error.
//!
//! The one thing to know: these tests make the journal a crash would leave
//! from the very batch `apply_pulled` builds (`Kb::add_pulled`), so they
//! check the real files, not a model of them.

use super::*;
use crate::fsio::JOURNAL;
use fleetkb_core::ids::{FleetId, MemberId};

const GENID: &str = "https://kb.example.org/demo/.well-known/genid/";

fn config() -> KbConfig {
    KbConfig::new(
        "http://127.0.0.1:7878",
        FleetId::new("demo").expect("valid fleet"),
        MemberId::new("jido").expect("valid robot"),
    )
}

fn open(dir: &Path) -> Result<Kb, KbError> {
    Kb::open(dir, Arc::new(ManualClock::new(0)))
}

fn object(id: &str, label: &str) -> (ItemRef, CanonicalGraph) {
    let ttl = format!(
        "@prefix kb: <https://w3id.org/fleetkb#> .
         @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
         <https://kb.example.org/demo/objects/sig-{id}> a kb:ObjectSignature ;
           kb:describes <https://kb.example.org/demo/objects/{id}> ;
           rdfs:label \"{label}\"@en ."
    );
    let g = CanonicalGraph::parse(ttl.as_bytes(), RdfSyntax::Turtle, GENID).expect("valid turtle");
    (
        ItemRef::new(ItemKind::Objects, ItemId::new(id).expect("valid id")),
        g,
    )
}

/// Every file under a folder with its bytes.
fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read dir") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).expect("under dir");
                out.push((
                    rel.display().to_string(),
                    std::fs::read(&p).expect("read file"),
                ));
            }
        }
    }
    out.sort();
    out
}

/// A KB that synced `cup` and `plate` at commit `a…`, and the pull that
/// follows: `cup` changed, `plate` deleted, `bowl` new, head `b…`.
struct Case {
    _tmp: tempfile::TempDir,
    dir: PathBuf,
    before: Vec<(String, Vec<u8>)>,
    pull: Vec<(ItemRef, Option<CanonicalGraph>)>,
    head: String,
}

fn case() -> Case {
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("kb");
    Kb::create(&dir, &config()).expect("create");
    let mut kb = open(&dir).expect("open");
    let first: Vec<_> = [object("cup", "cup"), object("plate", "plate")]
        .into_iter()
        .map(|(i, g)| (i, Some(g)))
        .collect();
    kb.apply_pulled(&first, &"a".repeat(40))
        .expect("first pull");
    drop(kb);
    let before = tree(&dir);
    let (cup, cup2) = object("cup", "red cup");
    let (bowl, bowl_g) = object("bowl", "bowl");
    let (plate, _) = object("plate", "plate");
    Case {
        _tmp: tmp,
        dir,
        before,
        pull: vec![(cup, Some(cup2)), (plate, None), (bowl, Some(bowl_g))],
        head: "b".repeat(40),
    }
}

impl Case {
    fn journal(&self) -> Vec<u8> {
        let kb = open(&self.dir).expect("open");
        let mut batch = Batch::new(&self.dir);
        kb.add_pulled(&mut batch, &self.pull, &self.head);
        batch.encode()
    }

    /// The folder after the pull, applied normally in a copy of the KB.
    fn after(&self) -> Vec<(String, Vec<u8>)> {
        let other = case();
        let mut kb = open(&other.dir).expect("open");
        kb.apply_pulled(&self.pull, &self.head).expect("pull");
        tree(&other.dir)
    }

    /// Puts the KB folder back to exactly `files`.
    fn restore(&self, files: &[(String, Vec<u8>)]) {
        std::fs::remove_dir_all(&self.dir).expect("clear");
        for (rel, data) in files {
            let p = self.dir.join(rel);
            std::fs::create_dir_all(p.parent().expect("has a folder")).expect("mkdir");
            std::fs::write(&p, data).expect("write");
        }
        for sub in ["staged", "models", "local", "synced/objects"] {
            std::fs::create_dir_all(self.dir.join(sub)).expect("mkdir");
        }
    }
}

#[test]
fn a_pull_lands_items_and_base_commit_together_and_leaves_no_journal() {
    let c = case();
    let mut kb = open(&c.dir).expect("open");
    kb.apply_pulled(&c.pull, &c.head).expect("pull");
    assert!(!c.dir.join(JOURNAL).exists());
    let kb = open(&c.dir).expect("reopen");
    assert_eq!(kb.config().base_commit.as_deref(), Some(c.head.as_str()));
    let ids: Vec<String> = kb.synced().keys().map(|i| i.id.to_string()).collect();
    assert_eq!(ids, ["bowl", "cup"]);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(c.dir.join(CONFIG_FILE))
            .expect("kb.toml")
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o600, "kb.toml may hold the token");
    }
}

#[test]
fn a_journal_torn_at_any_byte_leaves_the_kb_as_it_was() {
    let c = case();
    let bytes = c.journal();
    assert_eq!(tree(&c.dir), c.before, "building a batch writes nothing");
    for len in 0..bytes.len() {
        std::fs::write(c.dir.join(JOURNAL), &bytes[..len]).expect("torn journal");
        // Opening a KB reasons over the ontology (slow in a debug build):
        // at every byte, the recovery `Kb::open` starts with; a whole open
        // where a torn journal looks most complete (after each line, and
        // one byte short).
        if len + 1 != bytes.len() && (len == 0 || bytes[len - 1] != b'\n') {
            assert_eq!(
                crate::fsio::recover(&c.dir).expect("recover"),
                crate::fsio::Recovery::Discarded
            );
            assert_eq!(tree(&c.dir), c.before, "torn at {len}");
            continue;
        }
        let kb = open(&c.dir).unwrap_or_else(|e| panic!("torn at {len}: {e}"));
        assert_eq!(
            kb.config().base_commit.as_deref(),
            Some("a".repeat(40).as_str())
        );
        assert_eq!(kb.synced().len(), 2, "torn at {len}");
        drop(kb);
        assert_eq!(tree(&c.dir), c.before, "torn at {len}");
    }
}

#[test]
fn a_complete_journal_is_replayed_at_open_before_or_after_applying() {
    let c = case();
    let bytes = c.journal();
    let after = c.after();
    // Crash right after the commit point (nothing applied), and after
    // everything was applied but before the journal went.
    for applied in [&c.before, &after] {
        c.restore(applied);
        std::fs::write(c.dir.join(JOURNAL), &bytes).expect("journal");
        let kb = open(&c.dir).expect("open replays");
        assert_eq!(kb.config().base_commit.as_deref(), Some(c.head.as_str()));
        let ids: Vec<String> = kb.synced().keys().map(|i| i.id.to_string()).collect();
        assert_eq!(ids, ["bowl", "cup"]);
        drop(kb);
        assert_eq!(tree(&c.dir), after);
        // The same journal again, over its own result: harmless.
        std::fs::write(c.dir.join(JOURNAL), &bytes).expect("journal");
        drop(open(&c.dir).expect("open replays twice"));
        assert_eq!(tree(&c.dir), after);
    }
}

#[test]
fn clearing_staged_changes_is_one_batch() {
    let c = case();
    let mut kb = open(&c.dir).expect("open");
    let (cup, g) = object("cup", "blue cup");
    kb.stage_put(cup.kind, &cup.id, g).expect("stage");
    let (spoon, g) = object("spoon", "spoon");
    kb.stage_put(spoon.kind, &spoon.id, g).expect("stage");
    kb.clear_staged(&[cup.clone(), spoon.clone()])
        .expect("clear");
    assert!(kb.staged().is_empty());
    let synced_cup = kb.synced().get(&cup).expect("cup is synced");
    assert_eq!(kb.item(&cup), Some(synced_cup), "the synced version shows");
    assert_eq!(kb.item(&spoon), None, "a cleared new item is gone");
    drop(kb);
    let kb = open(&c.dir).expect("reopen");
    assert!(kb.staged().is_empty());
    assert!(!c.dir.join(JOURNAL).exists());
}

#[test]
fn a_bad_journal_is_a_clear_error_that_names_it() {
    let c = case();
    // A checksum that holds over a path out of the KB.
    let mut batch = Batch::new(&c.dir);
    batch.put(Path::new("synced/objects/x.nt"), b"x".to_vec());
    let good = batch.encode();
    let text = String::from_utf8(good).expect("text journal");
    let hostile = text.replace("synced/objects/x.nt", "../../escape.nt");
    // Re-checksum the hostile body, as a deliberate forger would.
    let body_end = hostile.trim_end().rfind('\n').expect("end line") + 1;
    let body = &hostile[..body_end];
    let sum: String = {
        use sha2::Digest;
        sha2::Sha256::digest(body.as_bytes())
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    };
    std::fs::write(c.dir.join(JOURNAL), format!("{body}end 1 {sum}\n")).expect("journal");
    let e = open(&c.dir).expect_err("hostile journal");
    let message = e.to_string();
    assert!(message.contains(".batch.journal"), "{message}");
    assert!(message.contains("batch journal"), "{message}");
    assert!(!c.dir.parent().expect("parent").join("escape.nt").exists());

    // A journal that is a folder: an I/O error that names it.
    std::fs::remove_file(c.dir.join(JOURNAL)).expect("remove");
    std::fs::create_dir(c.dir.join(JOURNAL)).expect("mkdir");
    let e = open(&c.dir).expect_err("journal is a folder");
    assert!(e.to_string().contains(".batch.journal"), "{e}");
}

#[test]
fn a_single_file_write_finishes_an_unfinished_batch_first() {
    // A clear that committed but failed halfway (say, a full disk) leaves
    // its journal; staging the item again must not be undone by its replay.
    let c = case();
    let mut kb = open(&c.dir).expect("open");
    let (cup, g) = object("cup", "blue cup");
    kb.stage_put(cup.kind, &cup.id, g).expect("stage");
    let mut unfinished = Batch::new(&c.dir);
    unfinished.remove(&Path::new(STAGED).join(items::rel_path(&cup)));
    std::fs::write(c.dir.join(JOURNAL), unfinished.encode()).expect("journal");
    let (_, g) = object("cup", "green cup");
    kb.stage_put(cup.kind, &cup.id, g.clone())
        .expect("stage again");
    assert!(!c.dir.join(JOURNAL).exists());
    drop(kb);
    let kb = open(&c.dir).expect("reopen");
    assert_eq!(kb.staged().get(&cup), Some(&Staged::Put(g)));
}
