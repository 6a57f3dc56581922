//! `POST /fleets/{f}/update`: SPARQL 1.1 Update for operators, committed
//! as one commit through [`Fleet::edit`].
//!
//! The operations run, in order, inside a transaction on the fleet's store
//! that is never committed: each later operation sees the earlier ones'
//! effects, and at the end the touched item graphs are read back, turned
//! into canonical items and compared with main; only changed items go into
//! the edit, each with an `If-Match` on the blob the evaluation read, so a
//! concurrent commit to the same item makes the update re-run (up to
//! [`ATTEMPTS`] times) instead of being lost. What the hub refuses, with
//! `bad_request`: writing the default graph (it is the union view; name an
//! item graph with `GRAPH` or `WITH`), any graph that is not an item graph
//! of the fleet, `LOAD` (the hub fetches nothing), `CLEAR`/`DROP DEFAULT`.
//! `CLEAR`/`DROP ALL` and `NAMED` mean every item graph (never the inferred
//! or live graphs).

use super::SparqlLimits;
use super::protocol::{self, Deadline, Params};
use crate::fleet::{Fleet, FleetError};
use crate::http::{ApiError, AppState, Need, authorize};
use crate::writer::Expect;
use axum::body::Body;
use axum::extract::{Path, RawQuery, State};
use axum::http::HeaderMap;
use axum::response::{IntoResponse, Response};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{GraphBase, ItemRef};
use oxigraph::model::{
    BlankNode, GraphName, GraphNameRef, Literal, NamedNode, NamedOrBlankNode, Quad, Term, Triple,
};
use oxigraph::sparql::{QueryDataset, QueryResults, QuerySolution, Variable};
use oxigraph::store::Store;
use serde_json::json;
use spargebra::algebra::GraphTarget;
use spargebra::term::{
    GraphNamePattern, GroundQuadPattern, GroundTerm, GroundTermPattern, NamedNodePattern,
    QuadPattern, TermPattern,
};
use spargebra::{GraphUpdateOperation, SparqlParser, Update};
use std::collections::{BTreeMap, HashMap, HashSet};

/// How many times an update re-runs when another commit changed one of its
/// items between evaluation and commit.
pub const ATTEMPTS: usize = 3;

/// Parameters of the query operation: refused here, because an update that
/// silently dropped them would not be what the client meant
/// (`using-graph-uri` is the update's own).
const QUERY_ONLY: [&str; 2] = ["default-graph-uri", "named-graph-uri"];

/// The items an update changes and what each must still be on main.
#[derive(Debug)]
pub struct Plan {
    pub items: Vec<(ItemRef, Option<CanonicalGraph>)>,
    pub expect: Vec<(ItemRef, Expect)>,
}

/// `POST /fleets/{f}/update` with an `application/sparql-update` body or
/// a form with `update=`.
pub async fn update_post(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let (f, caller) = authorize(&hub, &headers, &fleet, Need::Operate)?;
    let (params, direct) = protocol::read_operation(
        raw.as_deref(),
        &headers,
        body,
        hub.max_body,
        "application/sparql-update",
        "an update",
    )
    .await?;
    if !protocol::all(&params, "query").is_empty() {
        return Err(ApiError::bad_request(
            "this is the update endpoint; send queries to /fleets/{fleet}/sparql",
        ));
    }
    protocol::refuse_meaningful(&params, &QUERY_ONLY, "/fleets/{fleet}/sparql")?;
    let text = match (direct, protocol::single(&params, "update")?) {
        (Some(t), None) => t,
        (None, Some(t)) => t.to_owned(),
        (Some(_), Some(_)) => {
            return Err(ApiError::bad_request(
                "the update is given both in the body and as a parameter; give it once",
            ));
        }
        (None, None) => {
            return Err(ApiError::bad_request(
                "no update: give it as an application/sparql-update body or a form field update=",
            ));
        }
    };
    let mut parser = SparqlParser::new()
        .with_base_iri(f.config.graph_base.as_str())
        .map_err(ApiError::internal)?;
    for (prefix, ns) in fleetkb_core::vocab::PREDECLARED_PREFIXES {
        parser = parser.with_prefix(prefix, ns).map_err(ApiError::internal)?;
    }
    let update = parser
        .parse_update(&text)
        .map_err(|e| protocol::syntax_error(&e))?;
    let using = protocol_dataset(&params, &update)?;
    check_static(&update, &f.config.graph_base)?;
    let limits = hub.sparql.limits;
    let deadline = Deadline::for_request(&params, limits.query_timeout)?;
    let message = format!(
        "SPARQL update by {}\n\n{}",
        caller.member,
        first_lines(&text, 20)
    );
    for attempt in 1..=ATTEMPTS {
        let (work_f, work_update, work_using, work_deadline) =
            (f.clone(), update.clone(), using.clone(), deadline.clone());
        let work_hub = hub.clone();
        let plan = protocol::run_limited(&deadline, move || {
            let running = &work_hub.sparql.running;
            super::guard::run(running, &work_deadline, || {
                plan(
                    &work_f,
                    &work_update,
                    work_using.as_ref(),
                    &limits,
                    &work_deadline,
                )
            })
        })
        .await?;
        let names: Vec<String> = plan.items.iter().map(|(i, _)| i.to_string()).collect();
        if plan.items.is_empty() {
            let head = f.head().map(|h| h.to_string());
            return Ok(axum::Json(json!({
                "commit": null, "head": head, "changed": false, "items": names,
            }))
            .into_response());
        }
        match f
            .edit(&caller, plan.items, plan.expect, message.clone())
            .await
        {
            Ok(outcome) => {
                return Ok(axum::Json(json!({
                    "commit": outcome.commit, "head": outcome.head,
                    "changed": outcome.changed, "items": names,
                }))
                .into_response());
            }
            Err(FleetError::Stale { .. }) if attempt < ATTEMPTS => continue,
            Err(e) => return Err(e.into()),
        }
    }
    Err(ApiError::internal("update attempts exhausted"))
}

fn first_lines(text: &str, n: usize) -> String {
    let mut out: Vec<&str> = text.lines().take(n).collect();
    if text.lines().count() > n {
        out.push("...");
    }
    out.join("\n")
}

/// The dataset `using-graph-uri` / `using-named-graph-uri` give, if any;
/// 400 when the update also names its own with `USING` or `WITH`.
fn protocol_dataset(params: &Params, update: &Update) -> Result<Option<QueryDataset>, ApiError> {
    let defaults = protocol::all(params, "using-graph-uri");
    let named = protocol::all(params, "using-named-graph-uri");
    if defaults.is_empty() && named.is_empty() {
        return Ok(None);
    }
    let own = update.operations.iter().any(|op| {
        matches!(
            op,
            GraphUpdateOperation::DeleteInsert { using: Some(_), .. }
        )
    });
    if own {
        return Err(ApiError::bad_request(
            "the update names its dataset with USING or WITH and the request with using-graph-uri or using-named-graph-uri; give one",
        ));
    }
    let iri = |v: &str| {
        NamedNode::new(v).map_err(|e| ApiError::bad_request(format!("<{v}> is not an IRI: {e}")))
    };
    let mut spec = QueryDataset::new();
    spec.set_default_graph(
        defaults
            .into_iter()
            .map(|v| iri(v).map(GraphName::NamedNode))
            .collect::<Result<_, _>>()?,
    );
    spec.set_available_named_graphs(
        named
            .into_iter()
            .map(|v| iri(v).map(NamedOrBlankNode::NamedNode))
            .collect::<Result<_, _>>()?,
    );
    Ok(Some(spec))
}

fn item_of(base: &GraphBase, graph: &NamedNode) -> Result<ItemRef, ApiError> {
    base.item_of_graph(graph.as_str()).map_err(|e| {
        ApiError::bad_request(format!(
            "{e}; SPARQL Update on the hub changes item graphs only"
        ))
    })
}

fn default_graph_refused(what: &str) -> ApiError {
    ApiError::bad_request(format!(
        "{what} writes the default graph, which on the hub is the read-only union of the item, inferred and live graphs; name an item graph with GRAPH <...> or WITH <...>"
    ))
}

/// Refusals that need no data: default-graph writes, foreign graphs named
/// as constants, LOAD.
fn check_static(update: &Update, base: &GraphBase) -> Result<(), ApiError> {
    let named_graph = |g: &spargebra::term::GraphName, what: &str| match g {
        spargebra::term::GraphName::NamedNode(n) => item_of(base, n).map(|_| ()),
        spargebra::term::GraphName::DefaultGraph => Err(default_graph_refused(what)),
    };
    let pattern_graph = |g: &GraphNamePattern, what: &str| match g {
        GraphNamePattern::NamedNode(n) => item_of(base, n).map(|_| ()),
        GraphNamePattern::DefaultGraph => Err(default_graph_refused(what)),
        GraphNamePattern::Variable(_) => Ok(()),
    };
    for op in &update.operations {
        match op {
            GraphUpdateOperation::InsertData { data } => {
                for q in data {
                    named_graph(&q.graph_name, "INSERT DATA")?;
                }
            }
            GraphUpdateOperation::DeleteData { data } => {
                for q in data {
                    named_graph(&q.graph_name, "DELETE DATA")?;
                }
            }
            GraphUpdateOperation::DeleteInsert { delete, insert, .. } => {
                for q in delete {
                    pattern_graph(&q.graph_name, "DELETE")?;
                }
                for q in insert {
                    pattern_graph(&q.graph_name, "INSERT")?;
                }
            }
            GraphUpdateOperation::Load { .. } => {
                return Err(ApiError::bad_request(
                    "LOAD is not supported: the hub fetches no documents; PUT the item or use INSERT DATA",
                ));
            }
            GraphUpdateOperation::Clear { graph, .. }
            | GraphUpdateOperation::Drop { graph, .. } => match graph {
                GraphTarget::NamedNode(n) => {
                    item_of(base, n)?;
                }
                GraphTarget::DefaultGraph => {
                    return Err(default_graph_refused("CLEAR/DROP DEFAULT"));
                }
                GraphTarget::NamedGraphs | GraphTarget::AllGraphs => {}
            },
            GraphUpdateOperation::Create { graph, .. } => {
                item_of(base, graph)?;
            }
        }
    }
    Ok(())
}

fn store_err(e: impl std::fmt::Display) -> ApiError {
    ApiError::internal(format!("store: {e}"))
}

fn store_has_quads(store: &Store, graph: &NamedNode) -> bool {
    store
        .quads_for_pattern(None, None, None, Some(graph.as_ref().into()))
        .next()
        .is_some()
}

/// One graph the update touched: its content now, and as first read.
struct Touched {
    now: HashSet<Triple>,
    read: Vec<Triple>,
}

/// The update's view of the fleet: the live store, read without any lock
/// (every read is a snapshot), plus the graphs the update changed so far.
/// Pushes keep committing meanwhile: the store's one write transaction is
/// never taken here. A `WHERE` that follows a change is evaluated on a
/// private copy (the fork) made then, since it must see that change.
struct Working<'a> {
    store: &'a Store,
    base: &'a GraphBase,
    graphs: BTreeMap<String, (NamedNode, Touched)>,
    /// Main's blob of each touched item, read before its content.
    heads: BTreeMap<ItemRef, Option<git2::Oid>>,
    fleet: &'a Fleet,
    changed: bool,
    fork: Option<Store>,
}

impl<'a> Working<'a> {
    fn new(fleet: &'a Fleet) -> Self {
        Working {
            store: fleet.store(),
            base: &fleet.config.graph_base,
            graphs: BTreeMap::new(),
            heads: BTreeMap::new(),
            fleet,
            changed: false,
            fork: None,
        }
    }

    /// The touched graph, read on first use. The index is read before the
    /// store (which the writer publishes first), so the `If-Match` taken
    /// here is never newer than the content read: a commit in between
    /// makes the update re-run rather than be overwritten.
    fn touch(&mut self, graph: &NamedNode) -> Result<&mut HashSet<Triple>, ApiError> {
        if !self.graphs.contains_key(graph.as_str()) {
            let item = item_of(self.base, graph)?;
            let head = self.fleet.index().item_at_head(&item);
            self.heads.insert(item, head);
            let read = graph_triples(self.store, graph)?;
            let now = read.iter().cloned().collect();
            self.graphs.insert(
                graph.as_str().to_owned(),
                (graph.clone(), Touched { now, read }),
            );
        }
        Ok(&mut self
            .graphs
            .get_mut(graph.as_str())
            .expect("inserted above")
            .1
            .now)
    }

    fn has_quads(&self, graph: &NamedNode) -> bool {
        match self.graphs.get(graph.as_str()) {
            Some((_, t)) => !t.now.is_empty(),
            None => store_has_quads(self.store, graph),
        }
    }

    /// Every non-empty item graph.
    fn item_graphs(&self) -> Result<Vec<NamedNode>, ApiError> {
        let mut out = Vec::new();
        for g in self.store.named_graphs() {
            if let NamedOrBlankNode::NamedNode(n) = g.map_err(store_err)?
                && self.base.item_of_graph(n.as_str()).is_ok()
                && !self.graphs.contains_key(n.as_str())
                && store_has_quads(self.store, &n)
            {
                out.push(n);
            }
        }
        for (g, t) in self.graphs.values() {
            if !t.now.is_empty() {
                out.push(g.clone());
            }
        }
        Ok(out)
    }

    fn insert(&mut self, q: &Quad) -> Result<(), ApiError> {
        let GraphName::NamedNode(g) = &q.graph_name else {
            return Err(default_graph_refused("INSERT"));
        };
        let t = Triple::new(q.subject.clone(), q.predicate.clone(), q.object.clone());
        self.touch(g)?.insert(t);
        self.changed = true;
        if let Some(fork) = &self.fork {
            fork.insert(q).map_err(store_err)?;
        }
        Ok(())
    }

    fn remove(&mut self, q: &Quad) -> Result<(), ApiError> {
        let GraphName::NamedNode(g) = &q.graph_name else {
            return Err(default_graph_refused("DELETE"));
        };
        let t = Triple::new(q.subject.clone(), q.predicate.clone(), q.object.clone());
        self.touch(g)?.remove(&t);
        self.changed = true;
        if let Some(fork) = &self.fork {
            fork.remove(q).map_err(store_err)?;
        }
        Ok(())
    }

    fn clear(&mut self, g: &NamedNode) -> Result<(), ApiError> {
        self.touch(g)?.clear();
        self.changed = true;
        if let Some(fork) = &self.fork {
            fork.clear_graph(g.as_ref()).map_err(store_err)?;
        }
        Ok(())
    }

    /// Evaluates a `WHERE`: on the live store while nothing changed yet,
    /// else on the fork.
    fn solutions(
        &mut self,
        pattern: &spargebra::algebra::GraphPattern,
        update: &Update,
        spec: QueryDataset,
        limits: &SparqlLimits,
        deadline: &Deadline,
    ) -> Result<Vec<QuerySolution>, ApiError> {
        if self.changed && self.fork.is_none() {
            self.fork = Some(self.make_fork(deadline)?);
        }
        let store = self.fork.as_ref().unwrap_or(self.store);
        solutions(store, pattern, update, spec, limits, deadline)
    }

    /// A private store with the live store's quads and the changes so far;
    /// costs a copy of the store, paid only by updates whose `WHERE`
    /// follows a change in the same request.
    fn make_fork(&self, deadline: &Deadline) -> Result<Store, ApiError> {
        let fork = Store::new().map_err(store_err)?;
        let mut loader = fork.bulk_loader();
        let mut batch = Vec::with_capacity(4096);
        for q in self.store.iter() {
            let q = q.map_err(store_err)?;
            if let GraphName::NamedNode(g) = &q.graph_name
                && self.graphs.contains_key(g.as_str())
            {
                continue;
            }
            batch.push(q);
            if batch.len() == 4096 {
                deadline.check()?;
                loader
                    .load_quads(std::mem::take(&mut batch))
                    .map_err(store_err)?;
            }
        }
        for (g, t) in self.graphs.values() {
            batch.extend(t.now.iter().map(|t| t.clone().in_graph(g.clone())));
        }
        loader.load_quads(batch).map_err(store_err)?;
        loader.commit().map_err(store_err)?;
        Ok(fork)
    }
}

/// Evaluates `update` against the fleet's store (never locking it) and
/// returns the changed items.
pub fn plan(
    fleet: &Fleet,
    update: &Update,
    using: Option<&QueryDataset>,
    limits: &SparqlLimits,
    deadline: &Deadline,
) -> Result<Plan, ApiError> {
    let base = &fleet.config.graph_base;
    let mut w = Working::new(fleet);
    for op in &update.operations {
        deadline.check()?;
        match op {
            GraphUpdateOperation::InsertData { data } => {
                let mut bnodes = HashMap::new();
                for q in data {
                    let graph = data_graph(&q.graph_name, base, "INSERT DATA")?;
                    let subject = match &q.subject {
                        NamedOrBlankNode::BlankNode(b) => fresh(b, &mut bnodes).into(),
                        s => s.clone(),
                    };
                    let object = match &q.object {
                        Term::BlankNode(b) => fresh(b, &mut bnodes).into(),
                        o => o.clone(),
                    };
                    w.insert(&Quad::new(subject, q.predicate.clone(), object, graph))?;
                }
            }
            GraphUpdateOperation::DeleteData { data } => {
                for q in data {
                    let graph = data_graph(&q.graph_name, base, "DELETE DATA")?;
                    let Some(object) = ground_term(&q.object) else {
                        continue;
                    };
                    w.remove(&Quad::new(
                        q.subject.clone(),
                        q.predicate.clone(),
                        object,
                        graph,
                    ))?;
                }
            }
            GraphUpdateOperation::DeleteInsert {
                delete,
                insert,
                using: own,
                pattern,
            } => {
                let spec = match (own, using) {
                    (Some(own), _) => QueryDataset::from(own.clone()),
                    (None, Some(given)) => given.clone(),
                    (None, None) => {
                        let mut spec = QueryDataset::new();
                        spec.set_default_graph_as_union();
                        spec
                    }
                };
                let solutions = w.solutions(pattern, update, spec, limits, deadline)?;
                let mut removals = Vec::new();
                let mut additions = Vec::new();
                for solution in &solutions {
                    for p in delete {
                        if let Some(q) = ground_quad(p, solution) {
                            removals.push(q);
                        }
                    }
                    let mut bnodes = HashMap::new();
                    for p in insert {
                        if let Some(q) = template_quad(p, solution, &mut bnodes) {
                            additions.push(q);
                        }
                    }
                }
                for q in removals.iter().chain(&additions) {
                    match &q.graph_name {
                        GraphName::NamedNode(g) => {
                            item_of(base, g)?;
                        }
                        _ => return Err(default_graph_refused("DELETE/INSERT")),
                    }
                }
                for q in &removals {
                    w.remove(q)?;
                }
                for q in &additions {
                    w.insert(q)?;
                }
            }
            GraphUpdateOperation::Clear { graph, silent }
            | GraphUpdateOperation::Drop { graph, silent } => {
                let graphs = match graph {
                    GraphTarget::NamedNode(g) => {
                        item_of(base, g)?;
                        if !w.has_quads(g) {
                            if *silent {
                                continue;
                            }
                            return Err(ApiError::not_found(format!(
                                "graph <{g}> does not exist: no such item (use SILENT to ignore)"
                            )));
                        }
                        vec![g.clone()]
                    }
                    GraphTarget::DefaultGraph => {
                        return Err(default_graph_refused("CLEAR/DROP DEFAULT"));
                    }
                    GraphTarget::NamedGraphs | GraphTarget::AllGraphs => w.item_graphs()?,
                };
                for g in graphs {
                    w.clear(&g)?;
                }
            }
            GraphUpdateOperation::Create { graph, silent } => {
                item_of(base, graph)?;
                if w.has_quads(graph) && !silent {
                    return Err(ApiError::bad_request(format!(
                        "graph <{graph}> already exists (use SILENT to ignore)"
                    )));
                }
                // An empty item does not exist; creating one changes nothing.
            }
            GraphUpdateOperation::Load { .. } => {
                return Err(ApiError::bad_request(
                    "LOAD is not supported: the hub fetches no documents",
                ));
            }
        }
    }
    deadline.check()?;
    let genid = base.genid_prefix();
    let mut items = Vec::new();
    let mut expect = Vec::new();
    for (graph, touched) in w.graphs.into_values() {
        let item = item_of(base, &graph)?;
        let new = CanonicalGraph::from_triples(touched.now, &genid);
        let old = CanonicalGraph::from_triples(touched.read, &genid);
        if new.lines() == old.lines() {
            continue;
        }
        if let Some(Some(blob)) = w.heads.get(&item) {
            expect.push((item.clone(), Expect::Blob(*blob)));
        }
        items.push((item, (!new.is_empty()).then_some(new)));
    }
    Ok(Plan { items, expect })
}

fn data_graph(
    g: &spargebra::term::GraphName,
    base: &GraphBase,
    what: &str,
) -> Result<NamedNode, ApiError> {
    match g {
        spargebra::term::GraphName::NamedNode(n) => {
            item_of(base, n)?;
            Ok(n.clone())
        }
        spargebra::term::GraphName::DefaultGraph => Err(default_graph_refused(what)),
    }
}

fn graph_triples(store: &Store, graph: &NamedNode) -> Result<Vec<Triple>, ApiError> {
    store
        .quads_for_pattern(
            None,
            None,
            None,
            Some(GraphNameRef::NamedNode(graph.as_ref())),
        )
        .map(|q| {
            q.map(|q| Triple::new(q.subject, q.predicate, q.object))
                .map_err(store_err)
        })
        .collect()
}

fn fresh(b: &BlankNode, map: &mut HashMap<BlankNode, BlankNode>) -> BlankNode {
    map.entry(b.clone()).or_default().clone()
}

/// Evaluates an update's `WHERE` on `store`, within the time limit and
/// the solution limit of [`super::guard`].
fn solutions(
    store: &Store,
    pattern: &spargebra::algebra::GraphPattern,
    update: &Update,
    spec: QueryDataset,
    limits: &SparqlLimits,
    deadline: &Deadline,
) -> Result<Vec<QuerySolution>, ApiError> {
    let query = spargebra::Query::Select {
        dataset: None,
        pattern: pattern.clone(),
        base_iri: update.base_iri.clone(),
    };
    let mut prepared =
        super::guard::evaluator(deadline, limits).for_query(super::guard::guard_query(query));
    *prepared.dataset_mut() = spec;
    let results = prepared.on_store(store).execute().map_err(|e| match e {
        oxigraph::sparql::QueryEvaluationError::Cancelled => deadline.error(),
        other => ApiError::bad_request(format!("the update's WHERE cannot be evaluated: {other}")),
    })?;
    let QueryResults::Solutions(iter) = results else {
        return Err(ApiError::internal("a SELECT gave no solutions"));
    };
    let mut out = Vec::new();
    for (n, s) in iter.enumerate() {
        if n % 1024 == 0 {
            deadline.check()?;
        }
        if n >= limits.max_sorted {
            return Err(ApiError {
                details: vec![json!({"max_sorted": limits.max_sorted})],
                ..ApiError::bad_request(format!(
                    "the update's WHERE gives more than the hub's limit of {} solutions; narrow it or split the update",
                    limits.max_sorted
                ))
            });
        }
        out.push(s.map_err(|e| match e {
            oxigraph::sparql::QueryEvaluationError::Cancelled => deadline.error(),
            other => ApiError::bad_request(format!("the update's WHERE failed: {other}")),
        })?);
    }
    Ok(out)
}

fn bound(v: &Variable, s: &QuerySolution) -> Option<Term> {
    s.get(v).cloned()
}

#[allow(unreachable_patterns)]
fn ground_term(t: &GroundTerm) -> Option<Term> {
    match t {
        GroundTerm::NamedNode(n) => Some(n.clone().into()),
        GroundTerm::Literal(l) => Some(l.clone().into()),
        _ => None,
    }
}

#[allow(unreachable_patterns)]
fn ground_term_pattern(t: &GroundTermPattern, s: &QuerySolution) -> Option<Term> {
    match t {
        GroundTermPattern::NamedNode(n) => Some(n.clone().into()),
        GroundTermPattern::Literal(l) => Some(Term::Literal(l.clone())),
        GroundTermPattern::Variable(v) => bound(v, s),
        _ => None,
    }
}

#[allow(unreachable_patterns)]
fn term_pattern(
    t: &TermPattern,
    s: &QuerySolution,
    bnodes: &mut HashMap<BlankNode, BlankNode>,
) -> Option<Term> {
    match t {
        TermPattern::NamedNode(n) => Some(n.clone().into()),
        TermPattern::BlankNode(b) => Some(fresh(b, bnodes).into()),
        TermPattern::Literal(l) => Some(Literal::clone(l).into()),
        TermPattern::Variable(v) => bound(v, s),
        _ => None,
    }
}

fn predicate(p: &NamedNodePattern, s: &QuerySolution) -> Option<NamedNode> {
    match p {
        NamedNodePattern::NamedNode(n) => Some(n.clone()),
        NamedNodePattern::Variable(v) => match bound(v, s)? {
            Term::NamedNode(n) => Some(n),
            _ => None,
        },
    }
}

fn graph_name(g: &GraphNamePattern, s: &QuerySolution) -> Option<GraphName> {
    match g {
        GraphNamePattern::NamedNode(n) => Some(GraphName::NamedNode(n.clone())),
        GraphNamePattern::DefaultGraph => Some(GraphName::DefaultGraph),
        GraphNamePattern::Variable(v) => match bound(v, s)? {
            Term::NamedNode(n) => Some(GraphName::NamedNode(n)),
            _ => None,
        },
    }
}

fn subject_of(t: Term) -> Option<NamedOrBlankNode> {
    match t {
        Term::NamedNode(n) => Some(n.into()),
        Term::BlankNode(b) => Some(b.into()),
        _ => None,
    }
}

/// A `DELETE` template instantiated by one solution; `None` when a
/// variable is unbound or lands where its term cannot go.
fn ground_quad(p: &GroundQuadPattern, s: &QuerySolution) -> Option<Quad> {
    Some(Quad::new(
        subject_of(ground_term_pattern(&p.subject, s)?)?,
        predicate(&p.predicate, s)?,
        ground_term_pattern(&p.object, s)?,
        graph_name(&p.graph_name, s)?,
    ))
}

/// An `INSERT` template instantiated by one solution, blank nodes fresh
/// per solution.
fn template_quad(
    p: &QuadPattern,
    s: &QuerySolution,
    bnodes: &mut HashMap<BlankNode, BlankNode>,
) -> Option<Quad> {
    Some(Quad::new(
        subject_of(term_pattern(&p.subject, s, bnodes)?)?,
        predicate(&p.predicate, s)?,
        term_pattern(&p.object, s, bnodes)?,
        graph_name(&p.graph_name, s)?,
    ))
}
