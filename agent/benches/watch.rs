//! Benchmark: actions learned by watching on one body, recognized on
//! another (seed 002 V-B: learned on BERT2, recognized on iCub, 85% over 20
//! trials); the protocol is `fleetkb_agent::watch::evaluate`. Cover,
//! uncover, take, put, touch and give are each learned from three labelled
//! examples seen by a TIAGo through noise model A (30 Hz, 3 mm jitter, 4 mm
//! bias, 2% single-frame drops); the definitions go through their RDF.
//! Then, on an iCub:
//!
//! - the tuning set: 120 trials of the tuning cast through noise B (20 Hz,
//!   6 mm jitter, 8 mm bias, 4% drops in bursts of 3); every threshold and
//!   weight of the matcher was chosen on these (so its figure is
//!   optimistic);
//! - the held-out sets: 120 trials each of the held-out cast (other seeds,
//!   people, objects, sizes, placements, trajectory ranges) through noise
//!   B, and through noise C (15 Hz, 4 mm jitter, 12 mm bias, drops and
//!   hands occluding what they come near), which nothing was tuned on,
//!   and through noise D (25 Hz, 5 mm jitter, 10 mm bias, drops in bursts
//!   of 5, hands, arms and other objects occluding), defined before any
//!   of its results was seen, and through noise E (12 Hz, 7 mm jitter,
//!   6 mm bias, 5% drops, occlusions as D's), defined after D's results
//!   and before its own.
//!
//! Each set prints the accuracy (action, and action with agent and
//! objects), the confusion matrix, and the accuracy of a baseline matcher
//! that accepts exact sequences only, with CHRIS's 85% beside; then the
//! recognition time of the held-out trials.
//!
//! Run: `cargo bench -p fleetkb-agent --bench watch` (`-- --smoke` for 12
//! trials a set, `-- --only tuning` for the tuning set alone; `-- --show
//! ACT SEED [held-out]` prints one trial's
//! segments; `-- --write ACT SEED tiago|icub FILE` writes one trial as JSON
//! lines).

use fleetkb_agent::platform::PlatformLibrary;
use fleetkb_agent::watch::evaluate::{HELD_OUT_SEEDS, TUNING_SEEDS, TrialSet, evaluate, learn_all};
use fleetkb_agent::watch::simulate::{Act, Cast, NoiseModel, Observer, trial, trial_of};
use fleetkb_agent::watch::{MatchParams, Verdict, WatchParams, observe, recognize};
use std::time::Instant;

fn platforms() -> PlatformLibrary {
    PlatformLibrary::new(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots"))
}

fn show(act: Act, seed: u64, cast: Cast, lib: &PlatformLibrary, params: &WatchParams) {
    let defs = learn_all(lib, params, &NoiseModel::a(), 3).expect("learn");
    for (obs_name, observer, noise) in [
        ("tiago A", Observer::tiago("bert"), NoiseModel::a()),
        ("icub B", Observer::icub("icub"), NoiseModel::b()),
        ("icub C", Observer::icub("icub"), NoiseModel::c()),
        ("icub D", Observer::icub("icub"), NoiseModel::d()),
        ("icub E", Observer::icub("icub"), NoiseModel::e()),
    ] {
        let t = trial_of(cast, act, seed, &observer, &noise);
        let obs = observe(&t.sequence, lib, params).expect("observe");
        println!(
            "== {obs_name}: {} ({} frames)",
            t.description,
            t.sequence.frames.len()
        );
        if std::env::var("WATCH_DEBUG").is_ok() {
            for (tt, w) in &t.sequence.frames {
                let zs: Vec<String> = w
                    .objects
                    .iter()
                    .map(|o| format!("{}:{:.4}", o.id, o.pose.translation.vector.z))
                    .collect();
                println!("  {tt:.2} {}", zs.join(" "));
            }
        }
        for s in &obs.segments {
            println!("  segment {:.2}-{:.2}", s.start, s.end);
            println!("    before: {:?}", s.before);
            for e in &s.events {
                println!("    {:.2} {} {}", e.t, e.primitive, e.holds);
            }
            println!("    after: {:?}", s.after);
            let open = MatchParams {
                reject_above: f64::INFINITY,
                ..MatchParams::default()
            };
            for d in &defs {
                if let Verdict::Recognized(r) = recognize(s, &obs, std::slice::from_ref(d), &open) {
                    println!(
                        "    {} {:.3} {} {:?}",
                        r.name, r.score, r.agent, r.arguments
                    );
                }
            }
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let lib = platforms();
    let params = WatchParams::default();
    if let Some(i) = args.iter().position(|a| a == "--show") {
        let act = Act::ALL
            .into_iter()
            .find(|a| args.get(i + 1).is_some_and(|s| s == a.verb()))
            .expect("--show ACT SEED [held-out]");
        let seed = args.get(i + 2).and_then(|s| s.parse().ok()).unwrap_or(1);
        let cast = if args.get(i + 3).is_some_and(|s| s == "held-out") {
            Cast::HeldOut
        } else {
            Cast::Tuning
        };
        show(act, seed, cast, &lib, &params);
        return;
    }
    if let Some(i) = args.iter().position(|a| a == "--write") {
        // --write ACT SEED tiago|icub FILE: one trial as JSON lines, at
        // 10 Hz and light noise (the dialogue fixtures are made so).
        let act = Act::ALL
            .into_iter()
            .find(|a| args.get(i + 1).is_some_and(|s| s == a.verb()))
            .expect("--write ACT SEED OBSERVER FILE");
        let seed = args.get(i + 2).and_then(|s| s.parse().ok()).expect("SEED");
        let observer = match args.get(i + 3).map(String::as_str) {
            Some("icub") => Observer::icub("icub-1"),
            _ => Observer::tiago("jido"),
        };
        let noise = NoiseModel {
            rate_hz: 10.0,
            ..NoiseModel::a()
        };
        let t = trial(act, seed, &observer, &noise);
        let file = args.get(i + 4).expect("FILE");
        std::fs::write(file, fleetkb_agent::watch::to_jsonl(&t.sequence)).expect("write");
        println!("{}", t.description);
        return;
    }
    let smoke = args.iter().any(|a| a == "--smoke");
    let trials = if smoke { 12 } else { 120 };
    println!("learning on tiago through noise {}", NoiseModel::a().name);
    let defs = learn_all(&lib, &params, &NoiseModel::a(), 3).expect("learn");
    let sets = [
        (
            "tuning set (thresholds and weights chosen here)",
            TrialSet {
                cast: Cast::Tuning,
                first_seed: TUNING_SEEDS,
                trials,
                noise: NoiseModel::b(),
            },
        ),
        (
            "held-out set, noise B",
            TrialSet {
                cast: Cast::HeldOut,
                first_seed: HELD_OUT_SEEDS,
                trials,
                noise: NoiseModel::b(),
            },
        ),
        (
            "held-out set, noise C (evaluation only)",
            TrialSet {
                cast: Cast::HeldOut,
                first_seed: HELD_OUT_SEEDS + 100_000,
                trials,
                noise: NoiseModel::c(),
            },
        ),
        (
            "held-out set, noise D (evaluation only)",
            TrialSet {
                cast: Cast::HeldOut,
                first_seed: HELD_OUT_SEEDS + 200_000,
                trials,
                noise: NoiseModel::d(),
            },
        ),
        (
            "held-out set, noise E (evaluation only)",
            TrialSet {
                cast: Cast::HeldOut,
                first_seed: HELD_OUT_SEEDS + 300_000,
                trials,
                noise: NoiseModel::e(),
            },
        ),
    ];
    // `--only tuning` runs the tuning set alone (what tuning looks at).
    let only = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1));
    for (name, set) in &sets {
        if only.is_some_and(|o| !name.starts_with(o.as_str())) {
            continue;
        }
        println!(
            "\n== {name}: {} trials on icub through noise {}",
            set.trials, set.noise.name
        );
        let score = evaluate(&lib, &params, &defs, set).expect("evaluate");
        print!("{}", score.report());
        for w in &score.misses {
            println!("  miss: {w}");
        }
    }
    // Recognition time per main segment, held-out noise B trials.
    let icub = Observer::icub("icub");
    let mut times = Vec::new();
    for i in 0..trials {
        let act = Act::ALL[i % Act::ALL.len()];
        let t = trial_of(
            Cast::HeldOut,
            act,
            HELD_OUT_SEEDS + i as u64,
            &icub,
            &NoiseModel::b(),
        );
        let obs = observe(&t.sequence, &lib, &params).expect("observe");
        if let Some(s) = fleetkb_agent::watch::evaluate::main_segment(&obs) {
            let start = Instant::now();
            let v = recognize(&obs.segments[s], &obs, &defs, &params.matcher);
            times.push(start.elapsed().as_secs_f64() * 1e3);
            std::hint::black_box(v);
        }
    }
    times.sort_by(f64::total_cmp);
    if let (Some(med), Some(max)) = (times.get(times.len() / 2), times.last()) {
        println!("\nrecognition time per segment: median {med:.2} ms, max {max:.2} ms");
    }
}
