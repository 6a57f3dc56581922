//! The KB-API methods: one request (`protocol::Request`) applied to the
//! knowledge base, answered with a JSON value or an error naming an
//! exception, with the arguments, defaults and answer shapes of
//! KnowledgeCore 2.8 (the maintained server pykb talks to).
//!
//! The one thing to know: nothing here reasons, stores or matches events
//! itself. Every method is a call of `Kb`'s ORO operations (add,
//! safe_add, update, remove, find, lookup, subscribe, ...) on the models
//! the `models` argument names; this module only translates names
//! (`oro::Names`) and shapes. Subscriptions are the Kb's own, with a
//! callback that hands the event to the connection's [`EventSink`].

use super::oro::{MYSELF, Names};
use super::protocol::Request;
use crate::kb::{Event, EventKind, Kb, KbError, ModelId, Profile, ResourceKind, SubscriptionId};
use oxigraph::model::{NamedNodeRef, Term};
use serde_json::{Map, Value, json};
use std::collections::BTreeSet;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// The methods and their signatures, as `methods` lists them.
pub const METHODS: &[(&str, &str)] = &[
    ("hello", "hello()"),
    ("version", "version()"),
    ("methods", "methods()"),
    ("add", "add(stmts, models=None, lifespan=0)"),
    ("safe_add", "safe_add(stmts, models=None, lifespan=0)"),
    ("update", "update(stmts, models=None, lifespan=0)"),
    ("revise", "revise(stmts, policy)"),
    ("retract", "retract(stmts, models=None)"),
    ("remove", "remove(stmts, models=None)"),
    ("find", "find(patterns, vars=None, models=None)"),
    ("exist", "exist(stmts, models=None)"),
    ("about", "about(term, models=None)"),
    ("lookup", "lookup(resource, models=None)"),
    ("label", "label(term, models=None)"),
    ("details", "details(resource, models=None)"),
    ("classesof", "classesof(term, direct=False, models=None)"),
    ("sparql", "sparql(query, model=None)"),
    ("clear", "clear()"),
    (
        "subscribe",
        "subscribe(patterns, one_shot=False, models=None, event='true')",
    ),
    ("close", "close()"),
];

/// A failed call: the exception name and message of the `error` answer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ApiError {
    pub exception: &'static str,
    pub message: String,
}

impl ApiError {
    fn arg(message: impl Into<String>) -> Self {
        Self {
            exception: "BadArgument",
            message: message.into(),
        }
    }
}

impl From<KbError> for ApiError {
    fn from(e: KbError) -> Self {
        let exception = match &e {
            KbError::Statement { .. } => "StatementError",
            KbError::Contradiction { .. } => "ContradictionError",
            KbError::Query { .. } => "QueryError",
            KbError::Id(_) => "BadArgument",
            _ => "KbError",
        };
        Self {
            exception,
            message: e.to_string(),
        }
    }
}

/// Where a subscription's events go: the event id, its content (the new
/// or lost bindings in short names, as KnowledgeCore sends them) and the
/// Kb's event itself.
pub type EventSink = Arc<dyn Fn(&str, Value, &Event) + Send + Sync>;

/// One client's state: its subscriptions and where their events go.
pub struct Session {
    sink: EventSink,
    counter: Arc<AtomicU64>,
    /// Event id, then the Kb subscriptions behind it (one per model).
    subscriptions: Vec<(String, Vec<SubscriptionId>)>,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("subscriptions", &self.subscriptions.len())
            .finish_non_exhaustive()
    }
}

impl Session {
    /// A session whose events go to `sink`; event ids are numbered from
    /// `counter`, shared by every session of one service.
    pub fn new(sink: EventSink, counter: Arc<AtomicU64>) -> Self {
        Self {
            sink,
            counter,
            subscriptions: Vec::new(),
        }
    }

    /// Drops every subscription of this session (when its client leaves).
    pub fn end(&mut self, kb: &mut Kb) {
        for (_, ids) in self.subscriptions.drain(..) {
            for id in ids {
                kb.unsubscribe(id);
            }
        }
    }
}

/// Named arguments of one call: positional first, then keywords.
struct Args<'a> {
    req: &'a Request,
    params: &'static [&'static str],
}

impl<'a> Args<'a> {
    fn get(&self, name: &str) -> Option<&'a Value> {
        let i = self.params.iter().position(|p| *p == name)?;
        self.req
            .args
            .get(i)
            .or_else(|| self.req.kwargs.get(name))
            .filter(|v| !v.is_null())
    }

    fn check(&self) -> Result<(), ApiError> {
        if self.req.args.len() > self.params.len() {
            return Err(ApiError::arg(format!(
                "{} takes {} argument(s) ({}), got {}",
                self.req.method,
                self.params.len(),
                self.params.join(", "),
                self.req.args.len()
            )));
        }
        if let Some(k) = self
            .req
            .kwargs
            .keys()
            .find(|k| !self.params.contains(&k.as_str()))
        {
            return Err(ApiError::arg(format!(
                "{} has no argument {k:?} (it takes {})",
                self.req.method,
                self.params.join(", ")
            )));
        }
        Ok(())
    }

    fn required(&self, name: &str) -> Result<&'a Value, ApiError> {
        self.get(name).ok_or_else(|| {
            ApiError::arg(format!(
                "{}: the argument {name} is missing",
                self.req.method
            ))
        })
    }

    /// A list of strings (a lone string is a list of one).
    fn strings(&self, name: &str) -> Result<Vec<String>, ApiError> {
        let bad = |v: &Value| {
            ApiError::arg(format!(
                "{}: {name} must be a list of strings, got {v}",
                self.req.method
            ))
        };
        match self.required(name)? {
            Value::String(s) => Ok(vec![s.clone()]),
            Value::Array(a) => a
                .iter()
                .map(|v| v.as_str().map(str::to_owned).ok_or_else(|| bad(v)))
                .collect(),
            other => Err(bad(other)),
        }
    }

    fn string(&self, name: &str) -> Result<String, ApiError> {
        match self.required(name)? {
            Value::String(s) => Ok(s.clone()),
            other => Err(ApiError::arg(format!(
                "{}: {name} must be a string, got {other}",
                self.req.method
            ))),
        }
    }

    fn bool(&self, name: &str) -> Result<bool, ApiError> {
        match self.get(name) {
            None => Ok(false),
            Some(Value::Bool(b)) => Ok(*b),
            Some(other) => Err(ApiError::arg(format!(
                "{}: {name} must be true or false, got {other}",
                self.req.method
            ))),
        }
    }
}

/// Applies one request. `close` is the connection's business and never
/// reaches here.
pub fn call(
    kb: &mut Kb,
    names: &Names,
    session: &mut Session,
    req: &Request,
) -> Result<Value, ApiError> {
    let Some(&(_, signature)) = METHODS.iter().find(|(m, _)| *m == req.method) else {
        return Err(ApiError {
            exception: "UnknownMethod",
            message: format!(
                "no method {:?}; `methods` lists them: {}",
                req.method,
                METHODS
                    .iter()
                    .map(|(m, _)| *m)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    };
    let params = params_of(signature);
    let a = Args { req, params };
    a.check()?;
    match req.method.as_str() {
        "hello" => Ok(json!(format!(
            "fleetkb {}, KB-API of the ORO / KnowledgeCore family",
            env!("CARGO_PKG_VERSION")
        ))),
        "version" => Ok(json!(env!("CARGO_PKG_VERSION"))),
        "methods" => Ok(json!(METHODS.iter().map(|(_, s)| *s).collect::<Vec<_>>())),
        "add" | "safe_add" | "update" => {
            let stmts = a.strings("stmts")?;
            let models = models(kb, a.get("models"))?;
            let profile = lifespan(a.get("lifespan"))?;
            revise(kb, names, &req.method, &stmts, &models, profile)
        }
        "revise" => {
            let stmts = a.strings("stmts")?;
            let Value::Object(policy) = a.required("policy")? else {
                return Err(ApiError::arg("revise: policy must be a dictionary"));
            };
            let method = policy
                .get("method")
                .and_then(Value::as_str)
                .ok_or_else(|| ApiError::arg("revise: policy needs a \"method\""))?;
            let models = models(kb, policy.get("models"))?;
            let profile = lifespan(policy.get("lifespan"))?;
            revise(kb, names, method, &stmts, &models, profile)
        }
        "retract" | "remove" => {
            let stmts = a.strings("stmts")?;
            let models = models(kb, a.get("models"))?;
            revise(kb, names, "retract", &stmts, &models, Profile::LongTerm)
        }
        "find" => {
            let patterns = a.strings("patterns")?;
            let vars = match a.get("vars") {
                None => Vec::new(),
                Some(_) => a.strings("vars")?,
            };
            let models = models(kb, a.get("models"))?;
            find(kb, names, &patterns, &vars, &models)
        }
        "exist" => {
            let stmts = a.strings("stmts")?;
            let models = models(kb, a.get("models"))?;
            let stmts = rewrite(kb, names, &stmts)?;
            let refs: Vec<&str> = stmts.iter().map(String::as_str).collect();
            for m in &models {
                if !kb.exists(m, &refs)? {
                    return Ok(json!(false));
                }
            }
            Ok(json!(true))
        }
        "about" => {
            let term = a.string("term")?;
            let models = models(kb, a.get("models"))?;
            about(kb, names, &term, &models)
        }
        "lookup" => {
            let resource = a.string("resource")?;
            let models = models(kb, a.get("models"))?;
            lookup(kb, names, &resource, &models)
        }
        "label" => {
            let term = a.string("term")?;
            let models = models(kb, a.get("models"))?;
            label(kb, names, &term, &models)
        }
        "details" => {
            let resource = a.string("resource")?;
            let models = models(kb, a.get("models"))?;
            details(kb, names, &resource, &models)
        }
        "classesof" => {
            let term = a.string("term")?;
            let models = models(kb, a.get("models"))?;
            let t = names.term(&term, &known(kb));
            let mut out = BTreeSet::new();
            for m in &models {
                for c in kb.classes_of(m, &t)? {
                    out.insert(short_text(names, &c));
                }
            }
            Ok(json!(out.into_iter().collect::<Vec<_>>()))
        }
        "sparql" => {
            let query = a.string("query")?;
            let model = match a.get("model") {
                None => kb.me(),
                Some(v) => models(kb, Some(v))?
                    .into_iter()
                    .next()
                    .unwrap_or_else(|| kb.me()),
            };
            sparql(kb, &model, &query)
        }
        "clear" => {
            for m in kb.models() {
                kb.remove(&m, &["?s ?p ?o"])?;
            }
            session.end(kb);
            Ok(Value::Null)
        }
        "subscribe" => {
            let patterns = a.strings("patterns")?;
            let one_shot = a.bool("one_shot")?;
            let models = models(kb, a.get("models"))?;
            let kind = match a.get("event").map(|v| v.as_str().unwrap_or("")) {
                None | Some("true" | "NEW_INSTANCE" | "FACT_CHECKING" | "becomes_true") => {
                    EventKind::BecomesTrue
                }
                Some("false" | "becomes_false") => EventKind::BecomesFalse,
                Some("toggle" | "toggles") => EventKind::Toggles,
                Some(other) => {
                    return Err(ApiError::arg(format!(
                        "subscribe: event must be \"true\", \"false\" or \"toggle\", got {other:?}"
                    )));
                }
            };
            subscribe(kb, names, session, &patterns, one_shot, &models, kind)
        }
        other => Err(ApiError {
            exception: "UnknownMethod",
            message: format!("{other} is handled by the connection"),
        }),
    }
}

/// The parameter names of a signature such as `find(patterns, vars=None)`.
fn params_of(signature: &'static str) -> &'static [&'static str] {
    // The table is static: name each list once.
    match signature.split('(').next().unwrap_or("") {
        "add" | "safe_add" | "update" => &["stmts", "models", "lifespan"],
        "revise" => &["stmts", "policy"],
        "retract" | "remove" | "exist" => &["stmts", "models"],
        "find" => &["patterns", "vars", "models"],
        "about" | "label" => &["term", "models"],
        "lookup" | "details" => &["resource", "models"],
        "classesof" => &["term", "direct", "models"],
        "sparql" => &["query", "model"],
        "subscribe" => &["patterns", "one_shot", "models", "event"],
        _ => &[],
    }
}

/// The `models` argument: none, `[]` or `myself` is the robot's own model;
/// `all` every model the KB holds; other names are agents' models (made on
/// first write).
fn models(kb: &Kb, v: Option<&Value>) -> Result<Vec<ModelId>, ApiError> {
    let one = |s: &str| -> Result<ModelId, ApiError> {
        match s {
            "" | MYSELF | "default" => Ok(kb.me()),
            s => ModelId::new(s).map_err(|e| ApiError::arg(format!("models: {e}"))),
        }
    };
    let list: Vec<&str> = match v {
        None | Some(Value::Null) => Vec::new(),
        Some(Value::String(s)) => vec![s.as_str()],
        Some(Value::Array(a)) => a
            .iter()
            .map(|v| {
                v.as_str().ok_or_else(|| {
                    ApiError::arg(format!("models must be a list of model names, got {v}"))
                })
            })
            .collect::<Result<_, _>>()?,
        Some(other) => {
            return Err(ApiError::arg(format!(
                "models must be a list of model names, got {other}"
            )));
        }
    };
    if list.is_empty() {
        return Ok(vec![kb.me()]);
    }
    if list.contains(&"all") {
        let mut all = kb.models();
        if !all.contains(&kb.me()) {
            all.insert(0, kb.me());
        }
        return Ok(all);
    }
    let mut out: Vec<ModelId> = Vec::new();
    for s in list {
        let m = one(s)?;
        if !out.contains(&m) {
            out.push(m);
        }
    }
    Ok(out)
}

/// `lifespan` in seconds, rounded up to a memory profile: up to 10 s
/// short-term, up to 300 s episodic, beyond (or 0) long-term.
fn lifespan(v: Option<&Value>) -> Result<Profile, ApiError> {
    let secs = match v {
        None | Some(Value::Null) => 0.0,
        Some(Value::Number(n)) => n.as_f64().unwrap_or(0.0),
        Some(other) => {
            return Err(ApiError::arg(format!(
                "lifespan must be a number of seconds, got {other}"
            )));
        }
    };
    Ok(if secs <= 0.0 {
        Profile::LongTerm
    } else if secs <= 10.0 {
        Profile::ShortTerm
    } else if secs <= 300.0 {
        Profile::Episodic
    } else {
        Profile::LongTerm
    })
}

/// Whether the store mentions an IRI anywhere.
fn known(kb: &Kb) -> impl Fn(&str) -> bool + '_ {
    let store = kb.store();
    move |iri: &str| {
        let Ok(n) = NamedNodeRef::new(iri) else {
            return false;
        };
        store
            .quads_for_pattern(Some(n.into()), None, None, None)
            .next()
            .is_some()
            || store
                .quads_for_pattern(None, None, Some(n.into()), None)
                .next()
                .is_some()
            || store
                .quads_for_pattern(None, Some(n), None, None)
                .next()
                .is_some()
    }
}

fn rewrite(kb: &Kb, names: &Names, stmts: &[String]) -> Result<Vec<String>, ApiError> {
    let known = known(kb);
    stmts
        .iter()
        .map(|s| {
            names.statement(s, &known).map_err(|message| ApiError {
                exception: "StatementError",
                message,
            })
        })
        .collect()
}

fn revise(
    kb: &mut Kb,
    names: &Names,
    method: &str,
    stmts: &[String],
    models: &[ModelId],
    profile: Profile,
) -> Result<Value, ApiError> {
    let rewritten = rewrite(kb, names, stmts)?;
    let refs: Vec<&str> = rewritten.iter().map(String::as_str).collect();
    for m in models {
        match method {
            "add" => {
                kb.add(m, &refs, profile)?;
            }
            "safe_add" | "safe_update" => {
                kb.safe_add(m, &refs, profile)?;
            }
            "update" | "revision" => {
                // As KnowledgeCore: a functional property's value is
                // replaced, any other statement is added.
                let (functional, plain): (Vec<&str>, Vec<&str>) =
                    refs.iter().partition(|s| is_functional(kb, m, s));
                if !plain.is_empty() {
                    kb.add(m, &plain, profile)?;
                }
                if !functional.is_empty() {
                    kb.update(m, &functional, profile)?;
                }
            }
            "retract" => {
                kb.remove(m, &refs)?;
            }
            other => {
                return Err(ApiError::arg(format!(
                    "revise: unknown method {other:?} (add, safe_add, update, safe_update, revision, retract)"
                )));
            }
        }
    }
    Ok(Value::Null)
}

/// Whether a statement's predicate is functional in a model.
fn is_functional(kb: &mut Kb, model: &ModelId, statement: &str) -> bool {
    let toks: Vec<&str> = statement.split_whitespace().collect();
    let Some(p) = toks.get(1) else {
        return false;
    };
    if p.starts_with('?') {
        return false;
    }
    kb.exists(model, &[&format!("{p} a owl:FunctionalProperty")])
        .unwrap_or(false)
}

/// The variables of rewritten patterns, in order of appearance.
fn variables(patterns: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for p in patterns {
        for t in p.split_whitespace() {
            if let Some(v) = t.strip_prefix('?').or_else(|| t.strip_prefix('$'))
                && !v.is_empty()
                && !out.iter().any(|o| o == v)
            {
                out.push(v.to_owned());
            }
        }
    }
    out
}

/// Which variables to select and the key each gets in the answer: named
/// variables by their name; when only anonymous ones (`?__x`, pykb's `*`)
/// are asked for, `var1`, `var2`, ... (KnowledgeCore's rule).
fn selection(asked: &[String], patterns: &[String]) -> Vec<(String, String)> {
    let vars: Vec<String> = if asked.iter().all(|v| v.trim().is_empty()) {
        variables(patterns)
    } else {
        asked
            .iter()
            .map(|v| v.trim().trim_start_matches(['?', '$']).to_owned())
            .collect()
    };
    let named: Vec<String> = vars
        .iter()
        .filter(|v| !v.starts_with("__"))
        .cloned()
        .collect();
    if named.is_empty() {
        vars.into_iter()
            .enumerate()
            .map(|(i, v)| (v, format!("var{}", i + 1)))
            .collect()
    } else {
        named.into_iter().map(|v| (v.clone(), v)).collect()
    }
}

fn find(
    kb: &mut Kb,
    names: &Names,
    patterns: &[String],
    vars: &[String],
    models: &[ModelId],
) -> Result<Value, ApiError> {
    let rewritten = rewrite(kb, names, patterns)?;
    let refs: Vec<&str> = rewritten.iter().map(String::as_str).collect();
    let selected = selection(vars, &rewritten);
    if selected.is_empty() {
        // No variable: KnowledgeCore answers the patterns when they hold.
        for m in models {
            if !kb.exists(m, &refs)? {
                return Ok(json!([]));
            }
        }
        return Ok(json!(patterns));
    }
    let var_refs: Vec<&str> = selected.iter().map(|(v, _)| v.as_str()).collect();
    let mut out = Vec::new();
    for m in models {
        for b in kb.find(m, &var_refs, &refs, &[])? {
            out.push(Value::Object(row(names, &selected, &b)));
        }
    }
    Ok(Value::Array(out))
}

fn row(names: &Names, selected: &[(String, String)], b: &crate::kb::Binding) -> Map<String, Value> {
    selected
        .iter()
        .filter_map(|(v, key)| b.get(v).map(|t| (key.clone(), names.short(t))))
        .collect()
}

fn short_text(names: &Names, t: &Term) -> String {
    match names.short(t) {
        Value::String(s) => s,
        other => other.to_string(),
    }
}

fn about(kb: &mut Kb, names: &Names, raw: &str, models: &[ModelId]) -> Result<Value, ApiError> {
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    let term = (raw.split_whitespace().count() == 1).then(|| names.term(raw, &known(kb)));
    let label = serde_json::to_string(raw).expect("a string serializes");
    for m in models {
        let mut q = String::from("SELECT ?s ?p ?o WHERE { ");
        if let Some(t) = &term {
            q.push_str(&format!(
                "{{ {t} ?p ?o . BIND({t} AS ?s) }} UNION {{ ?s {t} ?o . BIND({t} AS ?p) }} UNION {{ ?s ?p {t} . BIND({t} AS ?o) }} UNION "
            ));
        }
        q.push_str(&format!(
            "{{ ?s rdfs:label ?o . BIND(rdfs:label AS ?p) FILTER(CONTAINS(STR(?o), {label})) }} }}"
        ));
        for row in select(kb, m, &q)? {
            let triple: Vec<Value> = ["s", "p", "o"]
                .iter()
                .map(|v| row.get(*v).map_or(Value::Null, |t| names.short(t)))
                .collect();
            let key = Value::Array(triple.clone()).to_string();
            if seen.insert(key) {
                out.push(Value::Array(triple));
            }
        }
    }
    Ok(Value::Array(out))
}

/// A SELECT over one model, its rows by variable name.
fn select(kb: &mut Kb, model: &ModelId, q: &str) -> Result<Vec<crate::kb::Binding>, ApiError> {
    use oxigraph::sparql::QueryResults;
    match kb.query_model(model, q)? {
        QueryResults::Solutions(solutions) => {
            let mut out = Vec::new();
            for s in solutions {
                let s = s.map_err(|e| ApiError {
                    exception: "QueryError",
                    message: e.to_string(),
                })?;
                out.push(
                    s.iter()
                        .map(|(v, t)| (v.as_str().to_owned(), t.clone()))
                        .collect(),
                );
            }
            Ok(out)
        }
        _ => Ok(Vec::new()),
    }
}

/// KnowledgeCore's type names of a resource in a model.
fn type_of(kb: &mut Kb, model: &ModelId, kind: ResourceKind, term: &str) -> &'static str {
    match kind {
        ResourceKind::Class => "class",
        ResourceKind::Instance => "instance",
        ResourceKind::Property => {
            if kb
                .exists(model, &[&format!("{term} a owl:DatatypeProperty")])
                .unwrap_or(false)
            {
                "datatype_property"
            } else {
                "object_property"
            }
        }
    }
}

fn lookup(kb: &mut Kb, names: &Names, raw: &str, models: &[ModelId]) -> Result<Value, ApiError> {
    let mut found: BTreeSet<(String, &'static str)> = BTreeSet::new();
    for m in models {
        for f in kb.lookup(m, raw, None)? {
            let t = f.resource.to_string();
            let ty = type_of(kb, m, f.kind, &t);
            found.insert((short_text(names, &f.resource), ty));
        }
        // The name itself, when the KB knows it.
        if raw.split_whitespace().count() == 1 {
            let t = names.term(raw, &known(kb));
            let iri = t.trim_start_matches('<').trim_end_matches('>').to_owned();
            if t.starts_with('<') && known(kb)(&iri) {
                let kind = resource_kind(kb, m, &t);
                let ty = type_of(kb, m, kind, &t);
                found.insert((names.short_iri(&iri), ty));
            }
        }
    }
    Ok(json!(
        found
            .into_iter()
            .map(|(id, ty)| json!([id, ty]))
            .collect::<Vec<_>>()
    ))
}

/// Class, property or instance, from what a model says of a term.
fn resource_kind(kb: &mut Kb, model: &ModelId, t: &str) -> ResourceKind {
    let ask = |kb: &mut Kb, p: &str| kb.exists(model, &[p]).unwrap_or(false);
    if ask(kb, &format!("{t} rdfs:subClassOf ?c"))
        || ask(kb, &format!("?i a {t}"))
        || ask(kb, &format!("{t} a owl:Class"))
    {
        ResourceKind::Class
    } else if ask(kb, &format!("?s {t} ?o")) || ask(kb, &format!("{t} a rdf:Property")) {
        ResourceKind::Property
    } else {
        ResourceKind::Instance
    }
}

fn labels(
    kb: &mut Kb,
    names: &Names,
    t: &str,
    models: &[ModelId],
) -> Result<Map<String, Value>, ApiError> {
    let mut out = Map::new();
    for m in models {
        for b in kb.find(m, &["l"], &[&format!("{t} rdfs:label ?l")], &[])? {
            if let Some(Term::Literal(l)) = b.get("l") {
                let key = l.language().unwrap_or("default").to_owned();
                out.insert(key, json!(l.value()));
            }
        }
    }
    if !out.contains_key("default") {
        let default = out.get("en").cloned().unwrap_or_else(|| {
            let iri = t.trim_start_matches('<').trim_end_matches('>');
            json!(names.short_iri(iri))
        });
        out.insert("default".into(), default);
    }
    Ok(out)
}

fn label(kb: &mut Kb, names: &Names, raw: &str, models: &[ModelId]) -> Result<Value, ApiError> {
    let t = names.term(raw, &known(kb));
    Ok(Value::Object(labels(kb, names, &t, models)?))
}

fn details(kb: &mut Kb, names: &Names, raw: &str, models: &[ModelId]) -> Result<Value, ApiError> {
    let t = names.term(raw, &known(kb));
    let m = models.first().cloned().unwrap_or_else(|| kb.me());
    let kind = resource_kind(kb, &m, &t);
    let ty = type_of(kb, &m, kind, &t);
    let mut res = Map::new();
    res.insert(
        "label".into(),
        Value::Object(labels(kb, names, &t, models)?),
    );
    res.insert("id".into(), json!(raw));
    res.insert("type".into(), json!(ty));
    let list = |kb: &mut Kb, name: &str, id: &str, pattern: String| -> Result<Value, ApiError> {
        let mut values = Vec::new();
        let mut seen = BTreeSet::new();
        for b in kb.find(&m, &["r"], &[&pattern], &[])? {
            if let Some(r) = b.get("r") {
                let short = short_text(names, r);
                if r.to_string() == t || !seen.insert(short.clone()) {
                    continue;
                }
                let l = labels(kb, names, &r.to_string(), models)?;
                values.push(json!({"id": short, "label": l}));
            }
        }
        Ok(json!({"name": name, "id": id, "values": values}))
    };
    let attributes = match kind {
        ResourceKind::Class => vec![
            list(
                kb,
                "Parents",
                "superClasses",
                format!("{t} rdfs:subClassOf ?r"),
            )?,
            list(
                kb,
                "Children",
                "subClasses",
                format!("?r rdfs:subClassOf {t}"),
            )?,
            list(kb, "Instances", "instances", format!("?r a {t}"))?,
        ],
        ResourceKind::Instance => vec![list(kb, "Classes", "classes", format!("{t} a ?r"))?],
        ResourceKind::Property => Vec::new(),
    };
    res.insert("attributes".into(), Value::Array(attributes));
    Ok(Value::Object(res))
}

fn sparql(kb: &mut Kb, model: &ModelId, query: &str) -> Result<Value, ApiError> {
    let failed = |e: &dyn std::fmt::Display| ApiError {
        exception: "QueryError",
        message: e.to_string(),
    };
    let bytes = super::results_json(kb.query_model(model, query)?).map_err(|e| failed(&e))?;
    serde_json::from_slice(&bytes).map_err(|e| failed(&e))
}

fn subscribe(
    kb: &mut Kb,
    names: &Names,
    session: &mut Session,
    patterns: &[String],
    one_shot: bool,
    models: &[ModelId],
    kind: EventKind,
) -> Result<Value, ApiError> {
    let rewritten = rewrite(kb, names, patterns)?;
    let refs: Vec<&str> = rewritten.iter().map(String::as_str).collect();
    let selected = selection(&[], &rewritten);
    let id = format!(
        "evt_{}",
        session.counter.fetch_add(1, Ordering::Relaxed) + 1
    );
    // One Kb subscription per model; a one-shot event fires once overall.
    let spent = Arc::new(AtomicBool::new(false));
    let trigger = if one_shot {
        crate::kb::Trigger::Once
    } else {
        crate::kb::Trigger::Repeat
    };
    let mut ids = Vec::new();
    for m in models {
        let sink = session.sink.clone();
        let names = names.clone();
        let selected = selected.clone();
        let evt = id.clone();
        let spent = spent.clone();
        let callback = Box::new(move |e: &Event| {
            if one_shot && spent.swap(true, Ordering::SeqCst) {
                return;
            }
            let content: Vec<Value> = e
                .bindings
                .iter()
                .map(|b| Value::Object(row(&names, &selected, b)))
                .collect();
            sink(&evt, Value::Array(content), e);
        });
        match kb.subscribe(m, &refs, kind, trigger, callback) {
            Ok(s) => ids.push(s),
            Err(e) => {
                for s in ids {
                    kb.unsubscribe(s);
                }
                return Err(e.into());
            }
        }
    }
    session.subscriptions.push((id.clone(), ids));
    Ok(json!(id))
}
