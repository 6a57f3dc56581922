//! Actions learned by watching on one robot are recognized on another of a
//! different make after a sync through a real hub (seed 002 V-B: learned
//! on BERT2, recognized on iCub): bert-1, a TIAGo, watches take, put and
//! cover through noise model A and is taught each with `agent watch
//! --teach`; icub-1 knows none of them until it syncs, then recognizes them
//! done by other people with other objects, seen through noise model B.

mod hub_support;

use fleetkb_agent::watch::simulate::{Act, NoiseModel, Observer, trial};
use fleetkb_agent::watch::to_jsonl;
use hub_support::{fleetkb, hub_with_robots, init_kb, text};

fn noise(rate_hz: f64, jitter: f64, drop_rate: f64, drop_burst: usize) -> NoiseModel {
    NoiseModel {
        name: "test".into(),
        rate_hz,
        jitter,
        bias: jitter,
        drop_rate,
        drop_burst,
        occlusion: 0.0,
        line_of_sight: 0.0,
    }
}

#[test]
fn actions_taught_on_a_tiago_are_recognized_on_an_icub_after_sync() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let root = tmp.path();
    let (_hub, url) = hub_with_robots(root, &[("bert-1", "tiago"), ("icub-1", "icub")]);
    let (bert, icub) = (init_kb(root, &url, "bert-1"), init_kb(root, &url, "icub-1"));
    let write = |name: &str, t: &fleetkb_agent::watch::simulate::Trial| {
        let path = root.join(name);
        std::fs::write(&path, to_jsonl(&t.sequence)).expect("write snapshots");
        path.display().to_string()
    };
    let (a, b) = (noise(30.0, 0.003, 0.02, 1), noise(20.0, 0.006, 0.04, 3));
    let acts = [Act::Take, Act::Put, Act::Cover];

    // Seen on icub-1 before it knows anything: not recognized (exit 1).
    let tests: Vec<_> = acts
        .iter()
        .map(|&act| trial(act, 7_000 + act as u64, &Observer::icub("icub-1"), &b))
        .collect();
    let first = write("test-0.jsonl", &tests[0]);
    let o = fleetkb(&["agent", "watch", "--kb", &icub, &first]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let lines = actions(&o);
    assert!(!lines.is_empty(), "{}", text(&o));
    for l in &lines {
        assert!(l["action"].is_null() && l["agent"].is_null(), "{l}");
        assert!(l["start"].as_f64() <= l["end"].as_f64(), "{l}");
    }
    assert!(
        text(&o).contains("unknown (no definitions)"),
        "{}",
        text(&o)
    );

    // bert-1 is taught from two examples of each.
    for act in acts {
        for k in 0..2u64 {
            let t = trial(
                act,
                100 + 10 * k + act as u64,
                &Observer::tiago("bert-1"),
                &a,
            );
            let path = write(&format!("train-{}-{k}.jsonl", act.verb()), &t);
            // SPEC section 8's order for one, a sentence for the other.
            let spec_order = format!("{} {} {}", act.verb(), t.agent, t.arguments.join(" "));
            let label = if k == 0 { &spec_order } else { &t.description };
            let o = fleetkb(&["agent", "watch", "--kb", &bert, &path, "--teach", label]);
            assert!(o.status.success(), "{label}: {}", text(&o));
            let taught = actions(&o);
            assert_eq!(taught.len(), 1, "{}", text(&o));
            assert_eq!(taught[0]["action"], act.verb(), "{label}");
            assert_eq!(taught[0]["agent"], t.agent.as_str(), "{label}");
            assert_eq!(
                taught[0]["objects"],
                serde_json::json!(t.arguments),
                "{label}"
            );
            let staged = format!("taught {} (staged actions/{};", act.verb(), act.verb());
            assert!(text(&o).contains(&staged), "{}", text(&o));
        }
    }
    for kb in [&bert, &icub] {
        let o = fleetkb(&["agent", "sync", "--kb", kb]);
        assert!(o.status.success(), "{}", text(&o));
    }

    // icub-1 recognizes each, with its agent and objects.
    for (i, t) in tests.iter().enumerate() {
        let path = write(&format!("test-{i}.jsonl"), t);
        let o = fleetkb(&["agent", "watch", "--kb", &icub, &path]);
        assert!(o.status.success(), "{}: {}", t.description, text(&o));
        let want = serde_json::json!({
            "action": t.act.verb(),
            "agent": t.agent,
            "objects": t.arguments,
        });
        let got = actions(&o);
        assert!(
            got.iter().any(|l| l["action"] == want["action"]
                && l["agent"] == want["agent"]
                && l["objects"] == want["objects"]
                && l["start"].as_f64() < l["end"].as_f64()),
            "{}: expected {want} in {}",
            t.description,
            text(&o)
        );
        // --text keeps the human form.
        let o = fleetkb(&["agent", "watch", "--kb", &icub, &path, "--text"]);
        let out = String::from_utf8_lossy(&o.stdout).to_string();
        let human = format!(
            "{} agent={} object={}",
            t.act.verb(),
            t.agent,
            t.arguments[0]
        );
        assert!(out.contains(&human), "{}: {out}", t.description);
    }

    // Several files are one series: the first test split in two.
    let whole = std::fs::read_to_string(&first).expect("read");
    let lines: Vec<&str> = whole.lines().collect();
    let (head, tail) = lines.split_at(lines.len() / 2);
    let (p1, p2) = (root.join("part-1.jsonl"), root.join("part-2.jsonl"));
    std::fs::write(&p1, head.join("\n")).expect("write");
    std::fs::write(&p2, tail.join("\n")).expect("write");
    let (p1, p2) = (p1.display().to_string(), p2.display().to_string());
    let o = fleetkb(&["agent", "watch", "--kb", &icub, &p1, &p2]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        actions(&o)
            .iter()
            .any(|l| l["action"] == tests[0].act.verb()),
        "{}",
        text(&o)
    );
    let o = fleetkb(&["agent", "watch", "--kb", &icub, &p2, &p1]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("part-1.jsonl:1: time:"), "{}", text(&o));

    // A bad snapshot line is named, and nothing is staged.
    let bad = root.join("bad.jsonl");
    std::fs::write(
        &bad,
        "{\"base\": \"http://x/\", \"time\": 0}\n{\"base\": \"http://x/\"}\n",
    )
    .expect("write");
    let o = fleetkb(&["agent", "watch", "--kb", &icub, &bad.display().to_string()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("bad.jsonl:2: time: missing"),
        "{}",
        text(&o)
    );
}

/// Seed 002 IV-D: watching two people, one takes a thing and then the
/// other touches another; `agent watch --plan` stages the recognized
/// actions as a shared plan (a step per action, performed by a role named
/// after its person, each depending on the one before), `agent sync`
/// pushes it to a real hub, and the other robot reads it back from the
/// hub's API.
#[test]
fn two_peoples_watched_actions_become_a_shared_plan_on_the_hub() {
    use fleetkb_agent::watch::simulate::{Cast, one_after_another, trial_of};
    let tmp = tempfile::tempdir().expect("temp dir");
    let root = tmp.path();
    let (_hub, url) = hub_with_robots(root, &[("bert-1", "tiago"), ("icub-1", "icub")]);
    let bert = init_kb(root, &url, "bert-1");
    let a = noise(30.0, 0.003, 0.02, 1);
    let tiago = Observer::tiago("bert-1");
    for act in [Act::Take, Act::Touch] {
        for k in 0..2u64 {
            let t = trial(act, 300 + 10 * k + act as u64, &tiago, &a);
            let path = root.join(format!("train-{}-{k}.jsonl", act.verb()));
            std::fs::write(&path, to_jsonl(&t.sequence)).expect("write");
            let o = agent_watch(&bert, &path, &["--teach", &t.description]);
            assert!(o.status.success(), "{}: {}", t.description, text(&o));
        }
    }
    // One person takes, 1.5 s later another (of the held-out cast, so
    // another name and other things) touches.
    let (first, second, seq) = (0..40u64)
        .find_map(|k| {
            let x = trial(Act::Take, 8_000 + 2 * k, &tiago, &a);
            let y = trial_of(Cast::HeldOut, Act::Touch, 8_001 + 2 * k, &tiago, &a);
            one_after_another(&x, &y, 1.5).map(|s| (x, y, s))
        })
        .expect("two scenes fit one table");
    let path = root.join("two-people.jsonl");
    std::fs::write(&path, fleetkb_agent::watch::to_jsonl(&seq)).expect("write");
    let o = agent_watch(&bert, &path, &["--plan", "Tidy up"]);
    assert!(o.status.success(), "{}", text(&o));
    let got: Vec<String> = actions(&o)
        .iter()
        .map(|l| l["action"].to_string())
        .collect();
    assert_eq!(got, ["\"take\"", "\"touch\""], "{}", text(&o));
    assert!(text(&o).contains("staged plans/tidy-up"), "{}", text(&o));
    let o = fleetkb(&["agent", "sync", "--kb", &bert]);
    assert!(o.status.success(), "{}", text(&o));

    // icub-1 reads it from the hub.
    let addr = url.trim_start_matches("http://");
    let got = hub_support::request(
        addr,
        "GET",
        "/fleets/lab/items/plans/tidy-up",
        Some("tok-icub-1"),
        &[("Accept", "application/n-triples")],
        b"",
    )
    .expect("GET the plan");
    assert_eq!(got.status, 200, "{}", got.body);
    let lines: Vec<&str> = got.body.lines().collect();
    let plan = lines
        .iter()
        .find_map(|l| {
            let s = l.split_whitespace().next()?.strip_prefix('<')?;
            let (plan, _) = s.split_once("#step-1>")?;
            plan.ends_with("/plans/tidy-up").then(|| plan.to_owned())
        })
        .unwrap_or_else(|| panic!("no step 1 in {}", got.body));
    let triple = |s: &str, p: &str, o: &str| format!("<{s}> <{p}> {o} .");
    let kb = |t: &str| format!("https://w3id.org/fleetkb#{t}");
    let has = |want: &str| lines.iter().any(|l| l.trim() == want);
    for (order, t) in [(1, &first), (2, &second)] {
        let step = format!("{plan}#step-{order}");
        let role = format!("<{plan}#role-{}>", t.agent);
        assert!(
            has(&triple(&step, &kb("performedBy"), &role)),
            "step {order} performed by {}: {}",
            t.agent,
            got.body
        );
        let action = format!(
            "<{}>",
            plan.replace("/plans/tidy-up", &format!("/actions/{}", t.act.verb()))
        );
        assert!(
            has(&triple(&step, &kb("invokes"), &action)),
            "step {order} invokes {}: {}",
            t.act.verb(),
            got.body
        );
    }
    assert!(
        has(&triple(
            &format!("{plan}#step-2"),
            &kb("dependsOn"),
            &format!("<{plan}#step-1>")
        )),
        "{}",
        got.body
    );
}

/// `fleetkb agent watch --kb KB SNAPSHOTS MORE...`.
fn agent_watch(kb: &str, snapshots: &std::path::Path, more: &[&str]) -> std::process::Output {
    let path = snapshots.display().to_string();
    let mut args = vec!["agent", "watch", "--kb", kb, &path];
    args.extend_from_slice(more);
    fleetkb(&args)
}

/// Every stdout line of `o` as JSON (an action line of SPEC section 8).
fn actions(o: &std::process::Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not a JSON line ({e}): {l}")))
        .collect()
}
