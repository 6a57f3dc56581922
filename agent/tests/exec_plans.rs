//! Shared plans run on the bundled panda in simulation (SPEC section 11):
//! seed 002's "uncover the toy" with its roles and their reversal, seed
//! 000's Pour-water and Cranfield assembly with balanced attribution;
//! people's steps are answered by the test (it moves what they move and
//! says "done").

mod exec_support;

use exec_support::{graph, kb_with, options, platforms, run, sim_in};
use fleetkb_agent::exec::plan::reverse_roles;
use fleetkb_agent::exec::{
    Attribution, Executor, Order, Performer, PlanRun, PlanStatus, Selected, SimExecutor, SkillBook,
};
use fleetkb_agent::kb::Kb;
use fleetkb_core::ids::ItemKind;
use fleetkb_core::items::SharedPlan;
use std::collections::BTreeMap;

/// panda-1's KB with the fleet's actions and plans staged.
fn kb() -> (tempfile::TempDir, Kb) {
    kb_with(
        "panda-1",
        &[
            (ItemKind::Actions, "take", "take.ttl"),
            (ItemKind::Actions, "put", "put.ttl"),
            (ItemKind::Actions, "pour", "pour.ttl"),
            (ItemKind::Plans, "uncover-the-toy", "uncover-the-toy.ttl"),
            (ItemKind::Plans, "pour-water", "pour-water.ttl"),
            (ItemKind::Plans, "cranfield", "cranfield.ttl"),
        ],
    )
}

fn plan(kb: &Kb, file: &str) -> SharedPlan {
    SharedPlan::from_graph(&graph(kb, file)).expect("a plan")
}

/// A person puts `object` on `place` (what the test does for their step).
fn person_puts(sim: &mut SimExecutor, object: &str, place: &str) {
    let w = sim.world_mut();
    let (top, at) = {
        let p = w.objects.iter().find(|o| o.id == place).expect("place");
        let half = p.shape.half_extents()[2];
        (
            p.pose.translation.vector.z + half,
            p.pose.translation.vector,
        )
    };
    let o = w
        .objects
        .iter_mut()
        .find(|o| o.id == object)
        .expect("object");
    let half = o.shape.half_extents()[2];
    o.pose.translation.vector = nalgebra::Vector3::new(at.x, at.y, top + half + 0.001);
    o.pose.rotation = nalgebra::UnitQuaternion::identity();
}

fn holds(kb: &mut Kb, sim: &SimExecutor, s: &str, p: &str, o: &str) -> bool {
    let w = sim.world();
    let me = kb.me();
    kb.exists(&me, &[&format!("<{}> {p} <{}>", w.iri(s), w.iri(o))])
        .expect("query")
}

#[test]
fn uncover_the_toy_runs_with_the_robot_as_robert_and_waits_for_larrys_done() {
    let (_d, mut kb) = kb();
    let lib = platforms();
    let mut sim = sim_in(&lib, "uncover_toy_panda.json", "panda-1");
    let book = SkillBook::from_kb(&kb);
    let words = ["toy".to_owned()];
    let Selected::Plan(iri) = book.select("uncover", &words).expect("as set up") else {
        panic!("uncover the toy is a plan");
    };
    assert_eq!(
        iri.as_str(),
        "http://example.org/fleet/plans/uncover-the-toy"
    );

    let bindings = BTreeMap::from([
        ("robert".to_owned(), "panda-1".to_owned()),
        ("larry".to_owned(), "larry".to_owned()),
    ]);
    let mut run = PlanRun::new(
        plan(&kb, "uncover-the-toy.ttl"),
        &bindings,
        "panda-1",
        "larry",
        Attribution::Roles,
    )
    .expect("as set up");
    let status = run
        .advance(&mut kb, &mut sim, &lib, &options())
        .expect("as set up");
    assert_eq!(
        status,
        PlanStatus::WaitingFor {
            person: "larry".into(),
            step: 2,
            said: "Your turn, larry: put toy left. Tell me when you are done.".into()
        }
    );
    assert_eq!(
        sim.holding(),
        Some("box"),
        "step 1: the robot holds the box"
    );
    // A "done" from someone else closes nothing.
    assert!(run.done_by("tom").is_err());
    person_puts(&mut sim, "toy", "left");
    run.done_by("larry").expect("as set up");
    let status = run
        .advance(&mut kb, &mut sim, &lib, &options())
        .expect("as set up");
    assert_eq!(status, PlanStatus::Finished);
    assert_eq!(sim.holding(), None);
    assert!(holds(&mut kb, &sim, "box", "kb:isOn", "middle"));
    assert!(holds(&mut kb, &sim, "toy", "kb:isOn", "left"));
}

#[test]
fn role_reversal_gives_the_robot_larrys_put_and_the_person_roberts_steps() {
    let (_d, mut kb) = kb();
    let lib = platforms();
    let mut sim = sim_in(&lib, "uncover_toy_panda.json", "panda-1");
    let bindings = BTreeMap::from([
        ("robert".to_owned(), "panda-1".to_owned()),
        ("larry".to_owned(), "larry".to_owned()),
    ]);
    let reversed = reverse_roles(&bindings, "robert", "larry");
    assert_eq!(reversed["robert"], "larry");
    let mut run = PlanRun::new(
        plan(&kb, "uncover-the-toy.ttl"),
        &reversed,
        "panda-1",
        "larry",
        Attribution::Roles,
    )
    .expect("as set up");
    let status = run
        .advance(&mut kb, &mut sim, &lib, &options())
        .expect("as set up");
    assert!(
        matches!(status, PlanStatus::WaitingFor { step: 1, .. }),
        "{status:?}"
    );
    // Larry, now robert, lifts the box away.
    person_puts(&mut sim, "box", "middle");
    run.done_by("larry").expect("as set up");
    let status = run
        .advance(&mut kb, &mut sim, &lib, &options())
        .expect("as set up");
    assert!(
        matches!(status, PlanStatus::WaitingFor { step: 3, .. }),
        "{status:?}"
    );
    assert!(
        holds(&mut kb, &sim, "toy", "kb:isOn", "left"),
        "the robot put the toy left"
    );
    run.done_by("larry").expect("as set up");
    assert_eq!(
        run.advance(&mut kb, &mut sim, &lib, &options())
            .expect("as set up"),
        PlanStatus::Finished
    );
}

#[test]
fn pour_water_is_selected_by_its_trigger_and_balanced_person_robot_person() {
    let (_d, mut kb) = kb();
    let lib = platforms();
    let mut sim = sim_in(&lib, "pour_water_panda.json", "panda-1");
    let book = SkillBook::from_kb(&kb);
    assert_eq!(
        book.select("serve", &["water".to_owned()])
            .expect("as set up"),
        Selected::Plan(oxigraph::model::NamedNode::new_unchecked(
            "http://example.org/fleet/plans/pour-water"
        ))
    );
    let err = run(
        &mut kb,
        &mut sim,
        &lib,
        Order::words("pour", Some("drink"), None),
    )
    .expect_err("refused");
    assert!(err.to_string().contains("shared plan"), "{err}");

    let mut run = PlanRun::new(
        plan(&kb, "pour-water.ttl"),
        &BTreeMap::new(),
        "panda-1",
        "tom",
        Attribution::Balanced,
    )
    .expect("as set up");
    let who: Vec<Performer> = run
        .order
        .iter()
        .map(|&i| run.performers[i].clone())
        .collect();
    assert_eq!(
        who,
        [
            Performer::Person("tom".into()),
            Performer::Robot,
            Performer::Person("tom".into())
        ]
    );
    assert!(matches!(
        run.advance(&mut kb, &mut sim, &lib, &options())
            .expect("as set up"),
        PlanStatus::WaitingFor { step: 1, .. }
    ));
    person_puts(&mut sim, "glass", "spot");
    run.done_by("tom").expect("as set up");
    let status = run
        .advance(&mut kb, &mut sim, &lib, &options())
        .expect("as set up");
    assert!(
        matches!(status, PlanStatus::WaitingFor { step: 3, .. }),
        "{status:?}"
    );
    let serve = &run.reports[0];
    assert!(serve.success, "{}", serve.said);
    let steps: Vec<&str> = serve
        .steps
        .iter()
        .filter(|s| s.ok)
        .map(|s| s.action.as_str())
        .collect();
    assert_eq!(steps, ["grasp", "orient"]);
    run.done_by("tom").expect("as set up");
    assert_eq!(
        run.advance(&mut kb, &mut sim, &lib, &options())
            .expect("as set up"),
        PlanStatus::Finished
    );
}

#[test]
fn cranfield_alternates_eight_steps_and_the_robot_places_its_four_parts() {
    let (_d, mut kb) = kb();
    let lib = platforms();
    let mut sim = sim_in(&lib, "cranfield_panda.json", "panda-1");
    let mut run = PlanRun::new(
        plan(&kb, "cranfield.ttl"),
        &BTreeMap::new(),
        "panda-1",
        "ann",
        Attribution::Balanced,
    )
    .expect("as set up");
    let robot_steps: Vec<i64> = run
        .order
        .iter()
        .filter(|&&i| run.performers[i] == Performer::Robot)
        .map(|&i| run.plan.steps[i].order)
        .collect();
    assert_eq!(robot_steps, [2, 4, 6, 8]);
    let person_parts = [
        (1, "backplate", "base-spot"),
        (3, "small-peg-2", "slot-2"),
        (5, "separator", "slot-4"),
        (7, "square-peg-2", "slot-6"),
    ];
    for (step, part, slot) in person_parts {
        match run
            .advance(&mut kb, &mut sim, &lib, &options())
            .expect("as set up")
        {
            PlanStatus::WaitingFor {
                step: s, person, ..
            } => {
                assert_eq!((s, person.as_str()), (step, "ann"));
            }
            other => panic!("step {step}: {other:?}"),
        }
        person_puts(&mut sim, part, slot);
        run.done_by("ann").expect("as set up");
    }
    assert_eq!(
        run.advance(&mut kb, &mut sim, &lib, &options())
            .expect("as set up"),
        PlanStatus::Finished
    );
    for (part, slot) in [
        ("small-peg-1", "slot-1"),
        ("big-peg", "slot-3"),
        ("square-peg-1", "slot-5"),
        ("top-plate", "slot-7"),
    ] {
        assert!(
            holds(&mut kb, &sim, part, "kb:isOn", slot),
            "{part} on {slot}"
        );
    }
}

#[test]
fn a_plan_whose_steps_depend_in_a_circle_is_refused() {
    let (_d, kb) = kb();
    let mut p = plan(&kb, "uncover-the-toy.ttl");
    let last = p
        .steps
        .iter()
        .find(|s| s.order == 3)
        .expect("as set up")
        .iri
        .clone();
    p.steps
        .iter_mut()
        .find(|s| s.order == 1)
        .expect("as set up")
        .depends_on
        .push(last);
    let err = PlanRun::new(
        p,
        &BTreeMap::new(),
        "panda-1",
        "larry",
        Attribution::Autonomous,
    )
    .expect_err("refused");
    assert!(err.to_string().contains("cycle"), "{err}");
}
