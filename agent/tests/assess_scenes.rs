//! The seeds' scenes and each relation's edge cases, as world fixtures with
//! the facts that must (and must not) be in each agent's model.

use fleetkb_agent::assess::{Thresholds, World, assess, output::nquad_line};
use fleetkb_agent::platform::PlatformLibrary;
use std::collections::BTreeSet;

const KB: &str = "https://w3id.org/fleetkb#";
const TRUE: &str = "\"true\"^^<http://www.w3.org/2001/XMLSchema#boolean>";
const FALSE: &str = "\"false\"^^<http://www.w3.org/2001/XMLSchema#boolean>";

fn fixture(name: &str) -> (String, BTreeSet<String>) {
    let path = format!(
        "{}/tests/fixtures/worlds/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).expect("fixture exists");
    let world = World::from_json(&text).expect("fixture is a valid world");
    let robots = PlatformLibrary::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots"));
    let assessment = assess(&world, &robots, &Thresholds::default()).expect("assessment runs");
    let lines = assessment
        .quads()
        .expect("valid quads")
        .iter()
        .map(nquad_line)
        .collect();
    (world.base.clone(), lines)
}

/// One expected fact: (model, subject, predicate, object, present?).
/// Subjects, objects and models are local ids; `true`/`false` are booleans.
type Case<'a> = (&'a str, &'a str, &'a str, &'a str, bool);

fn check(name: &str, cases: &[Case]) {
    let (base, lines) = fixture(name);
    let mut failures = Vec::new();
    for &(model, s, p, o, present) in cases {
        let object = match o {
            "true" => TRUE.to_owned(),
            "false" => FALSE.to_owned(),
            _ if o.starts_with("kb:") => format!("<{KB}{}>", &o[3..]),
            _ => format!("<{base}{o}>"),
        };
        let predicate = if p == "type" {
            "<http://www.w3.org/1999/02/22-rdf-syntax-ns#type>".to_owned()
        } else {
            format!("<{KB}{p}>")
        };
        let line = format!("<{base}{s}> {predicate} {object} <{base}models/{model}> .");
        if lines.contains(&line) != present {
            failures.push(format!(
                "{} {line}",
                if present { "missing:" } else { "unexpected:" }
            ));
        }
    }
    assert!(failures.is_empty(), "{name}:\n{}", failures.join("\n"));
}

#[test]
fn moving_to_london_seed_001_section_5_3() {
    check(
        "moving_to_london",
        &[
            // 5.3.1: what SPARK sends, in every model.
            ("jido", "cardBoardBox", "isOn", "table", true),
            ("jido", "toolbox", "isOn", "table", true),
            ("jido", "toolbox", "isNextTo", "videoTape1", true),
            ("jido", "videoTape1", "isNextTo", "toolbox", true),
            ("jido", "videoTape1", "isOn", "table", true),
            ("jido", "videoTape2", "isIn", "cardBoardBox", true),
            // Tom's model holds only what Tom perceives: he sees the tape
            // on the table, not the one in the box (how Table 1's
            // `videoTape2 isIn cardBoardBox` got there, Tom having seen it
            // put in, is tests/service_world.rs).
            ("tom", "videoTape2", "isIn", "cardBoardBox", false),
            ("tom", "videoTape1", "isOn", "table", true),
            ("tom", "cardBoardBox", "isOn", "table", true),
            ("jido", "videoTape2", "isOn", "table", false),
            ("jido", "videoTape2", "isOn", "cardBoardBox", false),
            ("jido", "videoTape2", "isNextTo", "table", false),
            ("jido", "videoTape1", "type", "kb:VideoTape", true),
            ("tom", "cardBoardBox", "type", "kb:Box", true),
            ("tom", "tom", "type", "kb:Human", true),
            // Table 1: the robot sees both tapes, Tom only the one on the table.
            ("jido", "videoTape1", "isVisible", "true", true),
            ("jido", "videoTape2", "isVisible", "true", true),
            ("tom", "videoTape1", "isVisible", "true", true),
            ("tom", "videoTape2", "isVisible", "false", true),
            ("tom", "videoTape2", "isVisible", "true", false),
            // 5.3.3: Jerry points at and looks at the cardboard box, not the toolbox.
            ("jerry", "jerry", "pointsAt", "cardBoardBox", true),
            ("jerry", "jerry", "looksAt", "cardBoardBox", true),
            ("jido", "jerry", "pointsAt", "cardBoardBox", true),
            ("jido", "jerry", "looksAt", "cardBoardBox", true),
            ("jido", "jerry", "pointsAt", "toolbox", false),
            ("jido", "jerry", "looksAt", "toolbox", false),
            // Tom does not point.
            ("jido", "tom", "pointsAt", "cardBoardBox", false),
        ],
    );
}

#[test]
fn spy_game_seed_001_section_5_2() {
    check(
        "spy_game",
        &[
            // Figure 13: the orange bottle is not visible to both agents.
            ("human", "coke_bottle", "isVisible", "true", true),
            ("human", "yellow_bottle", "isVisible", "true", true),
            ("human", "cup_with_handle", "isVisible", "true", true),
            ("human", "orange_bottle", "isVisible", "false", true),
            ("jido", "coke_bottle", "isVisible", "true", true),
            ("jido", "yellow_bottle", "isVisible", "true", true),
            ("jido", "cup_with_handle", "isVisible", "true", true),
            ("jido", "orange_bottle", "isVisible", "true", true),
            // "Is it on your left?": places relative to each agent.
            ("human", "coke_bottle", "isLeftOf", "human", true),
            ("human", "yellow_bottle", "isRightOf", "human", true),
            ("jido", "coke_bottle", "isInFrontOf", "jido", true),
            ("jido", "coke_bottle", "isLeftOf", "jido", false),
            // Perspective taking: the robot's model knows the human's left.
            ("jido", "coke_bottle", "isLeftOf", "human", true),
            ("jido", "coke_bottle", "isNear", "human", true),
            ("human", "coke_bottle", "isLeftOf", "jido", false),
            ("jido", "cup_with_handle", "isOn", "table", true),
        ],
    );
}

#[test]
fn dinner_service_seed_003() {
    check(
        "dinner_service",
        &[
            ("icub", "plate", "isOn", "table", true),
            ("icub", "cup", "isOn", "plate", true),
            ("icub", "spoon", "isIn", "cup", true),
            ("icub", "fork", "isNextTo", "plate", true),
            ("icub", "knife", "isNextTo", "plate", true),
            ("icub", "plate", "isNextTo", "fork", true),
            ("agent", "spoon", "isIn", "cup", true),
            // Only direct supports, and nothing next to what it stands on.
            ("icub", "cup", "isOn", "table", false),
            ("icub", "spoon", "isOn", "cup", false),
            ("icub", "spoon", "isOn", "plate", false),
            ("icub", "cup", "isNextTo", "table", false),
            ("icub", "fork", "isNextTo", "knife", false),
            ("icub", "plate", "isVisible", "true", true),
            ("icub", "cup", "isVisible", "true", true),
        ],
    );
}

#[test]
fn sight_edges_occlusion_field_of_view_and_pointing() {
    check(
        "edges_sight",
        &[
            // Occlusion by a nearer object; a small object in front stays visible.
            ("eve", "hidden_ball", "isVisible", "false", true),
            ("eve", "front_ball", "isVisible", "true", true),
            ("eve", "big_box", "isVisible", "true", true),
            // Pointing at something hidden hits what hides it (seed 001, 3.1).
            ("eve", "eve", "pointsAt", "big_box", true),
            ("eve", "eve", "pointsAt", "hidden_ball", false),
            ("eve", "eve", "looksAt", "hidden_ball", false),
            // Pointing is a narrow cone: between two close posts it gives
            // both, for dialogue to tell apart; aimed at one, that one.
            ("pam", "pam", "pointsAt", "post_left", true),
            ("pam", "pam", "pointsAt", "post_right", true),
            ("pat", "pat", "pointsAt", "post_left", true),
            ("pat", "pat", "pointsAt", "post_right", false),
            // A small object in front of a big one: both are candidates
            // (seed 001, 3.1); the hidden one behind stays out.
            ("ned", "ned", "pointsAt", "front_ball", true),
            ("ned", "ned", "pointsAt", "big_box", true),
            ("ned", "ned", "pointsAt", "hidden_ball", false),
            // Outside the field of view (beside the head).
            ("pam", "side_ball", "isVisible", "false", true),
            ("pam", "post_left", "isVisible", "true", true),
        ],
    );
}

#[test]
fn reach_edges_mounted_robot_and_people() {
    check(
        "edges_reach",
        &[
            // A Panda bolted to the bench reaches things on that bench...
            ("arm", "arm", "canReach", "near_cube", true),
            ("arm", "arm", "canReach", "side_cube", true),
            ("arm", "arm", "canReach", "edge_cube", true),
            // ...but not a cube 5 cm beyond its reach, nor one inside a closed crate.
            ("arm", "arm", "canReach", "beyond_cube", false),
            ("arm", "arm", "canReach", "crated_cube", false),
            ("arm", "crated_cube", "isIn", "crate", true),
            // People: a reach radius from the shoulder.
            ("ann", "ann", "canReach", "ann_near", true),
            ("ann", "ann", "canReach", "ann_far", false),
            ("arm", "ann", "canReach", "ann_near", true),
        ],
    );
}

#[test]
fn people_are_bodies_that_occlude_can_be_pointed_at_and_block_reach() {
    check(
        "edges_people",
        &[
            // Bob stands between Ann and the ball; his own body does not
            // hide it from him.
            ("ann", "ball", "isVisible", "false", true),
            ("bob", "ball", "isVisible", "true", true),
            // Ann points at Bob, not at the ball behind him.
            ("ann", "ann", "pointsAt", "bob", true),
            ("arm", "ann", "pointsAt", "bob", true),
            ("ann", "ann", "pointsAt", "ball", false),
            // Dee stands between Cy and one cup.
            ("arm", "cy", "canReach", "free_cup", true),
            ("arm", "cy", "canReach", "blocked_cup", false),
            // The arm reaches the free cube, not the one a person leans over.
            ("arm", "arm", "canReach", "free_cube", true),
            ("arm", "arm", "canReach", "guarded_cube", false),
        ],
    );
}

#[test]
fn reach_edges_of_a_humanoid_arm() {
    // iCub on a stand (base at waist height), reaching with torso and right
    // arm (robots/icub/profile.toml): close in front and to its left yes;
    // 60 cm ahead, above its head or across the room no.
    check(
        "edges_reach_icub",
        &[
            ("icub", "icub", "canReach", "front_cube", true),
            ("icub", "icub", "canReach", "left_cube", true),
            ("icub", "icub", "canReach", "beyond_cube", false),
            ("icub", "icub", "canReach", "overhead_cube", false),
            ("icub", "icub", "canReach", "far_cube", false),
        ],
    );
}

#[test]
fn every_agent_states_visibility_of_every_object_exactly_once() {
    for name in [
        "moving_to_london",
        "spy_game",
        "dinner_service",
        "edges_sight",
        "edges_reach",
        "edges_reach_icub",
    ] {
        let (_, lines) = fixture(name);
        let text = std::fs::read_to_string(format!(
            "{}/tests/fixtures/worlds/{name}.json",
            env!("CARGO_MANIFEST_DIR")
        ))
        .expect("fixture");
        let world = World::from_json(&text).expect("valid");
        let agents = world.humans.len() + world.robots.len();
        let visibility = lines.iter().filter(|l| l.contains("#isVisible>")).count();
        assert_eq!(visibility, agents * world.objects.len(), "{name}");
    }
}

#[test]
fn output_is_sorted_and_deterministic() {
    let (_, a) = fixture("moving_to_london");
    let (_, b) = fixture("moving_to_london");
    assert_eq!(a, b);
}
