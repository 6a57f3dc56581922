//! `fleetkb merge` as a git merge driver: a real `git merge` of two branches
//! of a knowledge repository calls it through `.gitattributes`, merges what
//! git's line merge cannot, and stops on a real clash (docs/merge.md).

use std::path::Path;
use std::process::{Command, Output};

fn git(repo: &Path, args: &[&str]) -> Output {
    Command::new("git")
        .args(args)
        .current_dir(repo)
        .env("GIT_CONFIG_GLOBAL", "/dev/null")
        .env("GIT_CONFIG_NOSYSTEM", "1")
        .env("GIT_AUTHOR_NAME", "tester")
        .env("GIT_AUTHOR_EMAIL", "tester@fleetkb.invalid")
        .env("GIT_COMMITTER_NAME", "tester")
        .env("GIT_COMMITTER_EMAIL", "tester@fleetkb.invalid")
        .env("GIT_AUTHOR_DATE", "2026-12-01T10:00:00Z")
        .env("GIT_COMMITTER_DATE", "2026-12-01T10:00:00Z")
        .output()
        .expect("git runs")
}

fn ok(repo: &Path, args: &[&str]) {
    let out = git(repo, args);
    assert!(
        out.status.success(),
        "git {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `actions/put` where the hub keeps it: `{kind}/{shard}/{id}.nt`, the
/// path git hands the driver as `%P`.
const PUT: &str = "actions/37/put.nt";
const S: &str = "<https://kb.example.org/demo/actions/put>";
const TYPE: &str = "<http://www.w3.org/1999/02/22-rdf-syntax-ns#type>";
const KB: &str = "https://w3id.org/fleetkb#";

/// A canonical action file: the put action with the given synonyms and the
/// order of its release step.
fn put_item(synonyms: &[&str], release_order: u32) -> String {
    let step = |n: u32| format!("<https://kb.example.org/demo/actions/put-s{n}>");
    let int = |n: u32| format!("\"{n}\"^^<http://www.w3.org/2001/XMLSchema#integer>");
    let mut lines = vec![
        format!("{S} {TYPE} <{KB}CompositeAction> ."),
        format!("{S} <http://www.w3.org/2000/01/rdf-schema#label> \"put\"@en ."),
        format!("{S} <{KB}hasStep> {} .", step(1)),
        format!("{S} <{KB}hasStep> {} .", step(2)),
        format!("{} {TYPE} <{KB}ActionStep> .", step(1)),
        format!("{} <{KB}order> {} .", step(1), int(1)),
        format!("{} <{KB}invokes> <{KB}grasp> .", step(1)),
        format!("{} {TYPE} <{KB}ActionStep> .", step(2)),
        format!("{} <{KB}order> {} .", step(2), int(release_order)),
        format!("{} <{KB}invokes> <{KB}release> .", step(2)),
    ];
    lines.extend(
        synonyms
            .iter()
            .map(|s| format!("{S} <{KB}synonym> \"{s}\" .")),
    );
    lines.sort();
    lines.iter().map(|l| format!("{l}\n")).collect()
}

/// A repository on `main` holding base; branch `robot` with theirs, then
/// `main` with ours; returns the repository folder.
fn repo_with_branches(base: &str, ours: &str, theirs: &str, driver: bool) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    let repo = dir.path();
    ok(repo, &["init", "-q", "-b", "main"]);
    if driver {
        std::fs::write(repo.join(".gitattributes"), "*.nt merge=fleetkb\n").expect("write");
        let command = format!(
            "'{}' merge %O %A %B --path %P -o %A",
            env!("CARGO_BIN_EXE_fleetkb")
        );
        ok(
            repo,
            &["config", "merge.fleetkb.name", "fleetkb item merge"],
        );
        ok(repo, &["config", "merge.fleetkb.driver", &command]);
    }
    let item = repo.join(PUT);
    std::fs::create_dir_all(item.parent().expect("folder")).expect("mkdir");
    std::fs::write(&item, base).expect("write");
    ok(repo, &["add", "-A"]);
    ok(repo, &["commit", "-q", "-m", "base"]);
    ok(repo, &["checkout", "-q", "-b", "robot"]);
    std::fs::write(&item, theirs).expect("write");
    ok(repo, &["commit", "-q", "-am", "theirs"]);
    ok(repo, &["checkout", "-q", "main"]);
    std::fs::write(&item, ours).expect("write");
    ok(repo, &["commit", "-q", "-am", "ours"]);
    dir
}

#[test]
fn git_merge_uses_the_driver_to_merge_item_sets() {
    let base = put_item(&["place"], 2);
    let ours = put_item(&["place", "set"], 2);
    let theirs = put_item(&["place", "sit"], 2);

    // Git's own line merge cannot merge two insertions at the same place.
    let plain = repo_with_branches(&base, &ours, &theirs, false);
    assert!(
        !git(plain.path(), &["merge", "-q", "robot", "-m", "merge"])
            .status
            .success()
    );

    let with_driver = repo_with_branches(&base, &ours, &theirs, true);
    ok(
        with_driver.path(),
        &["merge", "-q", "robot", "-m", "merge robot"],
    );
    let merged = std::fs::read_to_string(with_driver.path().join(PUT)).expect("read");
    assert_eq!(merged, put_item(&["place", "set", "sit"], 2));
    let log = git(with_driver.path(), &["log", "--format=%s", "-1"]);
    assert_eq!(String::from_utf8_lossy(&log.stdout).trim(), "merge robot");
}

#[test]
fn git_merge_stops_on_a_real_clash_and_leaves_the_candidate() {
    let put = fleetkb_core::ids::ItemRef::parse("actions", "put").expect("item");
    assert_eq!(put.repo_path(), PUT, "the driver sees the hub's own paths");
    let base = put_item(&["place"], 2);
    let ours = put_item(&["place"], 3);
    let theirs = put_item(&["place"], 4);
    let repo = repo_with_branches(&base, &ours, &theirs, true);
    let out = git(repo.path(), &["merge", "robot", "-m", "merge robot"]);
    assert!(!out.status.success(), "a clash must stop the merge");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(text.contains(PUT), "{text}");
    let candidate = std::fs::read_to_string(repo.path().join(PUT)).expect("read");
    assert!(
        candidate.contains("\"3\"^^") && candidate.contains("\"4\"^^"),
        "{candidate}"
    );
    let status = git(repo.path(), &["status", "--porcelain"]);
    assert!(String::from_utf8_lossy(&status.stdout).contains(&format!("UU {PUT}")));
}
