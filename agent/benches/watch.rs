//! Benchmark: actions learned by watching on one body, recognized on
//! another (seed 002 V-B: learned on BERT2, recognized on iCub, 85% over 20
//! trials). Cover, uncover, take, put, touch and give are each learned from
//! three labelled examples seen by a TIAGo through noise model A (30 Hz,
//! 3 mm jitter, 4 mm bias, 2% single-frame drops); the definitions go
//! through their RDF (written and read back, as a sync would carry them);
//! then 120 trials with other seeds (other people, objects, placements,
//! trajectories) are seen by an iCub through noise model B (20 Hz, 6 mm
//! jitter, 8 mm bias, 4% drops in bursts of 3) and recognized. Prints the
//! accuracy (action, and action with agent and objects), the confusion
//! matrix, and the same trials under a baseline matcher that accepts exact
//! sequences only (what a matcher without noise tolerance does).
//!
//! Run: `cargo bench -p fleetkb-agent --bench watch` (`-- --smoke` for 12
//! trials; `-- --show ACT SEED` prints one trial's segments; `-- --write
//! ACT SEED tiago|icub FILE` writes one trial as JSON lines).

use fleetkb_agent::platform::PlatformLibrary;
use fleetkb_agent::watch::definition::{example_triples, learn, read};
use fleetkb_agent::watch::simulate::{Act, NoiseModel, Observer, Trial, trial};
use fleetkb_agent::watch::{
    Definition, Label, MatchParams, Observation, Verdict, WatchParams, observe, recognize,
};
use oxigraph::model::NamedNode;
use std::collections::BTreeMap;
use std::time::Instant;

fn noise_a() -> NoiseModel {
    NoiseModel {
        name: "A (30 Hz, jitter 3 mm, bias 4 mm, 2% drops)".into(),
        rate_hz: 30.0,
        jitter: 0.003,
        bias: 0.004,
        drop_rate: 0.02,
        drop_burst: 1,
    }
}

fn noise_b() -> NoiseModel {
    NoiseModel {
        name: "B (20 Hz, jitter 6 mm, bias 8 mm, 4% drops of 3 frames)".into(),
        rate_hz: 20.0,
        jitter: 0.006,
        bias: 0.008,
        drop_rate: 0.04,
        drop_burst: 3,
    }
}

fn platforms() -> PlatformLibrary {
    PlatformLibrary::new(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots"))
}

/// The trial's main segment: the one with the most events.
fn main_segment(obs: &Observation) -> Option<usize> {
    (0..obs.segments.len()).max_by_key(|&i| obs.segments[i].events.len())
}

/// Every action learned from three examples seen by a TIAGo through `a`,
/// each through its RDF.
fn learn_all(
    lib: &PlatformLibrary,
    params: &WatchParams,
    a: &NoiseModel,
    say: bool,
) -> Vec<Definition> {
    let bert = Observer::tiago("bert2");
    let mut defs = Vec::new();
    for act in Act::ALL {
        let root =
            NamedNode::new_unchecked(format!("https://example.org/fleet/actions/{}", act.verb()));
        let mut examples = Vec::new();
        for k in 0..3u64 {
            let t = trial(act, 1_000 + 10 * k + act as u64, &bert, a);
            let obs = observe(&t.sequence, lib, params).expect("observe");
            let seg = main_segment(&obs).expect("a training example has a segment");
            let label = Label::parse(&t.description).expect("description");
            let ex = learn(&obs.segments[seg], &obs, &label).expect("learn");
            if say {
                println!("  {}: {} events", t.description, ex.events.len());
            }
            examples.push(ex);
        }
        // Through RDF, as the fleet carries it.
        let mut triples = example_triples(&root, &examples);
        triples.push(oxigraph::model::Triple::new(
            root.clone(),
            NamedNode::new_unchecked("http://www.w3.org/2000/01/rdf-schema#label"),
            oxigraph::model::Literal::new_language_tagged_literal_unchecked(act.verb(), "en"),
        ));
        defs.push(read(&root, &triples).expect("reads").expect("defined"));
    }
    defs
}

fn show(act: Act, seed: u64, lib: &PlatformLibrary, params: &WatchParams) {
    let defs = learn_all(lib, params, &noise_a(), false);
    for (obs_name, observer, noise) in [
        ("tiago", Observer::tiago("bert"), noise_a()),
        ("icub", Observer::icub("icub"), noise_b()),
    ] {
        let t = trial(act, seed, &observer, &noise);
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
            .expect("--show ACT SEED");
        let seed = args.get(i + 2).and_then(|s| s.parse().ok()).unwrap_or(1);
        show(act, seed, &lib, &params);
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
            ..noise_a()
        };
        let t = trial(act, seed, &observer, &noise);
        let file = args.get(i + 4).expect("FILE");
        std::fs::write(file, fleetkb_agent::watch::to_jsonl(&t.sequence)).expect("write");
        println!("{}", t.description);
        return;
    }
    let smoke = args.iter().any(|a| a == "--smoke");
    let trials = if smoke { 12 } else { 120 };
    let (a, b) = (noise_a(), noise_b());
    println!("learning on tiago through noise {}", a.name);
    let defs = learn_all(&lib, &params, &a, true);
    println!(
        "recognizing {trials} trials on icub through noise {}",
        b.name
    );
    let icub = Observer::icub("icub");
    let strict = MatchParams {
        reject_above: 0.0,
        ..MatchParams::default()
    };
    let mut confusion: BTreeMap<(String, String), usize> = BTreeMap::new();
    let (mut right, mut right_args, mut strict_right) = (0, 0, 0);
    let mut times = Vec::new();
    let mut wrong = Vec::new();
    for i in 0..trials {
        let act = Act::ALL[i % Act::ALL.len()];
        let t: Trial = trial(act, 50_000 + i as u64, &icub, &b);
        let obs = observe(&t.sequence, &lib, &params).expect("observe");
        let start = Instant::now();
        let verdict =
            main_segment(&obs).map(|s| recognize(&obs.segments[s], &obs, &defs, &params.matcher));
        times.push(start.elapsed().as_secs_f64() * 1e3);
        let strict_verdict =
            main_segment(&obs).map(|s| recognize(&obs.segments[s], &obs, &defs, &strict));
        let predicted = match &verdict {
            Some(Verdict::Recognized(r)) => r.name.clone(),
            _ => "reject".into(),
        };
        if matches!(&strict_verdict, Some(Verdict::Recognized(r)) if r.name == act.verb()) {
            strict_right += 1;
        }
        *confusion
            .entry((act.verb().to_owned(), predicted.clone()))
            .or_default() += 1;
        if predicted == act.verb() {
            right += 1;
            if let Some(Verdict::Recognized(r)) = &verdict {
                let got: Vec<&str> = r.arguments.iter().map(|(_, v)| v.as_str()).collect();
                let want: Vec<&str> = t.arguments.iter().map(String::as_str).collect();
                if r.agent == t.agent && got == want {
                    right_args += 1;
                } else {
                    wrong.push(format!("{}: saw {} {:?}", t.description, r.agent, got));
                }
            }
        } else {
            wrong.push(format!(
                "seed {}: {} -> {predicted} ({verdict:?})",
                50_000 + i,
                t.description
            ));
        }
    }
    let pct = |n: usize| 100.0 * n as f64 / trials as f64;
    let mut cols: Vec<String> = Act::ALL.iter().map(|a| a.verb().to_owned()).collect();
    cols.push("reject".into());
    println!("\nconfusion (rows: done, columns: recognized)");
    print!("{:>9}", "");
    for c in &cols {
        print!("{c:>9}");
    }
    println!();
    for act in Act::ALL {
        print!("{:>9}", act.verb());
        for c in &cols {
            print!(
                "{:>9}",
                confusion
                    .get(&(act.verb().to_owned(), c.clone()))
                    .unwrap_or(&0)
            );
        }
        println!();
    }
    times.sort_by(f64::total_cmp);
    println!(
        "\naction accuracy {right}/{trials} = {:.1}% (goal 95%, CHRIS 85%)",
        pct(right)
    );
    println!(
        "action with agent and objects {right_args}/{trials} = {:.1}%",
        pct(right_args)
    );
    println!(
        "baseline, exact sequences only: {strict_right}/{trials} = {:.1}% ({:.2}x)",
        pct(strict_right),
        right as f64 / strict_right.max(1) as f64
    );
    println!(
        "recognition time per segment: median {:.2} ms, max {:.2} ms",
        times[times.len() / 2],
        times[times.len() - 1]
    );
    for w in wrong {
        println!("  miss: {w}");
    }
}
