//! The Spy game (seed 001, section 5.2, figure 13): the person thinks of
//! an object and gives hints ("It is a tableware."); the robot keeps the
//! objects of the speaker's model that fit every hint and that the
//! speaker sees, asks for the type while their classes differ ("Which
//! type of object is it: bottle or cup?"), then for the value of the best
//! discriminant ("What colour is the object: red or yellow?"), and names
//! the object when one is left, or gives up when none is.

use super::interpret::{or_list, relation_phrase};
use super::parse::{Clause, Det, Parsed, Pronoun};
use super::speak;
use super::{DialogueError, Mode, Reply, Session};
use crate::kb::Kb;
use fleetkb_core::vocab::rdf;
use oxigraph::model::Term;

impl Session {
    /// Reads a clause as a hint while the game runs; false when it is
    /// not one (it is then heard as usual).
    pub(crate) fn spy_hint(
        &mut self,
        kb: &mut Kb,
        p: &Parsed,
        reply: &mut Reply,
    ) -> Result<bool, DialogueError> {
        let words: Vec<String> = match &p.clause {
            Clause::Statement {
                subject,
                attribute: Some(a),
                phrase: None,
                verb: None,
                ..
            } if matches!(subject.pronoun, Some(Pronoun::Anaphora | Pronoun::Focus)) => {
                a.words.clone()
            }
            Clause::Fragment(g) if g.det != Det::Other => g.words.clone(),
            Clause::Order { actor: None, words } if words.len() <= 2 => words.clone(),
            Clause::Finished => {
                self.mode = Mode::Listening;
                reply.say("Ok, let us stop playing.");
                return Ok(true);
            }
            _ => return Ok(false),
        };
        let lex = self.lexicon();
        let noun = words.join(" ");
        let hint = if let Some(c) = lex.class(kb, &noun)? {
            format!("?x a {c}")
        } else if let Some((prop, v)) = lex.adjective(kb, &noun)? {
            format!("?x {prop} {v}")
        } else {
            reply.say(format!("I am sorry, I don't know what {noun} is."));
            return Ok(true);
        };
        let Mode::Spy { hints } = &mut self.mode else {
            return Ok(false);
        };
        hints.push(hint);
        let hints = hints.clone();
        self.spy_round(kb, &hints, reply)?;
        Ok(true)
    }

    fn spy_round(
        &mut self,
        kb: &mut Kb,
        hints: &[String],
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let refs: Vec<&str> = hints.iter().map(String::as_str).collect();
        let mut cands: Vec<Term> = kb
            .find(&self.model, &["?x"], &refs, &[])?
            .into_iter()
            .filter_map(|b| b.get("x").cloned())
            .collect();
        cands.sort_by_cached_key(ToString::to_string);
        cands.dedup();
        // Only what the speaker can see counts (seed 001: visible for both).
        let seen: Vec<Term> = kb
            .find(&self.model, &["?x"], &["?x kb:isVisible true"], &[])?
            .into_iter()
            .filter_map(|b| b.get("x").cloned())
            .collect();
        cands.retain(|c| seen.contains(c));
        match cands.as_slice() {
            [] => {
                self.mode = Mode::Listening;
                reply.say("I give up: I see no such object.");
            }
            [one] => {
                let name = speak::name(kb, &self.model, &self.lang, one)?;
                let name = if name.starts_with("the ") {
                    name
                } else {
                    format!("the {name}")
                };
                self.mode = Mode::Listening;
                self.mention(one);
                reply.say(format!("The object is {name}!"));
            }
            many => {
                // Categories first, as the seed's robot does: the type,
                // when the objects' most specific classes differ.
                let mut types = Vec::new();
                for c in many {
                    if let Some(t) = speak::most_specific_class(kb, &self.model, c)? {
                        let l = speak::label(kb, &self.model, &self.lang, &t)?;
                        if !types.contains(&l) {
                            types.push(l);
                        }
                    }
                }
                if types.len() > 1 {
                    reply.say(format!("Which type of object is it: {}?", or_list(&types)));
                    reply.asks = true;
                    return Ok(());
                }
                let strs: Vec<String> = many.iter().map(ToString::to_string).collect();
                let refs: Vec<&str> = strs.iter().map(String::as_str).collect();
                let Some(d) = kb.best_discriminant(&self.model, &refs)? else {
                    self.mode = Mode::Listening;
                    reply.say("I give up: I cannot tell these objects apart.");
                    return Ok(());
                };
                let mut options = Vec::new();
                for (_, vs) in &d.values {
                    let v = vs
                        .iter()
                        .find(|v| v.to_string().contains(fleetkb_core::vocab::kb::NS))
                        .or_else(|| vs.first());
                    if let Some(v) = v {
                        let l = speak::label(kb, &self.model, &self.lang, v)?;
                        if !options.contains(&l) {
                            options.push(l);
                        }
                    }
                }
                let list = or_list(&options);
                if d.property
                    == Term::NamedNode(oxigraph::model::NamedNode::new_unchecked(rdf::TYPE))
                {
                    reply.say(format!("Which type of object is it: {list}?"));
                } else {
                    let range = kb.find(
                        &self.model,
                        &["?c"],
                        &[&format!("{} rdfs:range ?c", d.property)],
                        &[],
                    )?;
                    let what = match range
                        .into_iter()
                        .filter_map(|b| b.get("c").cloned())
                        .find(|c| c.to_string().contains(fleetkb_core::vocab::kb::NS))
                    {
                        Some(c) => speak::label(kb, &self.model, &self.lang, &c)?,
                        None => relation_phrase(kb, &self.model, &d.property)?,
                    };
                    reply.say(format!("What {what} is the object: {list}?"));
                }
                reply.asks = true;
            }
        }
        Ok(())
    }
}
