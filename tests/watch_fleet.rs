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
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("unknown (no definitions)"),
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
            let o = fleetkb(&[
                "agent",
                "watch",
                "--kb",
                &bert,
                &path,
                "--teach",
                &t.description,
            ]);
            assert!(o.status.success(), "{}: {}", t.description, text(&o));
            let out = String::from_utf8_lossy(&o.stdout).to_string();
            assert!(
                out.contains(&format!(
                    "taught {} (staged actions/{};",
                    act.verb(),
                    act.verb()
                )),
                "{out}"
            );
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
        let out = String::from_utf8_lossy(&o.stdout).to_string();
        assert!(o.status.success(), "{}: {}", t.description, text(&o));
        let mut want = format!(
            "{} agent={} object={}",
            t.act.verb(),
            t.agent,
            t.arguments[0]
        );
        if let Some(second) = t.arguments.get(1) {
            want.push_str(&format!(" object2={second}"));
        }
        assert!(
            out.contains(&want),
            "{}: expected {want:?} in {out}",
            t.description
        );
    }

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
