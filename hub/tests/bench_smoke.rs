//! The benchmark binary runs end to end in its smoke mode (figures unchecked).

#[test]
fn benchmark_smoke_mode_runs() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fleetkb-bench"))
        .arg("--smoke")
        .output()
        .expect("bench runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("pushes/s"), "{stdout}");
    assert!(stdout.contains("restart"), "{stdout}");
}

#[test]
fn storage_benchmark_smoke_mode_runs() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fleetkb-bench"))
        .args(["--storage", "--smoke"])
        .output()
        .expect("bench runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("git gc --aggressive"), "{stdout}");
    assert!(stdout.contains("libgit2 PackBuilder"), "{stdout}");
}

#[test]
fn scale_benchmark_smoke_mode_runs_over_http() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fleetkb-bench"))
        .args(["--scale", "--smoke"])
        .output()
        .expect("bench runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("KiB added/push"), "{stdout}");
    assert!(stdout.contains("target <= 1.25x"), "{stdout}");
}

#[test]
fn benchmark_hostile_mode_runs() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fleetkb-bench"))
        .args(["--hostile", "--smoke"])
        .output()
        .expect("bench runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("ratio hostile/quiet"), "{stdout}");
    assert!(stdout.contains("(0 not acknowledged)"), "{stdout}");
}
