//! Events and memory profiles: subscriptions that fire when a pattern
//! becomes true, becomes false or toggles, once or repeatedly, through
//! inference too (seed 001, 2.5.5), and facts that expire after 10 s
//! (short term) or 300 s (episodic) on an injected clock (2.5.4).

use fleetkb_agent::kb::{Event, EventKind, Kb, KbConfig, ManualClock, ModelId, Profile, Trigger};
use fleetkb_core::ids::{FleetId, MemberId};
use std::sync::{Arc, Mutex};
use std::time::Duration;

fn kb_with(clock: &ManualClock) -> (tempfile::TempDir, Kb) {
    let dir = tempfile::tempdir().expect("temp dir");
    let config = KbConfig::new(
        "http://127.0.0.1:7878",
        FleetId::new("demo").expect("valid fleet"),
        MemberId::new("jido").expect("valid robot"),
    );
    Kb::create(dir.path(), &config).expect("create kb");
    let kb = Kb::open(dir.path(), Arc::new(clock.clone())).expect("open kb");
    (dir, kb)
}

type Log = Arc<Mutex<Vec<(bool, Vec<String>)>>>;

/// A callback that records (became_true, sorted "var=value" of the bindings).
fn recorder() -> (Log, fleetkb_agent::kb::Callback) {
    let log: Log = Arc::default();
    let sink = Arc::clone(&log);
    let cb = Box::new(move |e: &Event| {
        let mut vals: Vec<String> = e
            .bindings
            .iter()
            .flat_map(|b| {
                b.iter()
                    .map(|(k, v)| format!("{k}={}", short(&v.to_string())))
            })
            .collect();
        vals.sort();
        sink.lock().expect("log lock").push((e.became_true, vals));
    });
    (log, cb)
}

fn short(term: &str) -> String {
    term.trim_matches(['<', '>'])
        .rsplit(['/', '#'])
        .next()
        .unwrap_or_default()
        .to_owned()
}

fn take(log: &Log) -> Vec<(bool, Vec<String>)> {
    std::mem::take(&mut *log.lock().expect("log lock"))
}

fn ev(t: bool, vals: &[&str]) -> (bool, Vec<String>) {
    (t, vals.iter().map(|s| (*s).to_owned()).collect())
}

#[test]
fn events_fire_on_true_false_and_toggle_once_or_repeatedly() {
    let clock = ManualClock::new(0);
    let (_dir, mut kb) = kb_with(&clock);
    let me = kb.me();
    let on_table = ["?x kb:isOn <table>"];
    let (t_log, t_cb) = recorder();
    let (f_log, f_cb) = recorder();
    let (g_log, g_cb) = recorder();
    let (o_log, o_cb) = recorder();
    kb.subscribe(
        &me,
        &on_table,
        EventKind::BecomesTrue,
        Trigger::Repeat,
        t_cb,
    )
    .expect("sub");
    kb.subscribe(
        &me,
        &on_table,
        EventKind::BecomesFalse,
        Trigger::Repeat,
        f_cb,
    )
    .expect("sub");
    kb.subscribe(&me, &on_table, EventKind::Toggles, Trigger::Repeat, g_cb)
        .expect("sub");
    let once = kb
        .subscribe(&me, &on_table, EventKind::BecomesTrue, Trigger::Once, o_cb)
        .expect("sub");

    // (step, expected true-log, false-log, toggle-log, once-log)
    type Step<'a> = (&'a str, &'a [(bool, &'a [&'a str])]);
    let steps: &[(&str, Step, Step, Step, Step)] = &[
        (
            "add box",
            ("t", &[(true, &["x=cardBoardBox"])]),
            ("f", &[]),
            ("g", &[(true, &["x=cardBoardBox"])]),
            ("o", &[(true, &["x=cardBoardBox"])]),
        ),
        ("add again", ("t", &[]), ("f", &[]), ("g", &[]), ("o", &[])),
        (
            "add toolbox",
            ("t", &[(true, &["x=toolbox"])]),
            ("f", &[]),
            ("g", &[(true, &["x=toolbox"])]),
            ("o", &[]),
        ),
        ("unrelated", ("t", &[]), ("f", &[]), ("g", &[]), ("o", &[])),
        (
            "remove box",
            ("t", &[]),
            ("f", &[(false, &["x=cardBoardBox"])]),
            ("g", &[(false, &["x=cardBoardBox"])]),
            ("o", &[]),
        ),
    ];
    for (step, t, f, g, o) in steps {
        match *step {
            "add box" => {
                kb.add(&me, &["<cardBoardBox> kb:isOn <table>"], Profile::LongTerm)
                    .expect("add");
            }
            "add again" => {
                kb.add(&me, &["<cardBoardBox> kb:isOn <table>"], Profile::LongTerm)
                    .expect("add");
            }
            "add toolbox" => {
                kb.add(&me, &["<toolbox> kb:isOn <table>"], Profile::LongTerm)
                    .expect("add");
            }
            "unrelated" => {
                kb.add(
                    &me,
                    &["<toolbox> kb:isNextTo <videoTape1>"],
                    Profile::LongTerm,
                )
                .expect("add");
            }
            "remove box" => {
                kb.remove(&me, &["<cardBoardBox> kb:isOn <table>"])
                    .expect("remove");
            }
            other => unreachable!("{other}"),
        }
        for (log, (name, want)) in [(&t_log, t), (&f_log, f), (&g_log, g), (&o_log, o)] {
            let want: Vec<_> = want.iter().map(|(b, v)| ev(*b, v)).collect();
            assert_eq!(take(log), want, "step {step:?}, subscriber {name}");
        }
    }
    // The once-subscription is spent.
    assert!(!kb.unsubscribe(once));
    // Events of another model do not reach this one's subscribers.
    kb.add(
        &ModelId::new("tom").expect("id"),
        &["<x> kb:isOn <table>"],
        Profile::LongTerm,
    )
    .expect("add");
    assert!(take(&t_log).is_empty());
}

#[test]
fn events_fire_when_a_pattern_becomes_true_through_inference() {
    let clock = ManualClock::new(0);
    let (_dir, mut kb) = kb_with(&clock);
    let jerry = ModelId::new("jerry").expect("id");
    // The seed 001 rule: pointsAt and looksAt give focusesOn.
    let (log, cb) = recorder();
    kb.subscribe(
        &jerry,
        &["<jerry> kb:focusesOn ?obj"],
        EventKind::Toggles,
        Trigger::Repeat,
        cb,
    )
    .expect("sub");
    kb.add(
        &jerry,
        &["<jerry> kb:pointsAt <cardBoardBox>"],
        Profile::LongTerm,
    )
    .expect("add");
    assert!(take(&log).is_empty(), "pointing alone is not focusing");
    kb.add(
        &jerry,
        &["<jerry> kb:looksAt <cardBoardBox>"],
        Profile::LongTerm,
    )
    .expect("add");
    assert_eq!(take(&log), vec![ev(true, &["obj=cardBoardBox"])]);
    kb.remove(&jerry, &["<jerry> kb:pointsAt <cardBoardBox>"])
        .expect("remove");
    assert_eq!(take(&log), vec![ev(false, &["obj=cardBoardBox"])]);

    // Class inheritance: an event on a superclass fires when the subclass
    // link is learnt after the instance (the Naming dialogue's order).
    let me = kb.me();
    let t = "<http://example.org/test#";
    let (log, cb) = recorder();
    kb.subscribe(
        &me,
        &[&format!("?x a {t}Tableware>")],
        EventKind::BecomesTrue,
        Trigger::Once,
        cb,
    )
    .expect("sub");
    kb.add(&me, &[&format!("<obj01> a {t}Mug>")], Profile::LongTerm)
        .expect("add");
    assert!(take(&log).is_empty());
    kb.add(
        &me,
        &[&format!("{t}Mug> rdfs:subClassOf {t}Tableware>")],
        Profile::LongTerm,
    )
    .expect("add");
    assert_eq!(take(&log), vec![ev(true, &["x=obj01"])]);

    // Over the ontology: the event on kb:Tableware fires for a kb:Mug once
    // Mug is known to be Tableware, whichever way the KB learns it.
    let (log, cb) = recorder();
    kb.subscribe(
        &me,
        &["?x a kb:Tableware"],
        EventKind::BecomesTrue,
        Trigger::Repeat,
        cb,
    )
    .expect("sub");
    kb.add(
        &me,
        &["<obj02> a kb:Mug", "kb:Mug rdfs:subClassOf kb:Tableware"],
        Profile::LongTerm,
    )
    .expect("add");
    let fired = take(&log);
    assert!(
        fired
            .iter()
            .any(|(t, v)| *t && v.contains(&"x=obj02".to_owned())),
        "{fired:?}"
    );
}

#[test]
fn memory_profiles_expire_on_the_injected_clock() {
    let clock = ManualClock::new(1_000_000);
    let (_dir, mut kb) = kb_with(&clock);
    let me = kb.me();
    kb.add(&me, &["<tom> kb:looksAt <vt1>"], Profile::ShortTerm)
        .expect("add");
    kb.add(&me, &["<tom> kb:pointsAt <vt1>"], Profile::Episodic)
        .expect("add");
    kb.add(&me, &["<vt1> a kb:VideoTape"], Profile::LongTerm)
        .expect("add");
    let (log, cb) = recorder();
    kb.subscribe(
        &me,
        &["<tom> kb:focusesOn ?o"],
        EventKind::BecomesFalse,
        Trigger::Repeat,
        cb,
    )
    .expect("sub");
    assert!(
        kb.exists(&me, &["<tom> kb:focusesOn <vt1>"])
            .expect("exists")
    );

    // (advance by seconds, then: looksAt?, pointsAt?, type?, focus events)
    let steps: &[(u64, bool, bool, bool, usize)] = &[
        (9, true, true, true, 0),
        (2, false, true, true, 1),
        (250, false, true, true, 0),
        (50, false, false, true, 0),
        (100_000, false, false, true, 0),
    ];
    for (i, (secs, looks, points, typed, events)) in steps.iter().enumerate() {
        clock.advance(Duration::from_secs(*secs));
        kb.tick().expect("tick");
        assert_eq!(
            kb.exists(&me, &["<tom> kb:looksAt <vt1>"]).expect("q"),
            *looks,
            "step {i}: looksAt"
        );
        assert_eq!(
            kb.exists(&me, &["<tom> kb:pointsAt <vt1>"]).expect("q"),
            *points,
            "step {i}: pointsAt"
        );
        assert_eq!(
            kb.exists(&me, &["<vt1> a kb:VideoTape"]).expect("q"),
            *typed,
            "step {i}: type"
        );
        assert_eq!(take(&log).len(), *events, "step {i}: became-false events");
    }
}

#[test]
fn re_adding_a_fact_refreshes_it_and_never_shortens_it() {
    let clock = ManualClock::new(0);
    let (_dir, mut kb) = kb_with(&clock);
    let me = kb.me();
    kb.add(&me, &["<tom> kb:isVisible true"], Profile::ShortTerm)
        .expect("add");
    clock.advance(Duration::from_secs(8));
    kb.add(&me, &["<tom> kb:isVisible true"], Profile::ShortTerm)
        .expect("refresh");
    clock.advance(Duration::from_secs(8));
    // Expiry is lazy too: no tick needed.
    assert!(
        kb.exists(&me, &["<tom> kb:isVisible true"]).expect("q"),
        "refreshed at 8 s"
    );
    clock.advance(Duration::from_secs(3));
    assert!(
        !kb.exists(&me, &["<tom> kb:isVisible true"]).expect("q"),
        "expired at 18 s"
    );

    kb.add(&me, &["<table> a kb:Table"], Profile::LongTerm)
        .expect("add");
    kb.add(&me, &["<table> a kb:Table"], Profile::ShortTerm)
        .expect("add short");
    clock.advance(Duration::from_secs(3600));
    assert!(
        kb.exists(&me, &["<table> a kb:Table"]).expect("q"),
        "long term stays long term"
    );
}

#[test]
fn a_tick_that_only_expires_short_term_facts_fires_no_event_for_inferences_that_still_hold() {
    // Retractions must not make a model's inferences flicker: measured as
    // the events a tick fires when it only expires short-term facts, in a
    // model the tables reason over incrementally and in one that needs a
    // full pass (owl:sameAs: core/tests/reason_fast.rs,
    // `data_that_changes_the_ontology_takes_the_full_pass`), with
    // subscriptions on inferred facts.
    for full_pass in [false, true] {
        let clock = ManualClock::new(0);
        let (_dir, mut kb) = kb_with(&clock);
        let me = kb.me();
        let mut long: Vec<String> = (0..20).map(|i| format!("<mug{i}> a kb:Mug")).collect();
        long.push("<mug0> kb:isOn <table>".into());
        long.push("<tom> kb:pointsAt <mug0>".into());
        if full_pass {
            long.push("<mug1> owl:sameAs <mug1b>".into());
        }
        let long: Vec<&str> = long.iter().map(String::as_str).collect();
        kb.add(&me, &long, Profile::LongTerm)
            .expect("long-term facts");
        kb.add(
            &me,
            &[
                "<tom> kb:looksAt <mug0>",
                "<cup9> a kb:Mug",
                "<mug3> a kb:Cup",
            ],
            Profile::ShortTerm,
        )
        .expect("short-term facts");
        let (log, cb) = recorder();
        kb.subscribe(
            &me,
            &["?x a kb:Tableware"],
            EventKind::Toggles,
            Trigger::Repeat,
            cb,
        )
        .expect("subscribed");
        let (focus_log, cb) = recorder();
        kb.subscribe(
            &me,
            &["<tom> kb:focusesOn ?o"],
            EventKind::Toggles,
            Trigger::Repeat,
            cb,
        )
        .expect("subscribed");
        let (on_log, cb) = recorder();
        kb.subscribe(
            &me,
            &["?x kb:isOn ?y", "?x a kb:Tableware"],
            EventKind::Toggles,
            Trigger::Repeat,
            cb,
        )
        .expect("subscribed");
        clock.advance(Duration::from_secs(11));
        kb.tick().expect("tick");
        let mode = if full_pass {
            "full pass"
        } else {
            "incremental"
        };
        // Only cup9 stopped being tableware (mug3 is still a Mug).
        assert_eq!(take(&log), vec![ev(false, &["x=cup9"])], "{mode}");
        assert_eq!(take(&focus_log), vec![ev(false, &["o=mug0"])], "{mode}");
        assert_eq!(
            take(&on_log),
            Vec::new(),
            "{mode}: mug0 is still on the table"
        );
        assert!(
            kb.exists(&me, &["<mug3> a kb:Tableware"]).expect("ask"),
            "{mode}"
        );
        // A second tick with nothing due fires nothing.
        clock.advance(Duration::from_secs(11));
        kb.tick().expect("tick");
        assert!(
            take(&log).is_empty() && take(&focus_log).is_empty(),
            "{mode}"
        );
    }
}
