//! World snapshots posted to a running service (`Service::assess_world`,
//! what `POST /world` calls): an unchanged snapshot changes nothing, and
//! each person's model keeps only what that person perceived, so a false
//! belief (seed 001, 5.3: the tape moved while Tom was away) exists and
//! lasts until the person sees the change.

use fleetkb_agent::kb::{Kb, KbConfig, ManualClock};
use fleetkb_agent::service::{Holder, KbLock, Service, ServiceOptions};
use fleetkb_core::ids::{FleetId, MemberId};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

fn fixture(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/worlds")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn create(dir: &Path, robot: &str) {
    let config = KbConfig::new(
        "http://127.0.0.1:1",
        FleetId::new("lab").expect("fleet id"),
        MemberId::new(robot).expect("robot id"),
    );
    Kb::create(dir, &config).expect("a new KB");
}

fn start(dir: &Path, clock: Arc<dyn fleetkb_agent::kb::Clock>) -> Service {
    let holder = Holder::serving();
    let lock = KbLock::acquire(dir, &holder).expect("the folder is free");
    let kb = Kb::open(dir, clock).expect("the KB opens");
    let options = ServiceOptions {
        kb_api: None,
        sync_every: None,
        tick_every: Duration::from_millis(20),
        robots: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../robots"),
        ..ServiceOptions::default()
    };
    Service::start(kb, lock, options).expect("the service starts")
}

/// Every file of a folder with its bytes.
fn folder_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .expect("models folder")
        .map(|e| {
            let e = e.expect("entry");
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).expect("readable"),
            )
        })
        .collect();
    out.sort();
    out
}

#[test]
fn the_same_snapshot_posted_twice_adds_removes_and_writes_nothing() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/worlds");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .expect("world fixtures")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    for file in &files {
        let world = fixture(file);
        let json: serde_json::Value = serde_json::from_str(&world).expect("JSON");
        let robot = json["robots"][0]["id"].as_str().unwrap_or("r1");
        for robot in [robot, "r1"] {
            let dir = tempfile::tempdir().expect("temp dir");
            create(dir.path(), robot);
            let s = start(dir.path(), Arc::new(fleetkb_agent::kb::SystemClock));
            let first = s.assess_world(&world).expect("first snapshot");
            assert!(!first.models.is_empty(), "{file}: {first:?}");
            let models = dir.path().join("models");
            let before = folder_bytes(&models);
            std::thread::sleep(Duration::from_millis(5));
            let again = s.assess_world(&world).expect("same snapshot");
            assert_eq!(
                folder_bytes(&models),
                before,
                "{file}: an unchanged snapshot writes nothing"
            );
            for (model, change) in &again.models {
                assert_eq!(
                    (change.added, change.removed),
                    (0, 0),
                    "{file}: {model}: {again:?}"
                );
            }
            s.shutdown().expect("stops");
            let s = start(dir.path(), Arc::new(fleetkb_agent::kb::SystemClock));
            let restarted = s
                .assess_world(&world)
                .expect("same snapshot after a restart");
            for (model, change) in &restarted.models {
                assert_eq!(
                    (change.added, change.removed),
                    (0, 0),
                    "{file}: {model} after a restart: {restarted:?}"
                );
            }
        }
    }
}

/// Whether `subject predicate object` (local ids of the world) holds in a
/// model, through the service's SPARQL.
fn holds(s: &Service, model: &str, subject: &str, predicate: &str, object: &str) -> bool {
    let base = "http://example.org/london/";
    let q = format!("ASK {{ <{base}{subject}> kb:{predicate} <{base}{object}> }}");
    let answer = s.query(&q, Some(model)).expect("ASK runs");
    let v: serde_json::Value = serde_json::from_slice(&answer).expect("SPARQL JSON");
    v["boolean"].as_bool().expect("a boolean answer")
}

/// The snapshot with the tape at `x` and Tom as given (`None`: out of the room).
fn snapshot(tape_x: f64, tom: Option<serde_json::Value>) -> String {
    let mut w: serde_json::Value = serde_json::from_str(&fixture("tape_moved.json")).expect("JSON");
    w["objects"][3]["pose"]["xyz"][0] = tape_x.into();
    w["humans"] = serde_json::Value::Array(tom.into_iter().collect());
    w.to_string()
}

#[test]
fn a_tape_moved_while_tom_is_away_is_a_false_belief_in_toms_model_until_he_sees_it() {
    // Seed 001, 5.3: Tom puts the tape in box A and leaves; it is moved to
    // box B; the robot knows, Tom does not, through every later tick, and
    // with Tom back but turned away; until Tom looks at the table.
    let dir = tempfile::tempdir().expect("temp dir");
    create(dir.path(), "jido");
    let clock = Arc::new(ManualClock::new(1_000));
    let s = start(dir.path(), clock.clone());
    let watching = serde_json::json!({"id": "tom", "head": {"xyz": [1.1, 0, 1.7], "rpy": [0, 0.7, std::f64::consts::PI]}});
    let turned_away =
        serde_json::json!({"id": "tom", "head": {"xyz": [1.6, 0, 1.7], "rpy": [0, 0.3, 0]}});
    let in_a = |s: &Service, m: &str| holds(s, m, "tape", "isIn", "boxA");
    let in_b = |s: &Service, m: &str| holds(s, m, "tape", "isIn", "boxB");

    s.assess_world(&snapshot(0.3, Some(watching.clone())))
        .expect("Tom watches the tape go into box A");
    assert!(in_a(&s, "jido") && in_a(&s, "tom"));

    let moved = s
        .assess_world(&snapshot(-0.3, None))
        .expect("the tape is moved while Tom is out");
    assert!(!moved.models.contains_key("tom"), "{moved:?}");
    assert!(
        in_b(&s, "jido") && !in_a(&s, "jido"),
        "the robot saw it move"
    );
    assert!(in_a(&s, "tom") && !in_b(&s, "tom"), "Tom did not");

    s.assess_world(&snapshot(-0.3, Some(turned_away)))
        .expect("Tom comes back, his back to the table");
    for _ in 0..3 {
        clock.advance(Duration::from_secs(24 * 3600));
        std::thread::sleep(Duration::from_millis(60));
        assert!(
            in_a(&s, "tom") && !in_b(&s, "tom"),
            "the false belief lasts"
        );
        assert!(in_b(&s, "jido") && !in_a(&s, "jido"));
    }
    assert!(!holds(&s, "tom", "tape", "isOn", "boxB"));

    s.assess_world(&snapshot(-0.3, Some(watching)))
        .expect("Tom looks at the table");
    assert!(
        in_b(&s, "tom") && !in_a(&s, "tom"),
        "Tom sees where it is now"
    );
    assert!(in_b(&s, "jido"));
}
