//! `docs/reference/vocabulary.md` is rendered from the bundled ontology
//! (`ontology/*.ttl`) and the shapes (`schemas/*.ttl`), so the page cannot
//! drift from what the hub seeds and validates. The test also checks that
//! every term the page promises (the spine's root classes, the
//! situation-assessment relations) is defined with a label and a comment.
//!
//! After changing the ontology or a shape, rewrite the page with
//! `FLEETKB_BLESS=1 cargo test -p fleetkb-core --test vocabulary_page`.

use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::{NamedOrBlankNode, Term};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::PathBuf;

const RDF: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#";
const RDFS: &str = "http://www.w3.org/2000/01/rdf-schema#";
const OWL: &str = "http://www.w3.org/2002/07/owl#";
const SH: &str = "http://www.w3.org/ns/shacl#";

const PREFIXES: [(&str, &str); 8] = [
    ("kb:", "https://w3id.org/fleetkb#"),
    ("rdf:", RDF),
    ("rdfs:", RDFS),
    ("owl:", OWL),
    ("xsd:", "http://www.w3.org/2001/XMLSchema#"),
    ("prov:", "http://www.w3.org/ns/prov#"),
    ("oro:", "http://kb.openrobots.org#"),
    ("sh:", SH),
];

/// The situation-assessment relations robots compute, in reading order.
const ASSESSMENT: [&str; 14] = [
    "isOn",
    "isIn",
    "isNextTo",
    "isVisible",
    "looksAt",
    "pointsAt",
    "focusesOn",
    "canReach",
    "isInFrontOf",
    "isBehind",
    "isLeftOf",
    "isRightOf",
    "isNear",
    "isFar",
];

/// Each item kind and the local name of its root class.
const KINDS: [(&str, Option<&str>); 5] = [
    ("actions", Some("Action")),
    ("objects", Some("ObjectSignature")),
    ("plans", Some("SharedPlan")),
    ("experiences", Some("Situation")),
    ("ontology", None),
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// One Turtle file as subject -> [(predicate, object)] in file order, and
/// the subjects in order of first appearance.
#[derive(Default)]
struct Graph {
    order: Vec<String>,
    about: BTreeMap<String, Vec<(String, Term)>>,
}

fn node_key(n: &NamedOrBlankNode) -> String {
    match n {
        NamedOrBlankNode::NamedNode(n) => n.as_str().to_owned(),
        NamedOrBlankNode::BlankNode(b) => format!("_:{}", b.as_str()),
    }
}

fn term_key(t: &Term) -> String {
    match t {
        Term::NamedNode(n) => n.as_str().to_owned(),
        Term::BlankNode(b) => format!("_:{}", b.as_str()),
        Term::Literal(l) => l.value().to_owned(),
    }
}

fn load(path: &std::path::Path) -> Graph {
    let text = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut g = Graph::default();
    for quad in RdfParser::from_format(RdfFormat::Turtle).for_slice(&text) {
        let quad = quad.unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let s = node_key(&quad.subject);
        if !g.about.contains_key(&s) {
            g.order.push(s.clone());
        }
        g.about
            .entry(s)
            .or_default()
            .push((quad.predicate.as_str().to_owned(), quad.object));
    }
    g
}

impl Graph {
    fn values(&self, s: &str, p: &str) -> Vec<&Term> {
        self.about
            .get(s)
            .into_iter()
            .flatten()
            .filter(|(q, _)| q == p)
            .map(|(_, o)| o)
            .collect()
    }
    fn keys(&self, s: &str, p: &str) -> Vec<String> {
        self.values(s, p).into_iter().map(term_key).collect()
    }
    fn one(&self, s: &str, p: &str) -> Option<String> {
        self.keys(s, p).into_iter().next()
    }
    fn types(&self, s: &str) -> Vec<String> {
        self.keys(s, &format!("{RDF}type"))
    }
    /// Labels as `text (lang)`, English first.
    fn labels(&self, s: &str) -> String {
        let mut labels: Vec<(u8, String)> = self
            .values(s, &format!("{RDFS}label"))
            .into_iter()
            .filter_map(|t| match t {
                Term::Literal(l) => {
                    let lang = l.language().unwrap_or("");
                    let rank = match lang {
                        "en" => 0,
                        "fr" => 1,
                        "es" => 2,
                        _ => 3,
                    };
                    Some((
                        rank,
                        if lang.is_empty() {
                            l.value().to_owned()
                        } else {
                            format!("{} ({lang})", l.value())
                        },
                    ))
                }
                _ => None,
            })
            .collect();
        labels.sort();
        labels
            .into_iter()
            .map(|(_, l)| l)
            .collect::<Vec<_>>()
            .join(", ")
    }
    fn comment(&self, s: &str) -> String {
        self.one(s, &format!("{RDFS}comment")).unwrap_or_default()
    }
}

fn short(iri: &str) -> String {
    for (prefix, ns) in PREFIXES {
        if let Some(local) = iri.strip_prefix(ns) {
            return format!("{prefix}{local}");
        }
    }
    format!("<{iri}>")
}

fn code(iri: &str) -> String {
    format!("`{}`", short(iri))
}

fn codes(iris: &[String]) -> String {
    iris.iter().map(|i| code(i)).collect::<Vec<_>>().join(", ")
}

fn cell(text: &str) -> String {
    text.replace('|', "\\|").replace('\n', " ")
}

fn kb(local: &str) -> String {
    format!("https://w3id.org/fleetkb#{local}")
}

fn is_a(g: &Graph, s: &str, class: &str) -> bool {
    g.types(s).iter().any(|t| t == class)
}

fn render_shapes(out: &mut String, shapes: &Graph) {
    let node_shapes: Vec<&String> = shapes
        .order
        .iter()
        .filter(|s| is_a(shapes, s, &format!("{SH}NodeShape")))
        .collect();
    for shape in node_shapes {
        let label = shapes
            .one(shape, &format!("{RDFS}label"))
            .unwrap_or_else(|| short(shape));
        let target = match (
            shapes.one(shape, &format!("{SH}targetClass")),
            shapes.one(shape, &format!("{SH}targetObjectsOf")),
        ) {
            (Some(c), _) => format!("every {}", code(&c)),
            (None, Some(p)) => format!("every object of {}", code(&p)),
            _ => "its focus nodes".to_owned(),
        };
        let _ = writeln!(out, "**{label}** ({}; applies to {target}):\n", code(shape));
        out.push_str("| property | count | value | rule |\n|---|---|---|---|\n");
        for prop in shapes.keys(shape, &format!("{SH}property")) {
            let path = shapes.one(&prop, &format!("{SH}path")).unwrap_or_default();
            let min = shapes
                .one(&prop, &format!("{SH}minCount"))
                .unwrap_or_else(|| "0".to_owned());
            let max = shapes
                .one(&prop, &format!("{SH}maxCount"))
                .unwrap_or_else(|| "n".to_owned());
            let count = if min == max {
                min
            } else {
                format!("{min}..{max}")
            };
            let mut value = Vec::new();
            if let Some(d) = shapes.one(&prop, &format!("{SH}datatype")) {
                value.push(code(&d));
            }
            if let Some(k) = shapes.one(&prop, &format!("{SH}nodeKind")) {
                value.push(match short(&k).as_str() {
                    "sh:IRI" => "IRI".to_owned(),
                    "sh:Literal" => "literal".to_owned(),
                    "sh:BlankNodeOrIRI" => "node".to_owned(),
                    other => format!("`{other}`"),
                });
            }
            if let Some(list) = shapes.one(&prop, &format!("{SH}in")) {
                let mut members = Vec::new();
                let mut at = list;
                while at != format!("{RDF}nil") {
                    let Some(first) = shapes.one(&at, &format!("{RDF}first")) else {
                        break;
                    };
                    members.push(code(&first));
                    at = shapes
                        .one(&at, &format!("{RDF}rest"))
                        .unwrap_or_else(|| format!("{RDF}nil"));
                }
                value.push(format!("one of {}", members.join(", ")));
            }
            let message = shapes
                .one(&prop, &format!("{SH}message"))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "| {} | {count} | {} | {} |",
                code(&path),
                if value.is_empty() {
                    "any".to_owned()
                } else {
                    value.join(", ")
                },
                cell(&message)
            );
        }
        out.push('\n');
    }
}

fn render(ontology: &[(&str, Graph)], schemas: &[(&str, Graph)]) -> String {
    let mut out = String::new();
    out.push_str("# Vocabulary reference\n\n");
    out.push_str(
        "<!-- Rendered from ontology/*.ttl and schemas/*.ttl by core/tests/vocabulary_page.rs; \
         do not edit by hand. After changing them run \
         `FLEETKB_BLESS=1 cargo test -p fleetkb-core --test vocabulary_page`. -->\n\n",
    );
    out.push_str(
        "The fleet's knowledge is RDF in the namespace `kb:` = `https://w3id.org/fleetkb#`. \
         The bundled ontology defines every term with labels (English, French, Spanish) and a \
         comment: `ontology/fleetkb.ttl` holds the spine of the item kinds and the relations \
         robots compute, `ontology/commonsense.ttl` the everyday classes, colours and sizes of \
         the scenarios. A new fleet's repository is seeded with both as `ontology` items, and a \
         fleet may add its own terms in further `ontology` items. Where a term means the same \
         as one of the ORO common-sense ontology (`oro:` = `http://kb.openrobots.org#`), it \
         keeps ORO's local name and states the equivalence.\n\n\
         Prefixes used below: `rdf:`, `rdfs:`, `owl:`, `xsd:` are the W3C namespaces, `prov:` \
         is `http://www.w3.org/ns/prov#`.\n\n",
    );

    out.push_str("## Items and their spine\n\n");
    out.push_str(
        "An item is one named graph, `{graph_base}{kind}/{id}`, and one file in the fleet \
         repository, `{kind}/{shard}/{id}.nt` ([repository.md](repository.md)). Every item but an `ontology` item holds exactly one root resource typed \
         with its kind's class (the one-root rule, checked in Rust since SHACL core cannot say \
         it); the shapes of `schemas/{kind}.ttl` state the rest. Pushed, edited and merged \
         items must conform; `fleetkb check FILE --kind K` checks a file.\n\n",
    );
    out.push_str("| kind | root class | shapes |\n|---|---|---|\n");
    for (kind, root) in KINDS {
        let _ = writeln!(
            out,
            "| `{kind}` | {} | {} |",
            root.map_or("none (any ontology triples)".to_owned(), |r| format!(
                "`kb:{r}`"
            )),
            if root.is_some() {
                format!("`schemas/{kind}.ttl`")
            } else {
                "none".to_owned()
            }
        );
    }
    out.push('\n');
    out.push_str(
        "Counts read `1` (exactly one), `1..n` (at least one), `0..1` (at most one) or \
         `0..n` (any number). A value is an IRI, a literal, a node (an IRI or a blank node, \
         which the hub turns into a skolem IRI), or a literal of the named datatype.\n\n",
    );
    for (kind, shapes) in schemas {
        let _ = writeln!(out, "### `{kind}`\n");
        render_shapes(&mut out, shapes);
    }

    let all = |s: &str| -> Option<&Graph> {
        ontology
            .iter()
            .map(|(_, g)| g)
            .find(|g| g.about.contains_key(s))
    };
    out.push_str("## Situation-assessment relations\n\n");
    out.push_str(
        "What `fleetkb agent assess` states in each agent's model \
         ([docs/situation-assessment.md](../situation-assessment.md) gives the geometry and \
         thresholds, [world-json.md](world-json.md) the input). Object-to-object relations \
         hold between objects; `isVisible` is a boolean stated for every object in each \
         agent's own model; the agent relations go from an agent to an object; the relative \
         places go from an object to an agent, in that agent's frame. `kb:focusesOn` is \
         inferred where both `kb:looksAt` and `kb:pointsAt` hold.\n\n",
    );
    out.push_str("| relation | labels | characteristics | meaning |\n|---|---|---|---|\n");
    for local in ASSESSMENT {
        let iri = kb(local);
        let g = all(&iri).unwrap_or_else(|| panic!("kb:{local} is not in the ontology"));
        let _ = writeln!(
            out,
            "| `kb:{local}` | {} | {} | {} |",
            cell(&g.labels(&iri)),
            characteristics(g, &iri),
            cell(&g.comment(&iri))
        );
    }
    out.push('\n');

    for (file, g) in ontology {
        let _ = writeln!(out, "## Terms of `ontology/{file}`\n");
        let classes: BTreeSet<&String> = g
            .order
            .iter()
            .filter(|s| is_a(g, s, &format!("{OWL}Class")))
            .collect();
        if !classes.is_empty() {
            out.push_str(
                "### Classes\n\n| class | labels | subclass of | equivalent to | meaning |\n|---|---|---|---|---|\n",
            );
            for c in classes {
                let _ = writeln!(
                    out,
                    "| {} | {} | {} | {} | {} |",
                    code(c),
                    cell(&g.labels(c)),
                    codes(&g.keys(c, &format!("{RDFS}subClassOf"))),
                    codes(&g.keys(c, &format!("{OWL}equivalentClass"))),
                    cell(&g.comment(c))
                );
            }
            out.push('\n');
        }
        let property_types = [
            format!("{OWL}ObjectProperty"),
            format!("{OWL}DatatypeProperty"),
            format!("{OWL}AnnotationProperty"),
            format!("{RDF}Property"),
        ];
        let properties: BTreeSet<&String> = g
            .order
            .iter()
            .filter(|s| property_types.iter().any(|t| is_a(g, s, t)))
            .collect();
        if !properties.is_empty() {
            out.push_str(
                "### Properties\n\n| property | labels | characteristics | domain | range | meaning |\n|---|---|---|---|---|---|\n",
            );
            for p in properties {
                let _ = writeln!(
                    out,
                    "| {} | {} | {} | {} | {} | {} |",
                    code(p),
                    cell(&g.labels(p)),
                    characteristics(g, p),
                    codes(&g.keys(p, &format!("{RDFS}domain"))),
                    codes(&g.keys(p, &format!("{RDFS}range"))),
                    cell(&g.comment(p))
                );
            }
            out.push('\n');
        }
        let schema_types: BTreeSet<String> = property_types
            .iter()
            .cloned()
            .chain([
                format!("{OWL}Class"),
                format!("{OWL}Ontology"),
                format!("{OWL}FunctionalProperty"),
                format!("{OWL}SymmetricProperty"),
                format!("{OWL}TransitiveProperty"),
            ])
            .collect();
        let individuals: BTreeSet<&String> = g
            .order
            .iter()
            .filter(|s| {
                let types = g.types(s);
                !types.is_empty() && types.iter().all(|t| !schema_types.contains(t))
            })
            .collect();
        if !individuals.is_empty() {
            out.push_str(
                "### Individuals\n\n| individual | type | labels | meaning |\n|---|---|---|---|\n",
            );
            for i in individuals {
                let _ = writeln!(
                    out,
                    "| {} | {} | {} | {} |",
                    code(i),
                    codes(&g.types(i)),
                    cell(&g.labels(i)),
                    cell(&g.comment(i))
                );
            }
            out.push('\n');
        }
    }
    out.trim_end().to_owned() + "\n"
}

/// Functional, symmetric, ..., and the axioms linking it to other properties.
fn characteristics(g: &Graph, p: &str) -> String {
    let mut out = Vec::new();
    let types = g.types(p);
    for (t, name) in [
        ("ObjectProperty", "object"),
        ("DatatypeProperty", "datatype"),
        ("AnnotationProperty", "annotation"),
        ("FunctionalProperty", "functional"),
        ("SymmetricProperty", "symmetric"),
        ("TransitiveProperty", "transitive"),
    ] {
        if types.contains(&format!("{OWL}{t}")) {
            out.push(name.to_owned());
        }
    }
    for (axiom, name) in [
        (format!("{RDFS}subPropertyOf"), "subproperty of"),
        (format!("{OWL}inverseOf"), "inverse of"),
        (format!("{OWL}equivalentProperty"), "equivalent to"),
        (format!("{OWL}propertyDisjointWith"), "disjoint with"),
        (kb("propertyConjunctionOf"), "holds when all of"),
    ] {
        let values = g.keys(p, &axiom);
        if !values.is_empty() {
            out.push(format!("{name} {}", codes(&values)));
        }
    }
    out.join("; ")
}

fn ontology_files() -> Vec<(&'static str, Graph)> {
    ["fleetkb.ttl", "commonsense.ttl"]
        .into_iter()
        .map(|f| (f, load(&root().join("ontology").join(f))))
        .collect()
}

fn schema_files() -> Vec<(&'static str, Graph)> {
    KINDS
        .iter()
        .filter(|(_, r)| r.is_some())
        .map(|(k, _)| (*k, load(&root().join(format!("schemas/{k}.ttl")))))
        .collect()
}

#[test]
fn every_promised_term_is_defined_with_a_label_and_a_comment() {
    let ontology = ontology_files();
    let defined = |iri: &str| ontology.iter().find(|(_, g)| g.about.contains_key(iri));
    let mut missing = Vec::new();
    let roots = KINDS.iter().filter_map(|(_, r)| *r);
    for local in roots.chain(ASSESSMENT) {
        let iri = kb(local);
        match defined(&iri) {
            None => missing.push(format!("kb:{local} is not defined")),
            Some((_, g)) => {
                if g.labels(&iri).is_empty() || g.comment(&iri).is_empty() {
                    missing.push(format!("kb:{local} lacks a label or a comment"));
                }
            }
        }
    }
    // Every class a shape targets is a class of the ontology.
    for (kind, shapes) in schema_files() {
        for s in &shapes.order {
            if let Some(c) = shapes.one(s, &format!("{SH}targetClass"))
                && defined(&c).is_none()
            {
                missing.push(format!(
                    "schemas/{kind}.ttl targets {} which is not defined",
                    short(&c)
                ));
            }
        }
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}

#[test]
fn the_vocabulary_page_is_rendered_from_the_ontology_and_shapes() {
    let page = root().join("docs/reference/vocabulary.md");
    let rendered = render(&ontology_files(), &schema_files());
    if std::env::var("FLEETKB_BLESS").is_ok_and(|v| v == "1") {
        std::fs::write(&page, &rendered).expect("write docs/reference/vocabulary.md");
        return;
    }
    let on_disk = std::fs::read_to_string(&page).unwrap_or_default();
    assert!(
        on_disk == rendered,
        "docs/reference/vocabulary.md is not what ontology/ and schemas/ render to; \
         run `FLEETKB_BLESS=1 cargo test -p fleetkb-core --test vocabulary_page` and commit the page"
    );
}
