//! Resolution of nominal groups, seed 001 Algorithm 4.1, in the speaker's
//! model (perspective taking): pronouns to the speaker, the robot or the
//! last referent; the group's words to a description (a class and
//! property values); candidates from the speaker's model; then the
//! filters of section 4.3 in order (the speaker's focus for "this/that",
//! "the other" excludes the last referent, what the speaker sees, what the
//! speaker focuses on, what was last spoken of). Several left: the caller
//! asks the discrimination question from [`Kb::best_discriminant`].

use super::lexicon::Lexicon;
use super::parse::{Det, Group, Pronoun};
use super::{DialogueError, Session};
use crate::kb::Kb;
use oxigraph::model::Term;

/// What a nominal group resolved to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Resolved {
    /// One individual.
    One(Term),
    /// A class with no instance in the speaker's model ("a glass",
    /// "benchmark" in an order).
    Class(Term),
    /// A word the knowledge base has no meaning for.
    Unknown(String),
    /// The description matches nothing the speaker knows of.
    Nothing,
    /// Several candidates remain.
    Many(Vec<Term>),
}

/// The description of a group: its class and (property, value) pairs.
#[derive(Debug, Clone, Default)]
pub struct Description {
    pub class: Option<Term>,
    pub values: Vec<(Term, Term)>,
    pub individual: Option<Term>,
}

/// Splits a group's words into adjectives and a noun against the lexicon
/// (the longest known tail is the noun: "video tape", "cardboard box").
pub fn describe(
    kb: &mut Kb,
    lex: &Lexicon,
    words: &[String],
    context_class: Option<&Term>,
) -> Result<Result<Description, String>, DialogueError> {
    let mut d = Description::default();
    let mut noun_at = words.len();
    for i in 0..words.len() {
        let tail = words[i..].join(" ");
        if tail == "one" || tail == "ones" || tail == "object" || tail == "thing" {
            d.class = context_class.cloned();
            noun_at = i;
            break;
        }
        if let Some(c) = lex.class(kb, &tail)? {
            d.class = Some(c);
            noun_at = i;
            break;
        }
        if let Some(x) = lex.individual(kb, &tail)?
            && (i > 0
                || lex
                    .adjective(kb, &tail)?
                    .is_none_or(|(p, _)| p == super::lexicon::kb_term("hasFeature")))
        {
            d.individual = Some(x);
            noun_at = i;
            break;
        }
    }
    for w in &words[..noun_at] {
        match lex.adjective(kb, w)? {
            Some(pv) => d.values.push(pv),
            None => return Ok(Err(w.clone())),
        }
    }
    if noun_at == words.len() && !words.is_empty() && d.values.len() < words.len() {
        return Ok(Err(words[words.len() - 1].clone()));
    }
    if noun_at == words.len() && d.values.is_empty() {
        // Only adjectives that are individuals themselves: "the yellow".
        return Ok(Err(words.last().cloned().unwrap_or_default()));
    }
    Ok(Ok(d))
}

impl Session {
    /// Resolves one group (Algorithm 4.1, steps 1 and 2 and the filters
    /// of section 4.3).
    pub(crate) fn resolve(
        &mut self,
        kb: &mut Kb,
        g: &Group,
        context_class: Option<&Term>,
    ) -> Result<Resolved, DialogueError> {
        let lex = self.lexicon();
        match g.pronoun {
            Some(Pronoun::Speaker) => return Ok(Resolved::One(self.speaker_iri.clone())),
            Some(Pronoun::Robot) => return Ok(Resolved::One(self.robot_iri.clone())),
            Some(Pronoun::Anaphora) => {
                return Ok(self
                    .last
                    .clone()
                    .map_or(Resolved::Unknown("it".into()), Resolved::One));
            }
            Some(Pronoun::Focus) => {
                let focus = self.focus(kb)?;
                if let Some(f) = focus.into_iter().next() {
                    return Ok(Resolved::One(f));
                }
                return Ok(self
                    .last
                    .clone()
                    .map_or(Resolved::Unknown("that".into()), Resolved::One));
            }
            None => {}
        }
        if let Some(n) = &g.name {
            return Ok(match lex.individual(kb, n)? {
                Some(x) => Resolved::One(x),
                None => Resolved::Unknown(n.clone()),
            });
        }
        let d = match describe(kb, &lex, &g.words, context_class)? {
            Ok(d) => d,
            Err(word) => return Ok(Resolved::Unknown(word)),
        };
        if let Some(x) = d.individual {
            return Ok(Resolved::One(x));
        }
        let mut patterns = Vec::new();
        if let Some(c) = &d.class {
            patterns.push(format!("?x a {c}"));
        }
        for (p, v) in &d.values {
            patterns.push(format!("?x {p} {v}"));
        }
        if patterns.is_empty() {
            return Ok(Resolved::Nothing);
        }
        let refs: Vec<&str> = patterns.iter().map(String::as_str).collect();
        let mut cands: Vec<Term> = kb
            .find(&self.model, &["?x"], &refs, &[])?
            .into_iter()
            .filter_map(|b| b.get("x").cloned())
            .filter(|t| matches!(t, Term::NamedNode(_)))
            .collect();
        cands.sort_by_cached_key(ToString::to_string);
        cands.dedup();
        if g.det == Det::Other {
            let recent: Vec<&Term> = self.history.iter().rev().collect();
            if let Some(r) = recent.into_iter().find(|r| cands.contains(r)) {
                let r = r.clone();
                cands.retain(|c| *c != r);
            }
        }
        if g.det == Det::Demonstrative {
            let focus = self.focus(kb)?;
            let focused: Vec<Term> = focus.into_iter().filter(|f| cands.contains(f)).collect();
            if let Some(f) = focused.into_iter().next() {
                return Ok(Resolved::One(f));
            }
        }
        if cands.is_empty() {
            return Ok(match d.class {
                Some(c) if d.values.is_empty() => Resolved::Class(c),
                _ => Resolved::Nothing,
            });
        }
        if cands.len() > 1 {
            let visible = self.visible(kb, &cands)?;
            if !visible.is_empty() && visible.len() < cands.len() {
                cands = visible;
            }
        }
        if cands.len() > 1 {
            let focus = self.focus(kb)?;
            let focused: Vec<Term> = cands
                .iter()
                .filter(|c| focus.contains(c))
                .cloned()
                .collect();
            if focused.len() == 1 {
                cands = focused;
            }
        }
        if cands.len() > 1
            && g.det != Det::Other
            && let Some(r) = self.history.iter().rev().find(|r| cands.contains(r))
        {
            return Ok(Resolved::One(r.clone()));
        }
        if cands.len() > 1 && g.det == Det::Indefinite {
            cands.truncate(1);
        }
        Ok(if cands.len() == 1 {
            Resolved::One(cands.remove(0))
        } else {
            Resolved::Many(cands)
        })
    }

    /// What the speaker focuses on, points at, then looks at, in that order.
    pub(crate) fn focus(&mut self, kb: &mut Kb) -> Result<Vec<Term>, DialogueError> {
        let mut out: Vec<Term> = Vec::new();
        for p in ["focusesOn", "pointsAt", "looksAt"] {
            let rows = kb.find(
                &self.model,
                &["?o"],
                &[&format!("{} kb:{p} ?o", self.speaker_iri)],
                &[],
            )?;
            let mut found: Vec<Term> = rows
                .into_iter()
                .filter_map(|b| b.get("o").cloned())
                .collect();
            found.sort_by_cached_key(ToString::to_string);
            for f in found {
                if !out.contains(&f) {
                    out.push(f);
                }
            }
        }
        Ok(out)
    }

    /// The candidates the speaker's model says the speaker sees.
    fn visible(&mut self, kb: &mut Kb, cands: &[Term]) -> Result<Vec<Term>, DialogueError> {
        let rows = kb.find(&self.model, &["?x"], &["?x kb:isVisible true"], &[])?;
        let seen: Vec<Term> = rows
            .into_iter()
            .filter_map(|b| b.get("x").cloned())
            .collect();
        Ok(cands.iter().filter(|c| seen.contains(c)).cloned().collect())
    }
}
