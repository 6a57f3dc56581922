//! Execution on the real bundled platforms (SPEC section 11): requests to
//! skills, the simulated executor's geometric grasps, experiences recorded
//! and reused by a robot of another body.

mod exec_support;

use exec_support::{iri, kb_with, platforms, run, sim_in, stage, world};
use fleetkb_agent::assess::World;
use fleetkb_agent::exec::{self, Executor, GraspType, Order, SimExecutor};
use fleetkb_agent::kb::Kb;
use fleetkb_core::ids::{ItemKind, ItemRef};

/// A robot's KB with the fleet's take and put staged.
fn kb(robot: &str) -> (tempfile::TempDir, Kb) {
    kb_with(
        robot,
        &[
            (ItemKind::Actions, "take", "take.ttl"),
            (ItemKind::Actions, "put", "put.ttl"),
        ],
    )
}

/// The error a `(verb, object)` request is refused with.
fn refusal(
    kb: &mut Kb,
    sim: &mut SimExecutor,
    lib: &fleetkb_agent::platform::PlatformLibrary,
    verb: &str,
    object: &str,
) -> exec::ExecError {
    run(kb, sim, lib, Order::words(verb, Some(object), None)).expect_err("refused")
}

/// The experience items a report names.
fn refs(report: &exec::DoReport) -> Vec<ItemRef> {
    exec::staged_refs(report)
}

#[test]
fn a_side_grasp_into_a_drawer_fails_on_its_wall_and_a_top_grasp_takes_the_can() {
    let (_d, mut kb) = kb("panda-1");
    let lib = platforms();
    let mut sim = sim_in(&lib, "can_in_drawer_panda.json", "panda-1");
    let report = run(
        &mut kb,
        &mut sim,
        &lib,
        Order::words("pick", Some("can-1"), None),
    )
    .expect("as set up");
    side_stopped_by_then_top(&report, "drawer-1");
    assert_eq!(sim.holding(), Some("can-1"));
}

/// tiago-1 takes can-7 from a drawer alone; its KB and what it did.
fn tiago_learns(
    lib: &fleetkb_agent::platform::PlatformLibrary,
) -> (tempfile::TempDir, Kb, exec::DoReport) {
    let (dir, mut tiago) = kb("tiago-1");
    let mut sim = sim_in(lib, "can_in_drawer_tiago.json", "tiago-1");
    let learned = run(
        &mut tiago,
        &mut sim,
        lib,
        Order::words("pick", Some("can-7"), None),
    )
    .expect("as set up");
    assert!(learned.success);
    (dir, tiago, learned)
}

/// What a sync would bring: `from`'s experiences of `report`, unchanged.
fn pull(from: &Kb, report: &exec::DoReport, to: &mut Kb) {
    for item in refs(report) {
        let graph = from.item(&item).expect("as set up").clone();
        to.stage_put(item.kind, &item.id, graph).expect("as set up");
    }
}

/// The side grasp failed on `wall`'s wall, then the top grasp took it.
fn side_stopped_by_then_top(report: &exec::DoReport, wall: &str) {
    assert!(report.success, "{}", report.said);
    let grasps: Vec<(Option<GraspType>, bool)> =
        report.steps.iter().map(|s| (s.grasp, s.ok)).collect();
    assert_eq!(
        grasps,
        [(Some(GraspType::Side), false), (Some(GraspType::Top), true)]
    );
    assert!(
        report.steps[0].said.contains(wall),
        "{}",
        report.steps[0].said
    );
}

#[test]
fn put_moves_the_can_into_the_gripper_then_onto_the_tray_and_assessment_sees_it() {
    let (_d, mut kb) = kb("tiago-1");
    let lib = platforms();
    let mut sim = sim_in(&lib, "can_in_drawer_tiago.json", "tiago-1");
    let me = kb.me();
    exec::perceive(&mut kb, sim.world(), &lib).expect("as set up");
    let w = sim.world().clone();
    assert!(
        kb.exists(
            &me,
            &[&format!(
                "{} kb:isIn {}",
                iri(&w, "can-7"),
                iri(&w, "drawer-2")
            )]
        )
        .expect("as set up")
    );

    // Grasp alone first: the can is held and out of the drawer.
    let take = run(
        &mut kb,
        &mut sim,
        &lib,
        Order::words("take", Some("can-7"), None),
    )
    .expect("as set up");
    assert!(take.success, "{}", take.said);
    assert_eq!(sim.holding(), Some("can-7"));
    let held = format!("{} kb:isHolding {}", iri(&w, "tiago-1"), iri(&w, "can-7"));
    assert!(kb.exists(&me, &[&held]).expect("as set up"));
    assert!(
        !kb.exists(
            &me,
            &[&format!(
                "{} kb:isIn {}",
                iri(&w, "can-7"),
                iri(&w, "drawer-2")
            )]
        )
        .expect("as set up")
    );

    // Then the rest of put: the grasp step finds its hand full, so a plain
    // release onto the tray is what remains to be done.
    let order = Order::typed(
        oxigraph::model::NamedNode::new_unchecked("https://w3id.org/fleetkb#release"),
        &[(
            oxigraph::model::NamedNode::new_unchecked("https://w3id.org/fleetkb#location"),
            oxigraph::model::NamedNode::new_unchecked(w.iri("tray-2")),
        )],
    );
    let put = run(&mut kb, &mut sim, &lib, order.clone()).expect("as set up");
    assert!(put.success, "{}", put.said);
    assert_eq!(put.steps[0].said, "I put the can-7 on the tray-2.");
    assert_eq!(sim.holding(), None);
    assert!(
        kb.exists(
            &me,
            &[&format!(
                "{} kb:isOn {}",
                iri(&w, "can-7"),
                iri(&w, "tray-2")
            )]
        )
        .expect("as set up")
    );
    assert!(!kb.exists(&me, &[&held]).expect("as set up"));
}

#[test]
fn a_composite_put_expands_to_grasp_then_release_on_the_platform() {
    let (_d, mut kb) = kb("tiago-1");
    let lib = platforms();
    let mut sim = sim_in(&lib, "can_in_drawer_tiago.json", "tiago-1");
    let report = run(
        &mut kb,
        &mut sim,
        &lib,
        Order::words("place", Some("can"), Some("tray")),
    )
    .expect("as set up");
    assert!(report.success, "{}", report.said);
    let actions: Vec<&str> = report
        .steps
        .iter()
        .filter(|s| s.ok)
        .map(|s| s.action.as_str())
        .collect();
    assert_eq!(actions, ["grasp", "release"]);
    assert_eq!(report.said, "I did put.");
}

#[test]
fn a_step_that_cannot_run_is_explained_in_words() {
    let (_d, mut kb) = kb("panda-1");
    let lib = platforms();
    let mut sim = sim_in(&lib, "can_in_drawer_panda.json", "panda-1");
    let cases = [
        (
            Order::words("release", None, Some("tray-1")),
            "I cannot put anything on the tray-1 because I am not holding anything.",
        ),
        (
            Order::words("grasp", Some("toy"), None),
            "I cannot grasp the toy because I do not know where it is.",
        ),
        (
            Order::words("put", Some("can-1"), Some("shelf")),
            "I cannot put the can-1 on the shelf because I do not know where it is.",
        ),
    ];
    for (order, said) in cases {
        let report = run(&mut kb, &mut sim, &lib, order.clone()).expect("as set up");
        assert!(!report.success);
        assert_eq!(report.said, said);
    }
    let err = refusal(&mut kb, &mut sim, &lib, "juggle", "can-1");
    assert_eq!(err.to_string(), "I do not know how to juggle");
}

#[test]
fn a_robot_of_another_body_reuses_the_grasp_that_worked_for_the_fleet() {
    // tiago-1 learns alone: the side grasp fails, the top grasp works.
    let lib = platforms();
    let (_a, tiago, learned) = tiago_learns(&lib);
    assert_eq!(learned.experiences.len(), 2, "{:?}", learned.experiences);
    let stored: Vec<exec::Stored> = refs(&learned)
        .iter()
        .map(|item| {
            exec::Stored::from_graph(tiago.item(item).expect("as set up")).expect("as set up")
        })
        .collect();
    assert_eq!(
        stored
            .iter()
            .map(|s| (s.grasp, s.outcome))
            .collect::<Vec<_>>(),
        [
            (Some(GraspType::Side), fleetkb_core::items::Outcome::Failure),
            (Some(GraspType::Top), fleetkb_core::items::Outcome::Success)
        ]
    );
    assert_eq!(stored[1].platform.as_deref(), Some("tiago"));
    assert!(stored[1].motion.is_some(), "the success keeps its motion");
    assert_eq!(stored[1].classes, [kb_iri("Can"), kb_iri("Drawer")]);

    // panda-1 gets them (as a sync would bring them) and takes another can
    // from another drawer in another room: the top grasp comes first.
    let (_b, mut panda) = kb("panda-1");
    pull(&tiago, &learned, &mut panda);
    let mut sim = sim_in(&lib, "can_in_drawer_panda.json", "panda-1");
    let reused = run(
        &mut panda,
        &mut sim,
        &lib,
        Order::words("pick", Some("can-1"), None),
    )
    .expect("as set up");
    assert!(reused.success, "{}", reused.said);
    assert_eq!(reused.retrieved.len(), 2);
    let tries: Vec<_> = reused.steps.iter().map(|s| (s.grasp, s.ok)).collect();
    assert_eq!(tries, [(Some(GraspType::Top), true)]);
    // tiago-1's motion (its hand's path relative to the can, not its
    // joints) is re-targeted to panda-1's hand and checked along its path
    // instead of being planned; the approach is checked as it always is.
    let first = &reused.steps[0];
    assert!(first.adapted, "the stored motion is adapted: {first:?}");
    assert!(first.effort.phases.adapted > 0, "{:?}", first.effort);
    assert_eq!(
        (
            first.effort.phases.ik,
            first.effort.phases.path,
            first.effort.phases.hand
        ),
        (0, 0, 3),
        "no IK sampling, no planned path; three swept hand boxes"
    );

    // Without the fleet's experience the same robot fails first.
    let (_c, mut alone) = kb("panda-1");
    let mut sim = sim_in(&lib, "can_in_drawer_panda.json", "panda-1");
    let fresh = run(
        &mut alone,
        &mut sim,
        &lib,
        Order::words("pick", Some("can-1"), None),
    )
    .expect("as set up");
    assert_eq!(fresh.steps.len(), 2);
}

fn kb_iri(local: &str) -> String {
    format!("https://w3id.org/fleetkb#{local}")
}

#[test]
fn a_world_written_back_as_json_reads_as_the_same_world() {
    for name in [
        "can_in_drawer_panda.json",
        "uncover_toy_panda.json",
        "cranfield_panda.json",
    ] {
        let w = world(name);
        let again = World::from_json(&w.to_json().to_string()).expect("reads back");
        assert_eq!(again.objects.len(), w.objects.len());
        for (a, b) in w.objects.iter().zip(&again.objects) {
            assert_eq!(
                (&a.id, &a.class, a.shape, a.open_top),
                (&b.id, &b.class, b.shape, b.open_top)
            );
            assert!((a.pose.translation.vector - b.pose.translation.vector).norm() < 1e-12);
            assert!(
                a.pose.rotation.angle_to(&b.pose.rotation) < 1e-9,
                "{name}: {}",
                a.id
            );
        }
        assert_eq!(again.robots, w.robots);
        assert_eq!(again.humans.len(), w.humans.len());
    }
}

#[test]
fn a_trigger_on_a_superclass_selects_the_skill_and_its_precondition_and_effect_are_in_the_model() {
    let (_d, mut kb) = kb("panda-1");
    stage(&mut kb, ItemKind::Actions, "fetch", "fetch.ttl");
    let lib = platforms();
    let mut sim = sim_in(&lib, "can_in_drawer_panda.json", "panda-1");
    // "bring" is no label or synonym: only the trigger (bring, Container)
    // names it, and a can is a container.
    let report = run(
        &mut kb,
        &mut sim,
        &lib,
        Order::words("bring", Some("can-1"), None),
    )
    .expect("as set up");
    assert_eq!(report.skill, "http://example.org/fleet/actions/fetch");
    let w = sim.world().clone();
    let me = kb.me();
    let reach = format!("{} kb:canReach {}", iri(&w, "panda-1"), iri(&w, "can-1"));
    assert!(report.success, "{}", report.said);
    assert!(
        kb.exists(
            &me,
            &[&format!(
                "{} kb:fetched {}",
                iri(&w, "panda-1"),
                iri(&w, "can-1")
            )]
        )
        .expect("as set up")
    );

    // Out of reach, the composite's precondition stops it before any motion.
    let mut far = world("can_in_drawer_panda.json");
    let can = far
        .objects
        .iter_mut()
        .find(|o| o.id == "can-1")
        .expect("as set up");
    can.pose.translation.vector.x = 0.75;
    let mut sim = SimExecutor::new(far, &lib, "panda-1").expect("as set up");
    let report = run(
        &mut kb,
        &mut sim,
        &lib,
        Order::words("bring", Some("can-1"), None),
    )
    .expect("as set up");
    assert_eq!(
        report.said,
        format!("I cannot reach the can-1 because {reach} does not hold.")
    );
    assert!(
        report
            .steps
            .iter()
            .all(|s| s.effort == exec::Effort::default()),
        "nothing moved"
    );
    // A tray is no container: "bring" names nothing for it.
    let err = refusal(&mut kb, &mut sim, &lib, "bring", "tray-1");
    assert_eq!(err.to_string(), "I do not know how to bring");
}

#[test]
fn an_action_nobody_taught_steps_for_is_refused_naming_it_and_the_platform() {
    let (_d, mut kb) = kb("panda-1");
    let lib = platforms();
    let mut sim = sim_in(&lib, "can_in_drawer_panda.json", "panda-1");
    let err = refusal(&mut kb, &mut sim, &lib, "give", "can-1");
    assert_eq!(
        err.to_string(),
        "I do not know how to give on a panda: nobody taught me its steps"
    );
    assert!(
        kb.staged().keys().all(|i| i.kind != ItemKind::Experiences),
        "nothing ran, nothing is recorded"
    );
}

#[test]
fn an_icub_puts_a_mug_into_a_storage_box_it_reaches_with_its_right_arm() {
    // No seed has this: another platform (revolute fingers), another
    // container, the object put into it rather than onto it.
    let (_d, mut kb) = kb("icub-1");
    let lib = platforms();
    let mut sim = sim_in(&lib, "mug_to_box_icub.json", "icub-1");
    let report = run(
        &mut kb,
        &mut sim,
        &lib,
        Order::words("put", Some("mug"), Some("box-1")),
    )
    .expect("as set up");
    assert!(report.success, "{report:#?}");
    let w = sim.world().clone();
    let me = kb.me();
    assert!(
        kb.exists(
            &me,
            &[&format!(
                "{} kb:isIn {}",
                iri(&w, "mug-1"),
                iri(&w, "box-1")
            )]
        )
        .expect("as set up")
    );
}

#[test]
fn a_cup_in_a_box_on_a_shelf_in_no_seed_is_taken_with_what_the_fleet_learned_from_a_can_in_a_drawer()
 {
    // tiago-1's experience is of a can in a drawer; panda-1 meets a cup in
    // an open box standing on a shelf, classes and placements no seed and
    // no other fixture has.
    let lib = platforms();
    let (_a, tiago, learned) = tiago_learns(&lib);

    // Alone, panda-1 tries the side grasp first and the box's wall stops it.
    let (_b, mut alone) = kb("panda-1");
    let mut sim = sim_in(&lib, "cup_in_box_on_shelf_panda.json", "panda-1");
    let fresh = run(
        &mut alone,
        &mut sim,
        &lib,
        Order::words("pick", Some("cup"), None),
    )
    .expect("as set up");
    side_stopped_by_then_top(&fresh, "box-3");

    // With the fleet's experience: retrieval ranks the can-in-drawer
    // situations for a cup in a box (similar, not the same classes), and
    // the top grasp comes first.
    let (_c, mut panda) = kb("panda-1");
    pull(&tiago, &learned, &mut panda);
    let mut sim = sim_in(&lib, "cup_in_box_on_shelf_panda.json", "panda-1");
    let reused = run(
        &mut panda,
        &mut sim,
        &lib,
        Order::words("pick", Some("cup"), None),
    )
    .expect("as set up");
    assert!(reused.success, "{}", reused.said);
    assert_eq!(reused.retrieved.len(), 2);
    assert!(
        reused
            .retrieved
            .iter()
            .all(|(_, score)| *score < 0.0 && *score > -3.0),
        "{:?}",
        reused.retrieved
    );
    let tries: Vec<_> = reused.steps.iter().map(|s| (s.grasp, s.ok)).collect();
    assert_eq!(tries, [(Some(GraspType::Top), true)]);
    assert!(reused.steps[0].adapted, "tiago-1's motion fits here too");
    assert!(
        reused.effort.collision_checks < fresh.effort.collision_checks,
        "{:?} vs {:?}",
        reused.effort,
        fresh.effort
    );
    assert_eq!(sim.holding(), Some("cup-4"));
}
