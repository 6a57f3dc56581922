//! The incremental rule engine: the entailments a robot needs at once after
//! every change (class and property hierarchies, domain and range,
//! equivalence, inverse, symmetric and transitive properties, and
//! `looksAt ∧ pointsAt ⇒ focusesOn`), kept up to date by semi-naive forward
//! chaining on additions and delete-and-rederive (DRed) on removals.
//!
//! The one thing to know: [`consequences`] (what one new fact lets the rules
//! derive) and [`derivable`] (whether a fact still has a one-step
//! derivation) must describe the same rule set. A rule added to one and not
//! the other leaves stale inferences after a removal. A model's closure
//! lives in its own [`FactIndex`] on top of a read-only base (the ontology's
//! closure); derived facts already in the base are never copied into a model.

use super::terms::{Fact, Id, Interner, Vocab};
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

    fn has_any_object(&self, s: Id, p: Id) -> bool {
        self.objects(s, p).next().is_some()
    }

    fn has_any_subject(&self, p: Id, o: Id) -> bool {
        self.subjects(p, o).next().is_some()
    }
}

/// Every fact one step of the rules derives from `f` together with `view`
/// (which already holds `f`), appended to `out`.
pub(crate) fn consequences(
    f: Fact,
    view: View<'_>,
    v: &Vocab,
    terms: &Interner,
    out: &mut Vec<Fact>,
) {
    let [s, p, o] = f;
    let res = |x: Id| terms.is_resource(x);
    let iri = |x: Id| terms.is_iri(x);
    if p == v.type_ {
        for d in view.objects(o, v.sub_class_of) {
            out.push([s, v.type_, d]);
        }
        if o == v.symmetric {
            for (x, y) in view.pairs(s) {
                if res(y) {
                    out.push([y, s, x]);
                }
            }
        }
        if o == v.transitive {
            for (x, y) in view.pairs(s) {
                for z in view.objects(y, s) {
                    out.push([x, s, z]);
                }
            }
        }
    }
    if p == v.sub_class_of && res(o) {
        for x in view.subjects(v.type_, s) {
            out.push([x, v.type_, o]);
        }
        for e in view.objects(o, v.sub_class_of) {
            out.push([s, v.sub_class_of, e]);
        }
        for b in view.subjects(v.sub_class_of, s) {
            out.push([b, v.sub_class_of, o]);
        }
    }
    if p == v.equivalent_class && res(o) {
        out.push([s, v.sub_class_of, o]);
        out.push([o, v.sub_class_of, s]);
    }
    if p == v.equivalent_property && iri(o) && iri(s) {
        out.push([s, v.sub_property_of, o]);
        out.push([o, v.sub_property_of, s]);
    }
    if p == v.sub_property_of && iri(o) {
        for (x, y) in view.pairs(s) {
            out.push([x, o, y]);
        }
        for q in view.objects(o, v.sub_property_of) {
            out.push([s, v.sub_property_of, q]);
        }
        for r in view.subjects(v.sub_property_of, s) {
            out.push([r, v.sub_property_of, o]);
        }
    }
    if p == v.domain && res(o) {
        for (x, _) in view.pairs(s) {
            out.push([x, v.type_, o]);
        }
    }
    if p == v.range && res(o) {
        for (_, y) in view.pairs(s) {
            if res(y) {
                out.push([y, v.type_, o]);
            }
        }
    }
    if p == v.inverse_of && iri(o) && iri(s) {
        for (x, y) in view.pairs(s) {
            if res(y) {
                out.push([y, o, x]);
            }
        }
        for (x, y) in view.pairs(o) {
            if res(y) {
                out.push([y, s, x]);
            }
        }
    }
    // Rules where `f` is the data fact `(s p o)` of any property.
    for q in view.objects(p, v.sub_property_of) {
        if iri(q) {
            out.push([s, q, o]);
        }
    }
    for c in view.objects(p, v.domain) {
        if res(c) {
            out.push([s, v.type_, c]);
        }
    }
    if res(o) {
        for c in view.objects(p, v.range) {
            if res(c) {
                out.push([o, v.type_, c]);
            }
        }
        for q in view
            .objects(p, v.inverse_of)
            .chain(view.subjects(v.inverse_of, p))
        {
            if iri(q) {
                out.push([o, q, s]);
            }
        }
        if view.contains(&[p, v.type_, v.symmetric]) {
            out.push([o, p, s]);
        }
    }
    if view.contains(&[p, v.type_, v.transitive]) {
        for z in view.objects(o, p) {
            out.push([s, p, z]);
        }
        for w in view.subjects(p, s) {
            out.push([w, p, o]);
        }
    }
    if p == v.looks_at && view.contains(&[s, v.points_at, o]) {
        out.push([s, v.focuses_on, o]);
    }
    if p == v.points_at && view.contains(&[s, v.looks_at, o]) {
        out.push([s, v.focuses_on, o]);
    }
}

/// Whether `h` follows in one rule step from the facts in `view` (which
/// must not hold `h` itself for the answer to mean anything).
pub(crate) fn derivable(h: Fact, view: View<'_>, v: &Vocab, terms: &Interner) -> bool {
    let [s, p, o] = h;
    if p == v.type_ {
        if view
            .objects(s, v.type_)
            .any(|c| view.contains(&[c, v.sub_class_of, o]))
        {
            return true;
        }
        if view
            .subjects(v.domain, o)
            .any(|q| view.has_any_object(s, q))
        {
            return true;
        }
        if view
            .subjects(v.range, o)
            .any(|q| view.has_any_subject(q, s))
        {
            return true;
        }
    }
    if p == v.sub_class_of {
        if view.contains(&[s, v.equivalent_class, o]) || view.contains(&[o, v.equivalent_class, s])
        {
            return true;
        }
        if view
            .objects(s, v.sub_class_of)
            .any(|d| view.contains(&[d, v.sub_class_of, o]))
        {
            return true;
        }
    }
    if p == v.sub_property_of {
        if view.contains(&[s, v.equivalent_property, o])
            || view.contains(&[o, v.equivalent_property, s])
        {
            return true;
        }
        if view
            .objects(s, v.sub_property_of)
            .any(|q| view.contains(&[q, v.sub_property_of, o]))
        {
            return true;
        }
    }
    if view
        .subjects(v.sub_property_of, p)
        .any(|q| view.contains(&[s, q, o]))
    {
        return true;
    }
    if terms.is_resource(o) {
        let inverse = view
            .objects(p, v.inverse_of)
            .chain(view.subjects(v.inverse_of, p))
            .any(|q| view.contains(&[o, q, s]));
        if inverse {
            return true;
        }
        if view.contains(&[p, v.type_, v.symmetric]) && view.contains(&[o, p, s]) {
            return true;
        }
    }
    if view.contains(&[p, v.type_, v.transitive])
        && view.objects(s, p).any(|z| view.contains(&[z, p, o]))
    {
        return true;
    }
    p == v.focuses_on && view.contains(&[s, v.looks_at, o]) && view.contains(&[s, v.points_at, o])
}

/// Adds `seeds` to `local` and everything they entail over `base`;
/// returns every fact that was not in `local` before, seeds included.
pub(crate) fn saturate(
    base: &FactIndex,
    local: &mut FactIndex,
    seeds: impl IntoIterator<Item = Fact>,
    v: &Vocab,
    terms: &Interner,
) -> Vec<Fact> {
    let mut added = Vec::new();
    let mut queue = Vec::new();
    for f in seeds {
        if local.insert(f) {
            added.push(f);
            queue.push(f);
        }
    }
    propagate(base, local, queue, &mut added, v, terms);
    added
}

fn propagate(
    base: &FactIndex,
    local: &mut FactIndex,
    mut queue: Vec<Fact>,
    added: &mut Vec<Fact>,
    v: &Vocab,
    terms: &Interner,
) {
    let mut heads = Vec::new();
    while let Some(f) = queue.pop() {
        heads.clear();
        consequences(f, View { base, local }, v, terms, &mut heads);
        for &h in &heads {
            if !base.contains(&h) && local.insert(h) {
                added.push(h);
                queue.push(h);
            }
        }
    }
}

/// Removes `gone` from `local` with everything that no longer follows
/// (delete and rederive). `kept(f)` says whether a fact stays regardless
/// (it is still asserted). Returns the facts that left `local`.
pub(crate) fn retract(
    base: &FactIndex,
    local: &mut FactIndex,
    gone: impl IntoIterator<Item = Fact>,
    kept: &dyn Fn(&Fact) -> bool,
    v: &Vocab,
    terms: &Interner,
) -> Vec<Fact> {
    // 1. Over-delete: everything with a derivation that uses a gone fact.
    let mut doomed: HashSet<Fact> = HashSet::new();
    let mut queue = Vec::new();
    for f in gone {
        if local.contains(&f) && !kept(&f) && doomed.insert(f) {
            queue.push(f);
        }
    }
    let mut heads = Vec::new();
    while let Some(f) = queue.pop() {
        heads.clear();
        consequences(f, View { base, local }, v, terms, &mut heads);
        for &h in &heads {
            if local.contains(&h) && !kept(&h) && doomed.insert(h) {
                queue.push(h);
            }
        }
    }
    for f in &doomed {
        local.remove(f);
    }
    // 2. Rederive what still has a derivation from what is left.
    let back: Vec<Fact> = doomed
        .iter()
        .copied()
        .filter(|f| derivable(*f, View { base, local }, v, terms))
        .collect();
    let mut restored = Vec::new();
    for &f in &back {
        if local.insert(f) {
            restored.push(f);
        }
    }
    let mut more = Vec::new();
    propagate(base, local, restored, &mut more, v, terms);
    doomed.into_iter().filter(|f| !local.contains(f)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use oxigraph::model::{Literal, Term};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// Random adds and removes, each followed by a comparison of the
    /// incrementally maintained closure with one computed from scratch:
    /// the DRed removal and the semi-naive addition must agree with the
    /// rules applied to the asserted facts alone.
    #[test]
    fn incremental_closure_equals_closure_from_scratch() {
        let mut terms = Interner::default();
        let v = Vocab::new(&mut terms);
        let entities: Vec<Id> = (0..5)
            .map(|i| terms.intern_iri(&format!("http://x/e{i}")))
            .collect();
        let classes: Vec<Id> = (0..4)
            .map(|i| terms.intern_iri(&format!("http://x/C{i}")))
            .collect();
        let props: Vec<Id> = (0..3)
            .map(|i| terms.intern_iri(&format!("http://x/p{i}")))
            .collect();
        let literal = terms.intern(&Term::Literal(Literal::new_simple_literal("lit")));
        let base = FactIndex::default();
        for seed in 0..12u64 {
            let mut rng = StdRng::seed_from_u64(seed);
            let mut asserted: HashSet<Fact> = HashSet::new();
            let mut local = FactIndex::default();
            for _ in 0..120 {
                let pick = |rng: &mut StdRng, xs: &[Id]| xs[rng.random_range(0..xs.len())];
                let f: Fact = match rng.random_range(0..10) {
                    0 => [pick(&mut rng, &entities), v.type_, pick(&mut rng, &classes)],
                    1 => [
                        pick(&mut rng, &classes),
                        v.sub_class_of,
                        pick(&mut rng, &classes),
                    ],
                    2 => [
                        pick(&mut rng, &props),
                        v.sub_property_of,
                        pick(&mut rng, &props),
                    ],
                    3 => {
                        let c = [v.symmetric, v.transitive][rng.random_range(0..2)];
                        [pick(&mut rng, &props), v.type_, c]
                    }
                    4 => [pick(&mut rng, &props), v.inverse_of, pick(&mut rng, &props)],
                    5 => {
                        let d = [v.domain, v.range][rng.random_range(0..2)];
                        [pick(&mut rng, &props), d, pick(&mut rng, &classes)]
                    }
                    6 => [pick(&mut rng, &entities), pick(&mut rng, &props), literal],
                    7 => [
                        pick(&mut rng, &entities),
                        [v.looks_at, v.points_at][rng.random_range(0..2)],
                        pick(&mut rng, &entities),
                    ],
                    _ => [
                        pick(&mut rng, &entities),
                        pick(&mut rng, &props),
                        pick(&mut rng, &entities),
                    ],
                };
                let remove = !asserted.is_empty() && rng.random_range(0..3) == 0;
                if remove {
                    let mut all: Vec<Fact> = asserted.iter().copied().collect();
                    all.sort_unstable();
                    let gone = all[rng.random_range(0..all.len())];
                    asserted.remove(&gone);
                    let keep = asserted.clone();
                    retract(&base, &mut local, [gone], &|f| keep.contains(f), &v, &terms);
                } else if asserted.insert(f) {
                    saturate(&base, &mut local, [f], &v, &terms);
                }
                let mut fresh = FactIndex::default();
                saturate(&base, &mut fresh, asserted.iter().copied(), &v, &terms);
                let mut got: Vec<Fact> = local.iter().copied().collect();
                let mut want: Vec<Fact> = fresh.iter().copied().collect();
                got.sort_unstable();
                want.sort_unstable();
                assert_eq!(
                    got, want,
                    "seed {seed}: incremental and fresh closures differ"
                );
            }
        }
    }
}
