//! Perceptual definitions (seed 002 III-A "action definitions"): what one
//! labelled example of an action looked like, over role variables instead
//! of its people and objects, so that "Larry takes the ball" is recognized
//! in "Robert takes the cup".
//!
//! Roles: `agent` is the person named first (their hand takes part in the
//! primitives); the objects named next are `object`, `object2`, ... (a
//! person named there, the recipient of a give, is a role too, by their
//! hand); every other entity of the events (the table a cup leaves) is
//! `other1`, `other2`, ... The enabling and resulting states are the
//! contacts between the roles' entities and the visibility of the object
//! roles, true or false, before the first and after the last event.
//!
//! In RDF (vocabulary in ontology/fleetkb.ttl), an action item's root
//! `kb:perceivedAs` one `kb:PerceptualDefinition` per example
//! (`{root}#percept-{k}`), with its `kb:roleVariable`s, `kb:primitiveEvent`s
//! (`kb:eventIndex`, `kb:primitive`, `kb:firstRole`, `kb:secondRole`,
//! `kb:holds`) and `kb:enablingState` / `kb:resultingState` facts. At most
//! [`MAX_EXAMPLES`] are kept per action, the newest.

use super::WatchError;
use super::label::Label;
use super::observe::{Observation, Segment};
use crate::assess::primitives::Primitive;
use crate::kb::Kb;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{ItemKind, ItemRef};
use fleetkb_core::items::{item_root, nested_iri};
use fleetkb_core::vocab::{kb, rdf, rdfs, xsd};
use oxigraph::model::{Literal, NamedNode, NamedOrBlankNode, Term, Triple};
use std::collections::{BTreeMap, BTreeSet};

/// Examples kept per action.
pub const MAX_EXAMPLES: usize = 3;

/// Which primitive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Kind {
    /// moving(x)
    Moving,
    /// contact(x, y)
    Contact,
    /// visible(x)
    Visible,
    /// displaced(x): a state fact only (x's place after the action differs
    /// from its place before; `Segment::displaced`).
    Displaced,
    /// inside(x, y): a state fact only, in argument order (x's centre is
    /// within y's extent; `Segment::inside_before`).
    Inside,
}

impl Kind {
    fn iri(self) -> &'static str {
        match self {
            Kind::Moving => kb::MOVING,
            Kind::Contact => kb::CONTACT,
            Kind::Visible => kb::VISIBLE,
            Kind::Displaced => kb::DISPLACED,
            Kind::Inside => kb::INSIDE,
        }
    }

    fn from_iri(iri: &str) -> Option<Kind> {
        [
            Kind::Moving,
            Kind::Contact,
            Kind::Visible,
            Kind::Displaced,
            Kind::Inside,
        ]
        .into_iter()
        .find(|k| k.iri() == iri)
    }
}

/// A primitive over names (role variables, or entities once grounded),
/// with its truth value; a contact's two names are in sorted order.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RoleAtom {
    /// The primitive.
    pub kind: Kind,
    /// Its first argument.
    pub first: String,
    /// The second argument of a contact.
    pub second: Option<String>,
    /// Starts / holds (true) or stops / does not hold (false).
    pub holds: bool,
}

impl RoleAtom {
    /// An atom with a contact's names sorted (`inside` keeps its order).
    pub fn new(kind: Kind, a: &str, b: Option<&str>, holds: bool) -> RoleAtom {
        let (first, second) = match b {
            Some(b) if kind == Kind::Inside => (a.to_owned(), Some(b.to_owned())),
            Some(b) if b < a => (b.to_owned(), Some(a.to_owned())),
            Some(b) => (a.to_owned(), Some(b.to_owned())),
            None => (a.to_owned(), None),
        };
        RoleAtom {
            kind,
            first,
            second,
            holds,
        }
    }

    /// The atom of a detected primitive, names mapped by `name`.
    pub fn of(p: &Primitive, holds: bool, name: impl Fn(&str) -> String) -> RoleAtom {
        match p {
            Primitive::Moving(x) => RoleAtom::new(Kind::Moving, &name(x), None, holds),
            Primitive::Visible(x) => RoleAtom::new(Kind::Visible, &name(x), None, holds),
            Primitive::Contact(x, y) => {
                RoleAtom::new(Kind::Contact, &name(x), Some(&name(y)), holds)
            }
        }
    }
}

/// A role variable and what fills it.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct RoleVar {
    /// `agent`, `object`, `object2`, `other1`, ...
    pub name: String,
    /// Filled by a person (by their hand) rather than an object.
    pub human: bool,
}

/// One learned example.
#[derive(Debug, Clone, PartialEq)]
pub struct Example {
    /// Its role variables: `agent` first, then the named objects, then the others.
    pub roles: Vec<RoleVar>,
    /// The primitive sequence, in time order (simultaneous events sorted).
    pub events: Vec<RoleAtom>,
    /// What held before.
    pub enabling: Vec<RoleAtom>,
    /// What held after.
    pub resulting: Vec<RoleAtom>,
}

/// An action's perceptual definitions.
#[derive(Debug, Clone, PartialEq)]
pub struct Definition {
    /// The action (the item's root).
    pub action: NamedNode,
    /// Its name (English label, else any label).
    pub name: String,
    /// The learned examples.
    pub examples: Vec<Example>,
}

/// Whether an entity id is what a phrase names: the same words, or the
/// phrase's last word as the id's last word ("coffee cup" and `cup`).
fn names(phrase: &str, id: &str) -> bool {
    let norm: String = id
        .to_lowercase()
        .chars()
        .map(|c| if c == '-' || c == '_' { ' ' } else { c })
        .collect();
    let norm = norm.trim_end_matches(|c: char| c.is_ascii_digit() || c == ' ');
    let last = |s: &str| s.rsplit(' ').next().map(str::to_owned).unwrap_or_default();
    norm == phrase || last(norm) == last(phrase)
}

/// The primitive name of an entity: a person's hand, or the object.
fn entity(obs: &Observation, id: &str) -> String {
    if obs.humans.contains(id) {
        format!("{id}.hand")
    } else {
        id.to_owned()
    }
}

/// The names of the events' entities in order of first appearance.
fn entities_of(segment: &Segment) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for e in &segment.events {
        let names = match &e.primitive {
            Primitive::Moving(x) | Primitive::Visible(x) => vec![x],
            Primitive::Contact(x, y) => vec![x, y],
        };
        for n in names {
            if !out.contains(n) {
                out.push(n.clone());
            }
        }
    }
    out
}

/// The events of a segment as atoms over `name`, simultaneous ones sorted.
pub fn atoms(segment: &Segment, name: impl Fn(&str) -> String) -> Vec<(f64, RoleAtom)> {
    let mut out: Vec<(f64, RoleAtom)> = segment
        .events
        .iter()
        .map(|e| (e.t, RoleAtom::of(&e.primitive, e.holds, &name)))
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
    out
}

/// The state atoms over `roles` (role name, entity name, human) in `state`.
pub fn state_atoms(roles: &[(String, String, bool)], state: &BTreeSet<Primitive>) -> Vec<RoleAtom> {
    let mut out = Vec::new();
    for (i, (ra, ea, ha)) in roles.iter().enumerate() {
        if !ha {
            let holds = state.contains(&Primitive::Visible(ea.clone()));
            out.push(RoleAtom::new(Kind::Visible, ra, None, holds));
        }
        for (rb, eb, hb) in &roles[i + 1..] {
            if *ha && *hb {
                continue;
            }
            let key = if ea < eb {
                Primitive::Contact(ea.clone(), eb.clone())
            } else {
                Primitive::Contact(eb.clone(), ea.clone())
            };
            out.push(RoleAtom::new(
                Kind::Contact,
                ra,
                Some(rb),
                state.contains(&key),
            ));
        }
    }
    out.sort();
    out
}

/// The `displaced` facts of the object roles in `roles` (role name,
/// entity name, human): true for those in `displaced`.
pub fn displaced_atoms(
    roles: &[(String, String, bool)],
    displaced: &BTreeSet<String>,
) -> Vec<RoleAtom> {
    roles
        .iter()
        .filter(|(_, _, human)| !human)
        .map(|(r, e, _)| RoleAtom::new(Kind::Displaced, r, None, displaced.contains(e)))
        .collect()
}

/// The `inside` facts of every ordered pair of object roles in `roles`
/// (role name, entity name, human): true for the pairs in `inside`.
pub fn inside_atoms(
    roles: &[(String, String, bool)],
    inside: &BTreeSet<(String, String)>,
) -> Vec<RoleAtom> {
    let objects: Vec<&(String, String, bool)> = roles.iter().filter(|r| !r.2).collect();
    let mut out = Vec::new();
    for (ra, ea, _) in &objects {
        for (rb, eb, _) in &objects {
            if ra != rb {
                let holds = inside.contains(&(ea.clone(), eb.clone()));
                out.push(RoleAtom::new(Kind::Inside, ra, Some(rb), holds));
            }
        }
    }
    out
}

/// Learns an example from a segment and its description.
pub fn learn(segment: &Segment, obs: &Observation, label: &Label) -> Result<Example, WatchError> {
    let agent = obs
        .humans
        .iter()
        .find(|h| h.to_lowercase() == label.agent)
        .ok_or_else(|| {
            WatchError::Label(format!(
                "I did not see {} (I saw {})",
                label.agent,
                list(obs.humans.iter())
            ))
        })?;
    let seen = entities_of(segment);
    let mut roles: Vec<(String, String, bool)> = vec![("agent".into(), entity(obs, agent), true)];
    for (i, phrase) in label.objects.iter().enumerate() {
        let candidates = obs
            .objects
            .iter()
            .chain(obs.humans.iter().filter(|h| *h != agent))
            .filter(|id| names(phrase, id));
        let mut candidates: Vec<&String> = candidates.collect();
        candidates.sort_by_key(|id| {
            seen.iter()
                .position(|s| *s == entity(obs, id))
                .unwrap_or(usize::MAX)
        });
        let Some(id) = candidates.first() else {
            return Err(WatchError::Label(format!(
                "I did not see {phrase} (I saw {})",
                list(obs.objects.iter())
            )));
        };
        let name = if i == 0 {
            "object".to_owned()
        } else {
            format!("object{}", i + 1)
        };
        roles.push((name, entity(obs, id), obs.humans.contains(*id)));
    }
    let mut others = 0;
    for e in &seen {
        if !roles.iter().any(|(_, en, _)| en == e) {
            others += 1;
            let human = obs.hand_owner(e).is_some();
            roles.push((format!("other{others}"), e.clone(), human));
        }
    }
    let role_of: BTreeMap<&str, &str> = roles
        .iter()
        .map(|(r, e, _)| (e.as_str(), r.as_str()))
        .collect();
    let name = |e: &str| {
        role_of
            .get(e)
            .map_or_else(|| e.to_owned(), |r| (*r).to_owned())
    };
    let events = atoms(segment, name).into_iter().map(|(_, a)| a).collect();
    Ok(Example {
        roles: roles
            .iter()
            .map(|(name, _, human)| RoleVar {
                name: name.clone(),
                human: *human,
            })
            .collect(),
        events,
        enabling: {
            let mut before = state_atoms(&roles, &segment.before);
            before.extend(inside_atoms(&roles, &segment.inside_before));
            before.sort();
            before
        },
        resulting: {
            let mut after = state_atoms(&roles, &segment.after);
            after.extend(displaced_atoms(&roles, &segment.displaced));
            after.extend(inside_atoms(&roles, &segment.inside_after));
            after.sort();
            after
        },
    })
}

fn list<'a>(names: impl Iterator<Item = &'a String>) -> String {
    let v: Vec<&str> = names.map(String::as_str).collect();
    if v.is_empty() {
        "nothing".into()
    } else {
        v.join(", ")
    }
}

fn nn(iri: &str) -> NamedNode {
    NamedNode::new_unchecked(iri)
}

fn atom_triples(node: &NamedNode, class: &str, a: &RoleAtom, out: &mut Vec<Triple>) {
    out.push(Triple::new(node.clone(), nn(rdf::TYPE), nn(class)));
    out.push(Triple::new(
        node.clone(),
        nn(kb::PRIMITIVE_PROP),
        nn(a.kind.iri()),
    ));
    out.push(Triple::new(
        node.clone(),
        nn(kb::FIRST_ROLE),
        Literal::new_simple_literal(&a.first),
    ));
    if let Some(b) = &a.second {
        out.push(Triple::new(
            node.clone(),
            nn(kb::SECOND_ROLE),
            Literal::new_simple_literal(b),
        ));
    }
    out.push(Triple::new(
        node.clone(),
        nn(kb::HOLDS),
        Literal::new_typed_literal(if a.holds { "true" } else { "false" }, nn(xsd::BOOLEAN)),
    ));
}

/// The triples of the examples under `root` (`{root}#percept-{k}`, k from 1).
pub fn example_triples(root: &NamedNode, examples: &[Example]) -> Vec<Triple> {
    let mut out = Vec::new();
    for (k, ex) in examples.iter().enumerate() {
        let k = k + 1;
        let def = nested_iri(root, "percept", &k.to_string());
        out.push(Triple::new(root.clone(), nn(kb::PERCEIVED_AS), def.clone()));
        out.push(Triple::new(
            def.clone(),
            nn(rdf::TYPE),
            nn(kb::PERCEPTUAL_DEFINITION),
        ));
        for r in &ex.roles {
            let node = nested_iri(root, "percept", &format!("{k}-role-{}", r.name));
            out.push(Triple::new(
                def.clone(),
                nn(kb::ROLE_VARIABLE_PROP),
                node.clone(),
            ));
            out.push(Triple::new(
                node.clone(),
                nn(rdf::TYPE),
                nn(kb::ROLE_VARIABLE),
            ));
            out.push(Triple::new(
                node.clone(),
                nn(kb::NAME),
                Literal::new_simple_literal(&r.name),
            ));
            let ty = if r.human {
                kb::iri("Human")
            } else {
                kb::iri("PhysicalObject")
            };
            out.push(Triple::new(node, nn(kb::VARIABLE_TYPE), nn(&ty)));
        }
        for (i, e) in ex.events.iter().enumerate() {
            let node = nested_iri(root, "percept", &format!("{k}-event-{}", i + 1));
            out.push(Triple::new(
                def.clone(),
                nn(kb::PRIMITIVE_EVENT_PROP),
                node.clone(),
            ));
            out.push(Triple::new(
                node.clone(),
                nn(kb::EVENT_INDEX),
                Literal::new_typed_literal((i + 1).to_string(), nn(xsd::INTEGER)),
            ));
            atom_triples(&node, kb::PRIMITIVE_EVENT, e, &mut out);
        }
        for (what, prop, facts) in [
            ("before", kb::ENABLING_STATE, &ex.enabling),
            ("after", kb::RESULTING_STATE, &ex.resulting),
        ] {
            for (i, s) in facts.iter().enumerate() {
                let node = nested_iri(root, "percept", &format!("{k}-{what}-{}", i + 1));
                out.push(Triple::new(def.clone(), nn(prop), node.clone()));
                atom_triples(&node, kb::STATE_FACT, s, &mut out);
            }
        }
    }
    out
}

/// The action item for `verb` with `example` added: the existing item
/// (`existing`, its root kept) with its perceptual definitions replaced by
/// the newest [`MAX_EXAMPLES`], or a new `kb:Action` labelled `verb` at
/// `root`. `credit` is added as `prov:wasAttributedTo`.
pub fn item_with(
    existing: Option<&CanonicalGraph>,
    root: &NamedNode,
    verb: &str,
    example: Example,
    credit: Option<&NamedNode>,
    genid: &str,
) -> Result<CanonicalGraph, WatchError> {
    let (root, mut kept, mut examples) = match existing {
        Some(g) => {
            let root = item_root(ItemKind::Actions, g).map_err(|e| WatchError::Definition {
                item: root.as_str().to_owned(),
                problem: e.to_string(),
            })?;
            let prefix = nested_iri(&root, "percept", "");
            let def = read(&root, &g.triples())?;
            let kept: Vec<Triple> = g
                .triples()
                .into_iter()
                .filter(|t| t.predicate.as_str() != kb::PERCEIVED_AS)
                .filter(|t| !matches!(&t.subject, NamedOrBlankNode::NamedNode(s) if s.as_str().starts_with(prefix.as_str())))
                .collect();
            (root, kept, def.map(|d| d.examples).unwrap_or_default())
        }
        None => (
            root.clone(),
            vec![
                Triple::new(root.clone(), nn(rdf::TYPE), nn(kb::ACTION)),
                Triple::new(
                    root.clone(),
                    nn(rdfs::LABEL),
                    Literal::new_language_tagged_literal_unchecked(verb, "en"),
                ),
            ],
            Vec::new(),
        ),
    };
    examples.push(example);
    if examples.len() > MAX_EXAMPLES {
        examples.drain(..examples.len() - MAX_EXAMPLES);
    }
    kept.extend(example_triples(&root, &examples));
    if let Some(member) = credit {
        let t = Triple::new(
            root.clone(),
            nn("http://www.w3.org/ns/prov#wasAttributedTo"),
            member.clone(),
        );
        if !kept.contains(&t) {
            kept.push(t);
        }
    }
    Ok(CanonicalGraph::from_triples(kept, genid))
}

/// Reads the perceptual definitions of `root` from an item's triples;
/// `None` when it has none.
pub fn read(root: &NamedNode, triples: &[Triple]) -> Result<Option<Definition>, WatchError> {
    let bad = |problem: String| WatchError::Definition {
        item: root.as_str().to_owned(),
        problem,
    };
    let mut by_subject: BTreeMap<String, Vec<(&str, &Term)>> = BTreeMap::new();
    for t in triples {
        if let NamedOrBlankNode::NamedNode(s) = &t.subject {
            by_subject
                .entry(s.as_str().to_owned())
                .or_default()
                .push((t.predicate.as_str(), &t.object));
        }
    }
    let props = |node: &str| by_subject.get(node).cloned().unwrap_or_default();
    let one = |node: &str, p: &str| -> Option<Term> {
        props(node)
            .into_iter()
            .find(|(q, _)| *q == p)
            .map(|(_, o)| o.clone())
    };
    let text = |node: &str, p: &str| -> Option<String> {
        match one(node, p)? {
            Term::Literal(l) => Some(l.value().to_owned()),
            _ => None,
        }
    };
    let atom = |node: &str| -> Result<RoleAtom, WatchError> {
        let kind = match one(node, kb::PRIMITIVE_PROP) {
            Some(Term::NamedNode(n)) => Kind::from_iri(n.as_str()),
            _ => None,
        }
        .ok_or_else(|| {
            bad(format!(
                "<{node}> has no kb:primitive moving, contact, visible, displaced or inside"
            ))
        })?;
        let first = text(node, kb::FIRST_ROLE)
            .ok_or_else(|| bad(format!("<{node}> has no kb:firstRole")))?;
        let second = text(node, kb::SECOND_ROLE);
        let holds = match text(node, kb::HOLDS).as_deref() {
            Some("true") => true,
            Some("false") => false,
            _ => return Err(bad(format!("<{node}> has no boolean kb:holds"))),
        };
        Ok(RoleAtom::new(kind, &first, second.as_deref(), holds))
    };
    let mut defs: Vec<String> = props(root.as_str())
        .into_iter()
        .filter(|(p, _)| *p == kb::PERCEIVED_AS)
        .filter_map(|(_, o)| match o {
            Term::NamedNode(n) => Some(n.as_str().to_owned()),
            _ => None,
        })
        .collect();
    if defs.is_empty() {
        return Ok(None);
    }
    defs.sort_by_key(|d| {
        d.rsplit('-')
            .next()
            .and_then(|k| k.parse::<usize>().ok())
            .unwrap_or(usize::MAX)
    });
    let mut examples = Vec::new();
    for d in &defs {
        let linked = |p: &str| -> Vec<String> {
            props(d)
                .into_iter()
                .filter(|(q, _)| *q == p)
                .filter_map(|(_, o)| match o {
                    Term::NamedNode(n) => Some(n.as_str().to_owned()),
                    _ => None,
                })
                .collect()
        };
        let mut roles = Vec::new();
        for r in linked(kb::ROLE_VARIABLE_PROP) {
            let name = text(&r, kb::NAME).ok_or_else(|| bad(format!("<{r}> has no kb:name")))?;
            let human = matches!(one(&r, kb::VARIABLE_TYPE), Some(Term::NamedNode(n)) if n.as_str() == kb::iri("Human"));
            roles.push(RoleVar { name, human });
        }
        roles.sort_by_key(|r| role_rank(&r.name));
        let mut events = Vec::new();
        for e in linked(kb::PRIMITIVE_EVENT_PROP) {
            let index = text(&e, kb::EVENT_INDEX)
                .and_then(|i| i.parse::<i64>().ok())
                .ok_or_else(|| bad(format!("<{e}> has no integer kb:eventIndex")))?;
            events.push((index, atom(&e)?));
        }
        events.sort_by(|a, b| a.0.cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
        let mut enabling = Vec::new();
        for s in linked(kb::ENABLING_STATE) {
            enabling.push(atom(&s)?);
        }
        let mut resulting = Vec::new();
        for s in linked(kb::RESULTING_STATE) {
            resulting.push(atom(&s)?);
        }
        enabling.sort();
        resulting.sort();
        if !roles.iter().any(|r| r.name == "agent") {
            return Err(bad(format!("<{d}> has no role variable named agent")));
        }
        examples.push(Example {
            roles,
            events: events.into_iter().map(|(_, a)| a).collect(),
            enabling,
            resulting,
        });
    }
    let labels: Vec<(String, String)> = props(root.as_str())
        .into_iter()
        .filter(|(p, _)| *p == rdfs::LABEL)
        .filter_map(|(_, o)| match o {
            Term::Literal(l) => Some((l.language().unwrap_or("").to_owned(), l.value().to_owned())),
            _ => None,
        })
        .collect();
    let name = labels
        .iter()
        .find(|(lang, _)| lang == "en")
        .or_else(|| labels.iter().min())
        .map(|(_, v)| v.clone())
        .ok_or_else(|| bad("the action has no rdfs:label".into()))?;
    Ok(Some(Definition {
        action: root.clone(),
        name,
        examples,
    }))
}

/// Order of role names: agent, object, object2..., other1...
pub fn role_rank(name: &str) -> (u8, usize, String) {
    let num = |s: &str| s.parse::<usize>().unwrap_or(0);
    if name == "agent" {
        (0, 0, String::new())
    } else if let Some(n) = name.strip_prefix("object") {
        (1, num(n), String::new())
    } else if let Some(n) = name.strip_prefix("other") {
        (2, num(n), String::new())
    } else {
        (3, 0, name.to_owned())
    }
}

/// Every perceptual definition among the robot's action items (synced
/// and staged), sorted by name; items whose definitions are malformed are
/// returned as errors beside them, not silently dropped.
pub fn definitions_in(kb: &Kb) -> (Vec<Definition>, Vec<WatchError>) {
    let mut refs: BTreeSet<ItemRef> = kb
        .synced()
        .keys()
        .filter(|r| r.kind == ItemKind::Actions)
        .cloned()
        .collect();
    refs.extend(
        kb.staged()
            .keys()
            .filter(|r| r.kind == ItemKind::Actions)
            .cloned(),
    );
    let mut defs = Vec::new();
    let mut problems = Vec::new();
    for r in refs {
        let Some(graph) = kb.item(&r) else { continue };
        let Ok(root) = item_root(ItemKind::Actions, graph) else {
            continue;
        };
        match read(&root, &graph.triples()) {
            Ok(Some(d)) => defs.push(d),
            Ok(None) => {}
            Err(e) => problems.push(e),
        }
    }
    defs.sort_by(|a, b| a.name.cmp(&b.name).then_with(|| a.action.cmp(&b.action)));
    (defs, problems)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> Example {
        Example {
            roles: vec![
                RoleVar {
                    name: "agent".into(),
                    human: true,
                },
                RoleVar {
                    name: "object".into(),
                    human: false,
                },
                RoleVar {
                    name: "other1".into(),
                    human: false,
                },
            ],
            events: vec![
                RoleAtom::new(Kind::Moving, "agent", None, true),
                RoleAtom::new(Kind::Contact, "object", Some("agent"), true),
                RoleAtom::new(Kind::Contact, "object", Some("other1"), false),
            ],
            enabling: vec![RoleAtom::new(Kind::Visible, "object", None, true)],
            resulting: vec![RoleAtom::new(Kind::Contact, "agent", Some("object"), true)],
        }
    }

    #[test]
    fn a_definition_reads_back_as_written_and_keeps_the_newest_examples() {
        let root = nn("https://x/actions/take");
        let mut graph: Option<CanonicalGraph> = None;
        for _ in 0..MAX_EXAMPLES + 1 {
            graph = Some(
                item_with(
                    graph.as_ref(),
                    &root,
                    "take",
                    example(),
                    None,
                    "https://x/.well-known/genid/",
                )
                .expect("item"),
            );
        }
        let graph = graph.expect("graph");
        let def = read(&root, &graph.triples())
            .expect("reads")
            .expect("has definitions");
        assert_eq!(def.name, "take");
        assert_eq!(def.examples.len(), MAX_EXAMPLES);
        assert_eq!(def.examples[0], example());
        assert!(fleetkb_core::validate::validate_item(ItemKind::Actions, &graph).is_empty());
    }

    #[test]
    fn a_malformed_definition_is_an_error_naming_the_node() {
        let root = nn("https://x/actions/take");
        let mut triples = example_triples(&root, &[example()]);
        triples.retain(|t| t.predicate.as_str() != kb::HOLDS);
        let e = read(&root, &triples).expect_err("no holds");
        assert!(e.to_string().contains("kb:holds"), "{e}");
    }
}
