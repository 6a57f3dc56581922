//! `fleetkb agent serve` as a robot runs it, against a real hub process:
//! it owns the KB folder (a second server is refused with its pid), CLI
//! commands given the same `--kb` go through it, a staged change is
//! pushed in the background and another robot's push is pulled without
//! anyone calling sync, SIGTERM stops it cleanly, and a killed service
//! loses no staged change and leaves no lock behind.

mod hub_support;

use hub_support::{HubProcess, fleetkb, init_kb as init, request, start_hub, text, write_fleet};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const FIXTURES: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/merge/colour_set_both_ways_breaks_a_functional_property"
);

fn fixture(name: &str) -> String {
    Path::new(FIXTURES).join(name).display().to_string()
}

/// A running `agent serve` and its addresses.
struct Served {
    child: Child,
    http: String,
    _kb_api: String,
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn serve(kb: &str) -> Served {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fleetkb"))
        .args([
            "agent",
            "serve",
            "--kb",
            kb,
            "--listen",
            "127.0.0.1:0",
            "--kb-api",
            "127.0.0.1:0",
            "--sync-every",
            "1",
        ])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("the fleetkb binary starts");
    let mut out = BufReader::new(child.stdout.take().expect("piped stdout"));
    let mut line = String::new();
    out.read_line(&mut line).expect("the kb-api line");
    let kb_api = line
        .trim()
        .strip_prefix("kb-api listening on ")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_owned();
    line.clear();
    out.read_line(&mut line).expect("the listen line");
    let http = line
        .trim()
        .strip_prefix("listening on http://")
        .unwrap_or_else(|| panic!("unexpected second line {line:?}"))
        .to_owned();
    Served {
        child,
        http,
        _kb_api: kb_api,
    }
}

fn json(o: &std::process::Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", text(o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(o)))
}

/// Waits (bounded) until `check` holds; the message names what never came.
fn eventually(what: &str, mut check: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while !check() {
        assert!(Instant::now() < deadline, "never happened: {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn has_item(kb: &str, id: &str) -> bool {
    let q = format!("ASK {{ GRAPH ?g {{ ?s ?p ?o }} FILTER(STRENDS(STR(?g), \"objects/{id}\")) }}");
    json(&fleetkb(&["agent", "query", "--kb", kb, &q]))["boolean"] == true
}

fn sigterm(child: &Child) {
    let o = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .output()
        .expect("kill runs");
    assert!(o.status.success(), "{}", text(&o));
}

struct Fleet {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    hub: HubProcess,
}

impl Drop for Fleet {
    fn drop(&mut self) {
        let _ = self.hub.child.kill();
        let _ = self.hub.child.wait();
    }
}

fn fleet() -> Fleet {
    let tmp = tempfile::tempdir().expect("temp dir");
    let root = tmp.path().to_owned();
    write_fleet(&root.join("fleets"), 2);
    let hub = start_hub(&root.join("data"), &root.join("fleets"));
    Fleet {
        _tmp: tmp,
        root,
        hub,
    }
}

#[test]
fn a_serving_agent_owns_its_folder_syncs_by_itself_and_cli_commands_go_through_it() {
    let f = fleet();
    let hub = format!("http://{}", f.hub.addr);
    let r1 = init(&f.root, &hub, "r1");
    let r2 = init(&f.root, &hub, "r2");
    let mut served = serve(&r1);

    // A second server on the same folder is refused, naming the holder.
    let second = fleetkb(&[
        "agent",
        "serve",
        "--kb",
        &r1,
        "--listen",
        "127.0.0.1:0",
        "--kb-api",
        "127.0.0.1:0",
    ]);
    assert_eq!(second.status.code(), Some(2), "{}", text(&second));
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(
        err.contains(&format!("pid {}", served.child.id())),
        "the refusal names the holder's pid: {err}"
    );

    // `agent put` goes through the service and the background sync pushes it.
    let o = fleetkb(&[
        "agent",
        "put",
        "--kb",
        &r1,
        "objects",
        "tape",
        &fixture("base.ttl"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let status = json(&fleetkb(&["agent", "status", "--kb", &r1]));
    assert_eq!(
        status["service"]["pid"],
        served.child.id(),
        "status came from the service: {status}"
    );
    eventually("r1's staged tape reaches the hub", || {
        json(&fleetkb(&["agent", "status", "--kb", &r1]))["staged"]
            .as_array()
            .is_some_and(Vec::is_empty)
    });

    // Another robot pushes; the service pulls on the hub's commit event.
    let o = fleetkb(&[
        "agent",
        "put",
        "--kb",
        &r2,
        "objects",
        "cup",
        &fixture("ours.ttl"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = fleetkb(&["agent", "sync", "--kb", &r2]);
    assert!(o.status.success(), "{}", text(&o));
    eventually("r2's cup is pulled into r1's served KB", || {
        has_item(&r1, "cup")
    });

    // `agent sync` through the service prints the same summary.
    let summary = json(&fleetkb(&["agent", "sync", "--kb", &r1]));
    assert!(
        summary["head"].as_str().is_some_and(|h| h.len() == 40),
        "{summary}"
    );

    // An invalid item is refused by the service with exit 1, nothing staged.
    let bad = f.root.join("bad.ttl");
    std::fs::write(&bad, "<urn:x> <urn:p> <urn:o> .\n").expect("bad item");
    let o = fleetkb(&[
        "agent",
        "put",
        "--kb",
        &r1,
        "objects",
        "bad",
        &bad.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));

    // A world snapshot lands in the models and republishes r1's live graph;
    // the same snapshot again changes nothing (no flicker for subscribers).
    let world = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/agent/tests/fixtures/worlds/spy_game.json"
    ))
    .expect("world fixture")
    .replace("\"jido\"", "\"r1\"");
    let post = || {
        let a = request(&served.http, "POST", "/world", None, &[], world.as_bytes())
            .expect("POST /world");
        assert_eq!(a.status, 200, "{}", a.body);
        serde_json::from_str::<serde_json::Value>(&a.body).expect("report JSON")
    };
    let first = post();
    assert!(first["models"]["r1"]["added"].as_u64() > Some(0), "{first}");
    let again = post();
    for (model, change) in again["models"].as_object().expect("models") {
        assert_eq!(change["removed"], 0, "{model}: {again}");
        assert_eq!(change["added"], 0, "{model}: {again}");
    }
    eventually("r1's perception reaches its live graph on the hub", || {
        let q = "ASK { GRAPH ?g { ?s ?p ?o } FILTER(STRENDS(STR(?g), \"live/r1\")) }";
        hub_sparql(&f.hub.addr, q).contains("true")
    });
    let bad = request(
        &served.http,
        "POST",
        "/world",
        None,
        &[],
        b"{\"objects\": 3}",
    )
    .expect("POST /world");
    assert_eq!(bad.status, 400, "a bad snapshot is refused: {}", bad.body);
    let say =
        |body: &[u8]| request(&served.http, "POST", "/say", None, &[], body).expect("POST /say");
    let refused = say(b"{}");
    assert_eq!(
        refused.status, 400,
        "a say without a speaker is refused: {}",
        refused.body
    );
    assert!(refused.body.contains("speaker"), "{}", refused.body);
    let taught = say(br#"{"speaker": "tom", "text": "A gizmo is a kind of tableware."}"#);
    assert_eq!(taught.status, 200, "{}", taught.body);
    let said: serde_json::Value = serde_json::from_str(&taught.body).expect("JSON");
    assert_eq!(said["answer"], "Ok.", "{said}");
    assert_eq!(said["staged"][0], "ontology/taught-gizmo", "{said}");
    let asked = say(br#"{"speaker": "tom", "text": "What is a gizmo?"}"#);
    assert_eq!(asked.status, 200, "{}", asked.body);
    assert!(
        asked.body.contains("A gizmo is a kind of tableware."),
        "{}",
        asked.body
    );
    // `agent chat` on the same folder goes through the service.
    let mut chat = Command::new(env!("CARGO_BIN_EXE_fleetkb"))
        .args(["agent", "chat", "--kb", &r1, "--speaker", "tom"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("agent chat");
    use std::io::Write as _;
    chat.stdin
        .take()
        .expect("stdin")
        .write_all(b"Is a gizmo a tableware?\n")
        .expect("write");
    let chatted = chat.wait_with_output().expect("chat");
    assert!(chatted.status.success(), "{}", text(&chatted));
    assert_eq!(String::from_utf8_lossy(&chatted.stdout), "Yes.\n");

    sigterm(&served.child);
    let code = served.child.wait().expect("the service stops");
    assert!(code.success(), "SIGTERM stops it cleanly: {code:?}");
    // The folder is free again: a direct command opens it.
    let status = json(&fleetkb(&["agent", "status", "--kb", &r1]));
    assert!(status.get("service").is_none(), "{status}");
    assert!(has_item(&r1, "cup"));
}

/// The operator's SPARQL query on the hub's `lab` fleet; the JSON results.
fn hub_sparql(hub: &str, q: &str) -> String {
    let path = format!("/fleets/lab/sparql?query={}", urlencode(q));
    request(
        hub,
        "GET",
        &path,
        Some("tok-op"),
        &[("Accept", "application/sparql-results+json")],
        b"",
    )
    .expect("hub SPARQL")
    .body
}

fn urlencode(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => {
                (b as char).to_string()
            }
            _ => format!("%{b:02X}"),
        })
        .collect()
}

#[test]
fn a_killed_service_loses_no_staged_change_and_its_lock_is_taken_over() {
    let tmp = tempfile::tempdir().expect("temp dir");
    // No hub listens here: every sync fails and backs off.
    let kb = init(tmp.path(), "http://127.0.0.1:1", "r1");
    let mut served = serve(&kb);
    let o = fleetkb(&[
        "agent",
        "put",
        "--kb",
        &kb,
        "objects",
        "tape",
        &fixture("base.ttl"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = fleetkb(&["agent", "sync", "--kb", &kb]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "an unreachable hub is exit 3: {}",
        text(&o)
    );
    let status = json(&fleetkb(&["agent", "status", "--kb", &kb]));
    assert_eq!(
        status["service"]["sync"]["hub_reachable"], false,
        "{status}"
    );
    served.child.kill().expect("kill -9 the service");
    served.child.wait().expect("it dies");
    // A new command takes the dead holder's lock and still sees the change.
    let status = json(&fleetkb(&["agent", "status", "--kb", &kb]));
    assert_eq!(status["staged"][0]["item"], "objects/tape", "{status}");
    let again = serve(&kb);
    let status = json(&fleetkb(&["agent", "status", "--kb", &kb]));
    assert_eq!(status["service"]["pid"], again.child.id(), "{status}");
}

#[test]
fn a_served_robot_acts_through_post_do_and_its_experiences_reach_the_hub() {
    let f = fleet();
    let hub = format!("http://{}", f.hub.addr);
    let r1 = init(&f.root, &hub, "r1");
    let served = serve(&r1);
    let take = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/agent/tests/fixtures/exec/take.ttl"
    );
    let o = fleetkb(&["agent", "put", "--kb", &r1, "actions", "take", take]);
    assert!(o.status.success(), "{}", text(&o));
    let world = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/agent/tests/fixtures/exec/can_in_drawer_panda.json"
    ))
    .expect("fixture world")
    .replace("panda-1", "r1");
    let world_file = f.root.join("world.json");
    std::fs::write(&world_file, &world).expect("write world");
    let after = f.root.join("after.json");

    // The CLI goes through the service (POST /do).
    let o = fleetkb(&[
        "agent",
        "do",
        "--kb",
        &r1,
        "--world",
        &world_file.display().to_string(),
        "--world-out",
        &after.display().to_string(),
        "pick",
        "can-1",
    ]);
    let acted = json(&o);
    assert_eq!(acted["success"], true, "{acted}");
    assert_eq!(
        acted["experiences"].as_array().map(Vec::len),
        Some(2),
        "{acted}"
    );
    let moved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&after).expect("the world after"))
            .expect("JSON");
    let can = moved["objects"]
        .as_array()
        .and_then(|o| o.iter().find(|o| o["id"] == "can-1"))
        .expect("can-1");
    assert!(
        can["pose"]["xyz"][2].as_f64().unwrap_or(0.0) > 0.9,
        "the can is lifted: {can}"
    );

    // A bad request changes nothing and says why.
    let bad = request(
        &served.http,
        "POST",
        "/do",
        None,
        &[],
        b"{\"verb\": \"pick\", \"colour\": \"red\"}",
    )
    .expect("POST /do");
    assert_eq!(bad.status, 400, "{}", bad.body);
    assert!(bad.body.contains("colour"), "{}", bad.body);

    // The background sync shares both situations with the fleet.
    eventually("r1's experiences reach the hub", || {
        let q = "SELECT ?g ?o WHERE { ?s a <https://w3id.org/fleetkb#Situation> ; <https://w3id.org/fleetkb#graspType> ?g ; <https://w3id.org/fleetkb#outcome> ?o }";
        let a = hub_sparql(&f.hub.addr, q);
        a.contains("topGrasp") && a.contains("sideGrasp") && a.contains("Failure")
    });
}

fn post_json(http: &str, path: &str, body: &serde_json::Value) -> serde_json::Value {
    let a = request(http, "POST", path, None, &[], body.to_string().as_bytes()).expect(path);
    assert_eq!(a.status, 200, "{path}: {}", a.body);
    serde_json::from_str(&a.body).expect("a JSON answer")
}

fn exec_fixture(name: &str) -> String {
    format!(
        "{}/agent/tests/fixtures/exec/{name}",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn a_served_robot_acts_in_its_last_snapshot_on_orders_from_say_and_waits_for_a_persons_done() {
    let f = fleet();
    let hub = format!("http://{}", f.hub.addr);
    let r1 = init(&f.root, &hub, "r1");
    let served = serve(&r1);
    for (kind, id, file) in [
        ("actions", "put", "put.ttl"),
        ("plans", "uncover-the-toy", "uncover-the-toy.ttl"),
    ] {
        let o = fleetkb(&["agent", "put", "--kb", &r1, kind, id, &exec_fixture(file)]);
        assert!(o.status.success(), "{}", text(&o));
    }
    // Tom stands across the bench and sees what the robot sees.
    let kitchen = std::fs::read_to_string(exec_fixture("can_in_drawer_panda.json"))
        .expect("fixture")
        .replace("panda-1", "r1")
        .replace(
            "\"humans\": []",
            r#""humans": [{ "id": "tom", "head": { "xyz": [0.6, 0, 1.6], "rpy": [0, 0.5, 3.14159] },
                "hand": { "xyz": [0.4, 0.2, 1.0], "rpy": [0, 0, 3.14159] } }]"#,
        );

    // Before any snapshot, a request without a world says what is missing.
    let a = request(
        &served.http,
        "POST",
        "/do",
        None,
        &[],
        b"{\"verb\": \"pick\", \"object\": \"can-1\"}",
    )
    .expect("POST /do");
    assert_eq!(a.status, 400, "{}", a.body);
    assert!(a.body.contains("POST /world"), "{}", a.body);

    // The service keeps the snapshot it is sent; dialogue's order runs in it.
    let w = request(
        &served.http,
        "POST",
        "/world",
        None,
        &[],
        kitchen.as_bytes(),
    )
    .expect("world");
    assert_eq!(w.status, 200, "{}", w.body);
    let said = post_json(
        &served.http,
        "/say",
        &serde_json::json!({"speaker": "tom", "text": "Put the can on the tray.", "do": true}),
    );
    assert_eq!(
        said["do"][0]["object"], "http://example.org/kitchen/can-1",
        "{said}"
    );
    assert_eq!(
        said["do"][0]["location"], "http://example.org/kitchen/tray-1",
        "{said}"
    );
    let acted = &said["acted"][0];
    assert_eq!(acted["success"], true, "{said}");
    let can = acted["world"]["objects"]
        .as_array()
        .and_then(|o| o.iter().find(|o| o["id"] == "can-1"))
        .expect("can-1")
        .clone();
    assert!(
        (can["pose"]["xyz"][1].as_f64().unwrap_or(0.0) - 0.35).abs() < 0.01,
        "the can is on the tray: {can}"
    );

    // A plan with a person's step over HTTP: the robot does step 1, waits
    // for larry's step 2, and goes on when larry is done.
    let playroom = std::fs::read_to_string(exec_fixture("uncover_toy_panda.json"))
        .expect("fixture")
        .replace("panda-1", "r1");
    let world: serde_json::Value = serde_json::from_str(&playroom).expect("JSON");
    let waiting = post_json(
        &served.http,
        "/do",
        &serde_json::json!({"world": world, "verb": "uncover", "object": "toy",
            "roles": {"robert": "r1", "larry": "larry"}}),
    );
    assert_eq!(waiting["success"], false, "{waiting}");
    assert_eq!(waiting["waiting"]["person"], "larry", "{waiting}");
    assert_eq!(waiting["waiting"]["step"], 2, "{waiting}");
    let run = waiting["run"].as_str().expect("a run id").to_owned();
    // Someone else's "done" closes nothing.
    let wrong = request(
        &served.http,
        "POST",
        &format!("/do/{run}/done"),
        None,
        &[],
        b"{\"person\": \"tom\"}",
    )
    .expect("done");
    assert_eq!(wrong.status, 400, "{}", wrong.body);
    assert!(wrong.body.contains("not tom's turn"), "{}", wrong.body);
    let finished = post_json(
        &served.http,
        &format!("/do/{run}/done"),
        &serde_json::json!({"person": "larry"}),
    );
    assert_eq!(finished["success"], true, "{finished}");
    assert_eq!(finished["said"], "I did the plan.", "{finished}");
    // The run is over.
    let again = request(
        &served.http,
        "POST",
        &format!("/do/{run}/done"),
        None,
        &[],
        b"{\"person\": \"larry\"}",
    )
    .expect("done");
    assert_eq!(again.status, 400, "{}", again.body);
}

#[test]
fn agent_do_closes_a_persons_step_given_with_done_and_otherwise_stops_waiting() {
    // The CLI on its own (no service holds the folder).
    let f = fleet();
    let hub = format!("http://{}", f.hub.addr);
    let r1 = init(&f.root, &hub, "r1");
    for (kind, id, file) in [
        ("actions", "put", "put.ttl"),
        ("plans", "uncover-the-toy", "uncover-the-toy.ttl"),
    ] {
        let o = fleetkb(&["agent", "put", "--kb", &r1, kind, id, &exec_fixture(file)]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let world_file = f.root.join("playroom.json");
    std::fs::write(
        &world_file,
        std::fs::read_to_string(exec_fixture("uncover_toy_panda.json"))
            .expect("fixture")
            .replace("panda-1", "r1"),
    )
    .expect("write world");
    let world = world_file.display().to_string();
    let args = |extra: &[&str]| {
        let mut a = vec![
            "agent",
            "do",
            "--kb",
            &r1,
            "--world",
            &world,
            "--role",
            "robert=r1",
            "--role",
            "larry=larry",
        ];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["uncover", "toy"]);
        a.into_iter().map(str::to_owned).collect::<Vec<_>>()
    };
    // No terminal and no answer for step 2: the robot does step 1, says
    // larry's turn and stops.
    let waiting = fleetkb(&args(&[]).iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(waiting.status.code(), Some(1), "{}", text(&waiting));
    let v: serde_json::Value = serde_json::from_slice(&waiting.stdout).expect("JSON on stdout");
    assert_eq!(v["waiting"]["step"], 2, "{v}");
    assert!(text(&waiting).contains("--done 2"), "{}", text(&waiting));
    // Answered in advance, the plan runs to its end.
    let done = fleetkb(
        &args(&["--done", "2"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert!(done.status.success(), "{}", text(&done));
    let v = json(&done);
    assert_eq!(v["said"], "I did the plan.", "{v}");
    // A role bound badly is refused.
    let bad = fleetkb(&[
        "agent", "do", "--kb", &r1, "--world", &world, "--role", "robert", "uncover", "toy",
    ]);
    assert_eq!(bad.status.code(), Some(2), "{}", text(&bad));
    assert!(text(&bad).contains("NAME=AGENT"), "{}", text(&bad));
}

/// "Watch my actions." end to end over the service (SPEC sections 9 and
/// 10, seed 002 V-B): `POST /say` starts watching, `POST /watch` shows
/// the robot snapshots of an action it does not know and it asks, the
/// description said over `POST /say` teaches it (staged, then pushed by
/// the background sync), the same action by someone else with something
/// else is then recognized, both through `POST /watch` and through
/// `agent chat --watch` (which goes through the running service); bad
/// snapshots are a 400 naming the line, and change nothing.
#[test]
fn watch_my_actions_works_over_post_say_post_watch_and_agent_chat() {
    use fleetkb_agent::watch::simulate::{Act, NoiseModel, Observer, trial};
    use fleetkb_agent::watch::to_jsonl;
    let f = fleet();
    let hub = format!("http://{}", f.hub.addr);
    let r1 = init(&f.root, &hub, "r1");
    let served = serve(&r1);
    let tiago = Observer::tiago("jido");
    let shown = trial(Act::Take, 400, &tiago, &NoiseModel::a());
    let again = trial(Act::Take, 411, &tiago, &NoiseModel::a());
    let say = |text: &str| {
        post_json(
            &served.http,
            "/say",
            &serde_json::json!({"speaker": "tom", "text": text}),
        )
    };
    let show = |t: &fleetkb_agent::watch::simulate::Trial| {
        let worlds: Vec<serde_json::Value> = to_jsonl(&t.sequence)
            .lines()
            .map(|l| serde_json::from_str(l).expect("a snapshot"))
            .collect();
        post_json(
            &served.http,
            "/watch",
            &serde_json::json!({"speaker": "tom", "snapshots": worlds}),
        )
    };

    let a = say("Watch my actions.");
    assert_eq!(a["answer"], "Ok. Show me something.", "{a}");
    assert_eq!(a["watching"], true, "{a}");
    let a = show(&shown);
    assert_eq!(a["answer"], "Need to learn this one.", "{a}");
    assert_eq!(a["asks"], true, "{a}");

    // Bad snapshots: the line and what is wrong, nothing changes.
    let bad = request(
        &served.http,
        "POST",
        "/watch",
        None,
        &[],
        br#"{"speaker": "tom", "snapshots": "{\"base\": \"http://x/\", \"time\": 1}\n{\"base\": \"http://x/\"}\n"}"#,
    )
    .expect("POST /watch");
    assert_eq!(bad.status, 400, "{}", bad.body);
    assert!(
        bad.body.contains("snapshots:2: time: missing"),
        "{}",
        bad.body
    );

    let a = say(&shown.description);
    assert_eq!(a["answer"], "Ok. Show me something.", "{a}");
    assert_eq!(a["staged"], serde_json::json!(["actions/take"]), "{a}");
    let a = show(&again);
    let want = format!(
        "I saw {} take the {}.",
        capital(&again.agent),
        again.arguments[0]
    );
    assert_eq!(a["answer"], want.as_str(), "{a}");

    // agent chat goes through the running service, --watch shown when asked.
    let file = f.root.join("again.jsonl");
    std::fs::write(&file, to_jsonl(&again.sequence)).expect("write");
    let mut child = Command::new(env!("CARGO_BIN_EXE_fleetkb"))
        .args(["agent", "chat", "--kb", &r1, "--speaker", "ann", "--watch"])
        .arg(&file)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("agent chat starts");
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().expect("stdin");
        stdin
            .write_all(b"Watch my actions.\nStop watching.\n")
            .expect("write stdin");
    }
    let o = child.wait_with_output().expect("agent chat ends");
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        format!("Ok. Show me something.\n{want}\nOk.\n")
    );

    // The background sync pushed what tom taught.
    let addr = hub.trim_start_matches("http://").to_owned();
    eventually("actions/take reaches the hub", || {
        request(
            &addr,
            "GET",
            "/fleets/lab/items/actions/take",
            Some("tok-r2"),
            &[],
            b"",
        )
        .is_ok_and(|a| a.status == 200)
    });
}

fn capital(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}
