//! What one robot is taught by dialogue, every robot of the fleet
//! understands after its next sync (SPEC section 10), on a real hub on
//! loopback with two robots of different makes: put learned on panda-1
//! (seed 002) is understood on tiago-1, and a kind taught on panda-1
//! removes the question tiago-1 asked about it.

mod hub_support;

use hub_support::{fleetkb, hub_with_robots, init_kb, text};
use std::io::Write;
use std::process::{Command, Stdio};

fn chat(kb: &str, lines: &str) -> Vec<String> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fleetkb"))
        .args(["agent", "chat", "--kb", kb, "--speaker", "tom"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("agent chat");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(lines.as_bytes())
        .expect("write");
    let out = child.wait_with_output().expect("chat output");
    assert!(out.status.success(), "{}", text(&out));
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_owned)
        .collect()
}

fn sync(kb: &str) {
    let o = fleetkb(&["agent", "sync", "--kb", kb]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn what_panda_1_is_taught_tiago_1_understands_after_its_next_sync() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let root = tmp.path();
    let (_hub, url) = hub_with_robots(root, &[("panda-1", "panda"), ("tiago-1", "tiago")]);
    let kb = |robot: &str| init_kb(root, &url, robot);
    let (panda, tiago) = (kb("panda-1"), kb("tiago-1"));

    // Before: tiago-1 knows neither put nor thermos.
    assert_eq!(
        chat(&tiago, "Put a toy on the left.\n"),
        ["Sorry, I don't know what \"put\" means. Explain it to me."]
    );
    // (Read-only: teaching tiago-1 here would stage a rival item.)
    assert_eq!(
        chat(&tiago, "What is a thermos?\n"),
        ["I am sorry, I don't know what thermos is."]
    );

    // panda-1 is taught both.
    assert_eq!(
        chat(
            &panda,
            "Put a toy on the left.\nGrasp a toy.\nRelease a toy on the left.\nIt is finished.\nA thermos is a kind of bottle.\n"
        ),
        [
            "Sorry, I don't know what \"put\" means. Explain it to me.",
            "Grasping...",
            "Releasing...",
            "Ok, I know what \"put\" means. What should I do now?",
            "Ok.",
        ]
    );
    sync(&panda);
    sync(&tiago);

    // After: the same sentences on tiago-1, understood, no question.
    assert_eq!(chat(&tiago, "Put a toy on the left.\n"), ["I will."]);
    // Without the sync this would have been "What is a thermos?".
    assert_eq!(chat(&tiago, "A flask is a kind of thermos.\n"), ["Ok."]);
    assert_eq!(
        chat(&tiago, "What is a thermos?\n"),
        ["A thermos is a kind of bottle."]
    );
    // Credited to the robot that was taught.
    let q = "SELECT ?who WHERE { ?a <http://www.w3.org/2000/01/rdf-schema#label> \"put\"@en ; \
             <http://www.w3.org/ns/prov#wasAttributedTo> ?who }";
    let o = fleetkb(&["agent", "query", "--kb", &tiago, q]);
    assert!(text(&o).contains("panda-1"), "{}", text(&o));
}
