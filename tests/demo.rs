//! `fleetkb demo` as a newcomer runs it: from any folder, on embedded
//! defaults, it narrates the five scenes, its self-checks hold and it exits
//! 0 leaving nothing behind; `--serve` keeps the hub up until SIGTERM; a
//! taken port fails loudly.

mod hub_support;

use hub_support::request;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn demo() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fleetkb"));
    c.arg("demo");
    c
}

#[test]
fn the_demo_plays_every_scene_and_its_checks_hold() {
    let cwd = tempfile::tempdir().expect("temp dir");
    let out = demo().current_dir(cwd.path()).output().expect("demo runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{stderr}");
    for n in 1..=5 {
        assert!(
            stdout.contains(&format!("\nScene {n}. ")),
            "scene {n} missing:\n{stdout}"
        );
    }
    assert!(!stdout.contains("CHECK FAILED"), "{stdout}");
    let checks = stdout
        .lines()
        .filter(|l| l.starts_with("  ok       "))
        .count();
    assert!(checks >= 20, "only {checks} checks:\n{stdout}");
    assert!(
        stdout.contains(&format!("All 5 scenes ran and all {checks} checks held.")),
        "{stdout}"
    );
    // What each scene is about, as a reader would look for it.
    for expected in [
        "asks its own knowledge base how to put (SPARQL): 1 grasp, 2 release",
        "answers from <https://kb.example.org/demo/live/icub-1>: videoTape2 isIn cardBoardBox",
        "single_valued: both sides set a single-valued property",
        "tiago-1-take-2: tiago-1 used a topGrasp -> Success",
        "panda-1  actions/put",
    ] {
        assert!(stdout.contains(expected), "no {expected:?} in:\n{stdout}");
    }
    // The temporary data folder is gone, and nothing was written where the
    // demo ran.
    let data = stdout
        .split("(a git repository in ")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .expect("the demo names its data folder");
    assert!(!std::path::Path::new(data).exists(), "{data} left behind");
    let left: Vec<_> = std::fs::read_dir(cwd.path()).expect("cwd").collect();
    assert!(
        left.is_empty(),
        "the demo wrote into its working folder: {left:?}"
    );
}

#[test]
fn serve_keeps_the_hub_running_until_sigterm() {
    let mut child = demo()
        .args(["--serve", "--listen", "127.0.0.1:0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("demo starts");
    let stdout = child.stdout.take().expect("piped");
    let mut lines = BufReader::new(stdout).lines();
    let url = loop {
        let line = lines
            .next()
            .expect("the demo prints where the hub keeps running")
            .expect("utf-8");
        if let Some(rest) = line.strip_prefix("The hub keeps running at ") {
            break rest.split_whitespace().next().expect("url").to_owned();
        }
    };
    let addr = url.trim_start_matches("http://");
    let fleet = request(
        addr,
        "GET",
        "/fleets/demo",
        Some("demo-viewer-token"),
        &[],
        b"",
    )
    .expect("the hub answers after the scenes");
    assert_eq!(fleet.status, 200, "{}", fleet.body);
    assert!(
        fleet.body.contains("\"open_conflicts\":0"),
        "{}",
        fleet.body
    );
    let log = request(
        addr,
        "GET",
        "/fleets/demo/log?limit=100",
        Some("demo-viewer-token"),
        &[],
        b"",
    )
    .expect("log");
    for author in ["panda-1", "tiago-1", "icub-1", "operator"] {
        assert!(
            log.body.contains(&format!("\"author\":\"{author}\"")),
            "{author}: {}",
            log.body
        );
    }
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(killed.success());
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        assert!(
            Instant::now() < deadline,
            "the demo did not stop on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(status.code(), Some(0));
}

#[test]
fn a_taken_port_fails_loudly() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let addr = taken.local_addr().expect("addr").to_string();
    let out = demo()
        .args(["--listen", &addr])
        .output()
        .expect("demo runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("cannot listen on {addr}")),
        "{stderr}"
    );
}
