//! What words mean, read from the knowledge base at the moment they are
//! heard: nouns are classes or named individuals (by `rdfs:label`, in the
//! speaker's language first), adjectives are values of a property whose
//! range is the value's class (yellow → `kb:hasColor`, with `kb:hasFeature`
//! as the fallback of seed 001 note 13), relations are properties labelled
//! "is {preposition}", and verbs are the fleet's actions (labels,
//! `kb:synonym`, `kb:trigger`) with their parameters' thematic roles and
//! expected types.
//!
//! The one thing to know: nothing here is a word list. A class, colour,
//! relation or action added to the fleet (an ontology item, a taught
//! action) is a word the robot understands after its next sync.

use super::DialogueError;
use crate::kb::{Binding, Kb, ModelId, ResourceKind};
use fleetkb_core::vocab::kb as kbv;
use oxigraph::model::{NamedNode, Term};
use oxigraph::sparql::QueryResults;
use std::collections::BTreeMap;

/// The IRI of a `kb:` term.
pub fn kb(local: &str) -> NamedNode {
    NamedNode::new_unchecked(format!("{}{local}", kbv::NS))
}

/// One action the fleet knows, as the dialogue uses it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ActionDef {
    pub iri: NamedNode,
    /// Lower-cased labels and synonyms.
    pub words: Vec<String>,
    /// The English label (else any), for answers.
    pub label: String,
    pub params: Vec<ParamDef>,
    /// (verb, target): the target a literal word or a class.
    pub triggers: Vec<(String, Option<Term>)>,
    /// Atomic, or composite with steps: the robot knows how to do it.
    pub defined: bool,
    /// A `kb:SharedPlan` rather than an action.
    pub plan: bool,
}

/// A parameter: its name, thematic role and expected class.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct ParamDef {
    pub name: String,
    pub role: NamedNode,
    pub expects: Option<NamedNode>,
}

/// Runs a SELECT over the whole knowledge base (items, ontology, models).
pub fn select(kb: &mut Kb, sparql: &str) -> Result<Vec<Binding>, DialogueError> {
    let QueryResults::Solutions(solutions) = kb.query(sparql)? else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for s in solutions {
        let s = s.map_err(|e| DialogueError::Query(e.to_string()))?;
        out.push(
            s.iter()
                .map(|(v, t)| (v.as_str().to_owned(), t.clone()))
                .collect(),
        );
    }
    Ok(out)
}

fn text(t: Option<&Term>) -> Option<String> {
    match t? {
        Term::Literal(l) => Some(l.value().to_owned()),
        Term::NamedNode(n) => Some(n.as_str().to_owned()),
        _ => None,
    }
}

fn node(t: Option<&Term>) -> Option<NamedNode> {
    match t? {
        Term::NamedNode(n) => Some(n.clone()),
        _ => None,
    }
}

/// Every action and shared plan the robot holds (fleet items, staged ones,
/// the bundled ontology's), sorted by IRI.
pub fn actions(kb: &mut Kb) -> Result<Vec<ActionDef>, DialogueError> {
    let mut defs: BTreeMap<String, ActionDef> = BTreeMap::new();
    let heads = select(
        kb,
        "SELECT DISTINCT ?a ?c ?w ?l WHERE { \
           ?a a ?c . VALUES ?c { kb:Action kb:AtomicAction kb:CompositeAction kb:SharedPlan } \
           { ?a rdfs:label ?w BIND(lang(?w) AS ?l) } UNION { ?a kb:synonym ?w } }",
    )?;
    for b in &heads {
        let (Some(a), Some(c), Some(w)) = (node(b.get("a")), text(b.get("c")), text(b.get("w")))
        else {
            continue;
        };
        let def = defs
            .entry(a.as_str().to_owned())
            .or_insert_with(|| ActionDef {
                iri: a.clone(),
                words: Vec::new(),
                label: String::new(),
                params: Vec::new(),
                triggers: Vec::new(),
                defined: false,
                plan: false,
            });
        def.defined |= c.ends_with("#AtomicAction");
        def.plan |= c.ends_with("#SharedPlan");
        let lower = w.to_lowercase();
        if !def.words.contains(&lower) {
            def.words.push(lower);
        }
        let lang = text(b.get("l")).unwrap_or_default();
        if def.label.is_empty() || lang == "en" {
            def.label = w;
        }
    }
    for b in select(
        kb,
        "SELECT DISTINCT ?a ?n ?r ?t WHERE { ?a kb:parameter ?p . ?p kb:name ?n ; kb:thematicRole ?r . \
           OPTIONAL { ?p kb:expectsType ?t } }",
    )? {
        if let (Some(a), Some(name), Some(role)) =
            (node(b.get("a")), text(b.get("n")), node(b.get("r")))
            && let Some(d) = defs.get_mut(a.as_str())
        {
            let p = ParamDef {
                name,
                role,
                expects: node(b.get("t")),
            };
            // An action whose roles the library knows can be ordered
            // (seed 001's action library: give, take, show...).
            d.defined = true;
            if !d.params.contains(&p) {
                d.params.push(p);
                d.params.sort();
            }
        }
    }
    for b in select(kb, "SELECT DISTINCT ?a WHERE { ?a kb:hasStep ?s }")? {
        if let Some(a) = node(b.get("a"))
            && let Some(d) = defs.get_mut(a.as_str())
        {
            d.defined = true;
        }
    }
    for b in select(
        kb,
        "SELECT DISTINCT ?a ?v ?t WHERE { ?a kb:trigger ?g . ?g kb:verb ?v . OPTIONAL { ?g kb:target ?t } }",
    )? {
        if let (Some(a), Some(v)) = (node(b.get("a")), text(b.get("v")))
            && let Some(d) = defs.get_mut(a.as_str())
        {
            let t = (v.to_lowercase(), b.get("t").cloned());
            if !d.triggers.contains(&t) {
                d.triggers.push(t);
            }
        }
    }
    Ok(defs.into_values().collect())
}

/// The lower-cased lemma of a verb as said: "grasps" → "grasp",
/// "releases" → "release", "carries" → "carry".
pub fn lemmas(word: &str) -> Vec<String> {
    let mut out = vec![word.to_owned()];
    if let Some(s) = word.strip_suffix("ies") {
        out.push(format!("{s}y"));
    }
    if let Some(s) = word.strip_suffix("es") {
        out.push(s.to_owned());
    }
    if let Some(s) = word.strip_suffix('s') {
        out.push(s.to_owned());
    }
    out
}

/// Reads words in one agent's model, in the speaker's language first.
pub struct Lexicon {
    pub model: ModelId,
    pub lang: String,
}

impl Lexicon {
    /// Resources labelled `phrase` (or its singular), in the speaker's
    /// language if any are, else in any language.
    pub fn meanings(
        &self,
        kb: &mut Kb,
        phrase: &str,
    ) -> Result<Vec<crate::kb::Found>, DialogueError> {
        for form in lemmas(phrase) {
            let mut found = kb.lookup(&self.model, &form, Some(&self.lang))?;
            if found.is_empty() {
                found = kb.lookup(&self.model, &form, None)?;
            }
            if !found.is_empty() {
                // kb: terms first: an `oro:` twin of a class is the same word.
                found.sort_by_key(|f| !f.resource.to_string().contains(kbv::NS));
                return Ok(found);
            }
        }
        Ok(Vec::new())
    }

    /// The class a noun names.
    pub fn class(&self, kb: &mut Kb, phrase: &str) -> Result<Option<Term>, DialogueError> {
        Ok(self
            .meanings(kb, phrase)?
            .into_iter()
            .find(|f| f.kind == ResourceKind::Class)
            .map(|f| f.resource))
    }

    /// A named individual a phrase names ("left", "Jido-E", "Rosie's mug").
    pub fn individual(&self, kb: &mut Kb, phrase: &str) -> Result<Option<Term>, DialogueError> {
        Ok(self
            .meanings(kb, phrase)?
            .into_iter()
            .find(|f| f.kind == ResourceKind::Instance)
            .map(|f| f.resource))
    }

    /// The property an adjective's value belongs to (yellow → hasColor)
    /// and the value; `None` when the word names no individual.
    pub fn adjective(
        &self,
        kb: &mut Kb,
        word: &str,
    ) -> Result<Option<(Term, Term)>, DialogueError> {
        let Some(value) = self.individual(kb, word)? else {
            return Ok(None);
        };
        let props = kb.find(
            &self.model,
            &["?p"],
            &["?p rdfs:range ?c", &format!("{value} a ?c")],
            &[],
        )?;
        let mut props: Vec<Term> = props
            .into_iter()
            .filter_map(|b| b.get("p").cloned())
            .collect();
        props.sort_by_key(|p| (!p.to_string().contains(kbv::NS), p.to_string()));
        Ok(Some((
            props
                .into_iter()
                .next()
                .unwrap_or_else(|| kb_term("hasFeature")),
            value,
        )))
    }

    /// The property a preposition names after the copula ("on" → isOn,
    /// "next to" → isNextTo), through the labels "is {prep}".
    pub fn relation(&self, kb: &mut Kb, prep: &str) -> Result<Option<Term>, DialogueError> {
        self.property(kb, &[format!("is {prep}"), prep.to_owned()])
    }

    /// The property a verb names ("like" → kb:likes).
    pub fn verb_property(&self, kb: &mut Kb, verb: &str) -> Result<Option<Term>, DialogueError> {
        self.property(kb, &[format!("{verb}s"), verb.to_owned()])
    }

    /// The first property labelled with one of `forms`.
    fn property(&self, kb: &mut Kb, forms: &[String]) -> Result<Option<Term>, DialogueError> {
        for form in forms {
            if let Some(f) = self
                .meanings(kb, form)?
                .into_iter()
                .find(|f| f.kind == ResourceKind::Property)
            {
                return Ok(Some(f.resource));
            }
        }
        Ok(None)
    }
}

/// A `kb:` term as a [`Term`].
pub fn kb_term(local: &str) -> Term {
    Term::NamedNode(kb(local))
}
