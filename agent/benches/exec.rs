//! Execution benchmark (SPEC section 11, issue 14): retrieval of similar
//! situations over 10,000 stored ones (target <= 10 ms p50; SkillMaN took
//! 2.5 s over 34), and the fleet learning dividend: tiago-1 learns to take
//! a can from a drawer alone, then panda-1, another body, takes cans from
//! drawers of its own kitchens in SkillMaN's three columns: adapting
//! tiago-1's stored motion, planning with its experience, planning
//! without it; collision checks are printed by phase.
//!
//! Run with `cargo bench -p fleetkb-agent --bench exec` (add `-- --smoke`
//! for a quick pass). Worlds and situations come from fixed seeds.

use fleetkb_agent::assess::World;
use fleetkb_agent::exec::{
    self, DoOptions, Effort, GraspType, Library, Order, SimExecutor, Stored, Taxonomy,
};
use fleetkb_agent::kb::{Kb, KbConfig, ManualClock};
use fleetkb_agent::platform::PlatformLibrary;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{FleetId, ItemId, ItemKind, MemberId};
use fleetkb_core::items::Outcome;
use fleetkb_core::ontology::Ontology;
use fleetkb_core::rdf_input::RdfSyntax;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

const TAKE: &str = include_str!("../tests/fixtures/exec/take.ttl");
const STOREROOM: &str = include_str!("../tests/fixtures/exec/can_in_drawer_tiago.json");
const KITCHEN: &str = include_str!("../tests/fixtures/exec/can_in_drawer_panda.json");

/// The benchmark's seeded random numbers.
struct Lcg(rand::rngs::StdRng);
impl Lcg {
    fn seeded(seed: u64) -> Lcg {
        Lcg(rand::SeedableRng::seed_from_u64(seed))
    }
    fn next(&mut self) -> f64 {
        rand::Rng::random::<f64>(&mut self.0)
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[((self.next() * v.len() as f64) as usize).min(v.len() - 1)]
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 - 1.0) * p).round() as usize]
}

/// `n` situations over `skills` skills, 2 or 3 participants of classes
/// drawn from the bundled ontology.
fn library(n: usize, skills: usize, rng: &mut Lcg) -> (Library, Vec<String>) {
    let classes: Vec<String> = Ontology::bundled()
        .classes()
        .filter(|c| c.starts_with("https://w3id.org/fleetkb#"))
        .map(str::to_owned)
        .collect();
    let mut lib = Library::default();
    for i in 0..n {
        let parts = 2 + (rng.next() * 2.0) as usize;
        lib.push(Stored {
            iri: format!("http://example.org/s/{i}"),
            skill: format!("http://example.org/skill/{}", i % skills),
            performer: "http://example.org/r".into(),
            platform: None,
            outcome: if rng.next() < 0.5 {
                Outcome::Success
            } else {
                Outcome::Failure
            },
            grasp: Some(if rng.next() < 0.5 {
                GraspType::Top
            } else {
                GraspType::Side
            }),
            classes: (0..parts).map(|_| rng.pick(&classes).clone()).collect(),
            motion: None,
        });
    }
    (lib, classes)
}

fn retrieval(smoke: bool) {
    let n = if smoke { 500 } else { 10_000 };
    let queries = if smoke { 11 } else { 101 };
    let taxonomy = Taxonomy::bundled();
    let mut rng = Lcg::seeded(7);
    println!("retrieval: filter by skill, rank by Wu-Palmer with part matching");
    for (label, skills) in [("every situation the query's skill", 1), ("10 skills", 10)] {
        let (lib, classes) = library(n, skills, &mut rng);
        let mut times = Vec::new();
        let mut scan = Vec::new();
        for _ in 0..queries {
            let q: Vec<String> = (0..2).map(|_| rng.pick(&classes).clone()).collect();
            let t = Instant::now();
            let ranked = lib.retrieve("http://example.org/skill/0", &q);
            std::hint::black_box(ranked.len());
            times.push(t.elapsed().as_secs_f64() * 1000.0);
            // Baseline in the same run: no skill index and no class table,
            // every situation scored by class name.
            let t = Instant::now();
            let mut all: Vec<f64> = lib
                .situations
                .iter()
                .map(|s| taxonomy.similarity(&q, &s.classes))
                .collect();
            all.sort_by(f64::total_cmp);
            std::hint::black_box(all.len());
            scan.push(t.elapsed().as_secs_f64() * 1000.0);
        }
        let p50 = median(times.clone());
        println!(
            "  {n} stored, {label}: p50 {p50:.3} ms, p95 {:.3} ms (target <= 10 ms p50: {}); unindexed scan p50 {:.3} ms ({:.1}x); SkillMaN 2500 ms over 34 situations",
            percentile(times, 0.95),
            if p50 <= 10.0 { "met" } else { "NOT met" },
            median(scan.clone()),
            median(scan) / p50.max(1e-9)
        );
    }
}

fn kb(dir: &Path, robot: &str) -> Kb {
    let config = KbConfig::new(
        "http://127.0.0.1:9",
        FleetId::new("bench").expect("fleet"),
        MemberId::new(robot).expect("robot"),
    );
    Kb::create(dir, &config).expect("create");
    let mut kb = Kb::open(dir, Arc::new(ManualClock::new(0))).expect("open");
    let genid = kb.config().graph_base.genid_prefix();
    let g = CanonicalGraph::parse(TAKE.as_bytes(), RdfSyntax::Turtle, &genid).expect("turtle");
    kb.stage_put(ItemKind::Actions, &ItemId::new("take").expect("id"), g)
        .expect("stage");
    kb
}

/// A kitchen: the fixture's drawer and can moved by a seeded offset.
fn kitchen(seed: u64) -> World {
    let mut v: serde_json::Value = serde_json::from_str(KITCHEN).expect("fixture");
    let mut rng = Lcg::seeded(seed);
    let (dx, dy) = (rng.next() * 0.12 - 0.06, rng.next() * 0.3 - 0.15);
    let (cx, cy) = (rng.next() * 0.1 - 0.05, rng.next() * 0.1 - 0.05);
    for o in v["objects"].as_array_mut().expect("objects") {
        let (ox, oy) = match o["id"].as_str() {
            Some("drawer-1") => (dx, dy),
            Some("can-1") => (dx + cx, dy + cy),
            _ => continue,
        };
        let xyz = &mut o["pose"]["xyz"];
        xyz[0] = (xyz[0].as_f64().unwrap_or(0.0) + ox).into();
        xyz[1] = (xyz[1].as_f64().unwrap_or(0.0) + oy).into();
    }
    World::from_json(&v.to_string()).expect("kitchen world")
}

#[derive(Default)]
struct Column {
    tasks: usize,
    successes: usize,
    checks: usize,
    ik: usize,
    /// Per successful task: wall time of every attempt up to the success, ms.
    to_success: Vec<f64>,
    /// The checks by phase, summed.
    phases: Effort,
    /// Tasks whose successful grasp adapted the stored motion.
    adapted: usize,
}

fn dividend(smoke: bool) {
    let lib = PlatformLibrary::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots"));
    let tmp = tempfile::tempdir().expect("temp dir");
    // tiago-1 learns alone.
    let mut tiago = kb(&tmp.path().join("tiago"), "tiago-1");
    let world = World::from_json(STOREROOM).expect("storeroom");
    let mut sim = SimExecutor::new(world, &lib, "tiago-1").expect("sim");
    let learned = exec::perform(
        &mut tiago,
        &mut sim,
        &lib,
        &Order::words("pick", Some("can-7"), None),
        &DoOptions::default(),
    )
    .expect("tiago acts");
    println!(
        "fleet learning dividend: tiago-1 alone: {} attempts, success {}, {} collision checks, {} IK solves, {:.1} ms; {} experiences pushed",
        learned.steps.len(),
        learned.success,
        learned.effort.collision_checks,
        learned.effort.ik_solves,
        learned.effort.micros as f64 / 1000.0,
        learned.experiences.len()
    );
    let tasks = if smoke { 2 } else { 20 };
    // The three columns of SkillMaN's Table 1: (use the experience, adapt
    // its stored motion).
    let names = [
        "adapt from the fleet's experience",
        "plan with the fleet's experience",
        "plan without it",
    ];
    let modes = [(true, true), (true, false), (false, false)];
    let mut cols: [Column; 3] = Default::default();
    for t in 0..tasks {
        // Rotate which condition runs first, so warm caches favour none.
        for c in 0..3 {
            let k = (c + t) % 3;
            let (use_fleet, adapt) = modes[k];
            let col = &mut cols[k];
            let dir = tmp.path().join(format!("panda-{t}-{k}"));
            let mut panda = kb(&dir, "panda-1");
            if use_fleet {
                // What a pull brings: tiago-1's experience items, unchanged.
                for e in &learned.experiences {
                    let (kind, id) = e.split_once('/').expect("kind/id");
                    let item = fleetkb_core::ids::ItemRef::parse(kind, id).expect("ref");
                    let g = tiago.item(&item).expect("staged").clone();
                    panda.stage_put(item.kind, &item.id, g).expect("stage");
                }
            }
            let mut sim = SimExecutor::new(kitchen(100 + t as u64), &lib, "panda-1").expect("sim");
            let options = DoOptions {
                use_experience: use_fleet,
                adapt,
                ..DoOptions::default()
            };
            let r = exec::perform(
                &mut panda,
                &mut sim,
                &lib,
                &Order::words("pick", Some("can-1"), None),
                &options,
            )
            .expect("panda acts");
            col.tasks += 1;
            let mut effort = Effort::default();
            for s in &r.steps {
                effort.add(&s.effort);
                if s.adapted {
                    col.adapted += 1;
                }
                if s.ok {
                    break;
                }
            }
            col.checks += effort.collision_checks;
            col.ik += effort.ik_solves;
            col.phases.add(&effort);
            if r.success {
                col.successes += 1;
                col.to_success.push(effort.micros as f64 / 1000.0);
            }
        }
    }
    let time = |c: &Column| {
        if c.to_success.is_empty() {
            0.0
        } else {
            median(c.to_success.clone())
        }
    };
    println!("  panda-1 (never did the task), {tasks} kitchens:");
    for (name, c) in names.iter().zip(&cols) {
        let per = |n: usize| n as f64 / c.tasks as f64;
        let p = &c.phases.phases;
        println!(
            "  {name:<34} success {}/{}  collision checks {:>6.1}/task (IK {:.1}, path {:.1}, hand {:.1}, adapted path {:.1})  IK solves {:>5.1}/task  time to first success {:>7.3} ms (median)  motion adapted in {}/{}",
            c.successes,
            c.tasks,
            per(c.checks),
            per(p.ik),
            per(p.path),
            per(p.hand),
            per(p.adapted),
            per(c.ik),
            time(c),
            c.adapted,
            c.tasks
        );
    }
    let without = &cols[2];
    for (name, c) in names.iter().zip(&cols).take(2) {
        println!(
            "  plan without / {name}: {:.1}x collision checks, {:.1}x IK solves, {:.1}x time to first success (goal >= 3x)",
            without.checks as f64 / c.checks.max(1) as f64,
            without.ik as f64 / c.ik.max(1) as f64,
            time(without) / time(c).max(1e-9)
        );
    }
}

fn main() {
    let smoke = std::env::args().any(|a| a == "--smoke");
    retrieval(smoke);
    dividend(smoke);
}
