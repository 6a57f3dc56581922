//! Reasoning: the entailments robots rely on, kept apart from what was
//! asserted.
//!
//! OWL 2 RL materialization is done by the `reasonable` crate (subclass and
//! subproperty closure, type inheritance, domain and range, equivalent
//! classes and properties, inverse, symmetric and transitive properties,
//! disjointness checks). Two things are fleetkb's own:
//!
//! - rules `p kb:propertyConjunctionOf q1, q2, ...` (the ontology states
//!   `kb:focusesOn` from `kb:looksAt` and `kb:pointsAt`, seed 001), applied
//!   to the closure and fed back until nothing new appears;
//! - the unique-name assumption for functional properties: fleetkb never
//!   concludes that two IRIs name one thing because a functional property
//!   has two values (OWL's `prp-fp` would make the table `owl:sameAs` the
//!   shelf and copy every fact). Declarations of `owl:FunctionalProperty`
//!   and `owl:InverseFunctionalProperty` are kept from `reasonable`, and a
//!   second value is reported as a [`Diagnostic`] instead, like the merge
//!   reports it as a conflict.
//!
//! This is the one rule set of fleetkb: the hub's inferred graph and the
//! agent's (per model, and over the items it holds) are both kept by a
//! [`Materialization`]. `reasonable` closes the ontology once per
//! [`Reasoner`]; module `engine` compiles that closure into lookup tables
//! and materializes instance data over them, incrementally both ways
//! ([`Materialization::add`] is semi-naive, [`Materialization::remove`] is
//! delete and rederive). Schema triples in the data are compiled with the
//! ontology (the TBox part only) and the instances materialized again over
//! the new tables. `reasonable` itself stays for three things: closing the
//! TBox, what the tables do not cover (`owl:sameAs`, a schema triple the
//! data entails: one full pass, [`Materialization::is_incremental`] false),
//! and as the reference every path is tested against
//! ([`Reasoner::infer_full`]). Neither applies property chains
//! (`prp-spo2`): the workspace builds `reasonable` without that feature.
//! The transitive properties of [`PATH_ONLY`] (`kb:dependsOn`) are not
//! closed on any path: their closure is quadratic in a chain's length.
//!
//! The one thing to know before changing it: [`Reasoner::infer`] returns
//! only new triples, sorted by their N-Triples line, without the noise every
//! OWL closure carries (`x a owl:Thing`, reflexive `owl:sameAs`,
//! `rdfs:subClassOf` and equivalences) and without triples that mention a
//! blank node (restriction classes: a query cannot name them, and their
//! labels change from run to run, which would make the output
//! non-deterministic). The function is graph-agnostic: callers pass one
//! graph's triples (one agent's model, or the fleet's items) with the
//! ontology.

use crate::canonical::line_of;
use crate::vocab::{owl, rdf, rdfs};
use oxigraph::model::{NamedNode, NamedOrBlankNode, Term, Triple};
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::{Arc, OnceLock};

mod engine;
mod literals;

pub use literals::{LiteralCause, LiteralSubject, literal_subjects};

/// `kb:propertyConjunctionOf`.
pub const PROPERTY_CONJUNCTION_OF: &str = "https://w3id.org/fleetkb#propertyConjunctionOf";
const OWL_THING: &str = "http://www.w3.org/2002/07/owl#Thing";
const OWL_NOTHING: &str = "http://www.w3.org/2002/07/owl#Nothing";
const OWL_SAME_AS: &str = "http://www.w3.org/2002/07/owl#sameAs";
const OWL_EQUIVALENT_PROPERTY: &str = "http://www.w3.org/2002/07/owl#equivalentProperty";
const OWL_INVERSE_FUNCTIONAL: &str = "http://www.w3.org/2002/07/owl#InverseFunctionalProperty";
/// Transitive properties whose closure is not materialized: chains of
/// them grow with the data they order (the steps of a plan), so their
/// closure is quadratic in it (a 1,500-step chain would be 1.1 million
/// triples). Their `owl:TransitiveProperty` declaration is withheld from
/// every path; a query asks for the closure with a property path
/// (`?a kb:dependsOn+ ?b`), which SPARQL evaluates on demand.
pub const PATH_ONLY: &[&str] = &["https://w3id.org/fleetkb#dependsOn"];
/// Rounds of rule application before giving up (each round only adds).
const MAX_RULE_ROUNDS: usize = 32;

/// Something the reasoner found wrong with the knowledge: an inconsistency
/// OWL 2 RL detects (disjoint classes or properties, ...) or a functional
/// property with several values.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Diagnostic {
    /// The rule that found it (`cax-dw`, `prp-pdw`, `prp-fp`, ...).
    pub rule: String,
    /// What is inconsistent, in words.
    pub message: String,
}

impl std::fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "[{}] {}", self.rule, self.message)
    }
}

/// What reasoning over some triples produced.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Inference {
    /// Entailed triples not asserted, sorted by N-Triples line, unique.
    pub triples: Vec<Triple>,
    /// Inconsistencies found, sorted.
    pub diagnostics: Vec<Diagnostic>,
}

/// A reasoner holding an ontology (the TBox) to reason over data with.
///
/// The ontology is closed with `reasonable` and compiled into lookup tables
/// the first time data is reasoned over (see [`Reasoner::infer`]); clones
/// share that work.
#[derive(Debug, Clone, Default)]
pub struct Reasoner {
    tbox: Arc<Vec<Triple>>,
    compiled: OnceLock<Arc<engine::Compiled>>,
}

impl Reasoner {
    /// A reasoner over these ontology triples.
    pub fn new(tbox: Vec<Triple>) -> Self {
        Self {
            tbox: Arc::new(tbox),
            compiled: OnceLock::new(),
        }
    }

    /// A reasoner over the bundled ontology, built once.
    pub fn bundled() -> &'static Reasoner {
        static REASONER: std::sync::OnceLock<Reasoner> = std::sync::OnceLock::new();
        REASONER
            .get_or_init(|| Reasoner::new(crate::ontology::Ontology::bundled().triples().to_vec()))
    }

    /// The ontology triples this reasoner starts from.
    pub fn tbox(&self) -> &[Triple] {
        &self.tbox
    }

    fn compiled(&self) -> &Arc<engine::Compiled> {
        self.compiled
            .get_or_init(|| Arc::new(engine::Compiled::build(&self.tbox)))
    }

    /// Reasons over the ontology and `data` together: the triples entailed
    /// that neither states, and the inconsistencies found.
    ///
    /// Instance data is materialized over the compiled ontology; schema
    /// triples in the data (`rdfs:subClassOf`, `owl:inverseOf`, ...) are
    /// compiled with the ontology first (the TBox part only, which is
    /// small). Only what the tables do not cover (`owl:sameAs`, a derived
    /// schema triple) takes one full `reasonable` pass
    /// ([`Reasoner::infer_full`]). Every way gives the same answer.
    pub fn infer(&self, data: &[Triple]) -> Inference {
        self.materialize_with(data, false).inference()
    }

    /// [`Reasoner::infer`] on the compiled ontology only: `None` when the
    /// data (or what it entails) changes the ontology, or when the ontology
    /// uses something the compiled tables do not cover (`owl:sameAs`
    /// between its terms, irregular RDF lists).
    pub fn infer_fast(&self, data: &[Triple]) -> Option<Inference> {
        let mut layer = fast_layer(Arc::clone(self.compiled()), data)?;
        let _ = layer.refresh_clashes();
        Some(layer.inference())
    }

    /// [`Reasoner::infer`] by one `reasonable` pass over the ontology and
    /// the data together (then the conjunction rules, to a fixpoint): the
    /// reference the fast path is tested against.
    pub fn infer_full(&self, data: &[Triple]) -> Inference {
        let mut asserted: HashSet<&Triple> = HashSet::with_capacity(self.tbox.len() + data.len());
        asserted.extend(self.tbox.iter());
        asserted.extend(data.iter());
        let asserted: Vec<&Triple> = asserted.into_iter().collect();
        closure_of(&asserted)
    }

    /// A materialization of `data` to add facts to and remove facts from:
    /// each [`Materialization::add`] and [`Materialization::remove`]
    /// returns only what changed, at a cost that depends on the facts
    /// changed (and the facts around them) rather than on the data
    /// already in.
    pub fn materialize(&self, data: &[Triple]) -> Materialization {
        self.materialize_with(data, true)
    }

    /// [`Reasoner::materialize`]; with `headroom`, room is reserved for as
    /// many facts again (worth it only when facts will be added).
    fn materialize_with(&self, data: &[Triple], headroom: bool) -> Materialization {
        let mut m = Materialization {
            tbox: Arc::clone(&self.tbox),
            base: Arc::clone(self.compiled()),
            compiled: Arc::clone(self.compiled()),
            schema: Vec::new(),
            state: State::Full {
                data: Vec::new(),
                inference: Inference::default(),
            },
        };
        let (schema, instances) = split_schema(data, &[]);
        m.rebuild(schema, instances, headroom);
        m
    }
}

/// A layer over `compiled` with `data` asserted and saturated; `None` when
/// the compiled tables cannot answer for it.
fn fast_layer(
    compiled: Arc<engine::Compiled>,
    data: &[Triple],
) -> Option<engine::Layer<Arc<engine::Compiled>>> {
    if !compiled.supported() {
        return None;
    }
    let mut layer = engine::Layer::new(compiled, true);
    let fresh = layer.assert_triples(data);
    layer.queue_asserted(&fresh);
    layer.saturate().ok()?;
    Some(layer)
}

/// Splits data into the triples that belong to the ontology's tables
/// (schema predicates, property characteristics, and the RDF lists that
/// schema triples point at, found from `known` and the data) and the
/// instance triples.
fn split_schema(data: &[Triple], known: &[Triple]) -> (Vec<Triple>, Vec<Triple>) {
    let mut schema: Vec<Triple> = Vec::new();
    let mut rest: Vec<&Triple> = Vec::new();
    for t in data {
        if engine::is_schema_triple(t) {
            schema.push(t.clone());
        } else {
            rest.push(t);
        }
    }
    // List cells hang from schema objects (owl:intersectionOf ( ... )).
    let mut heads: HashSet<Term> = schema
        .iter()
        .chain(known)
        .map(|t| t.object.clone())
        .collect();
    heads.extend(
        schema
            .iter()
            .chain(known)
            .filter(|t| matches!(t.predicate.as_str(), RDF_FIRST | RDF_REST))
            .map(|t| Term::from(t.subject.clone())),
    );
    loop {
        let before = rest.len();
        rest.retain(|t| {
            let cell = matches!(t.predicate.as_str(), RDF_FIRST | RDF_REST)
                && heads.contains(&Term::from(t.subject.clone()));
            if cell {
                schema.push((*t).clone());
                heads.insert(t.object.clone());
            }
            !cell
        });
        if rest.len() == before {
            break;
        }
    }
    (schema, rest.into_iter().cloned().collect())
}

const RDF_FIRST: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#first";
const RDF_REST: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#rest";

/// What adding or removing facts in a [`Materialization`] changed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Delta {
    /// Triples inferred now that were not before, sorted by N-Triples line
    /// (after a removal: removed triples that still follow from the rest).
    pub inferred: Vec<Triple>,
    /// Added triples that were inferred before: they are asserted now, so
    /// [`Materialization::inference`] no longer lists them. Sorted.
    pub now_asserted: Vec<Triple>,
    /// Triples inferred before that no longer follow (after a removal).
    /// Sorted.
    pub lost: Vec<Triple>,
    /// Diagnostics found now that were not before (a functional property
    /// clash that gained a value is reported again, with every value).
    pub diagnostics: Vec<Diagnostic>,
    /// Diagnostics that no longer hold. Sorted.
    pub resolved: Vec<Diagnostic>,
    /// True when the change touched the ontology part of the data (schema
    /// triples): the tables were compiled again and the instance data
    /// materialized over them (the answer is the same, only slower).
    pub recomputed: bool,
}

/// Data materialized over a [`Reasoner`]'s ontology, kept to add facts to
/// and remove facts from.
pub struct Materialization {
    tbox: Arc<Vec<Triple>>,
    /// The reasoner's tables (its ontology alone), shared.
    base: Arc<engine::Compiled>,
    /// The tables in use: the reasoner's, or its ontology with the data's
    /// schema triples compiled in.
    compiled: Arc<engine::Compiled>,
    /// The data's schema triples, sorted, unique.
    schema: Vec<Triple>,
    state: State,
}

enum State {
    /// Instance data over the compiled ontology.
    Fast(Box<engine::Layer<Arc<engine::Compiled>>>),
    /// What the tables do not cover: every change is a full pass.
    Full {
        /// Everything asserted, unique.
        data: Vec<Triple>,
        inference: Inference,
    },
}

impl std::fmt::Debug for Materialization {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Materialization")
            .field("schema", &self.schema.len())
            .field("incremental", &self.is_incremental())
            .finish_non_exhaustive()
    }
}

impl Materialization {
    /// Whether changes are incremental (false when the data uses what the
    /// compiled tables do not cover: each change is then a full pass).
    pub fn is_incremental(&self) -> bool {
        matches!(self.state, State::Fast(_))
    }

    /// Everything inferred so far: what [`Reasoner::infer`] returns for all
    /// the data asserted.
    pub fn inference(&self) -> Inference {
        match &self.state {
            State::Fast(layer) => layer.inference(),
            State::Full { inference, .. } => inference.clone(),
        }
    }

    /// Calls `f` with each triple of [`Materialization::inference`],
    /// unsorted, without collecting them (at a million facts that list is
    /// hundreds of MB a caller that only writes them out need not hold).
    pub fn for_each_inferred(&self, mut f: impl FnMut(Triple)) {
        match &self.state {
            State::Fast(layer) => layer.for_each_inferred(f),
            State::Full { inference, .. } => inference.triples.iter().cloned().for_each(&mut f),
        }
    }

    /// The diagnostics of [`Materialization::inference`], without its
    /// triples.
    pub fn diagnostics(&self) -> Vec<Diagnostic> {
        match &self.state {
            State::Fast(layer) => layer.all_diagnostics(),
            State::Full { inference, .. } => inference.diagnostics.clone(),
        }
    }

    /// Everything asserted, schema triples included (unsorted).
    fn asserted(&self) -> Vec<Triple> {
        match &self.state {
            State::Fast(layer) => {
                let mut all = layer.asserted_triples();
                all.extend(self.schema.iter().cloned());
                all
            }
            State::Full { data, .. } => data.clone(),
        }
    }

    /// Compiles the ontology with `schema` and materializes `instances`
    /// over it (or, when the tables cannot, one full pass).
    fn rebuild(&mut self, mut schema: Vec<Triple>, instances: Vec<Triple>, headroom: bool) {
        schema.sort_by_cached_key(line_of);
        schema.dedup();
        if schema.is_empty() {
            self.compiled = Arc::clone(&self.base);
        } else if schema != self.schema || Arc::ptr_eq(&self.compiled, &self.base) {
            let mut tbox: Vec<Triple> = self.tbox.as_ref().clone();
            tbox.extend(schema.iter().cloned());
            self.compiled = Arc::new(engine::Compiled::build(&tbox));
        }
        self.schema = schema;
        self.state = match fast_layer(Arc::clone(&self.compiled), &instances) {
            Some(mut layer) => {
                let _ = layer.refresh_clashes();
                if headroom {
                    layer.reserve_headroom();
                }
                State::Fast(Box::new(layer))
            }
            None => {
                let mut data = instances;
                data.extend(self.schema.iter().cloned());
                let inference = Reasoner {
                    tbox: Arc::clone(&self.tbox),
                    compiled: OnceLock::new(),
                }
                .infer_full(&data);
                State::Full { data, inference }
            }
        };
    }

    /// Reasons over `all` from the start and reports the difference.
    fn recompute(&mut self, all: Vec<Triple>, changed: &[Triple]) -> Delta {
        let before = self.inference();
        let (schema, instances) = split_schema(&all, &[]);
        self.rebuild(schema, instances, true);
        difference(&before, &self.inference(), changed)
    }

    /// Adds facts; returns what they entail that was not entailed before.
    pub fn add(&mut self, added: &[Triple]) -> Delta {
        let (schema, instances) = split_schema(added, &self.schema);
        let new_schema = schema.iter().any(|t| {
            self.schema
                .binary_search_by_key(&line_of(t), line_of)
                .is_err()
        });
        if let (State::Fast(layer), false) = (&mut self.state, new_schema) {
            let mark = layer.mark();
            let fresh = layer.assert_triples(&instances);
            let now_asserted = layer.previously_inferred(&fresh);
            layer.queue_asserted(&fresh);
            if layer.saturate().is_ok() {
                let clashes = layer.refresh_clashes();
                let (inferred, diagnostics) = layer.delta_since(mark, clashes);
                return Delta {
                    inferred,
                    now_asserted,
                    diagnostics,
                    ..Delta::default()
                };
            }
        }
        // After an abort the layer holds part of `added`: what is asserted
        // counts, once.
        let mut all = self.asserted();
        all.extend(added.iter().cloned());
        dedup_triples(&mut all);
        self.recompute(all, added)
    }

    /// Removes asserted facts; returns what no longer follows (and what
    /// still does though it is no longer asserted).
    pub fn remove(&mut self, removed: &[Triple]) -> Delta {
        let (schema, instances) = split_schema(removed, &self.schema);
        let schema_gone = schema.iter().any(|t| {
            self.schema
                .binary_search_by_key(&line_of(t), line_of)
                .is_ok()
        });
        if let (State::Fast(layer), false) = (&mut self.state, schema_gone) {
            let facts = layer.known_facts(&instances);
            // Cannot fail: every fact it fires was accepted before.
            if let Ok(r) = layer.retract(&facts) {
                let shown = |facts: &[engine::Fact]| layer.triples_of(&layer.shown_sorted(facts));
                let mut resolved = r.resolved;
                resolved.sort();
                let retracted: HashSet<engine::Fact> = facts.iter().copied().collect();
                let left: Vec<engine::Fact> = r
                    .left
                    .into_iter()
                    .filter(|f| !retracted.contains(f))
                    .collect();
                return Delta {
                    inferred: layer.triples_of(&layer.inferred_among(&r.still_entailed)),
                    lost: shown(&left),
                    diagnostics: r.found,
                    resolved,
                    ..Delta::default()
                };
            }
        }
        let gone: HashSet<&Triple> = removed.iter().collect();
        let mut all = self.asserted();
        all.retain(|t| !gone.contains(t));
        dedup_triples(&mut all);
        // A removed triple that still follows shows up as newly inferred.
        self.recompute(all, &[])
    }
}

fn dedup_triples(all: &mut Vec<Triple>) {
    let mut seen: HashSet<Triple> = HashSet::with_capacity(all.len());
    all.retain(|t| seen.insert(t.clone()));
}

fn difference(before: &Inference, after: &Inference, added: &[Triple]) -> Delta {
    let old: HashSet<&Triple> = before.triples.iter().collect();
    let new: HashSet<&Triple> = after.triples.iter().collect();
    let old_diagnostics: BTreeSet<&Diagnostic> = before.diagnostics.iter().collect();
    let new_diagnostics: BTreeSet<&Diagnostic> = after.diagnostics.iter().collect();
    let mut now_asserted: Vec<Triple> = added
        .iter()
        .filter(|t| old.contains(t) && !new.contains(t))
        .cloned()
        .collect();
    now_asserted.sort_by_cached_key(line_of);
    now_asserted.dedup();
    let asserted_now: HashSet<&Triple> = now_asserted.iter().collect();
    Delta {
        inferred: after
            .triples
            .iter()
            .filter(|t| !old.contains(t))
            .cloned()
            .collect(),
        lost: before
            .triples
            .iter()
            .filter(|t| !new.contains(t) && !asserted_now.contains(t))
            .cloned()
            .collect(),
        now_asserted,
        diagnostics: after
            .diagnostics
            .iter()
            .filter(|d| !old_diagnostics.contains(d))
            .cloned()
            .collect(),
        resolved: before
            .diagnostics
            .iter()
            .filter(|d| !new_diagnostics.contains(d))
            .cloned()
            .collect(),
        recomputed: true,
    }
}

/// The triples entailed by `asserted` (ontology and data together) that are
/// not themselves asserted.
pub fn infer(asserted: &[Triple]) -> Vec<Triple> {
    Reasoner::default().infer(asserted).triples
}

/// A `p kb:propertyConjunctionOf q1, q2, ...` rule.
#[derive(Debug)]
struct ConjunctionRule {
    head: NamedNode,
    body: Vec<NamedNode>,
}

/// What one full `reasonable` pass produced.
struct FullRun {
    /// The whole closure (asserted triples included, functional property
    /// declarations withheld).
    closure: Vec<Triple>,
    /// Diagnostics of `reasonable`, spurious range clashes dropped.
    engine_diagnostics: Vec<Diagnostic>,
    functional: BTreeSet<String>,
    inverse_functional: BTreeSet<String>,
    rules: Vec<ConjunctionRule>,
}

/// Closes `asserted` with `reasonable` and the conjunction rules; `None`
/// when `reasonable` panics.
fn run_full(asserted: &[&Triple]) -> Option<FullRun> {
    let mut functional: BTreeSet<String> = BTreeSet::new();
    let mut inverse_functional: BTreeSet<String> = BTreeSet::new();
    let mut rules: BTreeMap<NamedNode, Vec<NamedNode>> = BTreeMap::new();
    let mut input: Vec<Triple> = Vec::with_capacity(asserted.len());
    for t in asserted {
        let p = t.predicate.as_str();
        if let (NamedOrBlankNode::NamedNode(s), Term::NamedNode(o)) = (&t.subject, &t.object) {
            match (p, o.as_str()) {
                (rdf::TYPE, owl::FUNCTIONAL_PROPERTY) => {
                    functional.insert(s.as_str().to_owned());
                    continue;
                }
                (rdf::TYPE, OWL_INVERSE_FUNCTIONAL) => {
                    inverse_functional.insert(s.as_str().to_owned());
                    continue;
                }
                (rdf::TYPE, owl::TRANSITIVE_PROPERTY) if PATH_ONLY.contains(&s.as_str()) => {
                    continue;
                }
                (PROPERTY_CONJUNCTION_OF, _) => {
                    rules.entry(s.clone()).or_default().push(o.clone());
                }
                _ => {}
            }
        }
        input.push((*t).clone());
    }
    let rules: Vec<ConjunctionRule> = rules
        .into_iter()
        .map(|(head, mut body)| {
            body.sort();
            ConjunctionRule { head, body }
        })
        .collect();
    let (reasoner, engine_diagnostics) =
        catch_unwind(AssertUnwindSafe(|| materialize(input, &rules))).ok()?;
    Some(FullRun {
        closure: reasoner.view_output().to_vec(),
        engine_diagnostics,
        functional,
        inverse_functional,
        rules,
    })
}

/// The inference of a full run: the closure without what was asserted and
/// without noise, sorted, and every diagnostic.
fn inference_of(run: &FullRun, asserted: &[&Triple]) -> Inference {
    let closure = &run.closure;
    let mut diagnostics = run.engine_diagnostics.clone();
    diagnostics.extend(functional_clashes(closure, &run.functional, false));
    diagnostics.extend(functional_clashes(closure, &run.inverse_functional, true));
    diagnostics.sort();
    diagnostics.dedup();

    let asserted: HashSet<&Triple> = asserted.iter().copied().collect();
    let mut lines: Vec<(String, &Triple)> = closure
        .iter()
        .filter(|t| !is_noise(t) && !asserted.contains(t))
        .map(|t| (line_of(t), t))
        .collect();
    lines.sort_unstable_by(|a, b| a.0.cmp(&b.0));
    lines.dedup_by(|a, b| a.0 == b.0);
    Inference {
        triples: lines.into_iter().map(|(_, t)| t.clone()).collect(),
        diagnostics,
    }
}

fn closure_of(asserted: &[&Triple]) -> Inference {
    match run_full(asserted) {
        Some(run) => inference_of(&run, asserted),
        None => Inference {
            triples: Vec::new(),
            diagnostics: vec![Diagnostic {
                rule: "reasoner".to_owned(),
                message: "the OWL 2 RL reasoner failed on this input; no triples were inferred"
                    .to_owned(),
            }],
        },
    }
}

/// Runs `reasonable` to a fixpoint, then the conjunction rules, feeding
/// their conclusions back until nothing new appears.
fn materialize(
    input: Vec<Triple>,
    rules: &[ConjunctionRule],
) -> (reasonable::reasoner::Reasoner, Vec<Diagnostic>) {
    // What the schema alone entails for the property hierarchy and the
    // rules goes in with the data, so that one `reasonable` pass usually
    // suffices (a second, incremental pass costs as much as the first).
    let mut input = input;
    let hierarchy = sub_property_closure(&input);
    input.extend(hierarchy);
    let early = rule_prepass(&input, rules);
    input.extend(early);
    let mut r = reasonable::reasoner::Reasoner::new();
    r.load_triples(input);
    r.reason();
    for _ in 0..MAX_RULE_ROUNDS {
        let mut new = apply_rules(r.view_output(), rules);
        new.extend(sub_property_closure(r.view_output()));
        if new.is_empty() {
            break;
        }
        r.load_triples(new);
        r.reason();
    }
    let diagnostics = r
        .errors()
        .iter()
        .filter(|e| !is_spurious_range_clash(e.rule(), e.message()))
        .map(|e| Diagnostic {
            rule: e.rule().to_owned(),
            message: e.message().to_owned(),
        })
        .collect();
    (r, diagnostics)
}

/// Conclusions of the rules drawn from the asserted triples through the
/// property hierarchy (subproperties, equivalent, inverse and symmetric
/// properties), before the OWL closure; anything this misses is caught by
/// the rounds after the closure.
fn rule_prepass(input: &[Triple], rules: &[ConjunctionRule]) -> Vec<Triple> {
    if rules.is_empty() {
        return Vec::new();
    }
    // p -> every property it is a subproperty of (itself included).
    let mut supers: HashMap<&str, BTreeSet<&str>> = HashMap::new();
    let mut inverse: Vec<(&str, &str)> = Vec::new();
    let mut symmetric: HashSet<&str> = HashSet::new();
    for t in input {
        let (NamedOrBlankNode::NamedNode(s), Term::NamedNode(o)) = (&t.subject, &t.object) else {
            continue;
        };
        match t.predicate.as_str() {
            rdfs::SUB_PROPERTY_OF => {
                supers.entry(s.as_str()).or_default().insert(o.as_str());
            }
            OWL_EQUIVALENT_PROPERTY => {
                supers.entry(s.as_str()).or_default().insert(o.as_str());
                supers.entry(o.as_str()).or_default().insert(s.as_str());
            }
            owl::INVERSE_OF => {
                inverse.push((s.as_str(), o.as_str()));
                inverse.push((o.as_str(), s.as_str()));
            }
            rdf::TYPE if o.as_str() == owl::SYMMETRIC_PROPERTY => {
                symmetric.insert(s.as_str());
            }
            _ => {}
        }
    }
    let body: HashSet<&str> = rules
        .iter()
        .flat_map(|r| r.body.iter().map(NamedNode::as_str))
        .collect();
    // (p, swapped) -> body properties the triple of p counts for.
    let mut counts_for: HashMap<&str, Vec<(&str, bool)>> = HashMap::new();
    // The hierarchy triples are already transitive (sub_property_closure).
    fn above<'t>(supers: &HashMap<&'t str, BTreeSet<&'t str>>, p: &'t str) -> BTreeSet<&'t str> {
        let mut set = supers.get(p).cloned().unwrap_or_default();
        set.insert(p);
        set
    }
    let mut props: BTreeSet<&str> = supers.keys().copied().collect();
    props.extend(body.iter().copied());
    props.extend(inverse.iter().map(|(a, _)| *a));
    for p in props {
        for q in above(&supers, p) {
            if body.contains(q) {
                counts_for.entry(p).or_default().push((q, false));
                if symmetric.contains(p) || symmetric.contains(q) {
                    counts_for.entry(p).or_default().push((q, true));
                }
            }
        }
    }
    for &(r, p) in &inverse {
        // (x r y) gives (y p x), which counts for p's superproperties.
        for q in above(&supers, p) {
            if body.contains(q) {
                counts_for.entry(r).or_default().push((q, true));
            }
        }
    }
    let mut pairs: HashMap<&str, HashSet<(&NamedOrBlankNode, &Term)>> = HashMap::new();
    let mut swapped: Vec<(NamedOrBlankNode, Term, &str)> = Vec::new();
    for t in input {
        let Some(targets) = counts_for.get(t.predicate.as_str()) else {
            continue;
        };
        for &(q, swap) in targets {
            if !swap {
                pairs.entry(q).or_default().insert((&t.subject, &t.object));
            } else if let Some(s) = term_as_subject(&t.object) {
                swapped.push((s, Term::from(t.subject.clone()), q));
            }
        }
    }
    for (s, o, q) in &swapped {
        pairs.entry(q).or_default().insert((s, o));
    }
    let mut out = Vec::new();
    for rule in rules {
        let Some((first, rest)) = rule.body.split_first() else {
            continue;
        };
        let Some(candidates) = pairs.get(first.as_str()) else {
            continue;
        };
        let mut found: Vec<&(&NamedOrBlankNode, &Term)> = candidates
            .iter()
            .filter(|pair| {
                rest.iter()
                    .all(|q| pairs.get(q.as_str()).is_some_and(|set| set.contains(*pair)))
            })
            .collect();
        found.sort_by_key(|(s, o)| (s.to_string(), o.to_string()));
        out.extend(
            found
                .into_iter()
                .map(|(s, o)| Triple::new((*s).clone(), rule.head.clone(), (*o).clone())),
        );
    }
    out
}

fn term_as_subject(term: &Term) -> Option<NamedOrBlankNode> {
    match term {
        Term::NamedNode(n) => Some(n.clone().into()),
        Term::BlankNode(b) => Some(b.clone().into()),
        _ => None,
    }
}

/// `rdfs:subPropertyOf` triples the schema entails but `reasonable` does
/// not materialize (rules scm-spo and scm-eqp1: it applies subproperties to
/// data, but does not close the property hierarchy itself).
fn sub_property_closure(closure: &[Triple]) -> Vec<Triple> {
    let mut up: BTreeMap<&NamedNode, BTreeSet<&NamedNode>> = BTreeMap::new();
    let mut have: HashSet<(&NamedNode, &NamedNode)> = HashSet::new();
    for t in closure {
        let (NamedOrBlankNode::NamedNode(s), Term::NamedNode(o)) = (&t.subject, &t.object) else {
            continue;
        };
        match t.predicate.as_str() {
            rdfs::SUB_PROPERTY_OF => {
                up.entry(s).or_default().insert(o);
                have.insert((s, o));
            }
            OWL_EQUIVALENT_PROPERTY => {
                up.entry(s).or_default().insert(o);
                up.entry(o).or_default().insert(s);
            }
            _ => {}
        }
    }
    let sub_property_of = NamedNode::new_unchecked(rdfs::SUB_PROPERTY_OF);
    let mut out = Vec::new();
    for &start in up.keys() {
        let mut seen: BTreeSet<&NamedNode> = BTreeSet::new();
        let mut stack: Vec<&NamedNode> = up[start].iter().copied().collect();
        while let Some(p) = stack.pop() {
            if !seen.insert(p) {
                continue;
            }
            stack.extend(up.get(p).into_iter().flatten().copied());
        }
        for sup in seen {
            if sup != start && !have.contains(&(start, sup)) {
                out.push(Triple::new(
                    start.clone(),
                    sub_property_of.clone(),
                    sup.clone(),
                ));
            }
        }
    }
    out
}

/// `reasonable` 0.5.0-a1 reports a "range clash" for every IRI object of
/// a property whose range is a class (it checks literal-ness before asking
/// whether the range is a datatype at all). Only clashes with a real
/// datatype (XSD or RDF) are kept.
fn is_spurious_range_clash(rule: &str, message: &str) -> bool {
    rule == "rdfs-datatype-range"
        && !(message.contains("datatype <http://www.w3.org/2001/XMLSchema#")
            || message.contains("datatype <http://www.w3.org/1999/02/22-rdf-syntax-ns#"))
}

/// The conclusions of the rules over `closure` that it does not hold yet.
fn apply_rules(closure: &[Triple], rules: &[ConjunctionRule]) -> Vec<Triple> {
    let wanted: HashSet<&str> = rules
        .iter()
        .flat_map(|r| r.body.iter().chain([&r.head]))
        .map(NamedNode::as_str)
        .collect();
    let mut pairs: HashMap<&str, HashSet<(&NamedOrBlankNode, &Term)>> = HashMap::new();
    for t in closure {
        let p = t.predicate.as_str();
        if wanted.contains(p) {
            pairs.entry(p).or_default().insert((&t.subject, &t.object));
        }
    }
    let empty = HashSet::new();
    let mut out = Vec::new();
    for rule in rules {
        let Some((first, rest)) = rule.body.split_first() else {
            continue;
        };
        let have = pairs.get(rule.head.as_str()).unwrap_or(&empty);
        let mut found: Vec<(&NamedOrBlankNode, &Term)> = pairs
            .get(first.as_str())
            .unwrap_or(&empty)
            .iter()
            .filter(|pair| {
                rest.iter()
                    .all(|q| pairs.get(q.as_str()).is_some_and(|set| set.contains(*pair)))
            })
            .filter(|pair| !have.contains(*pair))
            .copied()
            .collect();
        found.sort_by_key(|(s, o)| (s.to_string(), o.to_string()));
        out.extend(
            found
                .into_iter()
                .map(|(s, o)| Triple::new(s.clone(), rule.head.clone(), o.clone())),
        );
    }
    out
}

/// Subjects (or, for inverse functional properties, objects) with several
/// values of a property declared to allow one.
fn functional_clashes(
    closure: &[Triple],
    props: &BTreeSet<String>,
    inverse: bool,
) -> Vec<Diagnostic> {
    if props.is_empty() {
        return Vec::new();
    }
    let mut values: BTreeMap<(String, &str), BTreeSet<String>> = BTreeMap::new();
    for t in closure {
        let p = t.predicate.as_str();
        if props.contains(p) {
            let (key, value) = if inverse {
                (t.object.to_string(), t.subject.to_string())
            } else {
                (t.subject.to_string(), t.object.to_string())
            };
            values.entry((key, p)).or_default().insert(value);
        }
    }
    values
        .into_iter()
        .filter(|(_, v)| v.len() > 1)
        .map(|((node, p), v)| functional_diagnostic(inverse, &node, p, v))
        .collect()
}

/// The diagnostic for `node` (N-Triples) having several `values` of the
/// (inverse) functional property `p`.
fn functional_diagnostic(
    inverse: bool,
    node: &str,
    p: &str,
    values: BTreeSet<String>,
) -> Diagnostic {
    let list: Vec<String> = values.into_iter().collect();
    let message = if inverse {
        format!(
            "{node} is the value of <{p}> for {} subjects ({}), but the property is declared inverse functional (one subject per value)",
            list.len(),
            list.join(", ")
        )
    } else {
        format!(
            "{node} has {} values for <{p}> ({}), but the property is declared functional (one value); fleetkb does not conclude they are the same thing",
            list.len(),
            list.join(", ")
        )
    };
    Diagnostic {
        rule: if inverse { "prp-ifp" } else { "prp-fp" }.to_owned(),
        message,
    }
}

/// Entailments every OWL closure carries that tell a robot nothing, and
/// triples mentioning blank nodes.
fn is_noise(t: &Triple) -> bool {
    let NamedOrBlankNode::NamedNode(s) = &t.subject else {
        return true;
    };
    let o = match &t.object {
        Term::NamedNode(o) => Some(o.as_str()),
        Term::BlankNode(_) => return true,
        _ => None,
    };
    let p = t.predicate.as_str();
    let reflexive = o == Some(s.as_str());
    match p {
        rdf::TYPE => {
            o == Some(OWL_THING)
                || (matches!(s.as_str(), OWL_THING | OWL_NOTHING) && o == Some(owl::CLASS))
        }
        OWL_SAME_AS | owl::EQUIVALENT_CLASS | OWL_EQUIVALENT_PROPERTY => reflexive,
        rdfs::SUB_CLASS_OF => reflexive || o == Some(OWL_THING),
        rdfs::SUB_PROPERTY_OF => reflexive,
        _ => false,
    }
}
