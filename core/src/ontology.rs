//! The bundled ontology (`ontology/*.ttl`): its triples, the items the hub
//! seeds a fleet with, and the facts other modules look up in it
//! (functional properties for the merge, the class hierarchy for the
//! validator's targets, labels and local names for dialogue and the world
//! format).
//!
//! The one thing to know before changing it: the files are compiled in with
//! `include_str!` and parsed once into [`Ontology::bundled`]; every lookup
//! table is derived from the triples at that moment, so adding a term to a
//! `.ttl` file is enough, and a file that fails to parse breaks the
//! `bundled_ontology_parses` test rather than a robot in the field. The
//! files hold no blank nodes, so an ontology item is exactly its file.

use crate::canonical::CanonicalGraph;
use crate::ids::ItemId;
use crate::rdf_input::{RdfInputError, RdfSyntax, parse_triples};
use crate::vocab::{owl, rdf, rdfs};
use oxigraph::model::{NamedNode, NamedOrBlankNode, Term, Triple};
use std::collections::{BTreeSet, HashMap, HashSet};

/// The ontology files shipped with fleetkb: (item id, Turtle text).
pub const BUNDLED_FILES: [(&str, &str); 2] = [
    ("fleetkb", include_str!("../../ontology/fleetkb.ttl")),
    (
        "commonsense",
        include_str!("../../ontology/commonsense.ttl"),
    ),
];

/// Skolem prefix for blank nodes of ontology items (the bundled files have
/// none; a hand-written ontology item may).
pub const ONTOLOGY_GENID_PREFIX: &str = "https://kb.example.org/ontology/.well-known/genid/";

/// Why an ontology file could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum OntologyError {
    #[error("ontology file {file:?}: {source}")]
    Parse {
        file: String,
        #[source]
        source: RdfInputError,
    },
    #[error("ontology file id {0:?} is not a valid item id")]
    BadId(String),
}

/// One `rdfs:label` of a term.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Label {
    /// The label text.
    pub text: String,
    /// Its language tag, if any (`en`, `fr`, `es`).
    pub lang: Option<String>,
}

/// A parsed ontology and the lookup tables derived from it.
#[derive(Debug, Default)]
pub struct Ontology {
    triples: Vec<Triple>,
    items: Vec<(ItemId, CanonicalGraph)>,
    functional: HashSet<String>,
    classes: BTreeSet<String>,
    /// Class -> every class it is a subclass of, itself included.
    superclasses: HashMap<String, BTreeSet<String>>,
    /// Class -> every class that is a subclass of it, itself included.
    subclasses: HashMap<String, BTreeSet<String>>,
    labels: HashMap<String, Vec<Label>>,
    comments: HashMap<String, Vec<Label>>,
}

impl Ontology {
    /// The ontology shipped in `ontology/`, parsed once.
    pub fn bundled() -> &'static Ontology {
        static ONTOLOGY: std::sync::OnceLock<Ontology> = std::sync::OnceLock::new();
        ONTOLOGY.get_or_init(|| {
            Ontology::from_turtle_files(&BUNDLED_FILES)
                .expect("the bundled ontology files are valid Turtle (tested)")
        })
    }

    /// Builds an ontology from Turtle files given as (item id, text).
    pub fn from_turtle_files(files: &[(&str, &str)]) -> Result<Ontology, OntologyError> {
        let mut items = Vec::with_capacity(files.len());
        let mut all = Vec::new();
        for (id, text) in files {
            let item_id = ItemId::new(id).map_err(|_| OntologyError::BadId((*id).to_owned()))?;
            let triples =
                parse_triples(text.as_bytes(), RdfSyntax::Turtle, None).map_err(|source| {
                    OntologyError::Parse {
                        file: (*id).to_owned(),
                        source,
                    }
                })?;
            let graph = CanonicalGraph::from_triples(triples, ONTOLOGY_GENID_PREFIX);
            all.extend(graph.triples());
            items.push((item_id, graph));
        }
        Ok(Ontology::from_parts(all, items))
    }

    /// Builds an ontology from triples already parsed (one unnamed item).
    pub fn from_triples(triples: Vec<Triple>) -> Ontology {
        Ontology::from_parts(triples, Vec::new())
    }

    fn from_parts(triples: Vec<Triple>, items: Vec<(ItemId, CanonicalGraph)>) -> Ontology {
        let mut functional = HashSet::new();
        let mut classes = BTreeSet::new();
        let mut up: HashMap<String, BTreeSet<String>> = HashMap::new();
        let mut labels: HashMap<String, Vec<Label>> = HashMap::new();
        let mut comments: HashMap<String, Vec<Label>> = HashMap::new();
        for t in &triples {
            let NamedOrBlankNode::NamedNode(s) = &t.subject else {
                continue;
            };
            let s = s.as_str();
            let p = t.predicate.as_str();
            let o_iri = match &t.object {
                Term::NamedNode(n) => Some(n.as_str()),
                _ => None,
            };
            match (p, o_iri) {
                (rdf::TYPE, Some(owl::FUNCTIONAL_PROPERTY)) => {
                    functional.insert(s.to_owned());
                }
                (rdf::TYPE, Some(owl::CLASS | rdfs::CLASS)) => {
                    classes.insert(s.to_owned());
                }
                (rdfs::SUB_CLASS_OF, Some(o)) => {
                    classes.insert(s.to_owned());
                    classes.insert(o.to_owned());
                    up.entry(s.to_owned()).or_default().insert(o.to_owned());
                }
                (owl::EQUIVALENT_CLASS, Some(o)) => {
                    classes.insert(s.to_owned());
                    classes.insert(o.to_owned());
                    up.entry(s.to_owned()).or_default().insert(o.to_owned());
                    up.entry(o.to_owned()).or_default().insert(s.to_owned());
                }
                (rdfs::LABEL | rdfs::COMMENT, None) => {
                    if let Term::Literal(l) = &t.object {
                        let label = Label {
                            text: l.value().to_owned(),
                            lang: l.language().map(str::to_owned),
                        };
                        let map = if p == rdfs::LABEL {
                            &mut labels
                        } else {
                            &mut comments
                        };
                        map.entry(s.to_owned()).or_default().push(label);
                    }
                }
                _ => {}
            }
        }
        let superclasses = closure(&classes, &up);
        let mut down: HashMap<String, BTreeSet<String>> = HashMap::new();
        for (c, sups) in &superclasses {
            for s in sups {
                down.entry(s.clone()).or_default().insert(c.clone());
            }
        }
        for l in labels.values_mut().chain(comments.values_mut()) {
            l.sort_by(|a, b| (&a.lang, &a.text).cmp(&(&b.lang, &b.text)));
        }
        Ontology {
            triples,
            items,
            functional,
            classes,
            superclasses,
            subclasses: down,
            labels,
            comments,
        }
    }

    /// IRIs of the properties declared `owl:FunctionalProperty`.
    pub fn functional_properties(&self) -> &HashSet<String> {
        &self.functional
    }

    /// The ontology as `ontology` items, one per bundled file.
    pub fn items(&self) -> Vec<(ItemId, CanonicalGraph)> {
        self.items.clone()
    }

    /// Every triple of the ontology, all files together.
    pub fn triples(&self) -> &[Triple] {
        &self.triples
    }

    /// IRIs of every class the ontology declares or relates, sorted.
    pub fn classes(&self) -> impl Iterator<Item = &str> {
        self.classes.iter().map(String::as_str)
    }

    /// Whether the IRI is a class of the ontology.
    pub fn is_class(&self, iri: &str) -> bool {
        self.classes.contains(iri)
    }

    /// Every class `class` is a subclass of (through `rdfs:subClassOf` and
    /// `owl:equivalentClass`), itself included.
    pub fn superclasses<'s>(&'s self, class: &'s str) -> BTreeSet<&'s str> {
        match self.superclasses.get(class) {
            Some(s) => s.iter().map(String::as_str).collect(),
            None => BTreeSet::from([class]),
        }
    }

    /// Every class that is a subclass of `class`, itself included.
    pub fn subclasses<'s>(&'s self, class: &'s str) -> BTreeSet<&'s str> {
        match self.subclasses.get(class) {
            Some(s) => s.iter().map(String::as_str).collect(),
            None => BTreeSet::from([class]),
        }
    }

    /// Whether `sub` is `sup` or one of its subclasses.
    pub fn is_subclass_of(&self, sub: &str, sup: &str) -> bool {
        sub == sup || self.superclasses.get(sub).is_some_and(|s| s.contains(sup))
    }

    /// Every `rdfs:label` of a term, sorted by language then text.
    pub fn labels(&self, iri: &str) -> &[Label] {
        self.labels.get(iri).map_or(&[], Vec::as_slice)
    }

    /// Every `rdfs:comment` of a term.
    pub fn comments(&self, iri: &str) -> &[Label] {
        self.comments.get(iri).map_or(&[], Vec::as_slice)
    }

    /// The label of a term in a language, falling back to English, then to
    /// an untagged label, then to any label.
    pub fn label(&self, iri: &str, lang: &str) -> Option<&str> {
        let labels = self.labels(iri);
        let with = |want: Option<&str>| {
            labels
                .iter()
                .find(|l| l.lang.as_deref() == want)
                .map(|l| l.text.as_str())
        };
        with(Some(lang))
            .or_else(|| with(Some("en")))
            .or_else(|| with(None))
            .or_else(|| labels.first().map(|l| l.text.as_str()))
    }

    /// Terms having a label equal to `text` (case-insensitive), in any
    /// language or only in `lang`: "banane" in French is `kb:Banana`.
    pub fn terms_labelled(&self, text: &str, lang: Option<&str>) -> Vec<&str> {
        let want = text.to_lowercase();
        let mut out: Vec<&str> = self
            .labels
            .iter()
            .filter(|(_, ls)| {
                ls.iter().any(|l| {
                    l.text.to_lowercase() == want && (lang.is_none() || l.lang.as_deref() == lang)
                })
            })
            .map(|(iri, _)| iri.as_str())
            .collect();
        out.sort_unstable();
        out
    }

    /// The class named by a local name, as the world format writes it
    /// (`"Table"` is `kb:Table`): an exact match in the `kb:` namespace
    /// first, then an exact local name in any namespace, then a
    /// case-insensitive match in `kb:`.
    pub fn class_by_local_name(&self, local: &str) -> Option<NamedNode> {
        if local.is_empty() {
            return None;
        }
        let kb = crate::vocab::kb::iri(local);
        if self.classes.contains(&kb) {
            return NamedNode::new(kb).ok();
        }
        let local_of = |iri: &str| iri.rsplit(['#', '/']).next().map(str::to_owned);
        let found = self
            .classes
            .iter()
            .find(|c| local_of(c).as_deref() == Some(local))
            .or_else(|| {
                self.classes.iter().find(|c| {
                    c.starts_with(crate::vocab::kb::NS)
                        && local_of(c).is_some_and(|l| l.eq_ignore_ascii_case(local))
                })
            })?;
        NamedNode::new(found.as_str()).ok()
    }
}

/// Reflexive-transitive closure of `up` over `nodes`.
fn closure(
    nodes: &BTreeSet<String>,
    up: &HashMap<String, BTreeSet<String>>,
) -> HashMap<String, BTreeSet<String>> {
    let mut out = HashMap::with_capacity(nodes.len());
    for n in nodes {
        let mut seen = BTreeSet::from([n.clone()]);
        let mut stack = vec![n.as_str()];
        while let Some(c) = stack.pop() {
            for s in up.get(c).into_iter().flatten() {
                if seen.insert(s.clone()) {
                    stack.push(s);
                }
            }
        }
        out.insert(n.clone(), seen);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vocab::kb;

    #[test]
    fn bundled_ontology_parses_into_one_item_per_file() {
        let o = Ontology::bundled();
        let items = o.items();
        let ids: Vec<&str> = items.iter().map(|(id, _)| id.as_str()).collect();
        assert_eq!(ids, ["fleetkb", "commonsense"]);
        for (id, g) in &items {
            assert!(g.len() > 100, "{id} has {} triples", g.len());
            assert!(
                !g.to_ntriples().contains(ONTOLOGY_GENID_PREFIX),
                "{id} has blank nodes"
            );
        }
        assert_eq!(
            o.triples().len(),
            items.iter().map(|(_, g)| g.len()).sum::<usize>()
        );
    }

    #[test]
    fn class_hierarchy_and_lookups() {
        let o = Ontology::bundled();
        assert!(o.is_subclass_of(kb::COMPOSITE_ACTION, kb::ACTION));
        assert!(o.is_subclass_of(&kb::iri("Mug"), &kb::iri("Artifact")));
        assert!(o.is_subclass_of(&kb::iri("Mug"), "http://kb.openrobots.org#Tableware"));
        assert!(!o.is_subclass_of(kb::ACTION, kb::COMPOSITE_ACTION));
        assert!(o.subclasses(kb::ACTION).contains(kb::ATOMIC_ACTION));
        assert_eq!(
            o.class_by_local_name("Table").map(|n| n.into_string()),
            Some(kb::iri("Table"))
        );
        assert_eq!(
            o.class_by_local_name("videotape").map(|n| n.into_string()),
            Some(kb::iri("VideoTape"))
        );
        assert_eq!(o.class_by_local_name("Unicorn"), None);
        assert_eq!(o.label(&kb::iri("Banana"), "fr"), Some("banane"));
        assert_eq!(o.label(&kb::iri("Banana"), "de"), Some("banana"));
        assert_eq!(o.terms_labelled("Banane", Some("fr")), [kb::iri("Banana")]);
        assert!(o.functional_properties().contains(kb::ORDER));
        assert!(!o.functional_properties().contains(kb::IS_IN));
    }
    #[test]
    fn every_spine_term_has_an_english_label_and_a_comment() {
        let o = Ontology::bundled();
        for term in [
            kb::ACTION,
            kb::ATOMIC_ACTION,
            kb::COMPOSITE_ACTION,
            kb::PARAMETER,
            kb::ACTION_STEP,
            kb::TRIGGER,
            kb::OBJECT_SIGNATURE,
            kb::SHARED_PLAN,
            kb::ROLE,
            kb::PLAN_STEP,
            kb::SITUATION,
            kb::SUCCESS,
            kb::FAILURE,
            kb::SYNONYM,
            kb::PARAMETER_PROP,
            kb::NAME,
            kb::THEMATIC_ROLE,
            kb::EXPECTS_TYPE,
            kb::HAS_STEP,
            kb::ORDER,
            kb::INVOKES,
            kb::PRECONDITION,
            kb::EFFECT,
            kb::TRIGGER_PROP,
            kb::VERB,
            kb::TARGET,
            kb::DESCRIBES,
            kb::HAS_ROLE,
            kb::PERFORMED_BY,
            kb::ARGUMENT,
            kb::DEPENDS_ON,
            kb::SKILL,
            kb::PARTICIPANT,
            kb::OUTCOME,
            kb::IS_ON,
            kb::IS_IN,
            kb::IS_NEXT_TO,
            kb::IS_VISIBLE,
            kb::LOOKS_AT,
            kb::POINTS_AT,
            kb::FOCUSES_ON,
            kb::CAN_REACH,
            kb::IS_IN_FRONT_OF,
            kb::IS_BEHIND,
            kb::IS_LEFT_OF,
            kb::IS_RIGHT_OF,
            kb::IS_NEAR,
            kb::IS_FAR,
        ] {
            assert!(
                o.labels(term)
                    .iter()
                    .any(|l| l.lang.as_deref() == Some("en")),
                "{term} has no English label"
            );
            assert!(!o.comments(term).is_empty(), "{term} has no comment");
        }
        for class in [
            "Table", "Mug", "Banana", "Cup", "Human", "Robot", "Drawer", "Can",
        ] {
            for lang in ["en", "fr", "es"] {
                assert!(
                    o.labels(&kb::iri(class))
                        .iter()
                        .any(|l| l.lang.as_deref() == Some(lang)),
                    "kb:{class} has no {lang} label"
                );
            }
        }
    }
}
