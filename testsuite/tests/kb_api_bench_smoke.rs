//! The KB-API benchmark against KnowledgeCore
//! (`agent/benches/kb_api_vs_knowledgecore.py`) in `--smoke` mode: a few
//! hundred facts through PyPI pykb on both servers, so the driver, its
//! launcher patch of KnowledgeCore 2.8.10 and its table keep working. The
//! figures themselves come from the full run (docs/benchmarks.md), never
//! from a timed test.

use fleetkb_testsuite::{python_modules, skip, workspace_root};
use std::process::Command;

const TEST: &str = "kb_api_bench_smoke";

#[test]
fn the_kb_api_benchmark_runs_both_servers_through_pykb_in_smoke_mode() {
    if !python_modules(TEST, &["kb", "knowledge_core", "reasonable"]) {
        return;
    }
    let exe = std::env::current_exe().expect("test binary");
    let Some(bin) = exe
        .parent()
        .and_then(|d| d.parent())
        .map(|d| d.join("fleetkb"))
        .filter(|b| b.is_file())
    else {
        skip(
            TEST,
            "the fleetkb binary beside the tests (cargo build --bin fleetkb)",
        );
        return;
    };
    let script = workspace_root().join("agent/benches/kb_api_vs_knowledgecore.py");
    let out = Command::new("python3")
        .arg(&script)
        .args(["--smoke", "--fleetkb"])
        .arg(&bin)
        .output()
        .expect("python3 runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for line in [
        "fleetkb at 800 facts: find p50",
        "KnowledgeCore at 800 facts: find p50",
        "add -> event delivered p50",
        "target: fleetkb find at 800 facts p50",
    ] {
        assert!(stdout.contains(line), "no `{line}` in:\n{stdout}");
    }
}
