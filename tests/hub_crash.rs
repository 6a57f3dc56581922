//! Kills the real hub with SIGKILL at pseudo-random moments during a stream
//! of writes, restarts it, and checks that every acknowledged write is there
//! and that `git fsck` passes.

mod hub_support;

use hub_support::*;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// A valid `experiences` item (schemas/experiences.ttl) in canonical
/// N-Triples, as the hub stores it: sorted lines, newline at the end.
fn experience(id: &str) -> String {
    let s = format!("<http://example.org/{id}>");
    let kb = "https://w3id.org/fleetkb#";
    let mut lines = [
        format!("{s} <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <{kb}Situation> ."),
        format!("{s} <{kb}skill> <{kb}grasp> ."),
        format!("{s} <{kb}performedBy> <http://example.org/robot> ."),
        format!("{s} <{kb}participant> <http://example.org/cup> ."),
        format!("{s} <{kb}outcome> <{kb}Success> ."),
        format!(
            "{s} <http://www.w3.org/ns/prov#generatedAtTime> \"2023-11-14T22:13:20Z\"^^<http://www.w3.org/2001/XMLSchema#dateTime> ."
        ),
    ];
    lines.sort();
    lines.iter().map(|l| format!("{l}\n")).collect()
}

/// A small deterministic generator for the kill delays.
fn next(seed: &mut u64) -> u64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    *seed >> 33
}

#[test]
fn sigkill_during_writes_loses_no_acknowledged_write() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (data, fleets) = (dir.path().join("data"), dir.path().join("fleets"));
    write_fleet(&fleets, 4);
    let mut seed = 42;
    let acked: Arc<Mutex<Vec<(String, String)>>> = Arc::default();
    for round in 0..4 {
        let hub = start_hub(&data, &fleets);
        let mut writers = Vec::new();
        for r in 1..=4 {
            let addr = hub.addr.clone();
            let acked = Arc::clone(&acked);
            writers.push(std::thread::spawn(move || {
                for n in 0.. {
                    let id = format!("e-{round}-{r}-{n}");
                    let body = experience(&id);
                    let token = format!("tok-r{r}");
                    match request(
                        &addr,
                        "PUT",
                        &format!("/fleets/lab/items/experiences/{id}"),
                        Some(&token),
                        &[("Content-Type", "application/n-triples")],
                        body.as_bytes(),
                    ) {
                        Ok(a) if a.status == 201 => acked.lock().expect("lock").push((id, body)),
                        Ok(a) => panic!("unexpected answer {a:?}"),
                        Err(_) => return,
                    }
                }
            }));
        }
        std::thread::sleep(Duration::from_millis(150 + next(&mut seed) % 500));
        let mut child = hub.child;
        child.kill().expect("SIGKILL");
        let _ = child.wait();
        for w in writers {
            w.join().expect("writer thread");
        }
    }
    let acked = acked.lock().expect("lock").clone();
    assert!(
        acked.len() > 20,
        "too few writes acknowledged ({}) to mean anything",
        acked.len()
    );
    let repo = data.join("lab.git");
    let out = git(&repo, &["fsck", "--strict"]);
    assert!(
        out.status.success(),
        "fsck: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let hub = start_hub(&data, &fleets);
    for (id, body) in &acked {
        let a = request(
            &hub.addr,
            "GET",
            &format!("/fleets/lab/items/experiences/{id}"),
            Some("tok-op"),
            &[("Accept", "application/n-triples")],
            b"",
        )
        .expect("hub answers");
        assert_eq!(a.status, 200, "acknowledged {id} is lost");
        assert_eq!(&a.body, body);
    }
    let mut child = hub.child;
    child.kill().expect("kill");
    let _ = child.wait();
}
