//! The recognition benchmark's protocol (seed 002 V-B: learned on BERT2,
//! recognized on iCub, 85% over 20 trials), shared by
//! `agent/benches/watch.rs` and its smoke test so that the figures and the
//! test run the same code:
//!
//! - every action is learned from a few labelled examples seen by a TIAGo
//!   through noise model A, with the tuning cast, and read back through
//!   its RDF (as a sync carries it);
//! - trials are recognized on an iCub: a *tuning* set (the tuning cast,
//!   noise B, seeds from [`TUNING_SEEDS`]) on which every threshold and
//!   weight of `MatchParams` and `WatchParams` was chosen, and *held-out*
//!   sets (the held-out cast: other people, objects, sizes, placements and
//!   trajectory ranges; seeds from [`HELD_OUT_SEEDS`]) under noise B and
//!   under noises C, D and E, which nothing was tuned on;
//! - each set reports the accuracy of the action, of the action with its
//!   agent and objects, the confusion matrix, and the same trials under a
//!   matcher that accepts exact sequences only.
//!
//! A trial's action is what its main segment (the one with most events)
//! is recognized as.

use super::definition::{example_triples, learn, read};
use super::simulate::{Act, Cast, NoiseModel, Observer, trial_of};
use super::{Definition, Label, MatchParams, Observation, Verdict, WatchError, WatchParams};
use super::{observe, recognize, recognize_all};
use crate::platform::PlatformLibrary;
use oxigraph::model::{Literal, NamedNode, Triple};
use std::collections::BTreeMap;

/// First seed of the learning examples.
pub const LEARN_SEEDS: u64 = 1_000;
/// First seed of the tuning trials.
pub const TUNING_SEEDS: u64 = 50_000;
/// First seed of the held-out trials.
pub const HELD_OUT_SEEDS: u64 = 2_000_000;
/// CHRIS's accuracy across bodies (seed 002 V-B).
pub const CHRIS_ACCURACY: f64 = 85.0;

/// The trial's main segment: the one with the most events.
pub fn main_segment(obs: &Observation) -> Option<usize> {
    (0..obs.segments.len()).max_by_key(|&i| obs.segments[i].events.len())
}

/// Every action learned from `examples` labelled examples seen by a TIAGo
/// through `noise` (tuning cast), each through its RDF.
pub fn learn_all(
    lib: &PlatformLibrary,
    params: &WatchParams,
    noise: &NoiseModel,
    examples: usize,
) -> Result<Vec<Definition>, WatchError> {
    let bert = Observer::tiago("bert2");
    let mut defs = Vec::new();
    for act in Act::ALL {
        let root =
            NamedNode::new_unchecked(format!("https://example.org/fleet/actions/{}", act.verb()));
        let mut learned = Vec::new();
        for k in 0..examples as u64 {
            let seed = LEARN_SEEDS + 10 * k + act as u64;
            let t = trial_of(Cast::Tuning, act, seed, &bert, noise);
            let obs = observe(&t.sequence, lib, params)?;
            let seg = main_segment(&obs).ok_or_else(|| {
                WatchError::Label(format!("{} (seed {seed}): nothing seen", t.description))
            })?;
            let label = Label::parse(&t.description)?;
            learned.push(learn(&obs.segments[seg], &obs, &label)?);
        }
        let mut triples = example_triples(&root, &learned);
        triples.push(Triple::new(
            root.clone(),
            NamedNode::new_unchecked("http://www.w3.org/2000/01/rdf-schema#label"),
            Literal::new_language_tagged_literal_unchecked(act.verb(), "en"),
        ));
        let def = read(&root, &triples)?.ok_or_else(|| WatchError::Definition {
            item: root.as_str().to_owned(),
            problem: "no definition read back".into(),
        })?;
        defs.push(def);
    }
    Ok(defs)
}

/// One set of trials and what the matchers made of them.
#[derive(Debug, Clone, Default)]
pub struct Score {
    /// Trials run.
    pub trials: usize,
    /// Action right.
    pub right: usize,
    /// Action, agent and objects right.
    pub right_args: usize,
    /// Action right under the exact-sequence baseline.
    pub strict_right: usize,
    /// (done, recognized or "reject") → count.
    pub confusion: BTreeMap<(String, String), usize>,
    /// One line per trial gone wrong.
    pub misses: Vec<String>,
}

impl Score {
    /// Percentage of `n` over the trials.
    pub fn pct(&self, n: usize) -> f64 {
        100.0 * n as f64 / self.trials.max(1) as f64
    }

    /// The action accuracy, percent.
    pub fn accuracy(&self) -> f64 {
        self.pct(self.right)
    }

    /// The confusion matrix and the accuracies, as the benchmark prints them.
    pub fn report(&self) -> String {
        let mut cols: Vec<String> = Act::ALL.iter().map(|a| a.verb().to_owned()).collect();
        cols.push("reject".into());
        // A single action taken for two (`watch::split`).
        cols.push("two".into());
        let mut out = String::from("confusion (rows: done, columns: recognized)\n");
        out.push_str(&format!("{:>9}", ""));
        for c in &cols {
            out.push_str(&format!("{c:>9}"));
        }
        out.push('\n');
        for act in Act::ALL {
            out.push_str(&format!("{:>9}", act.verb()));
            for c in &cols {
                let n = self
                    .confusion
                    .get(&(act.verb().to_owned(), c.clone()))
                    .unwrap_or(&0);
                out.push_str(&format!("{n:>9}"));
            }
            out.push('\n');
        }
        out.push_str(&format!(
            "action accuracy {}/{} = {:.1}% (goal 95%, CHRIS {CHRIS_ACCURACY:.0}%)\n",
            self.right,
            self.trials,
            self.accuracy()
        ));
        out.push_str(&format!(
            "action with agent and objects {}/{} = {:.1}%\n",
            self.right_args,
            self.trials,
            self.pct(self.right_args)
        ));
        out.push_str(&format!(
            "baseline, exact sequences only: {}/{} = {:.1}% (matcher {:.2}x)\n",
            self.strict_right,
            self.trials,
            self.pct(self.strict_right),
            self.right as f64 / self.strict_right.max(1) as f64
        ));
        out
    }
}

/// One set of trials to recognize.
#[derive(Debug, Clone)]
pub struct TrialSet {
    /// Whose people and things.
    pub cast: Cast,
    /// The first seed; trial `i` uses `first_seed + i`.
    pub first_seed: u64,
    /// How many (the actions in turn).
    pub trials: usize,
    /// The perception noise.
    pub noise: NoiseModel,
}

/// Recognizes every trial of `set` on an iCub against `defs`.
pub fn evaluate(
    lib: &PlatformLibrary,
    params: &WatchParams,
    defs: &[Definition],
    set: &TrialSet,
) -> Result<Score, WatchError> {
    let icub = Observer::icub("icub");
    let strict = MatchParams {
        reject_above: 0.0,
        ..params.matcher.clone()
    };
    let mut score = Score {
        trials: set.trials,
        ..Score::default()
    };
    for i in 0..set.trials {
        let act = Act::ALL[i % Act::ALL.len()];
        let seed = set.first_seed + i as u64;
        let t = trial_of(set.cast, act, seed, &icub, &set.noise);
        let obs = observe(&t.sequence, lib, params)?;
        let main = main_segment(&obs);
        // As `agent watch` recognizes: the segment as one action or two.
        let verdicts = main
            .map(|s| recognize_all(&obs.segments[s], &obs, defs, &params.matcher))
            .unwrap_or_default();
        let strict_verdict = main.map(|s| recognize(&obs.segments[s], &obs, defs, &strict));
        if matches!(&strict_verdict, Some(Verdict::Recognized(r)) if r.name == act.verb()) {
            score.strict_right += 1;
        }
        let verdict = match verdicts.as_slice() {
            [one] => Some(one.clone()),
            _ => None,
        };
        let predicted = match (&verdict, verdicts.len()) {
            (Some(Verdict::Recognized(r)), _) => r.name.clone(),
            (_, n) if n > 1 => "two".into(),
            _ => "reject".into(),
        };
        *score
            .confusion
            .entry((act.verb().to_owned(), predicted.clone()))
            .or_default() += 1;
        match &verdict {
            Some(Verdict::Recognized(r)) if r.name == act.verb() => {
                score.right += 1;
                let got: Vec<&str> = r.arguments.iter().map(|(_, v)| v.as_str()).collect();
                let want: Vec<&str> = t.arguments.iter().map(String::as_str).collect();
                if r.agent == t.agent && got == want {
                    score.right_args += 1;
                } else {
                    score.misses.push(format!(
                        "seed {seed}: {}: saw {} {got:?}",
                        t.description, r.agent
                    ));
                }
            }
            _ => score.misses.push(format!(
                "seed {seed}: {} -> {predicted} ({verdicts:?})",
                t.description
            )),
        }
    }
    Ok(score)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The benchmark's code at a tiny size (no timing): learning through
    /// RDF, every set's evaluation and its report run, and every trial
    /// lands in one cell of the confusion matrix.
    #[test]
    fn the_benchmark_protocol_runs_at_a_tiny_size() {
        let lib = PlatformLibrary::new(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots"),
        );
        let params = WatchParams::default();
        let defs = learn_all(&lib, &params, &NoiseModel::a(), 1).expect("learns");
        assert_eq!(defs.len(), Act::ALL.len());
        for (cast, first_seed, noise) in [
            (Cast::Tuning, TUNING_SEEDS, NoiseModel::b()),
            (Cast::HeldOut, HELD_OUT_SEEDS, NoiseModel::c()),
        ] {
            let set = TrialSet {
                cast,
                first_seed,
                trials: 3,
                noise,
            };
            let score = evaluate(&lib, &params, &defs, &set).expect("evaluates");
            assert_eq!(score.confusion.values().sum::<usize>(), 3);
            assert!(score.right_args <= score.right && score.right <= 3);
            let report = score.report();
            assert!(
                report.contains("confusion") && report.contains("CHRIS 85%"),
                "{report}"
            );
        }
    }
}
