//! A model's facts as the agent reads them: a set of facts indexed by
//! subject-predicate, predicate-object and predicate, and a view of a
//! model's closure on top of the ontology's.
//!
//! The one thing to know: nothing here reasons. The closure a model's
//! index holds is what `fleetkb_core::reason`'s materialization entails
//! (the one rule set the hub uses too); `Kb` copies its deltas in, so the
//! categorization and consistency checks read it without a query.

use super::terms::{Fact, Id};
use std::collections::{HashMap, HashSet};

/// A set of facts indexed by subject-predicate, predicate-object and
/// predicate, the three access paths the rules join on.
#[derive(Debug, Default, Clone)]
pub(crate) struct FactIndex {
    all: HashSet<Fact>,
    sp: HashMap<(Id, Id), HashSet<Id>>,
    po: HashMap<(Id, Id), HashSet<Id>>,
    by_p: HashMap<Id, HashSet<(Id, Id)>>,
}

impl FactIndex {
    /// Adds a fact; false when it was there already.
    pub(crate) fn insert(&mut self, f: Fact) -> bool {
        if !self.all.insert(f) {
            return false;
        }
        let [s, p, o] = f;
        self.sp.entry((s, p)).or_default().insert(o);
        self.po.entry((p, o)).or_default().insert(s);
        self.by_p.entry(p).or_default().insert((s, o));
        true
    }

    /// Removes a fact; false when it was absent.
    pub(crate) fn remove(&mut self, f: &Fact) -> bool {
        if !self.all.remove(f) {
            return false;
        }
        let [s, p, o] = *f;
        remove_from(&mut self.sp, (s, p), &o);
        remove_from(&mut self.po, (p, o), &s);
        remove_from(&mut self.by_p, p, &(s, o));
        true
    }

    pub(crate) fn contains(&self, f: &Fact) -> bool {
        self.all.contains(f)
    }

    pub(crate) fn len(&self) -> usize {
        self.all.len()
    }

    pub(crate) fn iter(&self) -> impl Iterator<Item = &Fact> {
        self.all.iter()
    }

    fn objects(&self, s: Id, p: Id) -> impl Iterator<Item = Id> + '_ {
        self.sp.get(&(s, p)).into_iter().flatten().copied()
    }

    fn subjects(&self, p: Id, o: Id) -> impl Iterator<Item = Id> + '_ {
        self.po.get(&(p, o)).into_iter().flatten().copied()
    }

    fn pairs(&self, p: Id) -> impl Iterator<Item = (Id, Id)> + '_ {
        self.by_p.get(&p).into_iter().flatten().copied()
    }
}

fn remove_from<K: std::hash::Hash + Eq, V: std::hash::Hash + Eq>(
    map: &mut HashMap<K, HashSet<V>>,
    key: K,
    value: &V,
) {
    if let Some(set) = map.get_mut(&key) {
        set.remove(value);
        if set.is_empty() {
            map.remove(&key);
        }
    }
}

/// A model's facts seen together with the base they sit on.
#[derive(Clone, Copy)]
pub(crate) struct View<'a> {
    pub(crate) base: &'a FactIndex,
    pub(crate) local: &'a FactIndex,
}

impl<'a> View<'a> {
    pub(crate) fn contains(&self, f: &Fact) -> bool {
        self.local.contains(f) || self.base.contains(f)
    }

    /// Objects of `(s, p, ?)`, possibly with repeats across the two layers.
    pub(crate) fn objects(&self, s: Id, p: Id) -> impl Iterator<Item = Id> + 'a {
        self.base.objects(s, p).chain(self.local.objects(s, p))
    }

    /// Subjects of `(?, p, o)`, possibly with repeats across the two layers.
    pub(crate) fn subjects(&self, p: Id, o: Id) -> impl Iterator<Item = Id> + 'a {
        self.base.subjects(p, o).chain(self.local.subjects(p, o))
    }

    pub(crate) fn pairs(&self, p: Id) -> impl Iterator<Item = (Id, Id)> + 'a {
        self.base.pairs(p).chain(self.local.pairs(p))
    }
}
