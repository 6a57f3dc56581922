//! The benchmark binary runs end to end in each smoke mode (figures
//! unchecked): one `check(args, expected)` per mode.

/// Runs `fleetkb-bench` with `args`; it must succeed and print every
/// fragment of `expected`.
fn check(args: &[&str], expected: &[&str]) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fleetkb-bench"))
        .args(args)
        .output()
        .expect("bench runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{args:?}: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for fragment in expected {
        assert!(
            stdout.contains(fragment),
            "{args:?} lacks {fragment:?}: {stdout}"
        );
    }
}

#[test]
fn benchmark_smoke_mode_runs() {
    check(&["--smoke"], &["pushes/s", "restart"]);
}

#[test]
fn storage_benchmark_smoke_mode_runs() {
    check(
        &["--storage", "--smoke"],
        &["git gc --aggressive", "libgit2 PackBuilder"],
    );
}

#[test]
fn scale_benchmark_smoke_mode_runs_over_http() {
    check(
        &["--scale", "--smoke"],
        &[
            "KiB added/push",
            "target <= 1.25x",
            "bare Oxigraph",
            "first query answered",
            "bulk ingest",
        ],
    );
}

#[test]
fn benchmark_hostile_mode_runs() {
    check(
        &["--hostile", "--smoke"],
        &["ratio hostile/quiet", "(0 not acknowledged)"],
    );
}

#[test]
fn federation_benchmark_smoke_mode_runs_an_upstream_and_two_replicas() {
    check(
        &["--federation", "--smoke"],
        &[
            "replica lag at",
            "replicas' main equals the upstream's: true",
            "upstream + 2 replicas",
            "replicas caught up true",
            "commits of history: p50",
        ],
    );
}
