//! Interpretation of each clause (seed 001, sections 4.1 to 4.3):
//! statements into the speaker's model (and the robot's, when it does not
//! contradict what the robot knows), orders into desires with thematic
//! roles and a [`GroundedOrder`], questions into answers in words, and the
//! discrimination question when a group stays ambiguous, whose answer is
//! merged into the group and the clause read again.

use super::lexicon::{self, ActionDef, kb_term};
use super::parse::{self, Clause, Det, Group, Parsed, Phrase};
use super::resolve::Resolved;
use super::speak;
use super::{DialogueError, GroundedOrder, Mode, Pending, Reply, RoleBinding, Session, Stated};
use crate::kb::{Kb, ModelId, Profile};
use fleetkb_core::vocab::rdf;
use oxigraph::model::{NamedNode, NamedOrBlankNode, Term, Triple};

/// A fact to state: subject, predicate, object.
pub(crate) type Fact = (Term, Term, Term);

/// A group that did not resolve to one thing, as the answer to give.
pub(crate) enum Miss {
    /// The robot asked a question (discrimination) or said what it lacks.
    Said,
}

impl Session {
    /// Handles one clause.
    pub(crate) fn hear(
        &mut self,
        kb: &mut Kb,
        p: Parsed,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        if let Some(pending) = self.pending.take() {
            return self.answer_pending(kb, pending, p, reply);
        }
        if matches!(self.mode, Mode::Spy { .. }) && self.spy_hint(kb, &p, reply)? {
            return Ok(());
        }
        match p.clause.clone() {
            Clause::Statement {
                subject,
                verb,
                attribute,
                phrase,
                object,
                negated,
            } => {
                if negated {
                    reply.say("I only understand affirmative statements.");
                    return Ok(());
                }
                self.statement(kb, &p, &subject, verb, attribute, phrase, object, reply)
            }
            Clause::Order { actor, words } => self.order(kb, &p, actor.as_ref(), &words, reply),
            Clause::WhatRelation { prep, group } => {
                self.what_relation(kb, &p, &prep, &group, reply)
            }
            Clause::Where { group } => self.where_is(kb, &p, &group, reply),
            Clause::WhatIs { group } => self.what_is(kb, &group, reply),
            Clause::YesNo {
                subject,
                attribute,
                phrase,
            } => self.yes_no(kb, &p, &subject, attribute, phrase, reply),
            Clause::Like { new, known } => self.like(kb, &new, &known, reply),
            Clause::KindOf { new, known } => self.kind_of(kb, &new, &known, reply),
            Clause::Naming { subject, what } => self.naming(kb, &p, &subject, &what, reply),
            Clause::TeachIntro => {
                if matches!(self.mode, Mode::Listening) {
                    self.mode = Mode::Intro;
                }
                reply.say("I am listening.");
                Ok(())
            }
            Clause::PlanIntro { name } => {
                self.mode = Mode::Plan {
                    name: name.join(" "),
                    steps: Vec::new(),
                };
                reply.say("Ok, what is the first action?");
                Ok(())
            }
            Clause::Finished => self.finished(kb, reply),
            Clause::SwapRoles => self.swap_roles(reply),
            Clause::SpyGame => {
                self.mode = Mode::Spy { hints: Vec::new() };
                reply.say("Ok, think of an object and give me a hint.");
                Ok(())
            }
            Clause::Reply(_) => {
                reply.say("Ok.");
                Ok(())
            }
            Clause::Fragment(g) => {
                // A bare word may be an order of one verb ("Stop").
                if g.det == Det::Definite && g.words.len() == 1 && g.name.is_none() {
                    return self.order(kb, &p, None, &g.words, reply);
                }
                reply.say(format!("I don't understand \"{}\".", p.text));
                Ok(())
            }
        }
    }

    fn answer_pending(
        &mut self,
        kb: &mut Kb,
        pending: Pending,
        p: Parsed,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        match pending {
            Pending::Discriminate {
                mut clause,
                group,
                class,
                original,
            } => {
                let answer = match &p.clause {
                    Clause::Fragment(g) => g.clone(),
                    Clause::Order { actor: None, words } => parse::group(words),
                    _ => {
                        // Not an answer: drop the question, hear it anew.
                        return self.hear(kb, p, reply);
                    }
                };
                let fixed = merged(&original, &answer);
                if group >= 10 {
                    self.overrides.push((group - 10, fixed));
                } else if let Some(g) = group_at(&mut clause, group) {
                    *g = fixed;
                }
                self.context_class = class;
                let r = self.hear(kb, clause, reply);
                self.context_class = None;
                self.overrides.clear();
                r
            }
            other => self.answer_teaching(kb, other, p, reply),
        }
    }

    /// Resolves a group for a clause; on anything but one referent the
    /// robot says why (or asks which) and `Err(Miss)` is returned.
    pub(crate) fn one(
        &mut self,
        kb: &mut Kb,
        p: &Parsed,
        index: usize,
        g: &Group,
        reply: &mut Reply,
    ) -> Result<Result<Term, Miss>, DialogueError> {
        let ctx = self.context_class.clone();
        match self.resolve(kb, g, ctx.as_ref())? {
            Resolved::One(t) => {
                self.mention(&t);
                Ok(Ok(t))
            }
            Resolved::Class(c) => {
                let l = speak::label(kb, &self.model, &self.lang, &c)?;
                reply.say(format!("I don't know of any {l}."));
                Ok(Err(Miss::Said))
            }
            Resolved::Unknown(w) => {
                reply.say(format!("I am sorry, I don't know what {w} is."));
                Ok(Err(Miss::Said))
            }
            Resolved::Nothing => {
                reply.say(format!("I don't know of {}.", g.said()));
                Ok(Err(Miss::Said))
            }
            Resolved::Many(c) => {
                self.discriminate(kb, p, index, g, &c, reply)?;
                Ok(Err(Miss::Said))
            }
        }
    }

    /// Asks the discrimination question built from the best discriminant.
    fn discriminate(
        &mut self,
        kb: &mut Kb,
        p: &Parsed,
        index: usize,
        g: &Group,
        cands: &[Term],
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let strs: Vec<String> = cands.iter().map(ToString::to_string).collect();
        let refs: Vec<&str> = strs.iter().map(String::as_str).collect();
        let d = kb.best_discriminant(&self.model, &refs)?;
        let class = match super::resolve::describe(kb, &self.lexicon(), &g.words, None)? {
            Ok(desc) => desc.class,
            Err(_) => None,
        };
        let mut options = Vec::new();
        match &d {
            Some(d) if d.property.to_string() == format!("<{}>", rdf::TYPE) => {
                for (_, vs) in &d.values {
                    if let Some(v) = preferred(vs) {
                        options.push(format!(
                            "the {}",
                            speak::label(kb, &self.model, &self.lang, v)?
                        ));
                    }
                }
            }
            Some(d) => {
                let adjective = is_feature(kb, &self.model, &d.property)?;
                for (_, vs) in &d.values {
                    let Some(v) = preferred(vs) else { continue };
                    let word = if matches!(v, Term::Literal(_)) {
                        speak::local_words(v)
                    } else if adjective {
                        speak::label(kb, &self.model, &self.lang, v)?
                    } else {
                        speak::name(kb, &self.model, &self.lang, v)?
                    };
                    options.push(if adjective {
                        format!("the {word} one")
                    } else {
                        let rel = relation_phrase(kb, &self.model, &d.property)?;
                        format!("the one {rel} {word}")
                    });
                }
            }
            None => {
                for c in cands {
                    options.push(speak::name(kb, &self.model, &self.lang, c)?);
                }
            }
        }
        options.dedup();
        let question = if d
            .as_ref()
            .is_some_and(|d| d.property.to_string() == format!("<{}>", rdf::TYPE))
        {
            let noun = g.words.last().cloned().unwrap_or_else(|| "one".into());
            format!("Which {noun}, {}?", or_list(&options))
        } else {
            format!("{}?", speak::capitalized(&or_list(&options)))
        };
        reply.say(question);
        reply.asks = true;
        self.pending = Some(Pending::Discriminate {
            clause: p.clone(),
            group: index,
            class,
            original: g.clone(),
        });
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn statement(
        &mut self,
        kb: &mut Kb,
        p: &Parsed,
        subject: &Group,
        verb: Option<String>,
        attribute: Option<Group>,
        phrase: Option<Phrase>,
        object: Option<Group>,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let Ok(s) = self.one(kb, p, 0, subject, reply)? else {
            return Ok(());
        };
        let lex = self.lexicon();
        let mut triples = Vec::new();
        if let Some(v) = verb {
            let Some(prop) = lex.verb_property(kb, &v)? else {
                reply.say(format!("I am sorry, I don't know what \"{v}\" means."));
                return Ok(());
            };
            let Some(og) = object else { return Ok(()) };
            let Ok(o) = self.one(kb, p, 1, &og, reply)? else {
                return Ok(());
            };
            triples.push((s.clone(), prop, o));
        }
        let Some(more) = self.complement_facts(kb, p, &s, attribute, phrase, reply)? else {
            return Ok(());
        };
        triples.extend(more);
        if !triples.is_empty() {
            self.mention(&s);
            self.last = Some(s.clone());
        }
        self.state(kb, &triples, true, reply)?;
        reply.say("Ok.");
        Ok(())
    }

    /// The facts a complement after the copula makes about `s`: "a
    /// fruit" a type, each adjective its property's value (`kb:hasFeature`
    /// when none), "in the box" a relation. `None` once the robot said
    /// what it lacks (or asked which).
    fn complement_facts(
        &mut self,
        kb: &mut Kb,
        p: &Parsed,
        s: &Term,
        attribute: Option<Group>,
        phrase: Option<Phrase>,
        reply: &mut Reply,
    ) -> Result<Option<Vec<Fact>>, DialogueError> {
        let lex = self.lexicon();
        let mut facts = Vec::new();
        if let Some(a) = attribute {
            if a.det == Det::Indefinite {
                let noun = a.words.join(" ");
                let Some(c) = lex.class(kb, &noun)? else {
                    reply.say(format!("I am sorry, I don't know what {noun} is."));
                    return Ok(None);
                };
                facts.push((
                    s.clone(),
                    Term::NamedNode(NamedNode::new_unchecked(rdf::TYPE)),
                    c,
                ));
            } else {
                for w in &a.words {
                    let (prop, value) = match lex.adjective(kb, w)? {
                        Some(pv) => pv,
                        None => (kb_term("hasFeature"), self.feature(w)?),
                    };
                    facts.push((s.clone(), prop, value));
                }
            }
        }
        if let Some(ph) = phrase {
            let Some(rel) = lex.relation(kb, &ph.prep)? else {
                reply.say(format!(
                    "I am sorry, I don't know what \"{}\" means.",
                    ph.prep
                ));
                return Ok(None);
            };
            let Ok(o) = self.one(kb, p, 2, &ph.group, reply)? else {
                return Ok(None);
            };
            facts.push((s.clone(), rel, o));
        }
        Ok(Some(facts))
    }

    /// A feature value the ontology has no individual for ("good"): an
    /// IRI under the entity base, as ORO's plain `good`.
    fn feature(&self, word: &str) -> Result<Term, DialogueError> {
        let slug: String = word
            .chars()
            .filter(|c| c.is_alphanumeric() || *c == '-')
            .collect();
        NamedNode::new(format!("{}{slug}", self.entity_base))
            .map(Term::NamedNode)
            .map_err(|e| DialogueError::Query(e.to_string()))
    }

    /// Adds facts to the speaker's model, and to the robot's when
    /// `believe` and they contradict nothing the robot knows.
    pub(crate) fn state(
        &mut self,
        kb: &mut Kb,
        facts: &[Fact],
        believe: bool,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let triples: Vec<Triple> = facts
            .iter()
            .filter_map(|(s, p, o)| triple(s, p, o))
            .collect();
        if triples.is_empty() {
            return Ok(());
        }
        kb.add_triples(&self.model, &triples, Profile::LongTerm)?;
        for t in &triples {
            reply.stated.push(Stated {
                model: self.model.clone(),
                triple: t.clone(),
            });
        }
        if believe && self.me != self.model {
            let stmts: Vec<String> = triples
                .iter()
                .map(|t| format!("{} {} {}", t.subject, t.predicate, t.object))
                .collect();
            let refs: Vec<&str> = stmts.iter().map(String::as_str).collect();
            match kb.safe_add(&self.me, &refs, Profile::LongTerm) {
                Ok(_) => {
                    for t in &triples {
                        reply.stated.push(Stated {
                            model: self.me.clone(),
                            triple: t.clone(),
                        });
                    }
                }
                Err(crate::kb::KbError::Contradiction { .. }) => {}
                Err(e) => return Err(e.into()),
            }
        }
        Ok(())
    }

    fn order(
        &mut self,
        kb: &mut Kb,
        p: &Parsed,
        actor: Option<&Group>,
        words: &[String],
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let library = lexicon::actions(kb)?;
        // The verb's extent: the longest start the library knows.
        let mut chosen: Option<(usize, Vec<&ActionDef>)> = None;
        for n in (1..=words.len().min(3)).rev() {
            let phrase = words[..n].join(" ");
            let forms = lexicon::lemmas(&phrase);
            let hits: Vec<&ActionDef> = library
                .iter()
                .filter(|a| {
                    forms
                        .iter()
                        .any(|f| a.words.contains(f) || a.triggers.iter().any(|(v, _)| v == f))
                })
                .collect();
            if !hits.is_empty() {
                chosen = Some((n, hits));
                break;
            }
        }
        let verb = words.first().cloned().unwrap_or_default();
        let Some((n, hits)) = chosen else {
            return self.unknown_verb(kb, p, &verb, reply);
        };
        let rest = &words[n..];
        let (groups, phrases) = parse::complements(rest);
        // Trigger targets (seed 000): the object's words or class select.
        let target_words = groups.last().map(|g| g.words.join(" ")).unwrap_or_default();
        let target_class = match groups.last() {
            Some(g) if g.pronoun.is_none() => {
                match super::resolve::describe(kb, &self.lexicon(), &g.words, None)? {
                    Ok(d) => d.class,
                    Err(_) => None,
                }
            }
            _ => None,
        };
        let verb_forms = lexicon::lemmas(&words[..n].join(" "));
        let mut best: Option<(u8, &ActionDef)> = None;
        for a in &hits {
            let by_label = verb_forms.iter().any(|f| a.words.contains(f));
            let mut score = u8::from(a.defined || a.plan) * 2 + u8::from(by_label);
            for (v, t) in &a.triggers {
                if !verb_forms.contains(v) {
                    continue;
                }
                let matches = match t {
                    None => true,
                    Some(Term::Literal(l)) => l.value().eq_ignore_ascii_case(&target_words),
                    Some(t) => match &target_class {
                        Some(c) => c == t || self.subclass(kb, c, t)?,
                        None => false,
                    },
                };
                if matches {
                    score += 8;
                }
            }
            if best.is_none_or(|(s, _)| score > s) {
                best = Some((score, a));
            }
        }
        let Some((score, action)) = best else {
            return self.unknown_verb(kb, p, &verb, reply);
        };
        let action = action.clone();
        let by_trigger = score >= 8;
        if !action.defined && !action.plan {
            return self.unknown_verb(kb, p, &verb, reply);
        }
        if action.plan {
            return self.plan_order(kb, &action, reply);
        }
        // Thematic roles from the syntax (seed 001 section 4.2).
        let has = |r: &str| {
            action
                .params
                .iter()
                .any(|p| p.role.as_str().ends_with(&format!("#{r}")))
        };
        let mut slots: Vec<(&str, &Group)> = Vec::new();
        match groups.as_slice() {
            [] => {}
            [o] => slots.push(("actsOnObject", o)),
            [r, o, ..] => {
                slots.push(("receivedBy", r));
                slots.push(("actsOnObject", o));
            }
        }
        for ph in &phrases {
            let role = if ph.prep == "to" && has("receivedBy") {
                "receivedBy"
            } else {
                "location"
            };
            slots.push((role, &ph.group));
        }
        let mut roles = Vec::new();
        for (i, (role, g)) in slots.iter().enumerate() {
            let ctx = self.context_class.clone();
            let over = self
                .overrides
                .iter()
                .find(|(k, _)| *k == i)
                .map(|(_, g)| g.clone());
            let g = over.as_ref().unwrap_or(g);
            let holder = match self.resolve(kb, g, ctx.as_ref())? {
                Resolved::One(t) => t,
                Resolved::Class(c)
                    if by_trigger
                        || g.det == Det::Indefinite
                        || matches!(self.mode, Mode::Plan { .. }) =>
                {
                    c
                }
                Resolved::Class(c) => {
                    let l = speak::label(kb, &self.model, &self.lang, &c)?;
                    reply.say(format!("I don't know of any {l}."));
                    return Ok(());
                }
                Resolved::Unknown(w) => {
                    reply.say(format!("I am sorry, I don't know what {w} is."));
                    return Ok(());
                }
                Resolved::Nothing => {
                    reply.say(format!("I don't know of {}.", g.said()));
                    return Ok(());
                }
                Resolved::Many(c) => {
                    return self.discriminate(kb, p, 10 + i, g, &c, reply);
                }
            };
            self.mention(&holder);
            let role_iri = lexicon::kb(role);
            // Type check against the parameter's expected class.
            if let Some(param) = action.params.iter().find(|p| p.role == role_iri)
                && let Some(t) = &param.expects
                && !self.is_a(kb, &holder, &Term::NamedNode(t.clone()))?
            {
                let what = speak::name(kb, &self.model, &self.lang, &holder)?;
                let need = speak::label(kb, &self.model, &self.lang, &Term::NamedNode(t.clone()))?;
                reply.say(format!(
                    "I cannot {} {what}: {} needs a {need} as its {}.",
                    action.label, action.label, param.name
                ));
                return Ok(());
            }
            roles.push(RoleBinding {
                role: role_iri,
                holder,
            });
        }
        if let Some(object) = roles
            .iter()
            .find(|r| r.role.as_str().ends_with("#actsOnObject"))
        {
            self.last = Some(object.holder.clone());
        }
        if let Mode::Plan { steps, .. } = &mut self.mode {
            let who = actor.map(|a| a.words.join(" ")).unwrap_or_default();
            let who = if who.is_empty() {
                "robot".to_owned()
            } else {
                who
            };
            steps.push((
                who,
                action.iri.clone(),
                roles.into_iter().map(|r| r.holder).collect(),
            ));
            reply.say("And then?");
            return Ok(());
        }
        let performer = match actor {
            Some(a) => match self.resolve(kb, a, None)? {
                Resolved::One(t) => t,
                _ => self.robot_iri.clone(),
            },
            None => self.robot_iri.clone(),
        };
        let order = self.desire(kb, &action, performer, roles, reply)?;
        match &mut self.mode {
            Mode::Action { steps, .. } => {
                steps.push((order.action.clone(), order.roles.clone()));
                reply.say(format!(
                    "{}...",
                    speak::capitalized(&speak::gerund(&action.label))
                ));
            }
            _ => reply.say("I will."),
        }
        reply.orders.push(order);
        Ok(())
    }

    /// States the desire of seed 001 figure 8 and returns the order.
    pub(crate) fn desire(
        &mut self,
        kb: &mut Kb,
        action: &ActionDef,
        performer: Term,
        roles: Vec<RoleBinding>,
        reply: &mut Reply,
    ) -> Result<GroundedOrder, DialogueError> {
        let existing = kb.find(
            &self.me,
            &["?s"],
            &[&format!("{} kb:desires ?s", self.speaker_iri)],
            &[],
        )?;
        let sit = NamedNode::new(format!(
            "{}desire-{}-{}",
            self.entity_base,
            self.speaker,
            existing.len() + 1
        ))
        .map_err(|e| DialogueError::Query(e.to_string()))?;
        let s = Term::NamedNode(sit.clone());
        let mut facts = vec![
            (self.speaker_iri.clone(), kb_term("desires"), s.clone()),
            (
                s.clone(),
                kb_term("skill"),
                Term::NamedNode(action.iri.clone()),
            ),
            (s.clone(), kb_term("performedBy"), performer.clone()),
        ];
        for r in &roles {
            facts.push((s.clone(), Term::NamedNode(r.role.clone()), r.holder.clone()));
        }
        self.state(kb, &facts, true, reply)?;
        Ok(GroundedOrder {
            action: action.iri.clone(),
            label: action.label.clone(),
            performer,
            speaker: self.speaker_iri.clone(),
            roles,
            situation: sit,
        })
    }

    fn unknown_verb(
        &mut self,
        _kb: &mut Kb,
        p: &Parsed,
        verb: &str,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        reply.say(format!(
            "Sorry, I don't know what \"{verb}\" means. Explain it to me."
        ));
        reply.asks = true;
        if !matches!(self.mode, Mode::Plan { .. }) {
            self.mode = Mode::Action {
                verb: verb.to_owned(),
                order: Box::new(p.clone()),
                steps: Vec::new(),
            };
        }
        Ok(())
    }

    fn what_relation(
        &mut self,
        kb: &mut Kb,
        p: &Parsed,
        prep: &str,
        g: &Group,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let Some(rel) = self.lexicon().relation(kb, prep)? else {
            reply.say(format!("I am sorry, I don't know what \"{prep}\" means."));
            return Ok(());
        };
        let Ok(o) = self.one(kb, p, 0, g, reply)? else {
            return Ok(());
        };
        let rows = kb.find(&self.model, &["?x"], &[&format!("?x {rel} {o}")], &[])?;
        let mut xs: Vec<Term> = rows
            .into_iter()
            .filter_map(|b| b.get("x").cloned())
            .collect();
        xs.sort_by_cached_key(ToString::to_string);
        xs.dedup();
        if xs.is_empty() {
            reply.say("Nothing.");
            return Ok(());
        }
        let mut names = Vec::new();
        for x in &xs {
            names.push(speak::name(kb, &self.model, &self.lang, x)?);
        }
        if let [x] = xs.as_slice() {
            self.mention(x);
        }
        reply.say(format!("{}.", speak::capitalized(&speak::list(&names))));
        Ok(())
    }

    fn where_is(
        &mut self,
        kb: &mut Kb,
        p: &Parsed,
        g: &Group,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let Ok(x) = self.one(kb, p, 0, g, reply)? else {
            return Ok(());
        };
        let mut phrases = Vec::new();
        for rel in ["isIn", "isOn", "isNextTo"] {
            let rows = kb.find(&self.model, &["?o"], &[&format!("{x} kb:{rel} ?o")], &[])?;
            let mut os: Vec<Term> = rows
                .into_iter()
                .filter_map(|b| b.get("o").cloned())
                .collect();
            os.sort_by_cached_key(ToString::to_string);
            os.dedup();
            let phrase = relation_phrase(kb, &self.model, &kb_term(rel))?;
            for o in os {
                if o == self.speaker_iri || o == self.robot_iri {
                    continue;
                }
                phrases.push(format!(
                    "{phrase} {}",
                    speak::name(kb, &self.model, &self.lang, &o)?
                ));
            }
        }
        for (rel, words) in [
            ("isLeftOf", "on your left"),
            ("isRightOf", "on your right"),
            ("isInFrontOf", "in front of you"),
            ("isBehind", "behind you"),
        ] {
            if kb.exists(
                &self.model,
                &[&format!("{x} kb:{rel} {}", self.speaker_iri)],
            )? {
                phrases.push(words.to_owned());
            }
        }
        let subject = speak::capitalized(&g.said());
        if phrases.is_empty() {
            reply.say(format!("I don't know where {} is.", g.said()));
        } else {
            reply.say(format!("{subject} is {}.", phrases.join(" and ")));
        }
        Ok(())
    }

    fn what_is(&mut self, kb: &mut Kb, g: &Group, reply: &mut Reply) -> Result<(), DialogueError> {
        let noun = g.words.join(" ");
        let Some(c) = self.lexicon().class(kb, &noun)? else {
            reply.say(format!("I am sorry, I don't know what {noun} is."));
            return Ok(());
        };
        let rows = kb.find(
            &self.model,
            &["?s"],
            &[&format!("{c} rdfs:subClassOf ?s")],
            &[],
        )?;
        let mut best: Option<(usize, Term)> = None;
        for b in rows {
            let Some(s @ Term::NamedNode(n)) = b.get("s") else {
                continue;
            };
            if *s == c
                || !n.as_str().starts_with(fleetkb_core::vocab::kb::NS)
                    && !n.as_str().starts_with(&self.entity_base)
            {
                continue;
            }
            let depth = kb
                .find(
                    &self.model,
                    &["?t"],
                    &[&format!("{s} rdfs:subClassOf ?t")],
                    &[],
                )?
                .len();
            if best.as_ref().is_none_or(|(d, _)| depth > *d) {
                best = Some((depth, s.clone()));
            }
        }
        let l = speak::label(kb, &self.model, &self.lang, &c)?;
        match best {
            Some((_, s)) => {
                let sl = speak::label(kb, &self.model, &self.lang, &s)?;
                reply.say(format!(
                    "{} is a kind of {sl}.",
                    speak::capitalized(&article(&l))
                ));
            }
            None => reply.say(format!(
                "I know what {} is, but not what kind of thing.",
                article(&l)
            )),
        }
        Ok(())
    }

    fn yes_no(
        &mut self,
        kb: &mut Kb,
        p: &Parsed,
        subject: &Group,
        attribute: Option<Group>,
        phrase: Option<Phrase>,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        // "Is a mug a tableware?": a question about classes.
        if subject.det == Det::Indefinite
            && let Some(a) = attribute.as_ref().filter(|a| a.det == Det::Indefinite)
        {
            let lex = self.lexicon();
            let (noun, parent) = (subject.words.join(" "), a.words.join(" "));
            let (Some(c), Some(d)) = (lex.class(kb, &noun)?, lex.class(kb, &parent)?) else {
                let unknown = if lex.class(kb, &noun)?.is_none() {
                    noun
                } else {
                    parent
                };
                reply.say(format!("I am sorry, I don't know what {unknown} is."));
                return Ok(());
            };
            let yes = c == d || self.subclass(kb, &c, &d)?;
            reply.say(if yes { "Yes." } else { "No." });
            return Ok(());
        }
        let Ok(s) = self.one(kb, p, 0, subject, reply)? else {
            return Ok(());
        };
        let Some(facts) = self.complement_facts(kb, p, &s, attribute, phrase, reply)? else {
            return Ok(());
        };
        let patterns: Vec<String> = facts
            .iter()
            .map(|(s, p, o)| format!("{s} {p} {o}"))
            .collect();
        // The topic stays the subject ("Is the tape on the table? Where is it?").
        self.last = Some(s.clone());
        let refs: Vec<&str> = patterns.iter().map(String::as_str).collect();
        let yes = !refs.is_empty() && kb.exists(&self.model, &refs)?;
        reply.say(if yes { "Yes." } else { "No." });
        Ok(())
    }

    pub(crate) fn subclass(
        &mut self,
        kb: &mut Kb,
        c: &Term,
        of: &Term,
    ) -> Result<bool, DialogueError> {
        Ok(
            kb.exists(&self.model, &[&format!("{c} rdfs:subClassOf {of}")])?
                || kb.exists(&self.model, &[&format!("{c} owl:equivalentClass {of}")])?,
        )
    }

    fn is_a(&mut self, kb: &mut Kb, x: &Term, class: &Term) -> Result<bool, DialogueError> {
        Ok(x == class
            || kb.exists(&self.model, &[&format!("{x} a {class}")])?
            || self.subclass(kb, x, class)?)
    }
}

/// The group a discrimination question was about, with the answer merged
/// in: "the banana" + "the green one" → "the green banana"; "Bottle"
/// replaces the noun; "that box" makes it demonstrative.
pub(crate) fn merged(original: &Group, answer: &Group) -> Group {
    let mut g = original.clone();
    if answer.det == Det::Demonstrative || answer.pronoun == Some(parse::Pronoun::Focus) {
        g.det = Det::Demonstrative;
    }
    let words: Vec<String> = answer
        .words
        .iter()
        .filter(|w| !matches!(w.as_str(), "one" | "ones"))
        .cloned()
        .collect();
    if answer
        .words
        .last()
        .is_some_and(|w| w == "one" || w == "ones")
        || words.is_empty()
    {
        let mut all = words;
        all.extend(original.words.iter().cloned());
        g.words = all;
    } else {
        // The answer names the thing ("Bottle", "the toolbox", "red"):
        // it goes before the original words, which it refines.
        let mut all = words;
        for w in &original.words {
            if !all.contains(w) {
                all.push(w.clone());
            }
        }
        g.words = all;
    }
    g
}

/// The group at `index` of a clause (0 subject, 1 object, 2 phrase).
fn group_at(p: &mut Parsed, index: usize) -> Option<&mut Group> {
    match (&mut p.clause, index) {
        (Clause::Statement { subject, .. }, 0) => Some(subject),
        (
            Clause::Statement {
                object: Some(g), ..
            },
            1,
        ) => Some(g),
        (
            Clause::Statement {
                phrase: Some(ph), ..
            },
            2,
        ) => Some(&mut ph.group),
        (Clause::YesNo { subject, .. }, 0) => Some(subject),
        (
            Clause::YesNo {
                phrase: Some(ph), ..
            },
            2,
        ) => Some(&mut ph.group),
        (Clause::Where { group }, 0) | (Clause::WhatRelation { group, .. }, 0) => Some(group),
        _ => None,
    }
}

/// Whether a property is a feature (its values read as adjectives).
fn is_feature(kb: &mut Kb, model: &ModelId, p: &Term) -> Result<bool, DialogueError> {
    Ok(*p == kb_term("hasFeature")
        || kb.exists(model, &[&format!("{p} rdfs:subPropertyOf kb:hasFeature")])?)
}

/// A relation as a phrase after "is": its English label without "is"
/// ("is on" → "on", "is next to" → "next to").
pub(crate) fn relation_phrase(
    kb: &mut Kb,
    model: &ModelId,
    p: &Term,
) -> Result<String, DialogueError> {
    let l = speak::label(kb, model, "en", p)?;
    Ok(l.strip_prefix("is ").unwrap_or(&l).to_owned())
}

/// The value to name among equivalents: a `kb:` term before an `oro:` twin.
fn preferred(vs: &[Term]) -> Option<&Term> {
    vs.iter()
        .find(|v| v.to_string().contains(fleetkb_core::vocab::kb::NS))
        .or_else(|| vs.first())
}

pub(crate) fn or_list(options: &[String]) -> String {
    match options {
        [] => String::new(),
        [a] => a.clone(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// "a mug", "an apple".
pub(crate) fn article(noun: &str) -> String {
    let an = noun
        .chars()
        .next()
        .is_some_and(|c| "aeiouAEIOU".contains(c));
    format!("{} {noun}", if an { "an" } else { "a" })
}

fn triple(s: &Term, p: &Term, o: &Term) -> Option<Triple> {
    let s = match s {
        Term::NamedNode(n) => NamedOrBlankNode::NamedNode(n.clone()),
        _ => return None,
    };
    let Term::NamedNode(p) = p else { return None };
    Some(Triple::new(s, p.clone(), o.clone()))
}
