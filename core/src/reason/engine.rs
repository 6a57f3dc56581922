//! The reasoner's fast path: the ontology (TBox) closed once by
//! `reasonable`, compiled into lookup tables, and instance data materialized
//! over those tables by a worklist fixpoint on interned terms.
//!
//! Rules applied to instance data, as `reasonable` 0.5.0-a1 applies them
//! (same conclusions, same diagnostic messages): every subject is an
//! `owl:Thing`; prp-dom, prp-rng, prp-spo1 (with prp-eqp1/2), prp-inv1/2,
//! prp-symp, prp-trp; cax-sco (with cax-eqc1/2),
//! cls-int1, cls-int2, cls-uni, cls-hv1, cls-hv2, cls-avf, cls-svf1,
//! cls-svf2; fleetkb's `kb:propertyConjunctionOf` rules; the checks cax-dw,
//! prp-pdw, prp-irp, prp-asyp, cls-nothing2, ill-formed `xsd:integer` /
//! `xsd:int` literals and datatype range clashes; and fleetkb's functional
//! property diagnostics. Not prp-spo2 (property chains): the workspace
//! builds `reasonable` without its `prp-spo2` feature, so neither path
//! applies chains.
//!
//! A [`Layer`] adds facts semi-naively (each new fact fires the rules of
//! its property and class against the indexes) and removes them by delete
//! and rederive ([`Layer::retract`]): the same rule code runs in a
//! collecting mode to over-delete, then the facts around the removed
//! ones' nodes are fired again. That works because every rule's head
//! shares its subject or object with a node of one of its body facts
//! ([`node_keys`]); a new rule must keep that true, and core's
//! `reason_fast` test checks add-then-remove for every rule.
//!
//! The one thing to know before changing it: the tables are only valid while
//! the data adds no schema. Asserted schema triples are routed to the
//! tables by the caller ([`is_schema_triple`], then the TBox part is
//! compiled again); a derived triple that would change them
//! (`rdfs:subClassOf`, `owl:inverseOf`, list cells of the ontology,
//! `owl:sameAs`, a property typed `owl:TransitiveProperty`, ...) aborts the
//! fast path with [`Abort`], and the caller reasons with the full
//! `reasonable` pass instead. The compiled ontology checks itself once: the
//! tables re-derive the TBox closure, and if they conclude anything
//! `reasonable` did not, the fast path is switched off for that ontology.

use super::{Diagnostic, Inference};
use oxigraph::model::{Literal, NamedNodeRef, Term, TermRef, Triple};
use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::hash::Hasher;
use std::ops::Deref;

/// An interned term.
pub(super) type Id = u32;
/// An interned triple (subject, predicate, object).
pub(super) type Fact = (Id, Id, Id);

pub(super) use crate::fxhash::{FastMap, FastSet, FxHasher};

// ---------------------------------------------------------------------------
// Vocabulary: interned first, so their ids are their positions here.

const RDF: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#";
const XSD_STRING: &str = "http://www.w3.org/2001/XMLSchema#string";
const XSD_INTEGER: &str = "http://www.w3.org/2001/XMLSchema#integer";
const XSD_INT: &str = "http://www.w3.org/2001/XMLSchema#int";
const RDF_LANG_STRING: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#langString";
const RDF_XML_LITERAL: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#XMLLiteral";

const VOCAB: [&str; 33] = [
    "http://www.w3.org/1999/02/22-rdf-syntax-ns#type",
    "http://www.w3.org/2002/07/owl#Thing",
    "http://www.w3.org/2002/07/owl#Nothing",
    "http://www.w3.org/2002/07/owl#Class",
    "http://www.w3.org/1999/02/22-rdf-syntax-ns#first",
    "http://www.w3.org/1999/02/22-rdf-syntax-ns#rest",
    "http://www.w3.org/1999/02/22-rdf-syntax-ns#nil",
    // Schema predicates (SCHEMA_FIRST..=SCHEMA_LAST).
    "http://www.w3.org/2000/01/rdf-schema#subClassOf",
    "http://www.w3.org/2000/01/rdf-schema#subPropertyOf",
    "http://www.w3.org/2002/07/owl#equivalentClass",
    "http://www.w3.org/2002/07/owl#equivalentProperty",
    "http://www.w3.org/2002/07/owl#sameAs",
    "http://www.w3.org/2000/01/rdf-schema#domain",
    "http://www.w3.org/2000/01/rdf-schema#range",
    "http://www.w3.org/2002/07/owl#inverseOf",
    "http://www.w3.org/2002/07/owl#intersectionOf",
    "http://www.w3.org/2002/07/owl#unionOf",
    "http://www.w3.org/2002/07/owl#hasValue",
    "http://www.w3.org/2002/07/owl#onProperty",
    "http://www.w3.org/2002/07/owl#someValuesFrom",
    "http://www.w3.org/2002/07/owl#allValuesFrom",
    "http://www.w3.org/2002/07/owl#disjointWith",
    "http://www.w3.org/2002/07/owl#propertyDisjointWith",
    "http://www.w3.org/2002/07/owl#complementOf",
    "http://www.w3.org/2002/07/owl#propertyChainAxiom",
    super::PROPERTY_CONJUNCTION_OF,
    // Property characteristics (META_FIRST..=META_LAST).
    "http://www.w3.org/2002/07/owl#SymmetricProperty",
    "http://www.w3.org/2002/07/owl#TransitiveProperty",
    "http://www.w3.org/2002/07/owl#IrreflexiveProperty",
    "http://www.w3.org/2002/07/owl#AsymmetricProperty",
    "http://www.w3.org/2002/07/owl#FunctionalProperty",
    "http://www.w3.org/2002/07/owl#InverseFunctionalProperty",
    // Kept last: not a schema term, used to check it is interned.
    "http://www.w3.org/2002/07/owl#Ontology",
];
const TYPE: Id = 0;
const THING: Id = 1;
const NOTHING: Id = 2;
const CLASS: Id = 3;
const FIRST: Id = 4;
const REST: Id = 5;
const NIL: Id = 6;
const SUB_CLASS_OF: Id = 7;
const SUB_PROPERTY_OF: Id = 8;
const EQUIVALENT_CLASS: Id = 9;
const EQUIVALENT_PROPERTY: Id = 10;
const SAME_AS: Id = 11;
const DOMAIN: Id = 12;
const RANGE: Id = 13;
const INVERSE_OF: Id = 14;
const INTERSECTION_OF: Id = 15;
const UNION_OF: Id = 16;
const HAS_VALUE: Id = 17;
const ON_PROPERTY: Id = 18;
const SOME_VALUES_FROM: Id = 19;
const ALL_VALUES_FROM: Id = 20;
const DISJOINT_WITH: Id = 21;
const PROPERTY_DISJOINT_WITH: Id = 22;
const CONJUNCTION: Id = 25;
const SCHEMA_FIRST: Id = SUB_CLASS_OF;
const SCHEMA_LAST: Id = CONJUNCTION;
const SYMMETRIC: Id = 26;
const TRANSITIVE: Id = 27;
const IRREFLEXIVE: Id = 28;
const ASYMMETRIC: Id = 29;
const FUNCTIONAL: Id = 30;
const INVERSE_FUNCTIONAL: Id = 31;
const META_FIRST: Id = SYMMETRIC;
const META_LAST: Id = INVERSE_FUNCTIONAL;

const NONE: u32 = u32::MAX;

/// Why the fast path cannot answer; the caller runs the full pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Abort {
    /// A triple would change the compiled ontology tables.
    Schema,
    /// An `rdf:XMLLiteral` needs the XML well-formedness check `reasonable`
    /// makes.
    XmlLiteral,
}

// ---------------------------------------------------------------------------
// Terms

fn term_hash(t: TermRef<'_>) -> u64 {
    let mut h = FxHasher::default();
    match t {
        TermRef::NamedNode(n) => {
            h.write_u8(0);
            h.write(n.as_str().as_bytes());
        }
        TermRef::BlankNode(b) => {
            h.write_u8(1);
            h.write(b.as_str().as_bytes());
        }
        TermRef::Literal(l) => {
            h.write_u8(2);
            h.write(l.value().as_bytes());
            match l.language() {
                Some(lang) => {
                    h.write_u8(3);
                    h.write(lang.as_bytes());
                }
                None => {
                    h.write_u8(4);
                    h.write(l.datatype().as_str().as_bytes());
                }
            }
        }
    }
    h.finish()
}

/// Interned terms with their N-Triples text; ids start at `offset`.
#[derive(Debug, Default)]
struct Dict {
    offset: Id,
    terms: Vec<Term>,
    text: Vec<String>,
    table: FastMap<u64, Id>,
    /// Ids whose hash collided with an earlier term's.
    overflow: Vec<(u64, Id)>,
}

impl Dict {
    fn with_offset(offset: Id) -> Self {
        Dict {
            offset,
            ..Dict::default()
        }
    }

    fn len(&self) -> usize {
        self.terms.len()
    }

    fn term(&self, id: Id) -> &Term {
        &self.terms[(id - self.offset) as usize]
    }

    fn find(&self, t: TermRef<'_>, h: u64) -> Option<Id> {
        let &first = self.table.get(&h)?;
        if self.term(first).as_ref() == t {
            return Some(first);
        }
        self.overflow
            .iter()
            .find(|(oh, id)| *oh == h && self.term(*id).as_ref() == t)
            .map(|(_, id)| *id)
    }

    fn insert(&mut self, t: TermRef<'_>, h: u64) -> Id {
        let id = self.offset + self.terms.len() as Id;
        let term = t.into_owned();
        self.text.push(term.to_string());
        self.terms.push(term);
        match self.table.entry(h) {
            std::collections::hash_map::Entry::Occupied(_) => self.overflow.push((h, id)),
            std::collections::hash_map::Entry::Vacant(v) => {
                v.insert(id);
            }
        }
        id
    }

    fn intern(&mut self, t: TermRef<'_>) -> Id {
        let h = term_hash(t);
        match self.find(t, h) {
            Some(id) => id,
            None => self.insert(t, h),
        }
    }
}

fn is_literal(t: &Term) -> bool {
    matches!(t, Term::Literal(_))
}

// ---------------------------------------------------------------------------
// Facts

/// A set of facts with the two indexes joins need, kept only for the
/// predicates that join (`indexed` in [`PropRules`]).
#[derive(Debug, Default)]
struct Store {
    facts: FastSet<Fact>,
    /// (subject, predicate) -> objects.
    out: FastMap<(Id, Id), Vec<Id>>,
    /// (predicate, object) -> subjects.
    inn: FastMap<(Id, Id), Vec<Id>>,
}

impl Store {
    fn index(&mut self, (s, p, o): Fact) {
        self.out.entry((s, p)).or_default().push(o);
        self.inn.entry((p, o)).or_default().push(s);
    }

    fn unindex(&mut self, (s, p, o): Fact) {
        drop_value(&mut self.out, (s, p), o);
        drop_value(&mut self.inn, (p, o), s);
    }
}

/// Removes one `value` from the list under `key` (order is not kept).
fn drop_value<K: std::hash::Hash + Eq, V: PartialEq + Copy>(
    map: &mut FastMap<K, Vec<V>>,
    key: K,
    value: V,
) {
    if let Some(list) = map.get_mut(&key) {
        if let Some(i) = list.iter().position(|&x| x == value) {
            list.swap_remove(i);
        }
        if list.is_empty() {
            map.remove(&key);
        }
    }
}

/// Facts by the nodes they touch: their subject, and their object unless
/// the fact is a typing (a class is not a node any rule derives about
/// from its instances). Every rule's head shares its subject or object
/// with such a node of one of its body facts, which is what lets a
/// removal re-derive by re-firing the facts around the removed ones.
type NodeIndex = FastMap<Id, Vec<Fact>>;

fn node_keys((s, p, o): Fact) -> [Id; 2] {
    if p == TYPE || o == s {
        [s, NONE]
    } else {
        [s, o]
    }
}

fn index_node(nodes: &mut NodeIndex, f: Fact) {
    for n in node_keys(f) {
        if n != NONE {
            nodes.entry(n).or_default().push(f);
        }
    }
}

fn unindex_node(nodes: &mut NodeIndex, f: Fact) {
    for n in node_keys(f) {
        if n != NONE {
            drop_value(nodes, n, f);
        }
    }
}

impl Store {
    fn node_index(&self) -> NodeIndex {
        let mut nodes = NodeIndex::default();
        for &f in &self.facts {
            index_node(&mut nodes, f);
        }
        nodes
    }
}

/// Which datatype a property's range is, for the checks `reasonable` makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RangeKind {
    String,
    Integer,
    Int,
    LangString,
    XmlLiteral,
    /// Another XSD or RDF datatype: only IRIs and blank nodes clash.
    Other,
}

/// What the ontology says about one property.
#[derive(Debug, Default)]
struct PropRules {
    /// Changes the tables when used in data.
    schema: bool,
    /// Joined on: its facts go in the store's indexes.
    indexed: bool,
    domain: Vec<Id>,
    range: Vec<Id>,
    /// Superproperties, transitively, equivalents included, itself not.
    sup: Vec<Id>,
    inverse: Vec<Id>,
    symmetric: bool,
    transitive: bool,
    irreflexive: bool,
    asymmetric: bool,
    functional: bool,
    inverse_functional: bool,
    /// cls-hv2: (value, restriction).
    has_value: Vec<(Id, Id)>,
    /// cls-avf: (restriction, filler).
    all_values: Vec<(Id, Id)>,
    /// cls-svf1/2: (restriction, filler).
    some_values: Vec<(Id, Id)>,
    /// prp-pdw: (p1, p2) pairs this property is in.
    disjoint: Vec<(Id, Id)>,
    /// Conjunction rules with the property in their body.
    conjunctions: Vec<u32>,
    /// Datatype ranges (XSD or RDF namespace).
    datatype_ranges: Vec<(Id, RangeKind)>,
}

/// What the ontology says about one class.
#[derive(Debug, Default)]
struct ClassRules {
    /// A property characteristic (`owl:TransitiveProperty`, ...).
    meta: bool,
    /// Superclasses, transitively, equivalents included, itself not.
    sup: Vec<Id>,
    /// cls-int2: members of its intersection lists.
    members: Vec<Id>,
    /// cls-int1: intersections it is a member of.
    in_intersections: Vec<u32>,
    /// cls-uni: unions it is a member of.
    in_unions: Vec<Id>,
    /// cls-hv1: (property, value).
    has_value: Vec<(Id, Id)>,
    /// cls-avf: (property, filler).
    all_values: Vec<(Id, Id)>,
    /// cls-svf1 with this class as filler: (restriction, property).
    filler_of: Vec<(Id, Id)>,
    /// cax-dw: (c1, c2) pairs this class is in.
    disjoint: Vec<(Id, Id)>,
}

/// Functional clash key: (inverse functional, node, property).
type ClashKey = (bool, Id, Id);

/// The ontology closed and compiled; built once per [`super::Reasoner`].
pub(super) struct Compiled {
    supported: bool,
    dict: Dict,
    store: Store,
    props: Vec<u32>,
    prop_rules: Vec<PropRules>,
    classes: Vec<u32>,
    class_rules: Vec<ClassRules>,
    /// (intersection class, members).
    intersections: Vec<(Id, Vec<Id>)>,
    /// (head, body) of `kb:propertyConjunctionOf` rules.
    conjunctions: Vec<(Id, Vec<Id>)>,
    /// What reasoning over the ontology alone infers, sorted.
    output: Vec<Fact>,
    output_triples: Vec<Triple>,
    output_set: FastSet<Fact>,
    /// Diagnostics of `reasonable` on the ontology alone.
    diagnostics: Vec<Diagnostic>,
    /// Functional property clashes in the ontology alone.
    clashes: BTreeMap<ClashKey, Diagnostic>,
    /// The ontology closure's facts by node, built on a layer's first
    /// removal.
    nodes: std::sync::OnceLock<NodeIndex>,
}

impl std::fmt::Debug for Compiled {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Compiled")
            .field("supported", &self.supported)
            .field("terms", &self.dict.len())
            .field("facts", &self.store.facts.len())
            .field("inferred", &self.output.len())
            .finish_non_exhaustive()
    }
}

impl Compiled {
    fn unsupported() -> Compiled {
        Compiled {
            supported: false,
            dict: Dict::default(),
            store: Store::default(),
            props: Vec::new(),
            prop_rules: Vec::new(),
            classes: Vec::new(),
            class_rules: Vec::new(),
            intersections: Vec::new(),
            conjunctions: Vec::new(),
            output: Vec::new(),
            output_triples: Vec::new(),
            output_set: FastSet::default(),
            diagnostics: Vec::new(),
            clashes: BTreeMap::new(),
            nodes: std::sync::OnceLock::new(),
        }
    }

    fn nodes(&self) -> &NodeIndex {
        self.nodes.get_or_init(|| self.store.node_index())
    }

    /// Whether the fast path can be used with this ontology.
    pub(super) fn supported(&self) -> bool {
        self.supported
    }

    fn prop(&self, p: Id) -> Option<&PropRules> {
        match self.props.get(p as usize) {
            Some(&i) if i != NONE => Some(&self.prop_rules[i as usize]),
            _ => None,
        }
    }

    fn class(&self, c: Id) -> Option<&ClassRules> {
        match self.classes.get(c as usize) {
            Some(&i) if i != NONE => Some(&self.class_rules[i as usize]),
            _ => None,
        }
    }

    fn base_len(&self) -> Id {
        self.dict.len() as Id
    }

    /// Closes the ontology with `reasonable` (as the full pass does) and
    /// compiles the closure into tables.
    pub(super) fn build(tbox: &[Triple]) -> Compiled {
        let refs: Vec<&Triple> = {
            let mut seen: HashSet<&Triple> = HashSet::with_capacity(tbox.len());
            tbox.iter().filter(|t| seen.insert(*t)).collect()
        };
        let Some(full) = super::run_full(&refs) else {
            return Compiled::unsupported();
        };
        let mut dict = Dict::with_offset(0);
        for iri in VOCAB {
            dict.intern(named_ref(iri));
        }
        let closure: Vec<Fact> = full
            .closure
            .iter()
            .map(|t| intern_triple(&mut dict, t))
            .collect();
        // The ontology's own output, exactly as the full pass builds it.
        let inference = super::inference_of(&full, &refs);
        let output: Vec<Fact> = inference
            .triples
            .iter()
            .map(|t| intern_triple(&mut dict, t))
            .collect();
        let conjunctions: Vec<(Id, Vec<Id>)> = full
            .rules
            .iter()
            .map(|r| {
                let head = dict.intern(r.head.as_ref().into());
                let body = r
                    .body
                    .iter()
                    .map(|b| dict.intern(b.as_ref().into()))
                    .collect();
                (head, body)
            })
            .collect();
        let functional: Vec<Id> = full
            .functional
            .iter()
            .map(|p| dict.intern(named_ref(p)))
            .collect();
        let inverse_functional: Vec<Id> = full
            .inverse_functional
            .iter()
            .map(|p| dict.intern(named_ref(p)))
            .collect();
        let mut c = Compiled {
            supported: true,
            dict,
            output_set: output.iter().copied().collect(),
            output,
            output_triples: inference.triples,
            diagnostics: full.engine_diagnostics.clone(),
            ..Compiled::unsupported()
        };
        c.compile(&closure, conjunctions, &functional, &inverse_functional);
        if !c.supported {
            return c;
        }
        // The tables re-derive the closure from itself: this recovers what
        // `reasonable` keeps but does not output (facts about literals), and
        // checks that the tables conclude nothing `reasonable` did not.
        let closure_set: FastSet<Fact> = closure.iter().copied().collect();
        let mut layer = Layer::new(&c, false);
        layer.assert_facts(closure.iter().copied());
        let saturated = layer.saturate();
        let extra = layer.new_facts.iter().any(|f| {
            !closure_set.contains(f)
                && !is_literal(layer.term(f.0))
                && matches!(layer.term(f.1), Term::NamedNode(_))
        });
        let Layer { store, .. } = layer;
        if saturated.is_err() || extra {
            c.supported = false;
            return c;
        }
        c.store = store;
        let keys: Vec<ClashKey> = c
            .store
            .facts
            .iter()
            .filter_map(|&(s, p, o)| {
                let r = c.prop(p)?;
                if r.functional {
                    Some((false, s, p))
                } else if r.inverse_functional {
                    Some((true, o, p))
                } else {
                    None
                }
            })
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect();
        let empty = Layer::new(&c, false);
        let clashes: BTreeMap<ClashKey, Diagnostic> = keys
            .into_iter()
            .filter_map(|k| empty.clash(k).map(|d| (k, d)))
            .collect();
        drop(empty);
        c.clashes = clashes;
        c
    }

    fn compile(
        &mut self,
        closure: &[Fact],
        conjunctions: Vec<(Id, Vec<Id>)>,
        functional: &[Id],
        inverse_functional: &[Id],
    ) {
        let n = self.dict.len();
        self.props = vec![NONE; n];
        self.classes = vec![NONE; n];
        let mut class_up: FastMap<Id, Vec<Id>> = FastMap::default();
        let mut prop_up: FastMap<Id, Vec<Id>> = FastMap::default();
        let mut firsts: FastMap<Id, Vec<Id>> = FastMap::default();
        let mut rests: FastMap<Id, Vec<Id>> = FastMap::default();
        let mut rest_in: FastMap<Id, u32> = FastMap::default();
        let mut by_pred: FastMap<Id, Vec<(Id, Id)>> = FastMap::default();
        for &(s, p, o) in closure {
            match p {
                SUB_CLASS_OF => class_up.entry(s).or_default().push(o),
                EQUIVALENT_CLASS => {
                    class_up.entry(s).or_default().push(o);
                    class_up.entry(o).or_default().push(s);
                }
                SUB_PROPERTY_OF => prop_up.entry(s).or_default().push(o),
                EQUIVALENT_PROPERTY => {
                    prop_up.entry(s).or_default().push(o);
                    prop_up.entry(o).or_default().push(s);
                }
                FIRST => firsts.entry(s).or_default().push(o),
                REST => {
                    rests.entry(s).or_default().push(o);
                    *rest_in.entry(o).or_default() += 1;
                }
                SAME_AS if s != o => {
                    // eq-* rules are not compiled.
                    self.supported = false;
                    return;
                }
                TYPE if matches!(o, FUNCTIONAL | INVERSE_FUNCTIONAL) => {
                    // Declarations are withheld from `reasonable`; a derived
                    // one would make it apply prp-fp, which is not compiled.
                    self.supported = false;
                    return;
                }
                _ => {}
            }
            by_pred.entry(p).or_default().push((s, o));
        }
        let pairs = |p: Id| by_pred.get(&p).map_or(&[][..], Vec::as_slice);

        // Lists as `reasonable` reads them (one value per cell, cells joined
        // by rdf:rest); anything irregular switches the fast path off.
        let list = |head: Id| -> Option<Vec<Id>> {
            if rest_in.get(&head).copied().unwrap_or(0) > 0 {
                return None;
            }
            let mut out = Vec::new();
            let mut seen = FastSet::default();
            let mut cell = head;
            while cell != NIL {
                if !seen.insert(cell) {
                    return None;
                }
                if cell != head && rest_in.get(&cell).copied().unwrap_or(0) != 1 {
                    return None;
                }
                match (
                    firsts.get(&cell).map(Vec::as_slice),
                    rests.get(&cell).map(Vec::as_slice),
                ) {
                    (Some([f]), Some([r])) => {
                        out.push(*f);
                        cell = *r;
                    }
                    _ => return None,
                }
            }
            Some(out)
        };

        let mut props: BTreeMap<Id, PropRules> = BTreeMap::new();
        let mut classes: BTreeMap<Id, ClassRules> = BTreeMap::new();
        for p in SCHEMA_FIRST..=SCHEMA_LAST {
            props.entry(p).or_default().schema = true;
        }
        for c in META_FIRST..=META_LAST {
            classes.entry(c).or_default().meta = true;
        }
        for (i, text) in self.dict.text.iter().enumerate() {
            if is_container_membership(text) {
                // rdf:_n axioms already in the closure: nothing to add.
                props.entry(i as Id).or_default();
            }
        }
        classes.entry(NOTHING).or_default();

        // Hierarchies, transitively.
        let closure_of = |up: &FastMap<Id, Vec<Id>>, start: Id| -> Vec<Id> {
            let mut seen: BTreeSet<Id> = BTreeSet::new();
            let mut stack: Vec<Id> = up.get(&start).cloned().unwrap_or_default();
            while let Some(x) = stack.pop() {
                if x != start && seen.insert(x) {
                    stack.extend(up.get(&x).into_iter().flatten().copied());
                }
            }
            seen.into_iter().collect()
        };
        for &c in class_up.keys() {
            let sup = closure_of(&class_up, c);
            classes.entry(c).or_default().sup = sup;
        }
        for &p in prop_up.keys() {
            let sup = closure_of(&prop_up, p);
            props.entry(p).or_default().sup = sup;
        }
        for &(p, d) in pairs(DOMAIN) {
            props.entry(p).or_default().domain.push(d);
        }
        for &(p, r) in pairs(RANGE) {
            let rules = props.entry(p).or_default();
            rules.range.push(r);
            if let Some(kind) = range_kind(&self.dict.text[r as usize]) {
                rules.datatype_ranges.push((r, kind));
            }
        }
        for &(p, q) in pairs(INVERSE_OF) {
            props.entry(p).or_default().inverse.push(q);
            props.entry(q).or_default().inverse.push(p);
        }
        for &(x, c) in pairs(TYPE) {
            let flag = match c {
                SYMMETRIC => |r: &mut PropRules| r.symmetric = true,
                TRANSITIVE => |r: &mut PropRules| {
                    r.transitive = true;
                    r.indexed = true;
                },
                IRREFLEXIVE => |r: &mut PropRules| r.irreflexive = true,
                ASYMMETRIC => |r: &mut PropRules| r.asymmetric = true,
                _ => continue,
            };
            flag(props.entry(x).or_default());
        }
        for &p in functional {
            let r = props.entry(p).or_default();
            r.functional = true;
            r.indexed = true;
        }
        for &p in inverse_functional {
            let r = props.entry(p).or_default();
            r.inverse_functional = true;
            r.indexed = true;
        }
        for &(c1, c2) in pairs(DISJOINT_WITH) {
            classes.entry(c1).or_default().disjoint.push((c1, c2));
            if c2 != c1 {
                classes.entry(c2).or_default().disjoint.push((c1, c2));
            }
        }
        for &(p1, p2) in pairs(PROPERTY_DISJOINT_WITH) {
            props.entry(p1).or_default().disjoint.push((p1, p2));
            if p2 != p1 {
                props.entry(p2).or_default().disjoint.push((p1, p2));
            }
        }

        // Class expressions.
        for &(x, l) in pairs(INTERSECTION_OF) {
            let Some(members) = list(l) else {
                self.supported = false;
                return;
            };
            if members.is_empty() {
                continue;
            }
            let i = self.intersections.len() as u32;
            classes
                .entry(x)
                .or_default()
                .members
                .extend(members.iter().copied());
            let mut distinct = members.clone();
            distinct.sort_unstable();
            distinct.dedup();
            for &m in &distinct {
                classes.entry(m).or_default().in_intersections.push(i);
            }
            self.intersections.push((x, members));
        }
        for &(u, l) in pairs(UNION_OF) {
            let Some(members) = list(l) else {
                self.supported = false;
                return;
            };
            for m in members {
                classes.entry(m).or_default().in_unions.push(u);
            }
        }
        let mut on_property: FastMap<Id, Vec<Id>> = FastMap::default();
        for &(x, p) in pairs(ON_PROPERTY) {
            on_property.entry(x).or_default().push(p);
        }
        let on = |x: Id| on_property.get(&x).cloned().unwrap_or_default();
        for &(x, y) in pairs(HAS_VALUE) {
            for p in on(x) {
                classes.entry(x).or_default().has_value.push((p, y));
                props.entry(p).or_default().has_value.push((y, x));
            }
        }
        for &(x, y) in pairs(ALL_VALUES_FROM) {
            for p in on(x) {
                classes.entry(x).or_default().all_values.push((p, y));
                let r = props.entry(p).or_default();
                r.all_values.push((x, y));
                r.indexed = true;
            }
        }
        for &(x, y) in pairs(SOME_VALUES_FROM) {
            for p in on(x) {
                classes.entry(y).or_default().filler_of.push((x, p));
                let r = props.entry(p).or_default();
                r.some_values.push((x, y));
                r.indexed = true;
            }
        }
        for (i, (_, body)) in conjunctions.iter().enumerate() {
            let mut distinct = body.clone();
            distinct.sort_unstable();
            distinct.dedup();
            for q in distinct {
                props.entry(q).or_default().conjunctions.push(i as u32);
            }
        }
        self.conjunctions = conjunctions;

        for (id, mut rules) in props {
            for v in [&mut rules.domain, &mut rules.range, &mut rules.inverse] {
                v.sort_unstable();
                v.dedup();
            }
            self.props[id as usize] = self.prop_rules.len() as u32;
            self.prop_rules.push(rules);
        }
        for (id, mut rules) in classes {
            for v in [&mut rules.members, &mut rules.in_unions] {
                v.sort_unstable();
                v.dedup();
            }
            self.classes[id as usize] = self.class_rules.len() as u32;
            self.class_rules.push(rules);
        }
    }
}

/// Whether a data triple belongs in the ontology's tables: a schema
/// predicate (`rdfs:subClassOf`, `owl:inverseOf`, ...) or a property
/// characteristic (`p a owl:TransitiveProperty`).
pub(super) fn is_schema_triple(t: &Triple) -> bool {
    let p = t.predicate.as_str();
    if VOCAB[SCHEMA_FIRST as usize..=SCHEMA_LAST as usize].contains(&p) {
        return true;
    }
    p == VOCAB[TYPE as usize]
        && matches!(&t.object, Term::NamedNode(o)
            if VOCAB[META_FIRST as usize..=META_LAST as usize].contains(&o.as_str()))
}

fn is_container_membership(text: &str) -> bool {
    text.strip_prefix('<')
        .and_then(|t| t.strip_suffix('>'))
        .and_then(|t| t.strip_prefix(RDF))
        .and_then(|t| t.strip_prefix('_'))
        .is_some_and(|n| {
            !n.is_empty()
                && n.bytes().all(|b| b.is_ascii_digit())
                && n.parse::<u64>().is_ok_and(|n| n > 0)
        })
}

/// The range kinds `reasonable` checks literals against; `None` for
/// classes and datatypes outside XSD and RDF (their clashes are dropped).
fn range_kind(text: &str) -> Option<RangeKind> {
    let iri = text.strip_prefix('<')?.strip_suffix('>')?;
    Some(match iri {
        XSD_STRING => RangeKind::String,
        XSD_INTEGER => RangeKind::Integer,
        XSD_INT => RangeKind::Int,
        RDF_LANG_STRING => RangeKind::LangString,
        RDF_XML_LITERAL => RangeKind::XmlLiteral,
        _ if iri.starts_with("http://www.w3.org/2001/XMLSchema#") || iri.starts_with(RDF) => {
            RangeKind::Other
        }
        _ => return None,
    })
}

fn integer_ok(lex: &str) -> bool {
    let digits = lex.strip_prefix(['+', '-']).unwrap_or(lex);
    !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())
}

fn int_ok(lex: &str) -> bool {
    integer_ok(lex) && lex.parse::<i32>().is_ok()
}

/// Whether a literal is in a range's value space, as `reasonable` decides;
/// `None` when it does not decide.
fn in_range(l: &Literal, kind: RangeKind) -> Option<bool> {
    let dt = l.datatype().as_str();
    Some(match kind {
        RangeKind::String => l.language().is_none() && dt == XSD_STRING,
        RangeKind::Integer => {
            (dt == XSD_INTEGER && integer_ok(l.value())) || (dt == XSD_INT && int_ok(l.value()))
        }
        RangeKind::Int => dt == XSD_INT && int_ok(l.value()),
        RangeKind::LangString => l.language().is_some(),
        RangeKind::XmlLiteral => dt == RDF_XML_LITERAL,
        RangeKind::Other => return None,
    })
}

// ---------------------------------------------------------------------------
// Materialization

/// Bit flags of a queued fact: which hierarchy expansions are already done
/// (the hierarchies are transitive, so a fact added by expanding one needs
/// no expansion of its own).
const CLASS_SUPS_DONE: u8 = 1;
const PROP_SUPS_DONE: u8 = 2;

/// Instance data materialized over a compiled ontology: the facts the
/// ontology's closure does not hold.
pub(super) struct Layer<C: Deref<Target = Compiled>> {
    c: C,
    dict: Dict,
    store: Store,
    /// Facts the caller asserted (in this layer or in the ontology's).
    asserted: FastSet<Fact>,
    /// Facts of this layer in the order they were derived.
    new_facts: Vec<Fact>,
    diagnostics: BTreeSet<Diagnostic>,
    /// Diagnostics in the order they were found (for deltas).
    diagnostic_log: Vec<Diagnostic>,
    /// Diagnostics by the nodes of the fact whose firing found them, so a
    /// removal re-checks only the nodes it touched.
    diagnostic_nodes: FastMap<Id, Vec<Diagnostic>>,
    /// Functional clash keys touched, with their current diagnostic.
    clashes: FastMap<ClashKey, Option<Diagnostic>>,
    touched_now: Vec<ClashKey>,
    queue: Vec<(Fact, u8)>,
    /// The last subject typed `owl:Thing`.
    last_thing: Id,
    check_schema: bool,
    /// The fact being fired (its nodes key the diagnostics it finds).
    firing: Fact,
    /// While a removal over-deletes: the heads rules draw, collected
    /// instead of added.
    collecting: Option<Vec<Fact>>,
    /// This layer's facts by node, built on the first removal.
    nodes: Option<NodeIndex>,
    /// Inside [`Layer::retract`].
    retracting: bool,
    /// Entries of `new_facts` removed since (or counted twice).
    stale: usize,
}

/// What [`Layer::retract`] changed.
pub(super) struct Retraction {
    /// Facts that left the layer (retracted facts included), unsorted.
    pub(super) left: Vec<Fact>,
    /// Retracted facts that still follow from the rest.
    pub(super) still_entailed: Vec<Fact>,
    /// Diagnostics found now that were not before.
    pub(super) found: Vec<Diagnostic>,
    /// Diagnostics that no longer hold.
    pub(super) resolved: Vec<Diagnostic>,
}

impl<C: Deref<Target = Compiled> + Clone> Layer<C> {
    pub(super) fn new(c: C, check_schema: bool) -> Self {
        let offset = c.base_len();
        Layer {
            c,
            dict: Dict::with_offset(offset),
            store: Store::default(),
            asserted: FastSet::default(),
            new_facts: Vec::new(),
            diagnostics: BTreeSet::new(),
            diagnostic_log: Vec::new(),
            clashes: FastMap::default(),
            touched_now: Vec::new(),
            queue: Vec::new(),
            last_thing: NONE,
            check_schema,
            diagnostic_nodes: FastMap::default(),
            firing: (NONE, NONE, NONE),
            collecting: None,
            nodes: None,
            retracting: false,
            stale: 0,
        }
    }

    fn term(&self, id: Id) -> &Term {
        if id < self.c.base_len() {
            self.c.dict.term(id)
        } else {
            self.dict.term(id)
        }
    }

    fn text(&self, id: Id) -> &str {
        if id < self.c.base_len() {
            &self.c.dict.text[id as usize]
        } else {
            &self.dict.text[(id - self.c.base_len()) as usize]
        }
    }

    fn intern(&mut self, t: TermRef<'_>) -> Id {
        let h = term_hash(t);
        if let Some(id) = self.c.dict.find(t, h) {
            return id;
        }
        match self.dict.find(t, h) {
            Some(id) => id,
            None => self.dict.insert(t, h),
        }
    }

    fn has(&self, f: Fact) -> bool {
        self.c.store.facts.contains(&f) || self.store.facts.contains(&f)
    }

    fn objects(&self, s: Id, p: Id) -> Vec<Id> {
        let mut out: Vec<Id> = Vec::new();
        for store in [&self.c.store, &self.store] {
            if let Some(v) = store.out.get(&(s, p)) {
                out.extend_from_slice(v);
            }
        }
        out
    }

    fn subjects(&self, p: Id, o: Id) -> Vec<Id> {
        let mut out: Vec<Id> = Vec::new();
        for store in [&self.c.store, &self.store] {
            if let Some(v) = store.inn.get(&(p, o)) {
                out.extend_from_slice(v);
            }
        }
        out
    }

    /// Adds a derived fact unless it is known.
    #[inline]
    fn add(&mut self, f: Fact, flags: u8) {
        if let Some(heads) = &mut self.collecting {
            if self.store.facts.contains(&f) && !self.asserted.contains(&f) {
                heads.push(f);
            }
            return;
        }
        if self.c.store.facts.contains(&f) || !self.store.facts.insert(f) {
            return;
        }
        if self.c.prop(f.1).is_some_and(|r| r.indexed) {
            self.store.index(f);
        }
        if let Some(nodes) = &mut self.nodes {
            index_node(nodes, f);
        }
        self.new_facts.push(f);
        self.queue.push((f, flags));
    }

    /// Asserts data triples; returns the facts newly asserted.
    pub(super) fn assert_triples(&mut self, data: &[Triple]) -> Vec<Fact> {
        let mut fresh = Vec::new();
        for t in data {
            let f = (
                self.intern(t.subject.as_ref().into()),
                self.intern(t.predicate.as_ref().into()),
                self.intern(t.object.as_ref()),
            );
            if self.asserted.insert(f) {
                fresh.push(f);
            }
        }
        fresh
    }

    /// Asserts facts and queues those the closure does not hold.
    fn assert_facts(&mut self, facts: impl IntoIterator<Item = Fact>) {
        for f in facts {
            self.asserted.insert(f);
            self.add(f, 0);
        }
    }

    /// Queues facts already asserted with [`Layer::assert_triples`].
    pub(super) fn queue_asserted(&mut self, facts: &[Fact]) {
        for &f in facts {
            self.add(f, 0);
        }
    }

    fn diagnose(&mut self, rule: &str, message: String) {
        if self.collecting.is_some() {
            return;
        }
        let d = Diagnostic {
            rule: rule.to_owned(),
            message,
        };
        if self.diagnostics.insert(d.clone()) {
            for n in node_keys(self.firing) {
                if n != NONE {
                    self.diagnostic_nodes.entry(n).or_default().push(d.clone());
                }
            }
            self.diagnostic_log.push(d);
        }
    }

    /// The id of a term this layer or the ontology knows, without interning.
    fn lookup(&self, t: TermRef<'_>) -> Option<Id> {
        let h = term_hash(t);
        self.c.dict.find(t, h).or_else(|| self.dict.find(t, h))
    }

    /// The facts of triples, those whose terms are all known.
    pub(super) fn known_facts(&self, data: &[Triple]) -> Vec<Fact> {
        data.iter()
            .filter_map(|t| {
                Some((
                    self.lookup(t.subject.as_ref().into())?,
                    self.lookup(t.predicate.as_ref().into())?,
                    self.lookup(t.object.as_ref())?,
                ))
            })
            .collect()
    }

    /// Everything asserted in this layer, as triples.
    pub(super) fn asserted_triples(&self) -> Vec<Triple> {
        self.asserted
            .iter()
            .filter_map(|&(s, p, o)| {
                let s = match self.term(s) {
                    Term::NamedNode(n) => oxigraph::model::NamedOrBlankNode::from(n.clone()),
                    Term::BlankNode(b) => b.clone().into(),
                    Term::Literal(_) => return None,
                };
                let Term::NamedNode(p) = self.term(p) else {
                    return None;
                };
                Some(Triple::new(s, p.clone(), self.term(o).clone()))
            })
            .collect()
    }

    /// Retracts asserted facts and everything that no longer follows,
    /// by delete and rederive: over-delete every fact with a derivation
    /// through a retracted one (the rules fired in collecting mode against
    /// the old closure), remove them, then re-fire every remaining fact
    /// around the removed ones' nodes, which brings back each removed fact
    /// that still has a derivation, and saturate. Diagnostics of those
    /// nodes are dropped and found again the same way, functional clashes
    /// of the touched keys recomputed; nothing else is looked at.
    pub(super) fn retract(&mut self, gone: &[Fact]) -> Result<Retraction, Abort> {
        let c = self.c.clone();
        // Every fact fired below was accepted when it came in (or is the
        // ontology's own): no schema check, no abort.
        let check = std::mem::replace(&mut self.check_schema, false);
        self.retracting = true;
        let result = self.retract_unchecked(&c, gone);
        self.check_schema = check;
        self.retracting = false;
        result
    }

    fn retract_unchecked(&mut self, c: &Compiled, gone: &[Fact]) -> Result<Retraction, Abort> {
        if self.nodes.is_none() {
            self.nodes = Some(self.store.node_index());
        }
        let mut doomed: FastSet<Fact> = FastSet::default();
        let mut queue: Vec<Fact> = Vec::new();
        let mut retracted: Vec<Fact> = Vec::new();
        for &f in gone {
            if self.asserted.remove(&f) {
                retracted.push(f);
                if self.store.facts.contains(&f) && doomed.insert(f) {
                    queue.push(f);
                }
            }
        }
        // 1. Over-delete.
        self.collecting = Some(Vec::new());
        let mut result = Ok(());
        while let Some(f) = queue.pop() {
            if let Err(e) = self.fire(c, f, 0) {
                result = Err(e);
                break;
            }
            let heads = std::mem::take(self.collecting.as_mut().expect("collecting"));
            for h in heads {
                if doomed.insert(h) {
                    queue.push(h);
                }
            }
        }
        self.collecting = None;
        result?;
        let mut nodes: BTreeSet<Id> = BTreeSet::new();
        for &f in &doomed {
            self.store.facts.remove(&f);
            if c.prop(f.1).is_some_and(|r| r.indexed) {
                self.store.unindex(f);
            }
            if let Some(index) = &mut self.nodes {
                unindex_node(index, f);
            }
            nodes.extend(node_keys(f).into_iter().filter(|&n| n != NONE));
            if let Some(r) = c.prop(f.1) {
                if r.functional {
                    self.touched_now.push((false, f.0, f.1));
                }
                if r.inverse_functional {
                    self.touched_now.push((true, f.2, f.1));
                }
            }
        }
        // The derived-fact log keeps removed facts until they are half of
        // it (readers skip them), so a removal does not cost the layer.
        self.stale += doomed.len();
        if self.stale > self.new_facts.len() / 2 {
            let mut seen: FastSet<Fact> = FastSet::default();
            let store = &self.store.facts;
            self.new_facts
                .retain(|f| store.contains(f) && seen.insert(*f));
            self.stale = 0;
        }
        self.last_thing = NONE;
        let mut dropped: BTreeSet<Diagnostic> = BTreeSet::new();
        for n in &nodes {
            for d in self.diagnostic_nodes.remove(n).unwrap_or_default() {
                if self.diagnostics.remove(&d) {
                    dropped.insert(d);
                }
            }
        }
        // 2. Rederive around the removed facts' nodes.
        let log_mark = self.diagnostic_log.len();
        let mut around: Vec<Fact> = Vec::new();
        for n in &nodes {
            if let Some(fs) = self.nodes.as_ref().and_then(|index| index.get(n)) {
                around.extend_from_slice(fs);
            }
            if let Some(fs) = c.nodes().get(n) {
                around.extend_from_slice(fs);
            }
        }
        for f in around {
            self.fire(c, f, 0)?;
        }
        self.saturate()?;
        let mut found: Vec<Diagnostic> = self.diagnostic_log[log_mark..]
            .iter()
            .filter(|d| !dropped.contains(*d))
            .cloned()
            .collect();
        let (fresh, gone) = self.refresh_clashes_both();
        found.extend(fresh);
        dropped.extend(gone);
        found.sort();
        found.dedup();
        let resolved = dropped
            .into_iter()
            .filter(|d| !self.diagnostics.contains(d))
            .collect();
        let left = doomed
            .into_iter()
            .filter(|f| !self.store.facts.contains(f))
            .collect();
        let still_entailed = retracted.into_iter().filter(|f| self.has(*f)).collect();
        Ok(Retraction {
            left,
            still_entailed,
            found,
            resolved,
        })
    }

    /// Applies every rule to the queued facts until nothing new appears.
    pub(super) fn saturate(&mut self) -> Result<(), Abort> {
        let c = self.c.clone();
        while let Some((f, flags)) = self.queue.pop() {
            self.fire(&c, f, flags)?;
        }
        Ok(())
    }

    fn fire(&mut self, c: &Compiled, f: Fact, flags: u8) -> Result<(), Abort> {
        let (s, p, o) = f;
        let base = c.base_len();
        if self.check_schema {
            let schema = match c.prop(p) {
                Some(r) => r.schema,
                None => p >= base && is_container_membership(self.text(p)),
            };
            let list_cell =
                matches!(p, FIRST | REST) && (s < base || (p == REST && o < base && o != NIL));
            let meta = p == TYPE && c.class(o).is_some_and(|r| r.meta);
            if schema || list_cell || meta {
                return Err(Abort::Schema);
            }
        }
        self.firing = f;
        // Facts of one subject come in runs: skip the lookup for the last.
        if self.last_thing != s || self.collecting.is_some() {
            self.add((s, TYPE, THING), 0);
            self.last_thing = s;
        }
        if let Term::Literal(l) = self.term(o) {
            let lex = l.value();
            let ill = match l.datatype().as_str() {
                XSD_INTEGER => !integer_ok(lex),
                XSD_INT => !int_ok(lex),
                RDF_XML_LITERAL if !self.retracting => return Err(Abort::XmlLiteral),
                _ => false,
            };
            if ill {
                let message = format!(
                    "ill-formed literal {} used in triple {} {} {}",
                    self.text(o),
                    self.text(s),
                    self.text(p),
                    self.text(o)
                );
                self.diagnose("rdfs-datatype", message);
            }
        }
        if let Some(r) = c.prop(p) {
            self.fire_property(c, f, flags, r);
        }
        if p == TYPE
            && let Some(r) = c.class(o)
        {
            self.fire_class(c, s, o, flags, r);
        }
        Ok(())
    }

    fn fire_property<'a>(&mut self, c: &'a Compiled, f: Fact, flags: u8, r: &'a PropRules) {
        let (s, p, o) = f;
        for &d in &r.domain {
            self.add((s, TYPE, d), 0);
        }
        for &d in &r.range {
            self.add((o, TYPE, d), 0);
        }
        if flags & PROP_SUPS_DONE == 0 {
            for &q in &r.sup {
                self.add((s, q, o), PROP_SUPS_DONE);
            }
        }
        for &q in &r.inverse {
            self.add((o, q, s), 0);
        }
        if r.symmetric {
            self.add((o, p, s), 0);
        }
        if r.transitive {
            for z in self.objects(o, p) {
                self.add((s, p, z), 0);
            }
            for x in self.subjects(p, s) {
                self.add((x, p, o), 0);
            }
        }
        for &(value, x) in &r.has_value {
            if value == o {
                self.add((s, TYPE, x), 0);
            }
        }
        for &(x, y) in &r.all_values {
            if self.has((s, TYPE, x)) {
                self.add((o, TYPE, y), 0);
            }
        }
        for &(x, y) in &r.some_values {
            if y == THING || self.has((o, TYPE, y)) {
                self.add((s, TYPE, x), 0);
            }
        }
        if r.irreflexive && s == o {
            let message = format!(
                "property {} of {} is irreflexive",
                self.text(p),
                self.text(s)
            );
            self.diagnose("prp-irp", message);
        }
        if r.asymmetric && self.has((o, p, s)) {
            for (x, y) in [(s, o), (o, s)] {
                let message = format!(
                    "property {} of {} and {} is asymmetric",
                    self.text(p),
                    self.text(x),
                    self.text(y)
                );
                self.diagnose("prp-asyp", message);
            }
        }
        for &(p1, p2) in &r.disjoint {
            let other = if p == p1 { p2 } else { p1 };
            if self.has((s, other, o)) {
                let message = format!(
                    "property {} is disjoint with {} for pair ({} {} {})",
                    self.text(p1),
                    self.text(p2),
                    self.text(s),
                    self.text(p1),
                    self.text(o)
                );
                self.diagnose("prp-pdw", message);
            }
        }
        for &rule in &r.conjunctions {
            let (head, body) = &c.conjunctions[rule as usize];
            if body.iter().all(|&q| q == p || self.has((s, q, o))) {
                self.add((s, *head, o), 0);
            }
        }
        for &(range, kind) in &r.datatype_ranges {
            let clash = match self.term(o) {
                Term::Literal(l) => in_range(l, kind) == Some(false),
                _ => true,
            };
            if clash {
                let message = format!(
                    "range clash: object {} is not in datatype {} for predicate {}",
                    self.text(o),
                    self.text(range),
                    self.text(p)
                );
                self.diagnose("rdfs-datatype-range", message);
            }
        }
        if r.functional {
            self.touched_now.push((false, s, p));
        }
        if r.inverse_functional {
            self.touched_now.push((true, o, p));
        }
    }

    fn fire_class<'a>(&mut self, c: &'a Compiled, s: Id, class: Id, flags: u8, r: &'a ClassRules) {
        if flags & CLASS_SUPS_DONE == 0 {
            for &d in &r.sup {
                self.add((s, TYPE, d), CLASS_SUPS_DONE);
            }
        }
        for &m in &r.members {
            self.add((s, TYPE, m), 0);
        }
        for &i in &r.in_intersections {
            let (x, members) = &c.intersections[i as usize];
            if members
                .iter()
                .all(|&m| m == class || self.has((s, TYPE, m)))
            {
                self.add((s, TYPE, *x), 0);
            }
        }
        for &u in &r.in_unions {
            self.add((s, TYPE, u), 0);
        }
        for &(p, value) in &r.has_value {
            self.add((s, p, value), 0);
        }
        for &(p, y) in &r.all_values {
            for v in self.objects(s, p) {
                self.add((v, TYPE, y), 0);
            }
        }
        for &(x, p) in &r.filler_of {
            for u in self.subjects(p, s) {
                self.add((u, TYPE, x), 0);
            }
        }
        for &(c1, c2) in &r.disjoint {
            let other = if class == c1 { c2 } else { c1 };
            if self.has((s, TYPE, other)) {
                let message = format!(
                    "inst {} is both {} and {} (disjoint classes)",
                    self.text(s),
                    self.text(c1),
                    self.text(c2)
                );
                self.diagnose("cax-dw", message);
            }
        }
        if class == NOTHING {
            let message = format!("instance {} is owl:Nothing (unsatisfiable)", self.text(s));
            self.diagnose("cls-nothing2", message);
        }
    }

    /// The functional property diagnostic of one key, over the ontology's
    /// closure and this layer.
    fn clash(&self, (inverse, node, p): ClashKey) -> Option<Diagnostic> {
        let values: BTreeSet<String> = if inverse {
            self.subjects(p, node)
                .into_iter()
                .filter(|&s| !is_literal(self.term(s)))
                .map(|s| self.text(s).to_owned())
                .collect()
        } else {
            if is_literal(self.term(node)) {
                return None;
            }
            self.objects(node, p)
                .into_iter()
                .map(|o| self.text(o).to_owned())
                .collect()
        };
        if values.len() < 2 {
            return None;
        }
        let Term::NamedNode(p) = self.term(p) else {
            return None;
        };
        Some(super::functional_diagnostic(
            inverse,
            self.text(node),
            p.as_str(),
            values,
        ))
    }

    /// Recomputes the functional diagnostics of the keys touched since the
    /// last call; returns those that are new.
    pub(super) fn refresh_clashes(&mut self) -> Vec<Diagnostic> {
        self.refresh_clashes_both().0
    }

    /// [`Layer::refresh_clashes`], and the clashes that no longer hold as
    /// they were.
    fn refresh_clashes_both(&mut self) -> (Vec<Diagnostic>, Vec<Diagnostic>) {
        let mut keys = std::mem::take(&mut self.touched_now);
        keys.sort_unstable();
        keys.dedup();
        let mut fresh = Vec::new();
        let mut gone = Vec::new();
        for k in keys {
            let now = self.clash(k);
            let before = match self.clashes.get(&k) {
                Some(d) => d.clone(),
                None => self.c.clashes.get(&k).cloned(),
            };
            if let Some(d) = &now
                && before.as_ref() != Some(d)
            {
                fresh.push(d.clone());
            }
            if let Some(b) = before
                && now.as_ref() != Some(&b)
            {
                gone.push(b);
            }
            self.clashes.insert(k, now);
        }
        (fresh, gone)
    }

    /// Whether a fact belongs in an inference's output: a named subject and
    /// predicate, no blank object, not one of the closure's noise triples.
    fn shown(&self, (s, p, o): Fact) -> bool {
        if !matches!(self.term(s), Term::NamedNode(_))
            || !matches!(self.term(p), Term::NamedNode(_))
            || matches!(self.term(o), Term::BlankNode(_))
        {
            return false;
        }
        match p {
            TYPE => !(o == THING || (matches!(s, THING | NOTHING) && o == CLASS)),
            SAME_AS | EQUIVALENT_CLASS | EQUIVALENT_PROPERTY | SUB_PROPERTY_OF => s != o,
            SUB_CLASS_OF => s != o && o != THING,
            _ => true,
        }
    }

    fn cmp_text(&self, a: Fact, b: Fact) -> std::cmp::Ordering {
        (self.text(a.0), self.text(a.1), self.text(a.2)).cmp(&(
            self.text(b.0),
            self.text(b.1),
            self.text(b.2),
        ))
    }

    fn triple(&self, (s, p, o): Fact) -> Option<Triple> {
        let (Term::NamedNode(s), Term::NamedNode(p)) = (self.term(s), self.term(p)) else {
            return None;
        };
        Some(Triple::new(s.clone(), p.clone(), self.term(o).clone()))
    }

    /// Sorts facts of this layer by their N-Triples line: terms are ranked
    /// by text once, then facts sorted by rank.
    fn sort_by_line(&self, facts: &mut [Fact]) {
        let total = self.c.dict.len() + self.dict.len();
        let mut seen = vec![false; total];
        let mut ids: Vec<Id> = Vec::new();
        for &(s, p, o) in facts.iter() {
            for id in [s, p, o] {
                if !std::mem::replace(&mut seen[id as usize], true) {
                    ids.push(id);
                }
            }
        }
        drop(seen);
        ids.sort_unstable_by(|&a, &b| self.text(a).cmp(self.text(b)));
        let mut rank = vec![0u32; total];
        for (i, &id) in ids.iter().enumerate() {
            rank[id as usize] = i as u32;
        }
        let r = |id: Id| u64::from(rank[id as usize]);
        if ids.len() < 1 << 21 {
            // Three ranks of 21 bits in one word: one integer sort.
            let mut keys: Vec<u64> = facts
                .iter()
                .map(|&(s, p, o)| (r(s) << 42) | (r(p) << 21) | r(o))
                .collect();
            keys.sort_unstable();
            let mask = (1u64 << 21) - 1;
            for (f, k) in facts.iter_mut().zip(keys) {
                let id = |x: u64| ids[(x & mask) as usize];
                *f = (id(k >> 42), id(k >> 21), id(k));
            }
        } else {
            facts.sort_unstable_by_key(|&(s, p, o)| (r(s), r(p), r(o)));
        }
    }

    /// New output facts among `facts` (derived, not asserted), sorted.
    pub(super) fn shown_sorted(&self, facts: &[Fact]) -> Vec<Fact> {
        let mut out: Vec<Fact> = facts
            .iter()
            .copied()
            .filter(|f| self.shown(*f) && !self.asserted.contains(f))
            .collect();
        self.sort_by_line(&mut out);
        out
    }

    /// The triples of sorted facts of this layer.
    pub(super) fn triples_of(&self, facts: &[Fact]) -> Vec<Triple> {
        facts.iter().filter_map(|&f| self.triple(f)).collect()
    }

    /// Every diagnostic: the ontology's, the functional clashes, this
    /// layer's; sorted, unique.
    pub(super) fn all_diagnostics(&self) -> Vec<Diagnostic> {
        let mut out: Vec<Diagnostic> = self.c.diagnostics.clone();
        for (k, d) in &self.c.clashes {
            if !self.clashes.contains_key(k) {
                out.push(d.clone());
            }
        }
        out.extend(self.clashes.values().flatten().cloned());
        out.extend(self.diagnostics.iter().cloned());
        out.sort();
        out.dedup();
        out
    }

    /// The inference over the ontology and everything asserted so far.
    /// Calls `f` with each triple [`Layer::inference`] lists, unsorted and
    /// one at a time, so that a caller writing them elsewhere never holds
    /// them all.
    pub(super) fn for_each_inferred(&self, mut f: impl FnMut(Triple)) {
        let c = &*self.c;
        for (fact, triple) in c.output.iter().zip(&c.output_triples) {
            if self.asserted.is_empty() || !self.asserted.contains(fact) {
                f(triple.clone());
            }
        }
        // Stale entries may be gone or listed twice.
        let mut seen: FastSet<Fact> = FastSet::default();
        for &fact in &self.new_facts {
            if self.stale != 0 && (!self.store.facts.contains(&fact) || !seen.insert(fact)) {
                continue;
            }
            if self.shown(fact)
                && !self.asserted.contains(&fact)
                && let Some(t) = self.triple(fact)
            {
                f(t);
            }
        }
    }

    pub(super) fn inference(&self) -> Inference {
        let new = if self.stale == 0 {
            self.shown_sorted(&self.new_facts)
        } else {
            let live: Vec<Fact> = self
                .new_facts
                .iter()
                .copied()
                .filter(|f| self.store.facts.contains(f))
                .collect();
            let mut new = self.shown_sorted(&live);
            new.dedup();
            new
        };
        let c = &*self.c;
        let base: Vec<usize> = (0..c.output.len())
            .filter(|&i| self.asserted.is_empty() || !self.asserted.contains(&c.output[i]))
            .collect();
        let mut triples = Vec::with_capacity(base.len() + new.len());
        let (mut i, mut j) = (0, 0);
        while i < base.len() || j < new.len() {
            let take_base = match (base.get(i), new.get(j)) {
                (Some(&b), Some(&n)) => self.cmp_text(c.output[b], n).is_lt(),
                (Some(_), None) => true,
                _ => false,
            };
            if take_base {
                triples.push(c.output_triples[base[i]].clone());
                i += 1;
            } else {
                if let Some(t) = self.triple(new[j]) {
                    triples.push(t);
                }
                j += 1;
            }
        }
        Inference {
            triples,
            diagnostics: self.all_diagnostics(),
        }
    }

    /// Reserves room for as many facts again, so that the adds that follow
    /// do not pay for growing the tables (a rehash of every fact).
    pub(super) fn reserve_headroom(&mut self) {
        let n = self.store.facts.len().max(1024);
        self.store.facts.reserve(n);
        self.asserted.reserve(self.asserted.len().max(1024));
        self.new_facts.reserve(n);
    }

    /// Number of facts derived so far (a mark for [`Layer::delta_since`]).
    pub(super) fn mark(&self) -> (usize, usize) {
        (self.new_facts.len(), self.diagnostic_log.len())
    }

    /// What was inferred since `mark`: new triples, sorted, and new
    /// diagnostics (including the functional clashes of `fresh_clashes`).
    pub(super) fn delta_since(
        &self,
        (facts, diags): (usize, usize),
        fresh_clashes: Vec<Diagnostic>,
    ) -> (Vec<Triple>, Vec<Diagnostic>) {
        let new = self.shown_sorted(&self.new_facts[facts..]);
        let mut diagnostics = self.diagnostic_log[diags..].to_vec();
        diagnostics.extend(fresh_clashes);
        diagnostics.sort();
        diagnostics.dedup();
        (self.triples_of(&new), diagnostics)
    }

    /// Of facts no longer asserted but still held, those the inference
    /// shows as inferred, sorted.
    pub(super) fn inferred_among(&self, facts: &[Fact]) -> Vec<Fact> {
        let mut out: Vec<Fact> = facts
            .iter()
            .copied()
            .filter(|f| {
                self.c.output_set.contains(f) || (self.store.facts.contains(f) && self.shown(*f))
            })
            .collect();
        self.sort_by_line(&mut out);
        out
    }

    /// Of facts about to be asserted, those the inference showed as
    /// inferred until now, sorted.
    pub(super) fn previously_inferred(&self, facts: &[Fact]) -> Vec<Triple> {
        let mut out: Vec<Fact> = facts
            .iter()
            .copied()
            .filter(|f| {
                self.c.output_set.contains(f) || (self.store.facts.contains(f) && self.shown(*f))
            })
            .collect();
        self.sort_by_line(&mut out);
        self.triples_of(&out)
    }
}

fn named_ref(iri: &str) -> TermRef<'_> {
    TermRef::NamedNode(NamedNodeRef::new_unchecked(iri))
}

fn intern_triple(dict: &mut Dict, t: &Triple) -> Fact {
    (
        dict.intern(t.subject.as_ref().into()),
        dict.intern(t.predicate.as_ref().into()),
        dict.intern(t.object.as_ref()),
    )
}
