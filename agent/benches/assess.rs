//! Assessment benchmark: a snapshot with 10, 100 and 1,000 objects, two
//! people and a Panda on a table; prints the time per whole assessment, the
//! growth from 100 to 1,000 objects, and reachability checks per second.
//!
//! Run with `cargo bench -p fleetkb-agent --bench assess`. Scenes are
//! generated from a fixed seed, so figures compare across runs.

use fleetkb_agent::assess::reach::{ReachStats, mounts, robot_can_reach};
use fleetkb_agent::assess::relations::symbolic;
use fleetkb_agent::assess::visibility::visibility;
use fleetkb_agent::assess::{Scene, Thresholds, World, assess_scene, eyes};
use fleetkb_agent::platform::PlatformLibrary;
use serde_json::json;
use std::time::{Duration, Instant};

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A room of `n` objects: a table with a Panda and a few things within its
/// reach, the rest scattered over a `side` x `side` m floor and shelves.
fn world(n: usize) -> World {
    world_in(n, 8.0)
}

fn world_in(n: usize, side: f64) -> World {
    let h = side / 2.0;
    let mut rng = Lcg(42);
    let mut objects = vec![json!({ "id": "table", "class": "Table",
        "shape": { "box": [1.6, 0.8, 0.05] }, "pose": { "xyz": [0, 0, 0.725] } })];
    for i in 1..n {
        let on_table = i <= 6;
        let (x, y, z) = if on_table {
            (rng.range(-0.4, 0.4), rng.range(-0.3, 0.3), 0.8)
        } else {
            (rng.range(-h, h), rng.range(-h, h), rng.range(0.05, 1.8))
        };
        let s = rng.range(0.04, 0.25);
        let shape = match i % 3 {
            0 => json!({ "box": [s, s * 0.8, s * 0.6] }),
            1 => json!({ "cylinder": { "radius": s / 2.0, "height": s } }),
            _ => json!({ "sphere": { "radius": s / 2.0 } }),
        };
        objects.push(
            json!({ "id": format!("o{i}"), "class": "Thing", "shape": shape,
            "pose": { "xyz": [x, y, z], "rpy": [0, 0, rng.range(-3.0, 3.0)] } }),
        );
    }
    let text = json!({
        "base": "http://example.org/bench/",
        "objects": objects,
        "humans": [
            { "id": "tom", "head": { "xyz": [1.5, 0.2, 1.65], "rpy": [0, 0.4, 3.1] },
              "hand": { "xyz": [1.2, 0.2, 1.1], "rpy": [0, 0.3, 3.1] }, "pointing": true },
            { "id": "jerry", "head": { "xyz": [0.0, 1.6, 1.7], "rpy": [0, 0.5, -1.57] },
              "hand": { "xyz": [0.1, 1.3, 1.1], "rpy": [0, 0.4, -1.6] }, "pointing": false }
        ],
        "robots": [
            { "id": "panda-1", "platform": "panda",
              "base": { "xyz": [-0.6, 0, 0.75], "rpy": [0, 0, 0] },
              "joints": { "panda_joint4": -2.0, "panda_joint6": 2.0 } }
        ]
    })
    .to_string();
    World::from_json(&text).expect("generated world is valid")
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn main() {
    let robots = PlatformLibrary::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots"));
    let t = Thresholds::default();
    let mut per_size = Vec::new();
    println!("situation assessment (two people, one Panda); median of runs");
    for &n in &[10usize, 100, 1000] {
        let w = world(n);
        let runs = if n >= 1000 { 15 } else { 60 };
        let mut times = Vec::with_capacity(runs);
        let mut facts = 0;
        let mut stats = ReachStats::default();
        for _ in 0..runs {
            let start = Instant::now();
            let scene = Scene::build(&w, &robots).expect("scene builds");
            let a = assess_scene(&scene, &t);
            times.push(start.elapsed());
            facts = a.facts.len();
            stats = a.reach_stats;
        }
        let m = median(times);
        println!(
            "  {n:>5} objects: {:>9.3} ms per assessment, {facts} facts, {} IK targets",
            m.as_secs_f64() * 1e3,
            stats.ik_targets
        );
        per_size.push((n, m));
    }
    // Where the time goes at 1,000 objects.
    {
        let w = world(1000);
        let start = Instant::now();
        let scene = Scene::build(&w, &robots).expect("scene builds");
        let build = start.elapsed();
        let start = Instant::now();
        let s = symbolic(&scene, &t);
        let rel = start.elapsed();
        let start = Instant::now();
        for (_, eye) in eyes(&scene, &t) {
            std::hint::black_box(visibility(&scene, &eye, &t));
        }
        let vis = start.elapsed();
        let mount = mounts(&scene, 0, &t);
        let mut stats = ReachStats::default();
        let start = Instant::now();
        for i in 0..scene.object_count() {
            std::hint::black_box(robot_can_reach(&scene, 0, i, &s, &mount, &t, &mut stats));
        }
        let reach = start.elapsed();
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        println!(
            "  1000 objects by phase: scene {:.2} ms, isOn/isIn/isNextTo {:.2} ms, visibility (3 agents) {:.2} ms, reach {:.2} ms",
            ms(build),
            ms(rel),
            ms(vis),
            ms(reach)
        );
    }
    // The same at constant density (the room grows with the object count),
    // which separates the algorithm's growth from a room getting more cluttered.
    let mut dense = Vec::new();
    for &n in &[100usize, 1000] {
        let w = world_in(n, 8.0 * (n as f64 / 100.0).sqrt());
        let mut times = Vec::new();
        for _ in 0..15 {
            let start = Instant::now();
            let scene = Scene::build(&w, &robots).expect("scene builds");
            std::hint::black_box(assess_scene(&scene, &t));
            times.push(start.elapsed());
        }
        dense.push(median(times).as_secs_f64());
    }
    println!(
        "  constant density (8 m room at 100 objects, 25 m at 1000): {:.3} ms -> {:.3} ms, {:.1}x",
        dense[0] * 1e3,
        dense[1] * 1e3,
        dense[1] / dense[0]
    );
    let t100 = per_size[1].1.as_secs_f64();
    let t1000 = per_size[2].1.as_secs_f64();
    println!(
        "  growth 100 -> 1000 objects: {:.1}x (10x objects)",
        t1000 / t100
    );
    println!(
        "  100 objects under 10 ms: {}",
        if t100 < 0.010 { "yes" } else { "NO" }
    );

    // Reachability alone: every object of the 100-object scene, repeatedly.
    let w = world(100);
    let scene = Scene::build(&w, &robots).expect("scene builds");
    let s = symbolic(&scene, &t);
    let mount = mounts(&scene, 0, &t);
    let mut stats = ReachStats::default();
    let start = Instant::now();
    let mut reachable = 0;
    let rounds = 50;
    for _ in 0..rounds {
        for i in 0..scene.object_count() {
            if robot_can_reach(&scene, 0, i, &s, &mount, &t, &mut stats) {
                reachable += 1;
            }
        }
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "reachability: {:.0} checks/s over all objects, {:.0} IK checks/s (targets inside the reach sphere), {} IK solves, {} reachable per round",
        (rounds * scene.object_count()) as f64 / secs,
        stats.ik_targets as f64 / secs,
        stats.ik_solves,
        reachable / rounds
    );
}
