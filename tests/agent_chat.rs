//! `fleetkb agent chat` end to end on a real knowledge base folder and a
//! real world snapshot (seed 001's Moving to London, assessed by the
//! agent): the answers on stdout one a line, the desire the order became
//! in the speaker's model (read back with `agent query --model`), and an
//! unreadable utterance named by its line with exit 2 while the other
//! lines are still answered.

use std::io::Write;
use std::process::{Command, Stdio};

fn fleetkb(args: &[&str], stdin: &str) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fleetkb"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run fleetkb");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(stdin.as_bytes())
        .expect("write stdin");
    child.wait_with_output().expect("fleetkb output")
}

fn init(dir: &std::path::Path) -> String {
    let kb = dir.join("kb").to_string_lossy().into_owned();
    // No hub listens on port 9: init still makes the KB.
    let out = fleetkb(
        &[
            "agent",
            "init",
            "--kb",
            &kb,
            "--hub",
            "http://127.0.0.1:9",
            "--fleet",
            "demo",
            "--robot",
            "jido",
            "--token",
            "t",
        ],
        "",
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    kb
}

#[test]
fn chat_answers_each_line_and_states_the_order_as_a_desire_in_the_speakers_model() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let kb = init(tmp.path());
    let world = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/agent/tests/fixtures/worlds/moving_to_london.json"
    );
    let out = fleetkb(
        &[
            "agent",
            "chat",
            "--kb",
            &kb,
            "--speaker",
            "tom",
            "--world",
            world,
        ],
        "Jido, can you give me the video tape?\nIs it on the table?\n",
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(stdout.lines().collect::<Vec<_>>(), ["I will.", "Yes."]);
    // Tom sees only the tape on the table: that one is the desire's object.
    let q = "SELECT ?o WHERE { ?h <https://w3id.org/fleetkb#desires> ?s . ?s <https://w3id.org/fleetkb#actsOnObject> ?o }";
    let out = fleetkb(&["agent", "query", "--kb", &kb, "--model", "tom", q], "");
    let body = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{body}");
    assert!(
        body.contains("http://example.org/london/videoTape1"),
        "{body}"
    );
    assert!(!body.contains("videoTape2"), "{body}");
}

#[test]
fn an_unreadable_utterance_is_named_by_its_line_and_the_rest_is_answered() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let kb = init(tmp.path());
    let out = fleetkb(
        &["agent", "chat", "--kb", &kb, "--speaker", "tom", "--json"],
        "This is \"open\nWhat is a mug?\n",
    );
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("stdin line 1") && stderr.contains("never closed"),
        "{stderr}"
    );
    let reply: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("one JSON reply for line 2");
    assert_eq!(
        reply["answer"], "A mug is a kind of drinking vessel.",
        "{reply}"
    );
}
