//! PyPI `pykb` (the KB-API client of the ORO / KnowledgeCore family),
//! unchanged, against the real `fleetkb agent serve` binary on a free
//! loopback port: seed 001's knowledge base examples (models for the robot
//! and a human, lookup by label, a find with variables, an event firing
//! through inference) plus the rest of the API a robot program uses. The
//! checks live in `testsuite/python/pykb_service.py`; the README's Python
//! robot program (`agent/examples/robot_program.py`) runs first.

use fleetkb_agent::kb::{Kb, KbConfig};
use fleetkb_core::ids::{FleetId, MemberId};
use fleetkb_testsuite::{python_modules, skip, workspace_root};
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};

const TEST: &str = "pykb_service";

/// What `agent/examples/robot_program.py` prints, as the README shows it.
const EXAMPLE_OUTPUT: &str = "\
the robot: [{'o': 'cup1', 'where': 'table1'}]
tom: [{'o': 'cup1', 'where': 'shelf1'}]
'my cup' is [['cup1', 'instance']]
event: [{'x': 'cup2'}]
";

/// The `fleetkb` binary `cargo test --workspace` built beside this test.
fn binary() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let dir = exe.parent()?.parent()?;
    let bin = dir.join("fleetkb");
    bin.is_file().then_some(bin)
}

struct Served(Child);

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn pykb_drives_the_agent_service_unchanged() {
    if !python_modules(TEST, &["kb"]) {
        return;
    }
    let Some(bin) = binary() else {
        skip(
            TEST,
            "the fleetkb binary beside the tests (cargo test --workspace builds it; or cargo build --bin fleetkb)",
        );
        return;
    };
    let dir = tempfile::tempdir().expect("temp dir");
    let kb = dir.path().join("kb");
    let config = KbConfig::new(
        "http://127.0.0.1:1",
        FleetId::new("lab").expect("fleet id"),
        MemberId::new("pr2").expect("robot id"),
    );
    Kb::create(&kb, &config).expect("a new KB");
    let mut child = Command::new(&bin)
        .arg("agent")
        .arg("serve")
        .arg("--kb")
        .arg(&kb)
        .args([
            "--listen",
            "127.0.0.1:0",
            "--kb-api",
            "127.0.0.1:0",
            "--sync-every",
            "0",
        ])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("agent serve starts");
    let stdout = child.stdout.take().expect("piped stdout");
    let served = Served(child);
    let mut line = String::new();
    BufReader::new(stdout)
        .read_line(&mut line)
        .expect("the kb-api line");
    let port = line
        .trim()
        .strip_prefix("kb-api listening on ")
        .and_then(|a| a.rsplit(':').next())
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_owned();
    // The README's robot program first, on the fresh service.
    let example = workspace_root().join("agent/examples/robot_program.py");
    let out = Command::new("python3")
        .arg(&example)
        .arg(&port)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "the README's robot program failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        EXAMPLE_OUTPUT,
        "the output the README shows"
    );
    let script = workspace_root().join("testsuite/python/pykb_service.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(&port)
        .output()
        .expect("python3 runs");
    drop(served);
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "pykb checks failed:\n{text}");
    assert!(text.contains("all checks passed"), "{text}");
}
