//! Subscriptions to patterns in a model: be called when the pattern
//! becomes true, becomes false, or either (seed 001, section 2.5.5).
//!
//! The one thing to know: a subscription's state is the set of bindings its
//! patterns had at the last evaluation; an event is the difference between
//! that set and the new one (new bindings: became true; lost bindings:
//! became false). A subscription is re-evaluated only when a change in its
//! model touched one of its patterns' predicates (asserted or inferred), or
//! always when a pattern has a variable predicate. A change that only adds
//! facts is evaluated incrementally: each pattern is bound to each added
//! fact it matches and only those instances are queried (patterns without
//! filters are monotone, so additions can only add bindings). Subscribing
//! records the current state and fires nothing for it.

use super::ModelId;
use super::terms::Id;
use oxigraph::model::Term;
use oxigraph::sparql::PreparedSparqlQuery;
use std::collections::{BTreeMap, HashSet};

/// One solution of a find: variable name (without `?`) to its value.
pub type Binding = BTreeMap<String, Term>;

/// Which changes of a pattern's truth call the subscriber.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// New bindings appear (the pattern becomes true for them).
    BecomesTrue,
    /// Bindings disappear (the pattern becomes false for them).
    BecomesFalse,
    /// Either.
    Toggles,
}

/// Whether a subscription fires once or every time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trigger {
    /// Fire once, then unsubscribe.
    Once,
    /// Fire every time.
    Repeat,
}

/// The id [`super::Kb::subscribe`] returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SubscriptionId(pub u64);

/// What a subscriber is called with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Event {
    /// The subscription that fired.
    pub subscription: SubscriptionId,
    /// The model whose change fired it.
    pub model: ModelId,
    /// True when the bindings became true, false when they became false.
    pub became_true: bool,
    /// The bindings that changed, sorted.
    pub bindings: Vec<Binding>,
}

/// A subscriber's callback.
pub type Callback = Box<dyn FnMut(&Event) + Send>;

pub(crate) struct Subscription {
    pub(crate) id: SubscriptionId,
    pub(crate) model: ModelId,
    pub(crate) query: PreparedSparqlQuery,
    /// The patterns, to evaluate only around the facts a change added.
    pub(crate) patterns: Vec<[super::statements::Tok; 3]>,
    /// Predicate ids of the patterns; `None` when one is a variable.
    pub(crate) predicates: Option<HashSet<Id>>,
    pub(crate) kind: EventKind,
    pub(crate) trigger: Trigger,
    pub(crate) state: HashSet<Binding>,
    pub(crate) callback: Callback,
}

impl Subscription {
    /// Whether a change touching these predicates may change the result.
    pub(crate) fn touched_by(&self, predicates: &HashSet<Id>) -> bool {
        match &self.predicates {
            None => true,
            Some(mine) => mine.iter().any(|p| predicates.contains(p)),
        }
    }

    /// Moves to the new state; the events to fire, in order (false, then
    /// true). Returns whether the subscription is spent (fired once).
    pub(crate) fn advance(&mut self, new: HashSet<Binding>) -> (Vec<Event>, bool) {
        let lost = sorted(self.state.difference(&new).cloned().collect());
        let gained = sorted(new.difference(&self.state).cloned().collect());
        self.state = new;
        self.emit(lost, gained)
    }

    /// Adds bindings found around added facts (those already held are no
    /// change); the events to fire and whether the subscription is spent.
    pub(crate) fn gain(&mut self, found: Vec<Binding>) -> (Vec<Event>, bool) {
        let mut gained = Vec::new();
        for b in found {
            if self.state.insert(b.clone()) {
                gained.push(b);
            }
        }
        self.emit(Vec::new(), sorted(gained))
    }

    fn emit(&mut self, lost: Vec<Binding>, gained: Vec<Binding>) -> (Vec<Event>, bool) {
        let mut events = Vec::new();
        let wants_false = matches!(self.kind, EventKind::BecomesFalse | EventKind::Toggles);
        let wants_true = matches!(self.kind, EventKind::BecomesTrue | EventKind::Toggles);
        if wants_false && !lost.is_empty() {
            events.push(self.event(false, lost));
        }
        if wants_true && !gained.is_empty() {
            events.push(self.event(true, gained));
        }
        if self.trigger == Trigger::Once && !events.is_empty() {
            events.truncate(1);
            return (events, true);
        }
        (events, false)
    }

    fn event(&self, became_true: bool, bindings: Vec<Binding>) -> Event {
        Event {
            subscription: self.id,
            model: self.model.clone(),
            became_true,
            bindings,
        }
    }
}

/// Bindings in a stable order (terms have no `Ord`; their text does).
pub(crate) fn sorted(mut bindings: Vec<Binding>) -> Vec<Binding> {
    bindings.sort_by_cached_key(|b| {
        b.iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(" ")
    });
    bindings
}
