//! Stops a runaway evaluation where oxigraph's cancellation token cannot:
//! inside an `ORDER BY`, a `GROUP BY` (aggregates) or a `DISTINCT`.
//!
//! Oxigraph checks its token at every quad it reads, but an `ORDER BY`
//! or a `GROUP BY` first collects its whole input (errors included) and
//! then sorts or groups it, so a sort over a join ran on, and grew, long
//! after the token fired (oxigraph/oxigraph#1871). This module rewrites a
//! query so that every solution entering an `ORDER BY` passes through a
//! guard function ([`GUARD`]) first, which counts them against
//! [`SparqlLimits::max_sorted`](super::SparqlLimits) and checks the
//! deadline, and every solution entering a `GROUP BY` or `DISTINCT`
//! through [`ALIVE`], which checks the deadline only (their memory is
//! their groups and distinct rows, bounded by the result limit). When one
//! is spent the guard unwinds the evaluation thread with a private
//! payload, which [`run`] catches and turns into the request's answer.
//! The sort therefore never holds more than `max_sorted` solutions, and
//! every evaluation stops within one solution of its deadline.
//!
//! The one thing to know before changing it: the unwind passes only
//! through oxigraph's evaluator, which holds no lock and no shared state
//! while it calls a function (store readers are snapshots), and it is
//! raised with `resume_unwind`, so the panic hook stays quiet. Every other
//! operator streams, so the token already stops it.

use super::SparqlLimits;
use super::protocol::Deadline;
use crate::http::ApiError;
use oxigraph::model::{Literal, NamedNode, Term};
use oxigraph::sparql::SparqlEvaluator;
use serde_json::json;
use spargebra::algebra::{Expression, Function, GraphPattern};
use spargebra::{Query, term::Variable};
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

/// The guard function's IRI; not a name a client can call usefully (it
/// only ever answers true).
pub const GUARD: &str = "urn:fleetkb:guard";

/// The deadline-only guard's IRI.
pub const ALIVE: &str = "urn:fleetkb:alive";

/// Why the guard stopped an evaluation (the unwind payload).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stop {
    Deadline,
    TooManySorted(usize),
}

/// What one evaluation may still spend.
struct Budget {
    deadline: Deadline,
    sorted: AtomicUsize,
    max_sorted: usize,
}

impl Budget {
    fn alive(&self) {
        if self.deadline.check().is_err() {
            resume_unwind(Box::new(Stop::Deadline));
        }
    }

    fn check(&self) {
        self.alive();
        if self.sorted.fetch_add(1, Ordering::Relaxed) >= self.max_sorted {
            self.deadline.token.cancel();
            resume_unwind(Box::new(Stop::TooManySorted(self.max_sorted)));
        }
    }
}

/// Evaluations running now, across the hub (the `fleetkb_sparql_running`
/// gauge): back to 0 once every stopped evaluation has really stopped.
#[derive(Debug, Default)]
pub struct Running(Arc<AtomicU64>);

impl Running {
    /// How many evaluations run now.
    pub fn now(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }

    fn enter(&self) -> RunningGuard {
        self.0.fetch_add(1, Ordering::Relaxed);
        RunningGuard(Arc::clone(&self.0))
    }
}

struct RunningGuard(Arc<AtomicU64>);

impl Drop for RunningGuard {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

/// An evaluator with the deadline's token and the guard function, for one
/// evaluation.
pub fn evaluator(deadline: &Deadline, limits: &SparqlLimits) -> SparqlEvaluator {
    let budget = Arc::new(Budget {
        deadline: deadline.clone(),
        sorted: AtomicUsize::new(0),
        max_sorted: limits.max_sorted,
    });
    let alive = Arc::clone(&budget);
    SparqlEvaluator::new()
        .with_cancellation_token(deadline.token.clone())
        .with_custom_function(NamedNode::new_unchecked(GUARD), move |_args: &[Term]| {
            budget.check();
            Some(Literal::from(true).into())
        })
        .with_custom_function(NamedNode::new_unchecked(ALIVE), move |_args: &[Term]| {
            alive.alive();
            Some(Literal::from(true).into())
        })
}

/// Runs one evaluation (on a blocking thread), counted in `running`,
/// turning the guard's stop into the request's error.
pub fn run<T>(
    running: &Running,
    deadline: &Deadline,
    work: impl FnOnce() -> Result<T, ApiError>,
) -> Result<T, ApiError> {
    let _running = running.enter();
    match catch_unwind(AssertUnwindSafe(work)) {
        Ok(result) => result,
        Err(payload) => match payload.downcast_ref::<Stop>() {
            Some(Stop::Deadline) => Err(deadline.error()),
            Some(Stop::TooManySorted(max)) => Err(too_many_sorted(*max)),
            None => resume_unwind(payload),
        },
    }
}

/// `bad_request` 400 for an `ORDER BY` over more solutions than allowed.
pub fn too_many_sorted(max: usize) -> ApiError {
    ApiError {
        details: vec![json!({"max_sorted": max})],
        ..ApiError::bad_request(format!(
            "ORDER BY would sort more than the hub's limit of {max} solutions; narrow the pattern, or sort a sub-query that is DISTINCT or LIMITed"
        ))
    }
}

/// The query with a guard in front of every `ORDER BY`'s input.
pub fn guard_query(query: Query) -> Query {
    match query {
        Query::Select {
            dataset,
            pattern,
            base_iri,
        } => Query::Select {
            dataset,
            pattern: guard_pattern(pattern),
            base_iri,
        },
        Query::Construct {
            template,
            dataset,
            pattern,
            base_iri,
        } => Query::Construct {
            template,
            dataset,
            pattern: guard_pattern(pattern),
            base_iri,
        },
        Query::Describe {
            dataset,
            pattern,
            base_iri,
        } => Query::Describe {
            dataset,
            pattern: guard_pattern(pattern),
            base_iri,
        },
        Query::Ask {
            dataset,
            pattern,
            base_iri,
        } => Query::Ask {
            dataset,
            pattern: guard_pattern(pattern),
            base_iri,
        },
    }
}

fn boxed(p: GraphPattern) -> Box<GraphPattern> {
    Box::new(guard_pattern(p))
}

/// The guard as a filter over `inner`. Its arguments are `BOUND(?v)` of
/// every in-scope variable: never an error (so no solution is dropped),
/// and they keep the optimizer from pushing the filter below a join,
/// where it would count the join's inputs instead of the sort's.
fn guarded(inner: GraphPattern, function: &str) -> GraphPattern {
    let mut vars: Vec<Variable> = Vec::new();
    inner.on_in_scope_variable(|v| {
        if !vars.contains(v) {
            vars.push(v.clone());
        }
    });
    GraphPattern::Filter {
        expr: Expression::FunctionCall(
            Function::Custom(NamedNode::new_unchecked(function)),
            vars.into_iter().map(Expression::Bound).collect(),
        ),
        inner: Box::new(inner),
    }
}

#[allow(unreachable_patterns)]
fn guard_pattern(pattern: GraphPattern) -> GraphPattern {
    match pattern {
        GraphPattern::OrderBy { inner, expression } => GraphPattern::OrderBy {
            inner: Box::new(guarded(guard_pattern(*inner), GUARD)),
            expression,
        },
        GraphPattern::Join { left, right } => GraphPattern::Join {
            left: boxed(*left),
            right: boxed(*right),
        },
        GraphPattern::LeftJoin {
            left,
            right,
            expression,
        } => GraphPattern::LeftJoin {
            left: boxed(*left),
            right: boxed(*right),
            expression,
        },
        GraphPattern::Filter { expr, inner } => GraphPattern::Filter {
            expr,
            inner: boxed(*inner),
        },
        GraphPattern::Union { left, right } => GraphPattern::Union {
            left: boxed(*left),
            right: boxed(*right),
        },
        GraphPattern::Graph { name, inner } => GraphPattern::Graph {
            name,
            inner: boxed(*inner),
        },
        GraphPattern::Extend {
            inner,
            variable,
            expression,
        } => GraphPattern::Extend {
            inner: boxed(*inner),
            variable,
            expression,
        },
        GraphPattern::Minus { left, right } => GraphPattern::Minus {
            left: boxed(*left),
            right: boxed(*right),
        },
        GraphPattern::Project { inner, variables } => GraphPattern::Project {
            inner: boxed(*inner),
            variables,
        },
        GraphPattern::Distinct { inner } => GraphPattern::Distinct {
            inner: Box::new(guarded(guard_pattern(*inner), ALIVE)),
        },
        GraphPattern::Reduced { inner } => GraphPattern::Reduced {
            inner: boxed(*inner),
        },
        GraphPattern::Slice {
            inner,
            start,
            length,
        } => GraphPattern::Slice {
            inner: boxed(*inner),
            start,
            length,
        },
        GraphPattern::Group {
            inner,
            variables,
            aggregates,
        } => GraphPattern::Group {
            inner: Box::new(guarded(guard_pattern(*inner), ALIVE)),
            variables,
            aggregates,
        },
        // Basic patterns, paths, VALUES and SERVICE (refused later) hold
        // no ORDER BY.
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn guards(q: &str) -> usize {
        let query = spargebra::SparqlParser::new()
            .parse_query(q)
            .expect("a valid query");
        guard_query(query).to_string().matches(GUARD).count()
    }

    fn alive(q: &str) -> usize {
        let query = spargebra::SparqlParser::new()
            .parse_query(q)
            .expect("a valid query");
        guard_query(query).to_string().matches(ALIVE).count()
    }

    #[test]
    fn every_group_and_distinct_checks_the_deadline() {
        assert_eq!(alive("SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"), 1);
        assert_eq!(alive("SELECT DISTINCT ?p WHERE { ?s ?p ?o }"), 1);
        assert_eq!(alive("SELECT ?p WHERE { ?s ?p ?o }"), 0);
    }

    #[test]
    fn every_order_by_is_guarded_and_nothing_else() {
        assert_eq!(guards("SELECT * WHERE { ?s ?p ?o }"), 0);
        assert_eq!(guards("SELECT * WHERE { ?s ?p ?o } ORDER BY ?o"), 1);
        assert_eq!(
            guards(
                "SELECT * WHERE { { SELECT ?s WHERE { ?s ?p ?o } ORDER BY ?s LIMIT 3 } OPTIONAL { ?s ?q ?x } } ORDER BY ?x"
            ),
            2
        );
        assert_eq!(
            guards("CONSTRUCT { ?s ?p ?o } WHERE { { SELECT * { ?s ?p ?o } ORDER BY ?p } }"),
            1
        );
    }
}
