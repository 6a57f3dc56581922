//! Two actions done less than the segment gap apart are one segment, and
//! recognition still reports both, in order, with their agents and
//! objects (`watch::split`); a single action is not cut in two.
//! Definitions are learned from the benchmark's examples (noise A, TIAGo);
//! the pairs are of the held-out cast after the tuning one, seen by an
//! iCub through noise B.

use fleetkb_agent::platform::PlatformLibrary;
use fleetkb_agent::watch::evaluate::{HELD_OUT_SEEDS, learn_all, main_segment};
use fleetkb_agent::watch::simulate::{
    Act, Cast, NoiseModel, Observer, Trial, one_after_another, trial_of,
};
use fleetkb_agent::watch::{Definition, Verdict, WatchParams, observe, recognize_all};

fn lib() -> PlatformLibrary {
    PlatformLibrary::new(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots"))
}

/// The platforms, the default parameters and the benchmark's definitions.
fn learned() -> (PlatformLibrary, WatchParams, Vec<Definition>) {
    let lib = lib();
    let params = WatchParams::default();
    let defs = learn_all(&lib, &params, &NoiseModel::a(), 3).expect("learns");
    (lib, params, defs)
}

fn names(verdicts: &[Verdict]) -> Vec<String> {
    verdicts
        .iter()
        .map(|v| match v {
            Verdict::Recognized(r) => format!("{} {} {:?}", r.name, r.agent, r.arguments),
            Verdict::Unknown { best } => format!("unknown {best:?}"),
        })
        .collect()
}

fn truth(t: &Trial) -> String {
    let roles: Vec<(String, String)> = t
        .arguments
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let role = if i == 0 {
                "object".to_owned()
            } else {
                format!("object{}", i + 1)
            };
            (role, a.clone())
        })
        .collect();
    format!("{} {} {roles:?}", t.act.verb(), t.agent)
}

/// The first pair of trials of `first` then `second` (seeds from `seed`)
/// whose scenes do not run into each other.
fn pair(
    first: Act,
    second: Act,
    seed: u64,
    pause: f64,
) -> (Trial, Trial, fleetkb_agent::assess::world::Sequence) {
    let icub = Observer::icub("icub");
    let noise = NoiseModel::b();
    for k in 0..50 {
        let a = trial_of(Cast::Tuning, first, seed + 2 * k, &icub, &noise);
        let b = trial_of(Cast::HeldOut, second, seed + 2 * k + 1, &icub, &noise);
        if let Some(seq) = one_after_another(&a, &b, pause) {
            return (a, b, seq);
        }
    }
    panic!("no pair of {first:?} and {second:?} fits one table from seed {seed}");
}

#[test]
fn two_actions_less_than_the_gap_apart_are_recognized_as_two() {
    let (lib, params, defs) = learned();
    let cases = [
        (Act::Touch, Act::Take, 0.4),
        (Act::Take, Act::Touch, 0.3),
        (Act::Put, Act::Take, 0.5),
        (Act::Cover, Act::Touch, 0.4),
        (Act::Touch, Act::Uncover, 0.6),
        (Act::Give, Act::Put, 0.4),
    ];
    let mut failed = Vec::new();
    for (i, (first, second, pause)) in cases.into_iter().enumerate() {
        let (a, b, seq) = pair(
            first,
            second,
            HELD_OUT_SEEDS + 7_000 + 100 * i as u64,
            pause,
        );
        let what = format!("{} then {} ({pause} s later)", a.description, b.description);
        let obs = observe(&seq, &lib, &params).expect("observes");
        let seg = main_segment(&obs).expect("a segment");
        let segment = &obs.segments[seg];
        // Both actions are in the one segment (what segmentation alone does).
        assert!(
            segment.start < a.end && segment.end > a.end + pause,
            "{what}: segment {:.2}-{:.2}",
            segment.start,
            segment.end
        );
        let got = names(&recognize_all(segment, &obs, &defs, &params.matcher));
        if got != vec![truth(&a), truth(&b)] {
            failed.push(format!("{what}: {got:?}"));
        }
    }
    assert!(failed.is_empty(), "{failed:#?}");
}

/// Two people acting at the same time on disjoint things (their motions
/// start together, so no moment without a moving hand separates them)
/// are both recognized, each with its agent and objects
/// (`watch::together`; reported in the order of their first events,
/// which need not be the order the scripts started).
#[test]
fn two_people_acting_at_once_on_different_things_are_both_recognized() {
    let (lib, params, defs) = learned();
    let cases = [
        (Act::Take, Act::Touch),
        (Act::Cover, Act::Take),
        (Act::Put, Act::Touch),
        (Act::Touch, Act::Uncover),
    ];
    let mut failed = Vec::new();
    for (i, (first, second)) in cases.into_iter().enumerate() {
        // A negative pause: the second starts with the first.
        let (a, b, seq) = (0..20u64)
            .find_map(|k| {
                let seed = HELD_OUT_SEEDS + 9_000 + 100 * i as u64 + 2 * k;
                let icub = Observer::icub("icub");
                let x = trial_of(Cast::Tuning, first, seed, &icub, &NoiseModel::b());
                let y = trial_of(Cast::HeldOut, second, seed + 1, &icub, &NoiseModel::b());
                let at_once = -(x.end - x.start);
                one_after_another(&x, &y, at_once).map(|s| (x, y, s))
            })
            .expect("two scenes fit one table");
        let what = format!("{} while {}", a.description, b.description);
        let obs = observe(&seq, &lib, &params).expect("observes");
        let seg = main_segment(&obs).expect("a segment");
        let got = names(&recognize_all(
            &obs.segments[seg],
            &obs,
            &defs,
            &params.matcher,
        ));
        let mut want = vec![truth(&a), truth(&b)];
        let (mut got_sorted, _) = (got.clone(), want.sort());
        got_sorted.sort();
        if got_sorted != want {
            failed.push(format!("{what}: {got:?}"));
        }
    }
    assert!(failed.is_empty(), "{failed:#?}");
}
