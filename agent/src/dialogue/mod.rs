//! Dialogue and grounding (SPEC section 10): the robot understands a
//! controlled English as Dialogs does (seed 001, section 4), grounds every
//! nominal group in the speaker's model, and learns from what it is told.
//!
//! - `parse`: utterance → clauses → forms and nominal groups (function
//!   words only);
//! - `lexicon`: content words → classes, individuals, property values,
//!   relations and the fleet's actions, read from the knowledge base;
//! - `resolve`: nominal groups → individuals (Algorithm 4.1);
//! - `interpret`: each form → statements in models, desires, answers;
//! - `teach`: teaching forms → validated items staged for sync, credited
//!   to the robot with `prov:wasAttributedTo`;
//! - `game`: the Spy game (seed 001, section 5.2);
//! - `watching`: "watch my actions" (seed 002 V-B), over `crate::watch`;
//! - `speak`: terms → words in the speaker's language.
//!
//! The one thing to know: a [`Dialogue`] keeps, per speaker, only the
//! conversation (last referents, a question waiting for its answer, what
//! is being taught); every fact lives in the [`Kb`]. Orders are not
//! executed here: they become a desire in the KB and a typed
//! [`GroundedOrder`] the executor (section 11) consumes.

mod game;
mod interpret;
pub mod lexicon;
pub mod parse;
mod resolve;
pub mod speak;
mod teach;
mod watching;

use crate::kb::{Kb, KbError, ModelId};
use fleetkb_core::ids::ItemRef;
use oxigraph::model::{NamedNode, Term, Triple};
use serde_json::{Value, json};
use std::collections::BTreeMap;

pub use parse::ParseError;
pub(crate) use teach::slug;

/// Why an utterance could not be handled at all (not understanding a
/// word is an answer, not an error).
#[derive(Debug, thiserror::Error)]
pub enum DialogueError {
    #[error("utterance: {0}")]
    Parse(#[from] ParseError),
    #[error("speaker {speaker:?}: {message}")]
    Speaker { speaker: String, message: String },
    #[error("language {0:?} is not one of en, fr, es")]
    Language(String),
    #[error(transparent)]
    Kb(#[from] KbError),
    #[error("query failed: {0}")]
    Query(String),
}

/// A fact the robot stated, and the model it went into.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stated {
    pub model: ModelId,
    pub triple: Triple,
}

/// One thematic role of an order and who or what holds it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RoleBinding {
    pub role: NamedNode,
    pub holder: Term,
}

/// An order grounded in the fleet's actions: what the executor runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GroundedOrder {
    /// The action (or shared plan) selected.
    pub action: NamedNode,
    /// Its label, as the answer says it.
    pub label: String,
    /// Who is asked to do it (the robot, or a role told in a plan).
    pub performer: Term,
    /// Who asked.
    pub speaker: Term,
    pub roles: Vec<RoleBinding>,
    /// The desired situation stated in the KB.
    pub situation: NamedNode,
}

/// What the robot answered and did for one utterance.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Reply {
    /// The robot's answer, one sentence a line.
    pub lines: Vec<String>,
    /// Facts stated, with their models.
    pub stated: Vec<Stated>,
    /// Orders grounded (each also a desire in the KB).
    pub orders: Vec<GroundedOrder>,
    /// Items staged for the next sync (what was taught).
    pub staged: Vec<ItemRef>,
    /// The robot asked a question and waits for its answer.
    pub asks: bool,
    /// The robot watches the speaker and waits to be shown what they do
    /// (`Dialogue::watched`; `POST /watch` over the service).
    pub watching: bool,
}

impl Reply {
    /// The answer as one line.
    pub fn text(&self) -> String {
        self.lines.join(" ")
    }

    /// The JSON `POST /say` answers and `agent chat --json` prints.
    pub fn to_json(&self) -> Value {
        json!({
            "answer": self.text(),
            "lines": self.lines,
            "asks": self.asks,
            "watching": self.watching,
            "stated": self.stated.iter().map(|s| json!({
                "model": s.model.to_string(),
                "subject": s.triple.subject.to_string(),
                "predicate": s.triple.predicate.to_string(),
                "object": s.triple.object.to_string(),
            })).collect::<Vec<_>>(),
            "orders": self.orders.iter().map(|o| json!({
                "action": o.action.as_str(),
                "label": o.label,
                "performer": term_str(&o.performer),
                "speaker": term_str(&o.speaker),
                "situation": o.situation.as_str(),
                "roles": o.roles.iter().map(|r| json!({
                    "role": r.role.as_str(), "holder": term_str(&r.holder)
                })).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "staged": self.staged.iter().map(ToString::to_string).collect::<Vec<_>>(),
        })
    }

    fn say(&mut self, line: impl Into<String>) {
        self.lines.push(line.into());
    }
}

fn term_str(t: &Term) -> String {
    match t {
        Term::NamedNode(n) => n.as_str().to_owned(),
        other => other.to_string(),
    }
}

/// The languages answers and word lookups can use.
pub const LANGUAGES: [&str; 3] = ["en", "fr", "es"];

/// A question the robot asked, waiting for its answer.
#[derive(Debug, Clone)]
pub(crate) enum Pending {
    /// "The yellow one or the green one?": the clause, re-read with the
    /// answer merged into the group at `group` (seed 001, figure 9).
    Discriminate {
        clause: parse::Parsed,
        group: usize,
        class: Option<Term>,
        original: parse::Group,
    },
    /// "What is a Mug?" (naming, seed 001 section 5.1): the answer is the
    /// class's parent.
    Parent { class: Term },
    /// "What kind of object is "Rosie's mug"?": the answer is its class.
    KindOf { object: Term },
    /// "What is the name of ...?": the answer is its label.
    Name { object: Term },
    /// "Which role do I take: robert or larry?" for a plan just ordered.
    PlanRole {
        order: GroundedOrder,
        roles: Vec<(String, NamedNode)>,
    },
}

/// A shared plan's roles: each name and IRI.
pub(crate) type PlanRoles = Vec<(String, NamedNode)>;

/// What is being taught (seed 002 IV-C and IV-D, seed 000).
#[derive(Debug, Clone, Default)]
pub(crate) enum Mode {
    #[default]
    Listening,
    /// After "I will teach you ...": the next clause teaches.
    Intro,
    /// "Sorry, I don't know what put means. Explain it to me.": orders
    /// are steps until "It is finished".
    Action {
        verb: String,
        order: Box<parse::Parsed>,
        steps: Vec<(NamedNode, Vec<RoleBinding>)>,
    },
    /// The Spy game: the hints so far, as patterns on `?x`.
    Spy { hints: Vec<String> },
    /// "Learn a shared plan": steps with their performers until finished.
    Plan {
        name: String,
        steps: Vec<(String, NamedNode, Vec<Term>)>,
    },
}

/// One speaker's side of the conversation.
#[derive(Debug)]
pub(crate) struct Session {
    pub(crate) speaker: String,
    pub(crate) model: ModelId,
    pub(crate) me: ModelId,
    pub(crate) lang: String,
    pub(crate) speaker_iri: Term,
    pub(crate) robot_iri: Term,
    pub(crate) entity_base: String,
    pub(crate) graph_base: String,
    /// The last referent ("it").
    pub(crate) last: Option<Term>,
    /// Referents in the order they were spoken of.
    pub(crate) history: Vec<Term>,
    pub(crate) pending: Option<Pending>,
    pub(crate) mode: Mode,
    /// While a clause is read again after a discrimination answer: the
    /// noun's class of the question ("the green one" is a banana).
    pub(crate) context_class: Option<Term>,
    /// ... and the order slots the answers fixed.
    pub(crate) overrides: Vec<(usize, parse::Group)>,
    /// The shared plan last ordered, its roles, and the robot's role.
    pub(crate) plan: Option<(GroundedOrder, PlanRoles, usize)>,
}

impl Session {
    pub(crate) fn lexicon(&self) -> lexicon::Lexicon {
        lexicon::Lexicon {
            model: self.model.clone(),
            lang: self.lang.clone(),
        }
    }

    pub(crate) fn mention(&mut self, t: &Term) {
        if *t == self.speaker_iri || *t == self.robot_iri {
            return;
        }
        self.last = Some(t.clone());
        self.history.retain(|h| h != t);
        self.history.push(t.clone());
        if self.history.len() > 16 {
            self.history.remove(0);
        }
    }
}

/// The robot's conversations, one per speaker.
#[derive(Debug, Default)]
pub struct Dialogue {
    sessions: BTreeMap<String, Session>,
    /// Speakers who said "watch my actions" (`watching`).
    watching: BTreeMap<String, watching::Watching>,
}

impl Dialogue {
    /// A dialogue with no conversation yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Handles one utterance of `speaker` in `lang` (en, fr or es: the
    /// language of the labels answers use and words are looked up in
    /// first; the grammar is English).
    pub fn say(
        &mut self,
        kb: &mut Kb,
        speaker: &str,
        text: &str,
        lang: &str,
    ) -> Result<Reply, DialogueError> {
        if let Some(reply) = self.watch_say(kb, speaker, text, lang)? {
            return Ok(reply);
        }
        let robot = kb.config().robot.to_string();
        let vocatives = [robot.as_str(), "robot", "jido", "rosie"];
        let clauses = parse::parse(text, &vocatives)?;
        let session = self.session(kb, speaker, lang)?;
        let mut reply = Reply::default();
        for c in clauses {
            session.hear(kb, c, &mut reply)?;
            if reply.asks {
                break;
            }
        }
        Ok(reply)
    }

    /// The conversation with `speaker`, begun if need be, in `lang`.
    fn session(
        &mut self,
        kb: &mut Kb,
        speaker: &str,
        lang: &str,
    ) -> Result<&mut Session, DialogueError> {
        if !LANGUAGES.contains(&lang) {
            return Err(DialogueError::Language(lang.to_owned()));
        }
        if !self.sessions.contains_key(speaker) {
            let model = ModelId::new(speaker).map_err(|e| DialogueError::Speaker {
                speaker: speaker.to_owned(),
                message: e.to_string(),
            })?;
            let s = new_session(kb, speaker, model)?;
            self.sessions.insert(speaker.to_owned(), s);
        }
        let session = self
            .sessions
            .get_mut(speaker)
            .ok_or_else(|| DialogueError::Query("session vanished".into()))?;
        session.lang = lang.to_owned();
        Ok(session)
    }

    /// The robot starts the naming game (seed 001, section 5.1): "What is
    /// the name of the white cluster on the table?" about `object`.
    pub fn ask_name(
        &mut self,
        kb: &mut Kb,
        speaker: &str,
        object: &Term,
        lang: &str,
    ) -> Result<Reply, DialogueError> {
        let session = self.session(kb, speaker, lang)?;
        let mut reply = Reply::default();
        session.ask_name(kb, object, &mut reply)?;
        Ok(reply)
    }
}

/// The agent IRI of `id` as the model knows it (a world's `{base}tom`),
/// else under the KB's entity base.
fn agent_iri(kb: &mut Kb, model: &ModelId, id: &str) -> Result<Term, DialogueError> {
    for class in ["kb:Agent", "kb:Human", "kb:Robot"] {
        let rows = kb.find(model, &["?a"], &[&format!("?a a {class}")], &[])?;
        let mut hits: Vec<Term> = rows
            .into_iter()
            .filter_map(|b| b.get("a").cloned())
            .filter(|t| {
                matches!(t, Term::NamedNode(n)
                    if n.as_str().ends_with(&format!("/{id}")) || n.as_str().ends_with(&format!("#{id}")))
            })
            .collect();
        hits.sort_by_cached_key(ToString::to_string);
        if let Some(h) = hits.into_iter().next() {
            return Ok(h);
        }
    }
    let base = kb.config().entity_base.clone();
    Ok(Term::NamedNode(
        NamedNode::new(format!("{base}{id}")).map_err(|e| DialogueError::Speaker {
            speaker: id.to_owned(),
            message: e.to_string(),
        })?,
    ))
}

fn new_session(kb: &mut Kb, speaker: &str, model: ModelId) -> Result<Session, DialogueError> {
    // A speaker the robot has not perceived yet gets an empty model, so
    // words are read over the ontology all the same.
    kb.add_triples(&model, &[], crate::kb::Profile::LongTerm)?;
    let me = kb.me();
    let robot = me.to_string();
    let speaker_iri = agent_iri(kb, &model, speaker)?;
    let robot_iri = agent_iri(kb, &me, &robot)?;
    Ok(Session {
        speaker: speaker.to_owned(),
        model,
        me,
        lang: "en".into(),
        speaker_iri,
        robot_iri,
        entity_base: kb.config().entity_base.clone(),
        graph_base: kb.config().graph_base.as_str().to_owned(),
        last: None,
        history: Vec::new(),
        pending: None,
        mode: Mode::Listening,
        context_class: None,
        overrides: Vec::new(),
        plan: None,
    })
}
