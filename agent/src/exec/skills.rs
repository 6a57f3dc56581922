//! Requests to skills (SPEC section 11, seed 000 Algorithm 1): the fleet's
//! actions and shared plans as the robot knows them, the selection of one
//! by a request's verb and target (triggers first, then labels and
//! synonyms), and the expansion of a composite action into the atomic
//! actions its platform profile maps.

use super::ExecError;
use crate::kb::Kb;
use crate::platform::Platform;
use fleetkb_core::ids::ItemKind;
use fleetkb_core::items::{Action, Label, SharedPlan, Trigger};
use fleetkb_core::ontology::Ontology;
use fleetkb_core::vocab::{kb, rdf, rdfs};
use oxigraph::model::{NamedNode, NamedOrBlankNode, Term};
use std::collections::BTreeMap;

/// What a request selected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Selected {
    /// An action, by IRI.
    Action(NamedNode),
    /// A shared plan, by IRI.
    Plan(NamedNode),
}

/// One atomic action of an expansion, with the profile's name for it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AtomicCall {
    /// The atomic action's IRI (`kb:grasp`).
    pub action: NamedNode,
    /// The profile's name (`grasp`).
    pub name: String,
    /// The actions the expansion went through, outermost first (`put`).
    pub within: Vec<NamedNode>,
}

/// The actions and plans a robot knows: its items (staged over synced)
/// and the ontology's baseline actions.
#[derive(Debug, Clone, Default)]
pub struct SkillBook {
    /// Actions by IRI.
    pub actions: BTreeMap<String, Action>,
    /// Plans by IRI.
    pub plans: BTreeMap<String, SharedPlan>,
    /// Trigger pairs of plans (plans carry `kb:trigger` outside the typed view).
    plan_triggers: BTreeMap<String, Vec<(String, Option<String>)>>,
}

impl SkillBook {
    /// Reads every action and plan item of `kb` plus the bundled
    /// ontology's actions; an item that does not read as its kind is
    /// skipped (it was validated when it was staged or pulled).
    pub fn from_kb(kb: &Kb) -> SkillBook {
        let mut book = SkillBook::baseline();
        for graph in super::items_of(kb, ItemKind::Actions) {
            if let Ok(a) = Action::from_graph(graph) {
                book.add_action(a);
            }
        }
        for graph in super::items_of(kb, ItemKind::Plans) {
            if let Ok(p) = SharedPlan::from_graph(graph) {
                book.add_plan(p);
            }
        }
        book
    }

    /// The ontology's actions (grasp, release, reach, point, orient, take,
    /// give, put, cover, uncover) with their labels and synonyms.
    pub fn baseline() -> SkillBook {
        let ont = Ontology::bundled();
        let mut book = SkillBook::default();
        for t in ont.triples() {
            let (NamedOrBlankNode::NamedNode(s), Term::NamedNode(o)) = (&t.subject, &t.object)
            else {
                continue;
            };
            let kind = o.as_str();
            if t.predicate.as_str() != rdf::TYPE
                || ![kb::ACTION, kb::ATOMIC_ACTION, kb::COMPOSITE_ACTION].contains(&kind)
            {
                continue;
            }
            let mut labels = Vec::new();
            let mut synonyms = Vec::new();
            for u in ont.triples() {
                if u.subject.to_string() != s.to_string() {
                    continue;
                }
                if let Term::Literal(l) = &u.object {
                    let label = Label {
                        value: l.value().to_owned(),
                        language: l.language().map(str::to_owned),
                    };
                    match u.predicate.as_str() {
                        rdfs::LABEL => labels.push(label),
                        kb::SYNONYM => synonyms.push(label),
                        _ => {}
                    }
                }
            }
            book.actions.insert(
                s.as_str().to_owned(),
                Action {
                    iri: s.clone(),
                    labels,
                    synonyms,
                    parameters: Vec::new(),
                    steps: Vec::new(),
                    preconditions: Vec::new(),
                    effects: Vec::new(),
                    triggers: Vec::new(),
                    composite: kind == kb::COMPOSITE_ACTION,
                    other: Default::default(),
                },
            );
        }
        book
    }

    /// Adds (or replaces) an action.
    pub fn add_action(&mut self, action: Action) {
        self.actions.insert(action.iri.as_str().to_owned(), action);
    }

    /// Adds (or replaces) a plan; its triggers are read from the triples
    /// outside the typed view.
    pub fn add_plan(&mut self, plan: SharedPlan) {
        let mut triggers = Vec::new();
        let other = plan.other.triples();
        for t in &other {
            if t.subject.to_string() == plan.iri.to_string()
                && t.predicate.as_str() == kb::TRIGGER_PROP
            {
                let node = t.object.to_string();
                let word = |p: &str| {
                    other
                        .iter()
                        .find(|u| u.subject.to_string() == node && u.predicate.as_str() == p)
                        .map(|u| term_word(&u.object))
                };
                if let Some(verb) = word(kb::VERB) {
                    triggers.push((verb, word(kb::TARGET)));
                }
            }
        }
        self.plan_triggers
            .insert(plan.iri.as_str().to_owned(), triggers);
        self.plans.insert(plan.iri.as_str().to_owned(), plan);
    }

    /// Seed 000 Algorithm 1: the skill a `(verb, target)` request names.
    /// `target_words` are the words the target is known by (its id, its
    /// class's local name and labels, its class's superclasses), lower
    /// case. A trigger whose verb and target both match wins; then a plan
    /// whose label is the verb followed by a target word ("uncover the
    /// toy"); then an action whose label or synonym is the verb, preferring
    /// one with steps or mapped by the platform. The error says which word
    /// is unknown.
    pub fn select(&self, verb: &str, target_words: &[String]) -> Result<Selected, ExecError> {
        let verb = verb.trim().to_lowercase();
        let target_matches = |t: &Option<String>| match t {
            None => true,
            Some(t) => target_words.iter().any(|w| *w == t.to_lowercase()),
        };
        for (iri, a) in &self.actions {
            if a.triggers.iter().any(|tr| {
                term_word(&tr.verb).to_lowercase() == verb
                    && target_matches(&tr.target.as_ref().map(term_word))
                    && !target_words.is_empty()
                    || trigger_without_target(tr, &verb)
            }) {
                return Ok(Selected::Action(NamedNode::new_unchecked(iri)));
            }
        }
        for (iri, triggers) in &self.plan_triggers {
            if triggers
                .iter()
                .any(|(v, t)| v.to_lowercase() == verb && target_matches(t))
            {
                return Ok(Selected::Plan(NamedNode::new_unchecked(iri)));
            }
        }
        for (iri, p) in &self.plans {
            if p.labels.iter().any(|l| {
                let label = l.value.to_lowercase();
                let mut words = label.split_whitespace();
                words.next() == Some(verb.as_str())
                    && words.any(|w| target_words.iter().any(|t| t == w))
            }) {
                return Ok(Selected::Plan(NamedNode::new_unchecked(iri)));
            }
        }
        let mut best: Option<(u8, &String)> = None;
        for (iri, a) in &self.actions {
            let named = a
                .labels
                .iter()
                .chain(&a.synonyms)
                .any(|l| l.value.to_lowercase() == verb);
            if !named {
                continue;
            }
            let rank = if !a.steps.is_empty() { 2 } else { 1 };
            if best.is_none_or(|(r, _)| rank > r) {
                best = Some((rank, iri));
            }
        }
        match best {
            Some((_, iri)) => Ok(Selected::Action(NamedNode::new_unchecked(iri))),
            None => Err(ExecError::UnknownVerb { verb }),
        }
    }

    /// The words an action is called by (its English label, else any).
    pub fn name_of(&self, action: &NamedNode) -> String {
        self.actions
            .get(action.as_str())
            .and_then(|a| {
                a.labels
                    .iter()
                    .find(|l| l.language.as_deref() == Some("en"))
                    .or(a.labels.first())
            })
            .map(|l| l.value.clone())
            .unwrap_or_else(|| local_name(action.as_str()).to_owned())
    }

    /// Expands an action into the platform's atomic actions: an action the
    /// profile maps (by the local name of its IRI or an English label) is
    /// atomic; any other is replaced by its steps in `kb:order`. A cycle or
    /// an action with neither is an error naming the action.
    pub fn expand(
        &self,
        action: &NamedNode,
        platform: &Platform,
    ) -> Result<Vec<AtomicCall>, ExecError> {
        let mut out = Vec::new();
        self.expand_into(action, platform, &mut Vec::new(), &mut out)?;
        Ok(out)
    }

    fn expand_into(
        &self,
        action: &NamedNode,
        platform: &Platform,
        within: &mut Vec<NamedNode>,
        out: &mut Vec<AtomicCall>,
    ) -> Result<(), ExecError> {
        if within.contains(action) {
            return Err(ExecError::Cycle {
                action: self.name_of(action),
            });
        }
        let known = self.actions.get(action.as_str());
        let has_steps = known.is_some_and(|a| !a.steps.is_empty());
        if !has_steps && let Some(name) = self.profile_name(action, platform) {
            out.push(AtomicCall {
                action: action.clone(),
                name,
                within: within.clone(),
            });
            return Ok(());
        }
        let Some(a) = known.filter(|_| has_steps) else {
            return Err(ExecError::NoSteps {
                action: self.name_of(action),
                platform: platform.profile.platform.clone(),
            });
        };
        let mut steps = a.steps.clone();
        steps.sort();
        within.push(action.clone());
        for s in &steps {
            self.expand_into(&s.invokes, platform, within, out)?;
        }
        within.pop();
        Ok(())
    }

    fn profile_name(&self, action: &NamedNode, platform: &Platform) -> Option<String> {
        let local = local_name(action.as_str());
        if platform.actions.contains_key(local) {
            return Some(local.to_owned());
        }
        self.actions.get(action.as_str()).and_then(|a| {
            a.labels
                .iter()
                .map(|l| l.value.to_lowercase())
                .find(|l| platform.actions.contains_key(l.as_str()))
        })
    }
}

fn trigger_without_target(tr: &Trigger, verb: &str) -> bool {
    tr.target.is_none() && term_word(&tr.verb).to_lowercase() == verb
}

/// A trigger word: a literal's value, or an IRI's local name.
fn term_word(t: &Term) -> String {
    match t {
        Term::Literal(l) => l.value().to_owned(),
        Term::NamedNode(n) => local_name(n.as_str()).to_owned(),
        other => other.to_string(),
    }
}

/// The part of an IRI after its last `#` or `/`.
pub fn local_name(iri: &str) -> &str {
    iri.rsplit(['#', '/']).next().unwrap_or(iri)
}
