//! 32 simulated robots pushing 50 changes each, mostly from stale bases and
//! onto shared items: afterwards every acknowledged change is on main (or in
//! a conflict record), main validates, and the repository is fsck-clean.

mod common;

use common::*;
use fleetkb_core::ids::ItemKind;
use std::collections::BTreeMap;

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn thirty_two_robots_fifty_pushes_each_lose_nothing() {
    const ROBOTS: usize = 32;
    const PUSHES: usize = 50;
    let t = TestHub::new(ROBOTS);
    let fleet = t.fleet();
    let root = fleet.head().expect("root");
    let mut tasks = Vec::new();
    for r in 1..=ROBOTS {
        let fleet = fleet.clone();
        let caller = t.caller(&format!("r{r}"));
        tasks.push(tokio::spawn(async move {
            let mut prev = root;
            let mut acked = Vec::new();
            for n in 0..PUSHES {
                // Deterministic overlap: shared items picked by a mix of r and n.
                let shared = format!("experiences/shared-{}", (r * 7 + n * 3) % 10);
                let own = format!("experiences/own-r{r}");
                let subject = format!("r{r}-n{n}");
                // Each push states the item's root too (a no-op where the
                // base has it), so it is valid whatever base it starts from.
                let changes = [
                    create(&shared, &shared),
                    vec![add(&shared, &subject, "x")],
                    create(&own, &own),
                    vec![add(&own, &subject, "y")],
                ]
                .concat();
                let out = fleet
                    .push(&caller, format!("urn:r{r}:{n}"), prev, changes)
                    .await
                    .expect("every push is accepted");
                // Robots re-base only every few pushes, so most pushes merge.
                if n % 5 == 0 {
                    prev = fleet.known_commit(&out.head).expect("head known");
                }
                acked.push((shared, own, subject, out));
            }
            acked
        }));
    }
    let mut all = Vec::new();
    for task in tasks {
        all.extend(task.await.expect("robot task"));
    }
    assert_eq!(all.len(), ROBOTS * PUSHES);
    let mut items: BTreeMap<String, String> = BTreeMap::new();
    for path in fleet.items(None) {
        items.insert(path.to_string(), item_text(&fleet, &path.to_string()));
    }
    let conflicts = fleet.conflicts(None);
    for (shared, own, subject, out) in &all {
        assert!(
            fleet.known_commit(&out.commit).is_ok(),
            "robot commit {} unreachable",
            out.commit
        );
        for path in [shared, own] {
            let needle = format!("<http://example.org/{subject}>");
            let on_main = items
                .get(path.as_str())
                .is_some_and(|text| text.contains(&needle));
            let in_conflict = conflicts.iter().any(|c| {
                format!("{}/{}", c.kind, c.item) == *path && c.commits.theirs == out.commit
            });
            assert!(on_main || in_conflict, "{subject} of {path} is lost");
        }
    }
    for kind in ItemKind::ALL {
        for i in fleet.items(Some(kind)) {
            let (_, bytes) = fleet.item(&i, None).expect("item");
            let g = fleetkb_core::canonical::CanonicalGraph::parse(
                &bytes,
                fleetkb_core::rdf_input::RdfSyntax::NTriples,
                "urn:x:",
            )
            .expect("canonical");
            assert!(
                fleetkb_core::validate::validate_item(kind, &g).is_empty(),
                "{i} invalid"
            );
        }
    }
    // Folds run on a thread of their own; fsck looks at a quiet
    // repository (the writers stopped, each after waiting for its fold).
    t.hub.shutdown();
    let out = git(fleet.path(), &["fsck", "--strict"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Robot refs point at each robot's last pushed commit.
    let ix = fleet.index();
    for r in 1..=ROBOTS {
        let last = all
            .iter()
            .rev()
            .find(|(_, own, _, _)| own == &format!("experiences/own-r{r}"))
            .expect("pushed");
        assert_eq!(
            ix.robots.get(&format!("r{r}")).map(|c| c.to_string()),
            Some(last.3.commit.clone())
        );
    }
    drop(ix);
    let head = t.head();
    let t = t.restart();
    assert_eq!(t.head(), head);
    let fleet = t.fleet();
    for (path, text) in &items {
        assert_eq!(
            &item_text(&fleet, path),
            text,
            "{path} differs after restart"
        );
    }
    assert_eq!(fleet.index().patches.len(), ROBOTS * PUSHES);
}
