//! World JSON errors name the JSON path and the problem; robots with a bad
//! platform or joint fail with theirs.

use fleetkb_agent::assess::{AssessError, Thresholds, World, assess};
use fleetkb_agent::platform::PlatformLibrary;

fn check(json: &str, path: &str, problem: &str) {
    let err = World::from_json(json).expect_err(json);
    assert_eq!(err.path, path, "{json}: {err}");
    assert!(err.problem.contains(problem), "{json}: {err}");
}

const BOX: &str = r#""shape": {"box": [1, 1, 1]}, "pose": {"xyz": [0, 0, 0]}"#;

#[test]
fn invalid_worlds_name_the_json_path() {
    let b = r#""base": "http://example.org/w/""#;
    let cases = [
        ("{", "$", "not JSON"),
        ("[]", "$", "must be a JSON object"),
        (r#"{"objects": []}"#, "base", "missing"),
        (r#"{"base": "not an iri "}"#, "base", "not an IRI prefix"),
        (
            &format!(r#"{{{b}, "objects": {{}}}}"#),
            "objects",
            "must be an array",
        ),
        (
            &format!(
                r#"{{{b}, "objects": [{{"id": "a", {BOX}}}, {{"id": "b", "shape": {{"cone": {{}}}}, "pose": {{"xyz": [0,0,0]}}}}]}}"#
            ),
            "objects[1].shape",
            "unknown shape `cone`",
        ),
        (
            &format!(
                r#"{{{b}, "objects": [{{"id": "a", "shape": {{"box": [1, -1, 1]}}, "pose": {{"xyz": [0,0,0]}}}}]}}"#
            ),
            "objects[0].shape.box[1]",
            "must be positive",
        ),
        (
            &format!(
                r#"{{{b}, "objects": [{{"id": "a", "shape": {{"cylinder": {{"radius": 1}}}}, "pose": {{"xyz": [0,0,0]}}}}]}}"#
            ),
            "objects[0].shape.cylinder.height",
            "missing",
        ),
        (
            &format!(
                r#"{{{b}, "objects": [{{"id": "a", "shape": {{"sphere": {{"radius": 1}}}}, "pose": {{"xyz": [0,0]}}}}]}}"#
            ),
            "objects[0].pose.xyz",
            "3 numbers",
        ),
        (
            &format!(r#"{{{b}, "objects": [{{"id": "a", {BOX}}}, {{"id": "a", {BOX}}}]}}"#),
            "objects[1].id",
            "used by another entity",
        ),
        (
            &format!(r#"{{{b}, "objects": [{{"id": "a b", {BOX}}}]}}"#),
            "objects[0].id",
            "cannot be the end of an IRI",
        ),
        (
            &format!(r#"{{{b}, "objects": [{{"id": "a", "class": "not a class", {BOX}}}]}}"#),
            "objects[0].class",
            "class local name",
        ),
        (
            &format!(r#"{{{b}, "humans": [{{"id": "h"}}]}}"#),
            "humans[0].head",
            "missing",
        ),
        (
            &format!(
                r#"{{{b}, "humans": [{{"id": "h", "head": {{"xyz": [0,0,1]}}, "pointing": true}}]}}"#
            ),
            "humans[0].pointing",
            "needs a `hand`",
        ),
        (
            &format!(
                r#"{{{b}, "humans": [{{"id": "h", "head": {{"xyz": [0,0,1]}}, "fov_deg": 400}}]}}"#
            ),
            "humans[0].fov_deg",
            "more than a full turn",
        ),
        (
            &format!(
                r#"{{{b}, "robots": [{{"id": "r", "platform": "panda", "base": {{"xyz": [0,0,0]}}, "joints": {{"j": "x"}}}}]}}"#
            ),
            "robots[0].joints.j",
            "finite number",
        ),
    ];
    for (json, path, problem) in cases {
        check(json, path, problem);
    }
}

#[test]
fn unknown_platforms_and_joints_name_the_robot() {
    let robots = PlatformLibrary::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots"));
    let cases = [
        (
            r#"{"base": "http://example.org/w/", "robots": [{"id": "r", "platform": "nao", "base": {"xyz": [0,0,0]}}]}"#,
            "robots[0].platform",
            "nao",
        ),
        (
            r#"{"base": "http://example.org/w/", "robots": [{"id": "r", "platform": "panda", "base": {"xyz": [0,0,0]}, "joints": {"elbow": 1}}]}"#,
            "robots[0].joints.elbow",
            "no joint named `elbow`",
        ),
    ];
    for (json, path, text) in cases {
        let world = World::from_json(json).expect("valid JSON world");
        let err = assess(&world, &robots, &Thresholds::default()).expect_err(json);
        let message = err.to_string();
        assert!(matches!(
            err,
            AssessError::Platform { .. } | AssessError::UnknownJoint { .. }
        ));
        assert!(
            message.starts_with(path) && message.contains(text),
            "{message}"
        );
    }
}
