//! Categorization over a model (seed 001, section 2.5.3): label lookup by
//! language, classes and instances, common ancestors, and the best
//! discriminant between candidates ("the yellow one or the green one?").
//!
//! The one thing to know: these read the model's materialized closure
//! (asserted, inferred and the ontology's closure) directly from the fact
//! indexes rather than through SPARQL, so "instances of Tableware" already
//! includes every Mug once `Mug subClassOf Tableware` is known, and answers
//! are sorted so that they are the same on every run.

use super::terms::Id;
use super::{Kb, KbError, ModelId};
use oxigraph::model::Term;
use std::collections::{BTreeMap, BTreeSet, HashSet};

/// What a looked-up resource is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ResourceKind {
    Class,
    Property,
    Instance,
}

/// A resource a label lookup found.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Found {
    pub resource: Term,
    pub kind: ResourceKind,
}

/// The property that best tells candidates apart, and each candidate's
/// distinguishing values of it (values every candidate shares left out).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Discriminant {
    pub property: Term,
    /// Candidate, then its values; in the order the candidates were given.
    pub values: Vec<(Term, Vec<Term>)>,
    /// True when every candidate has a value and no two share the same set.
    pub complete: bool,
}

/// How well a property splits candidates, best first when compared:
/// (tells all apart, no shared values, groups, candidates with a value,
/// not rdf:type, asserted values).
type Score = (bool, bool, usize, usize, bool, usize);

const IGNORED_FOR_DISCRIMINATION: [&str; 4] = [
    "http://www.w3.org/2000/01/rdf-schema#comment",
    "http://www.w3.org/2002/07/owl#sameAs",
    "http://www.w3.org/2002/07/owl#differentFrom",
    "http://www.w3.org/2000/01/rdf-schema#seeAlso",
];

impl Kb {
    /// Resources with a label equal (ignoring case) to `label`, in `lang`
    /// when given: `lookup(&me, "banane", Some("fr"))` finds `kb:Banana`.
    pub fn lookup(
        &mut self,
        model: &ModelId,
        label: &str,
        lang: Option<&str>,
    ) -> Result<Vec<Found>, KbError> {
        self.expire_due()?;
        let Some(mi) = self.model_for_read(model) else {
            return Ok(Vec::new());
        };
        let want = label.to_lowercase();
        let view = self.view(mi);
        let mut found = HashSet::new();
        for (r, l) in view.pairs(self.vocab.label) {
            let Term::Literal(lit) = self.terms.term(l) else {
                continue;
            };
            if lit.value().to_lowercase() != want {
                continue;
            }
            let lang_ok = match lang {
                None => true,
                Some(want) => lit.language().is_some_and(|have| {
                    have.eq_ignore_ascii_case(want)
                        || have
                            .to_ascii_lowercase()
                            .starts_with(&format!("{}-", want.to_ascii_lowercase()))
                }),
            };
            if lang_ok {
                found.insert(Found {
                    resource: self.terms.term(r).clone(),
                    kind: self.kind_of(mi, r),
                });
            }
        }
        let mut found: Vec<Found> = found.into_iter().collect();
        found.sort_by_cached_key(|f| (f.kind, f.resource.to_string()));
        Ok(found)
    }

    /// Every class `x` is an instance of, inherited ones included.
    pub fn classes_of(&mut self, model: &ModelId, x: &str) -> Result<Vec<Term>, KbError> {
        let x = self.parse_term(x)?;
        self.expire_due()?;
        let (Some(mi), Some(id)) = (self.model_for_read(model), self.terms.get(&x)) else {
            return Ok(Vec::new());
        };
        let ids: BTreeSet<Id> = self.view(mi).objects(id, self.vocab.type_).collect();
        Ok(self.sorted_terms(ids))
    }

    /// Every instance of a class, through subclasses too.
    pub fn instances_of(&mut self, model: &ModelId, class: &str) -> Result<Vec<Term>, KbError> {
        let class = self.parse_term(class)?;
        self.expire_due()?;
        let (Some(mi), Some(id)) = (self.model_for_read(model), self.terms.get(&class)) else {
            return Ok(Vec::new());
        };
        let ids: BTreeSet<Id> = self.view(mi).subjects(self.vocab.type_, id).collect();
        Ok(self.sorted_terms(ids))
    }

    /// The most specific classes both `a` and `b` belong to (for
    /// instances) or are subclasses of (for classes).
    pub fn common_ancestors(
        &mut self,
        model: &ModelId,
        a: &str,
        b: &str,
    ) -> Result<Vec<Term>, KbError> {
        let (a, b) = (self.parse_term(a)?, self.parse_term(b)?);
        self.expire_due()?;
        let (Some(mi), Some(a), Some(b)) = (
            self.model_for_read(model),
            self.terms.get(&a),
            self.terms.get(&b),
        ) else {
            return Ok(Vec::new());
        };
        let common: BTreeSet<Id> = self
            .ancestors(mi, a)
            .intersection(&self.ancestors(mi, b))
            .copied()
            .collect();
        let view = self.view(mi);
        let sc = self.vocab.sub_class_of;
        let lowest: BTreeSet<Id> = common
            .iter()
            .copied()
            .filter(|c| {
                !common.iter().any(|d| {
                    d != c && view.contains(&[*d, sc, *c]) && !view.contains(&[*c, sc, *d])
                })
            })
            .collect();
        Ok(self.sorted_terms(lowest))
    }

    /// The property whose values split `candidates` best in a model:
    /// first one that tells every candidate apart with values no two share
    /// (hasColor yellow / green), then the one making the most groups.
    /// `None` when no property separates any two candidates.
    pub fn best_discriminant(
        &mut self,
        model: &ModelId,
        candidates: &[&str],
    ) -> Result<Option<Discriminant>, KbError> {
        let terms: Vec<Term> = candidates
            .iter()
            .map(|c| self.parse_term(c))
            .collect::<Result<_, _>>()?;
        self.expire_due()?;
        let Some(mi) = self.model_for_read(model) else {
            return Ok(None);
        };
        if terms.len() < 2 {
            return Ok(None);
        }
        let ids: Vec<Option<Id>> = terms.iter().map(|t| self.terms.get(t)).collect();
        // property -> per candidate, its values
        let mut table: BTreeMap<Id, Vec<BTreeSet<Id>>> = BTreeMap::new();
        let m = &self.models[mi];
        let mut asserted_count: BTreeMap<Id, usize> = BTreeMap::new();
        for (i, id) in ids.iter().enumerate() {
            let Some(id) = id else { continue };
            for f in m
                .closure
                .iter()
                .chain(self.base.iter())
                .filter(|f| f[0] == *id)
            {
                table
                    .entry(f[1])
                    .or_insert_with(|| vec![BTreeSet::new(); ids.len()])[i]
                    .insert(f[2]);
                if m.asserted.contains_key(f) {
                    *asserted_count.entry(f[1]).or_default() += 1;
                }
            }
        }
        let mut best: Option<(Score, Id)> = None;
        for (p, sets) in &table {
            let name = match self.terms.term(*p) {
                Term::NamedNode(n) => n.as_str().to_owned(),
                _ => continue,
            };
            if IGNORED_FOR_DISCRIMINATION.contains(&name.as_str()) {
                continue;
            }
            let covered = sets.iter().filter(|s| !s.is_empty()).count();
            let groups: BTreeSet<&BTreeSet<Id>> = sets.iter().collect();
            if groups.len() < 2 {
                continue;
            }
            let complete = covered == sets.len() && groups.len() == sets.len();
            let valued: Vec<&BTreeSet<Id>> = sets.iter().filter(|s| !s.is_empty()).collect();
            let disjoint = valued
                .iter()
                .enumerate()
                .all(|(i, a)| valued[i + 1..].iter().all(|b| a.is_disjoint(b)));
            let not_type = *p != self.vocab.type_;
            let score = (
                complete,
                disjoint,
                groups.len(),
                covered,
                not_type,
                asserted_count.get(p).copied().unwrap_or(0),
            );
            // Ties keep the first property in id order, which is stable
            // for a given base; better scores replace it.
            if best.as_ref().is_none_or(|(s, _)| score > *s) {
                best = Some((score, *p));
            }
        }
        let Some(((complete, ..), p)) = best else {
            return Ok(None);
        };
        let sets = &table[&p];
        let shared: BTreeSet<Id> = sets.iter().skip(1).fold(sets[0].clone(), |acc, s| {
            acc.intersection(s).copied().collect()
        });
        let values = terms
            .iter()
            .zip(sets)
            .map(|(t, s)| {
                (
                    t.clone(),
                    self.sorted_terms(s.difference(&shared).copied().collect()),
                )
            })
            .collect();
        Ok(Some(Discriminant {
            property: self.terms.term(p).clone(),
            values,
            complete,
        }))
    }

    fn model_for_read(&self, model: &ModelId) -> Option<usize> {
        self.model_index.get(model).copied()
    }

    fn sorted_terms(&self, ids: BTreeSet<Id>) -> Vec<Term> {
        let mut out: Vec<Term> = ids
            .into_iter()
            .map(|i| self.terms.term(i).clone())
            .collect();
        out.sort_by_cached_key(ToString::to_string);
        out
    }

    /// A class's superclasses (itself included), or an instance's classes.
    fn ancestors(&self, mi: usize, x: Id) -> BTreeSet<Id> {
        let view = self.view(mi);
        if self.kind_of(mi, x) == ResourceKind::Class {
            let mut out: BTreeSet<Id> = view.objects(x, self.vocab.sub_class_of).collect();
            out.insert(x);
            out
        } else {
            view.objects(x, self.vocab.type_).collect()
        }
    }

    fn kind_of(&self, mi: usize, r: Id) -> ResourceKind {
        let v = &self.vocab;
        let view = self.view(mi);
        let typed = |c: Id| view.contains(&[r, v.type_, c]);
        if typed(v.owl_class)
            || typed(v.rdfs_class)
            || view.objects(r, v.sub_class_of).next().is_some()
            || view.subjects(v.sub_class_of, r).next().is_some()
            || view.subjects(v.type_, r).next().is_some()
        {
            return ResourceKind::Class;
        }
        let property_types = [
            v.rdf_property,
            v.object_property,
            v.datatype_property,
            v.functional,
            v.symmetric,
            v.transitive,
        ];
        if property_types.iter().any(|c| typed(*c))
            || view.objects(r, v.sub_property_of).next().is_some()
            || view.objects(r, v.domain).next().is_some()
            || view.objects(r, v.range).next().is_some()
        {
            return ResourceKind::Property;
        }
        ResourceKind::Instance
    }
}
