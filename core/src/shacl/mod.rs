//! A small SHACL core validator: shapes parsed from Turtle into an internal
//! model once, then evaluated over canonical item graphs.
//!
//! Supported: targets `sh:targetClass` (with the ontology's subclass
//! closure plus the item's own `rdfs:subClassOf`), `sh:targetNode`,
//! `sh:targetSubjectsOf`, `sh:targetObjectsOf`; `sh:property` with an IRI
//! `sh:path` or `[ sh:inversePath IRI ]`; constraints `sh:minCount`,
//! `sh:maxCount`, `sh:datatype` (with a lexical check of the common XSD
//! types), `sh:class`, `sh:nodeKind`, `sh:in`, `sh:hasValue`, `sh:node`.
//! A shape using anything else is refused at parse time rather than
//! silently ignored, so the shapes never promise more than is checked.
//!
//! The one thing to know: evaluation works on the N-Triples text of
//! canonical lines (terms are compared as their N-Triples strings, and the
//! shapes' terms are stored in that same form), and a `sh:node` violation
//! is reported as the nested node's own violations, so that messages name
//! the step or parameter that is wrong rather than its parent.

mod eval;

use crate::rdf_input::{RdfInputError, RdfSyntax, parse_triples};
use crate::vocab::{rdf, rdfs};
use oxigraph::model::{Graph, NamedOrBlankNodeRef, Term, TermRef};
use std::collections::HashMap;

pub use eval::{Index, validate_graph, validate_indexed};

const SH: &str = "http://www.w3.org/ns/shacl#";

/// Why a shapes graph could not be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShapesError {
    #[error("shapes are not valid Turtle: {0}")]
    Parse(#[from] RdfInputError),
    #[error("shape {shape}: {problem}")]
    Unsupported { shape: String, problem: String },
}

/// Which terms a `sh:nodeKind` admits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeKind {
    Iri,
    BlankNode,
    Literal,
    BlankNodeOrIri,
    BlankNodeOrLiteral,
    IriOrLiteral,
}

impl NodeKind {
    fn from_iri(iri: &str) -> Option<Self> {
        Some(match iri.strip_prefix(SH)? {
            "IRI" => NodeKind::Iri,
            "BlankNode" => NodeKind::BlankNode,
            "Literal" => NodeKind::Literal,
            "BlankNodeOrIRI" => NodeKind::BlankNodeOrIri,
            "BlankNodeOrLiteral" => NodeKind::BlankNodeOrLiteral,
            "IRIOrLiteral" => NodeKind::IriOrLiteral,
            _ => return None,
        })
    }

    /// Words for the kind, for messages.
    pub fn describe(self) -> &'static str {
        match self {
            NodeKind::Iri => "an IRI",
            NodeKind::BlankNode => "a blank node",
            NodeKind::Literal => "a literal",
            NodeKind::BlankNodeOrIri => "a node (IRI or blank node)",
            NodeKind::BlankNodeOrLiteral => "a blank node or a literal",
            NodeKind::IriOrLiteral => "an IRI or a literal",
        }
    }
}

/// How a shape selects its focus nodes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// Instances of the class (IRI, no brackets) or of its subclasses.
    Class(String),
    /// The node itself (N-Triples form).
    Node(String),
    /// Subjects of the predicate (N-Triples form).
    SubjectsOf(String),
    /// Objects of the predicate (N-Triples form).
    ObjectsOf(String),
}

/// A property path: a predicate or its inverse (N-Triples form).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Path {
    Predicate(String),
    Inverse(String),
}

impl Path {
    /// The path as SHACL result paths are printed: `<p>` or `^<p>`.
    pub fn to_ntriples(&self) -> String {
        match self {
            Path::Predicate(p) => p.clone(),
            Path::Inverse(p) => format!("^{p}"),
        }
    }
}

/// One SHACL core constraint.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Constraint {
    MinCount(usize),
    MaxCount(usize),
    /// Datatype IRI without brackets.
    Datatype(String),
    /// Class IRI without brackets.
    Class(String),
    NodeKind(NodeKind),
    /// Allowed terms, N-Triples form.
    In(Vec<String>),
    /// Required term, N-Triples form.
    HasValue(String),
    /// Index of a node shape in [`Shapes`].
    Node(usize),
}

impl Constraint {
    /// The SHACL component's short name (`minCount`, `maxCount`, ...).
    pub fn component(&self) -> &'static str {
        match self {
            Constraint::MinCount(_) => "minCount",
            Constraint::MaxCount(_) => "maxCount",
            Constraint::Datatype(_) => "datatype",
            Constraint::Class(_) => "class",
            Constraint::NodeKind(_) => "nodeKind",
            Constraint::In(_) => "in",
            Constraint::HasValue(_) => "hasValue",
            Constraint::Node(_) => "node",
        }
    }
}

/// A property shape: constraints on the values reached by a path.
#[derive(Debug, Clone)]
pub struct PropertyShape {
    pub path: Path,
    /// `sh:name`, if given.
    pub name: Option<String>,
    /// `sh:message`: the half sentence saying what would be right.
    pub message: Option<String>,
    pub constraints: Vec<Constraint>,
}

/// A node shape: targets, constraints on the focus node itself, property
/// shapes.
#[derive(Debug, Clone)]
pub struct NodeShape {
    /// The shape's own term, N-Triples form.
    pub id: String,
    /// The noun its focus nodes are called by (`rdfs:label` of the shape).
    pub noun: Option<String>,
    pub message: Option<String>,
    pub targets: Vec<Target>,
    pub constraints: Vec<Constraint>,
    pub properties: Vec<PropertyShape>,
}

/// A parsed shapes graph.
#[derive(Debug, Clone, Default)]
pub struct Shapes {
    pub(crate) nodes: Vec<NodeShape>,
    /// True when some shape walks a path backwards (needs the object index).
    pub(crate) uses_inverse: bool,
}

/// Predicates a shape may carry that do not constrain anything.
const ANNOTATIONS: [&str; 6] = [
    "http://www.w3.org/ns/shacl#message",
    "http://www.w3.org/ns/shacl#name",
    "http://www.w3.org/ns/shacl#description",
    "http://www.w3.org/ns/shacl#severity",
    "http://www.w3.org/ns/shacl#order",
    "http://www.w3.org/ns/shacl#group",
];

impl Shapes {
    /// Parses a shapes graph written in Turtle.
    pub fn parse_turtle(text: &str) -> Result<Shapes, ShapesError> {
        let triples = parse_triples(text.as_bytes(), RdfSyntax::Turtle, None)?;
        let graph: Graph = triples.into_iter().collect();
        Parser {
            graph: &graph,
            index: HashMap::new(),
            nodes: Vec::new(),
            uses_inverse: false,
        }
        .run()
    }

    /// The node shapes, in the order they were found.
    pub fn node_shapes(&self) -> &[NodeShape] {
        &self.nodes
    }
}

struct Parser<'g> {
    graph: &'g Graph,
    index: HashMap<String, usize>,
    nodes: Vec<NodeShape>,
    uses_inverse: bool,
}

fn sh(local: &str) -> String {
    format!("{SH}{local}")
}

impl<'g> Parser<'g> {
    fn run(mut self) -> Result<Shapes, ShapesError> {
        // Node shapes: typed sh:NodeShape, or carrying a target.
        let mut roots: Vec<NamedOrBlankNodeRef<'g>> = Vec::new();
        let node_shape = sh("NodeShape");
        for t in self.graph.iter() {
            let p = t.predicate.as_str();
            let typed = p == rdf::TYPE
                && matches!(t.object, TermRef::NamedNode(n) if n.as_str() == node_shape);
            let targeted = p.strip_prefix(SH).is_some_and(|l| l.starts_with("target"));
            if (typed || targeted) && !roots.contains(&t.subject) {
                roots.push(t.subject);
            }
        }
        roots.sort_by_key(|s| s.to_string());
        for r in roots {
            self.node_shape(r)?;
        }
        Ok(Shapes {
            nodes: self.nodes,
            uses_inverse: self.uses_inverse,
        })
    }

    fn objects(&self, s: NamedOrBlankNodeRef<'g>, p: &str) -> Vec<TermRef<'g>> {
        let Ok(p) = oxigraph::model::NamedNodeRef::new(p) else {
            return Vec::new();
        };
        let mut v: Vec<TermRef<'g>> = self.graph.objects_for_subject_predicate(s, p).collect();
        v.sort_by_key(|t| t.to_string());
        v
    }

    fn one_string(&self, s: NamedOrBlankNodeRef<'g>, p: &str) -> Option<String> {
        self.objects(s, p).into_iter().find_map(|o| match o {
            TermRef::Literal(l) => Some(l.value().to_owned()),
            _ => None,
        })
    }

    fn node_shape(&mut self, s: NamedOrBlankNodeRef<'g>) -> Result<usize, ShapesError> {
        let id = s.to_string();
        if let Some(&i) = self.index.get(&id) {
            return Ok(i);
        }
        let i = self.nodes.len();
        self.index.insert(id.clone(), i);
        self.nodes.push(NodeShape {
            id: id.clone(),
            noun: self.one_string(s, rdfs::LABEL),
            message: self.one_string(s, &sh("message")),
            targets: Vec::new(),
            constraints: Vec::new(),
            properties: Vec::new(),
        });
        let mut targets = Vec::new();
        let mut constraints = Vec::new();
        let mut properties = Vec::new();
        let graph = self.graph;
        for t in graph.triples_for_subject(s) {
            let p = t.predicate.as_str();
            let Some(local) = p.strip_prefix(SH) else {
                continue;
            };
            let iri_object = || match t.object {
                TermRef::NamedNode(n) => Ok(n.as_str().to_owned()),
                other => Err(self.unsupported(&id, format!("sh:{local} {other} is not an IRI"))),
            };
            match local {
                "targetClass" => targets.push(Target::Class(iri_object()?)),
                "targetNode" => targets.push(Target::Node(t.object.to_string())),
                "targetSubjectsOf" => {
                    targets.push(Target::SubjectsOf(format!("<{}>", iri_object()?)))
                }
                "targetObjectsOf" => {
                    targets.push(Target::ObjectsOf(format!("<{}>", iri_object()?)))
                }
                "property" => {
                    let ps = match t.object {
                        TermRef::NamedNode(n) => NamedOrBlankNodeRef::NamedNode(n),
                        TermRef::BlankNode(b) => NamedOrBlankNodeRef::BlankNode(b),
                        other => {
                            return Err(
                                self.unsupported(&id, format!("sh:property {other} is a literal"))
                            );
                        }
                    };
                    properties.push(self.property_shape(ps)?);
                }
                "message" | "name" | "description" | "severity" | "order" | "group" => {}
                _ => constraints.push(self.constraint(&id, local, t.object, s)?),
            }
        }
        targets.sort_by_key(|t| format!("{t:?}"));
        let node = &mut self.nodes[i];
        node.targets = targets;
        node.constraints = constraints.into_iter().flatten().collect();
        node.properties = properties;
        Ok(i)
    }

    fn property_shape(&mut self, s: NamedOrBlankNodeRef<'g>) -> Result<PropertyShape, ShapesError> {
        let id = s.to_string();
        let paths = self.objects(s, &sh("path"));
        let path = match paths.as_slice() {
            [TermRef::NamedNode(p)] => Path::Predicate(format!("<{}>", p.as_str())),
            [TermRef::BlankNode(b)] => {
                let inv = self.objects(NamedOrBlankNodeRef::BlankNode(*b), &sh("inversePath"));
                match inv.as_slice() {
                    [TermRef::NamedNode(p)] => {
                        self.uses_inverse = true;
                        Path::Inverse(format!("<{}>", p.as_str()))
                    }
                    _ => {
                        return Err(self.unsupported(
                            &id,
                            "only IRI paths and sh:inversePath of an IRI are supported".into(),
                        ));
                    }
                }
            }
            _ => return Err(self.unsupported(&id, "needs exactly one IRI sh:path".into())),
        };
        let mut constraints = Vec::new();
        let graph = self.graph;
        for t in graph.triples_for_subject(s) {
            let p = t.predicate.as_str();
            let Some(local) = p.strip_prefix(SH) else {
                continue;
            };
            if local == "path" || ANNOTATIONS.contains(&p) {
                continue;
            }
            if let Some(c) = self.constraint(&id, local, t.object, s)? {
                constraints.push(c);
            }
        }
        constraints.sort_by_key(|c| format!("{c:?}"));
        Ok(PropertyShape {
            path,
            name: self.one_string(s, &sh("name")),
            message: self.one_string(s, &sh("message")),
            constraints,
        })
    }

    fn constraint(
        &mut self,
        id: &str,
        local: &str,
        object: TermRef<'g>,
        _shape: NamedOrBlankNodeRef<'g>,
    ) -> Result<Option<Constraint>, ShapesError> {
        let count = |o: TermRef<'_>| -> Result<usize, ShapesError> {
            match o {
                TermRef::Literal(l) => l
                    .value()
                    .parse::<usize>()
                    .map_err(|_| self.unsupported(id, format!("sh:{local} {o} is not a count"))),
                _ => Err(self.unsupported(id, format!("sh:{local} {o} is not a count"))),
            }
        };
        let iri = |o: TermRef<'_>| -> Result<String, ShapesError> {
            match o {
                TermRef::NamedNode(n) => Ok(n.as_str().to_owned()),
                _ => Err(self.unsupported(id, format!("sh:{local} {o} is not an IRI"))),
            }
        };
        Ok(Some(match local {
            "minCount" => Constraint::MinCount(count(object)?),
            "maxCount" => Constraint::MaxCount(count(object)?),
            "datatype" => Constraint::Datatype(iri(object)?),
            "class" => Constraint::Class(iri(object)?),
            "nodeKind" => {
                let k = iri(object)?;
                Constraint::NodeKind(NodeKind::from_iri(&k).ok_or_else(|| {
                    self.unsupported(id, format!("sh:nodeKind <{k}> is not a node kind"))
                })?)
            }
            "hasValue" => Constraint::HasValue(object.to_string()),
            "in" => Constraint::In(self.list(id, object)?),
            "node" => {
                let n = match object {
                    TermRef::NamedNode(n) => NamedOrBlankNodeRef::NamedNode(n),
                    TermRef::BlankNode(b) => NamedOrBlankNodeRef::BlankNode(b),
                    other => {
                        return Err(self.unsupported(id, format!("sh:node {other} is a literal")));
                    }
                };
                Constraint::Node(self.node_shape(n)?)
            }
            "deactivated" if object.to_string().contains("false") => return Ok(None),
            other => {
                return Err(self.unsupported(
                    id,
                    format!("constraint sh:{other} is not supported by the fleetkb validator"),
                ));
            }
        }))
    }

    /// The members of an RDF list, N-Triples form.
    fn list(&self, id: &str, head: TermRef<'g>) -> Result<Vec<String>, ShapesError> {
        let nil = format!("{}nil", rdf::NS);
        let mut out = Vec::new();
        let mut node = head;
        for _ in 0..10_000 {
            let s = match node {
                TermRef::NamedNode(n) if n.as_str() == nil => return Ok(out),
                TermRef::NamedNode(n) => NamedOrBlankNodeRef::NamedNode(n),
                TermRef::BlankNode(b) => NamedOrBlankNodeRef::BlankNode(b),
                TermRef::Literal(_) => break,
            };
            let first = self.objects(s, &format!("{}first", rdf::NS));
            let rest = self.objects(s, &format!("{}rest", rdf::NS));
            match (first.as_slice(), rest.as_slice()) {
                ([f], [r]) => {
                    out.push(Term::from(*f).to_string());
                    node = *r;
                }
                _ => break,
            }
        }
        Err(self.unsupported(id, "sh:in is not a well-formed RDF list".into()))
    }

    fn unsupported(&self, id: &str, problem: String) -> ShapesError {
        ShapesError::Unsupported {
            shape: id.to_owned(),
            problem,
        }
    }
}
