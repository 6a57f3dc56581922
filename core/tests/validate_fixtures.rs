//! Data-driven validation tests: every fixture under
//! `tests/fixtures/valid/<kind>/` must conform, every fixture under
//! `tests/fixtures/invalid/<kind>/` must be refused with a message holding
//! its `# expect: <fragment>` first line (and, when a `# component: <name>`
//! line follows, a violation of that component).

use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{GraphBase, ItemKind};
use fleetkb_core::rdf_input::RdfSyntax;
use fleetkb_core::validate::{Violation, validate_item};
use std::path::{Path, PathBuf};

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures");
const KINDS: [ItemKind; 4] = [
    ItemKind::Actions,
    ItemKind::Objects,
    ItemKind::Plans,
    ItemKind::Experiences,
];

fn genid() -> String {
    GraphBase::new("https://kb.example.org/demo/")
        .expect("valid base")
        .genid_prefix()
}

fn fixtures(class: &str, kind: ItemKind) -> Vec<PathBuf> {
    let dir = Path::new(FIXTURES).join(class).join(kind.as_str());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("fixture folder {}: {e}", dir.display()))
        .map(|e| e.expect("readable folder entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "ttl"))
        .collect();
    files.sort();
    files
}

fn load(path: &Path) -> (String, CanonicalGraph) {
    let text = std::fs::read_to_string(path).expect("readable fixture");
    let graph = CanonicalGraph::parse(text.as_bytes(), RdfSyntax::Turtle, &genid())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (text, graph)
}

fn directive<'t>(text: &'t str, name: &str) -> Option<&'t str> {
    text.lines()
        .take_while(|l| l.starts_with('#'))
        .find_map(|l| l.strip_prefix(&format!("# {name}:")))
        .map(str::trim)
}

fn show(violations: &[Violation]) -> String {
    violations
        .iter()
        .map(|v| format!("  [{}] {}", v.component, v.message))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The one check of this boundary: a fixture and what must come of it.
fn check(kind: ItemKind, path: &Path, expected: Option<(&str, Option<&str>)>) {
    let (_, graph) = load(path);
    let violations = validate_item(kind, &graph);
    match expected {
        None => assert!(
            violations.is_empty(),
            "{} should conform but has:\n{}",
            path.display(),
            show(&violations)
        ),
        Some((fragment, component)) => {
            assert!(
                violations.iter().any(|v| v.message.contains(fragment)),
                "{}: no violation says {fragment:?}; got:\n{}",
                path.display(),
                show(&violations)
            );
            if let Some(c) = component {
                assert!(
                    violations.iter().any(|v| v.component == c),
                    "{}: no {c} violation; got:\n{}",
                    path.display(),
                    show(&violations)
                );
            }
        }
    }
}

#[test]
fn valid_fixtures_conform() {
    for kind in KINDS {
        let files = fixtures("valid", kind);
        assert!(
            files.len() >= 3,
            "{kind}: only {} valid fixtures",
            files.len()
        );
        for path in files {
            check(kind, &path, None);
        }
    }
}

#[test]
fn invalid_fixtures_are_refused_with_their_expected_message() {
    for kind in KINDS {
        let files = fixtures("invalid", kind);
        assert!(
            files.len() >= 6,
            "{kind}: only {} invalid fixtures",
            files.len()
        );
        for path in files {
            let (text, _) = load(&path);
            let fragment = directive(&text, "expect")
                .unwrap_or_else(|| panic!("{} has no '# expect:' line", path.display()));
            check(kind, &path, Some((fragment, directive(&text, "component"))));
        }
    }
}

#[test]
fn violations_name_focus_path_and_component() {
    let path = Path::new(FIXTURES).join("invalid/plans/missing-order.ttl");
    let (_, graph) = load(&path);
    let violations = validate_item(ItemKind::Plans, &graph);
    assert_eq!(
        violations,
        [Violation {
            focus: "<https://kb.example.org/demo/plan#s2>".to_owned(),
            path: Some("<https://w3id.org/fleetkb#order>".to_owned()),
            component: "minCount",
            message: "plan step <https://kb.example.org/demo/plan#s2> has no kb:order; every step needs exactly one integer order".to_owned(),
        }]
    );
}

#[test]
fn a_fixture_valid_for_one_kind_is_refused_as_another() {
    let path = Path::new(FIXTURES).join("valid/actions/put.ttl");
    let (_, graph) = load(&path);
    let violations = validate_item(ItemKind::Plans, &graph);
    assert!(
        violations.iter().any(|v| v.component == "root"),
        "{}",
        show(&violations)
    );
}

#[test]
fn ontology_items_are_not_validated_against_shapes() {
    for (_, graph) in fleetkb_core::ontology::Ontology::bundled().items() {
        assert!(validate_item(ItemKind::Ontology, &graph).is_empty());
    }
    assert!(validate_item(ItemKind::Ontology, &CanonicalGraph::empty()).is_empty());
}
