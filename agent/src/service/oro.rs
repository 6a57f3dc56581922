//! ORO's short names: the statements KB-API clients send (`johnny rdf:type
//! Human`, `myself sees cup1`) rewritten into the knowledge base's
//! statement syntax (`agent/src/kb/statements.rs`), and terms written back
//! the short way in answers.
//!
//! The one thing to know: a bare word is resolved by position and by what
//! the knowledge base already holds. A predicate is always a `kb:` term;
//! a class position (the object of `rdf:type`, either side of
//! `rdfs:subClassOf`, `owl:equivalentClass`, `owl:disjointWith`) is a
//! `kb:` term; anywhere else the word is the `kb:` term when the knowledge
//! base mentions it, else an entity already known under one of the entity
//! bases (the KB's, then those of the world snapshots seen), else a new
//! entity under the KB's entity base. `myself` is the robot itself.
//! Writing back inverts this, so an answer's names can be sent again.

use fleetkb_core::vocab::{PREDECLARED_PREFIXES, kb, owl, rdf, rdfs};
use oxigraph::model::Term;
use serde_json::Value;

/// The name ORO clients use for the robot itself, and for its model.
pub const MYSELF: &str = "myself";

/// The ORO common-sense ontology's namespace, which the bundled ontology
/// aligns with (`owl:equivalentClass`); written `oro:` both ways.
pub const ORO_NS: &str = "http://kb.openrobots.org#";

/// What short names resolve against.
#[derive(Debug, Clone)]
pub struct Names {
    /// The KB's entity base (new entities go here).
    pub entity_base: String,
    /// Entity bases of world snapshots assessed by the service.
    pub world_bases: Vec<String>,
    /// The robot's member id (`myself`).
    pub robot: String,
}

const CLASS_PREDICATES: [&str; 3] = [
    rdfs::SUB_CLASS_OF,
    owl::EQUIVALENT_CLASS,
    "http://www.w3.org/2002/07/owl#disjointWith",
];

impl Names {
    /// The bases an entity may live under, the KB's first.
    fn bases(&self) -> impl Iterator<Item = &str> {
        std::iter::once(self.entity_base.as_str()).chain(
            self.world_bases
                .iter()
                .map(String::as_str)
                .filter(|b| *b != self.entity_base),
        )
    }

    /// A statement in ORO short names as a statement of the KB's syntax.
    /// `known` says whether the knowledge base mentions an IRI. `*` is a
    /// fresh variable, as in KnowledgeCore. `Err`: not three terms.
    pub fn statement(&self, text: &str, known: &dyn Fn(&str) -> bool) -> Result<String, String> {
        let toks = tokens(text);
        if toks.len() != 3 {
            return Err(format!(
                "statement {text:?}: a statement is three terms (subject predicate object), this one has {}",
                toks.len()
            ));
        }
        let predicate = match toks[1]
            .strip_prefix("oro:")
            .map_or_else(|| bare(toks[1]), |_| None)
        {
            Some(w) => Some(format!("{}{w}", kb::NS)),
            None => expand(toks[1]),
        };
        let class_object = predicate.as_deref() == Some(rdf::TYPE)
            || predicate
                .as_deref()
                .is_some_and(|p| CLASS_PREDICATES.contains(&p));
        let class_subject = predicate
            .as_deref()
            .is_some_and(|p| CLASS_PREDICATES.contains(&p));
        let mut out = Vec::with_capacity(3);
        for (i, tok) in toks.iter().enumerate() {
            if *tok == "*" {
                out.push(format!("?__star{i}"));
                continue;
            }
            if let Some(local) = tok.strip_prefix("oro:") {
                out.push(format!("<{ORO_NS}{local}>"));
                continue;
            }
            let Some(word) = bare(tok) else {
                out.push((*tok).to_owned());
                continue;
            };
            let iri = match i {
                1 => format!("{}{word}", kb::NS),
                0 if class_subject => format!("{}{word}", kb::NS),
                2 if class_object => format!("{}{word}", kb::NS),
                _ => self.entity(word, known),
            };
            out.push(format!("<{iri}>"));
        }
        Ok(out.join(" "))
    }

    /// The IRI of a bare word in a subject or object position.
    fn entity(&self, word: &str, known: &dyn Fn(&str) -> bool) -> String {
        if word == MYSELF {
            return self.myself(known);
        }
        let vocab = format!("{}{word}", kb::NS);
        if known(&vocab) {
            return vocab;
        }
        self.bases()
            .map(|b| format!("{b}{word}"))
            .find(|iri| known(iri))
            .unwrap_or_else(|| format!("{}{word}", self.entity_base))
    }

    /// The robot's own IRI: under the base where it is already known.
    fn myself(&self, known: &dyn Fn(&str) -> bool) -> String {
        self.bases()
            .map(|b| format!("{b}{}", self.robot))
            .find(|iri| known(iri))
            .unwrap_or_else(|| format!("{}{}", self.entity_base, self.robot))
    }

    /// A term the way KB-API answers write it: `myself`, the local name of
    /// `kb:` terms and entities, `prefix:name` for the other predeclared
    /// prefixes, `<iri>` otherwise; literals as KnowledgeCore returns them
    /// (numbers and booleans as JSON, strings quoted).
    pub fn short(&self, term: &Term) -> Value {
        match term {
            Term::NamedNode(n) => Value::String(self.short_iri(n.as_str())),
            Term::BlankNode(b) => Value::String(format!("_:{}", b.as_str())),
            Term::Literal(l) => {
                let dt = l.datatype().as_str();
                let v = l.value();
                if dt.ends_with("#boolean") {
                    return Value::Bool(v == "true" || v == "1");
                }
                if dt.ends_with("#integer") || dt.ends_with("#int") || dt.ends_with("#long") {
                    if let Ok(n) = v.parse::<i64>() {
                        return Value::from(n);
                    }
                } else if (dt.ends_with("#decimal")
                    || dt.ends_with("#double")
                    || dt.ends_with("#float"))
                    && let Ok(x) = v.parse::<f64>()
                    && let Some(n) = serde_json::Number::from_f64(x)
                {
                    return Value::Number(n);
                }
                Value::String(format!("\"{v}\""))
            }
            #[allow(unreachable_patterns)]
            other => Value::String(other.to_string()),
        }
    }

    /// An IRI written the short way.
    pub fn short_iri(&self, iri: &str) -> String {
        for base in self.bases() {
            if let Some(local) = iri.strip_prefix(base) {
                if local == self.robot {
                    return MYSELF.to_owned();
                }
                if is_word(local) {
                    return local.to_owned();
                }
            }
        }
        if let Some(local) = iri.strip_prefix(kb::NS)
            && is_word(local)
        {
            return local.to_owned();
        }
        if let Some(local) = iri.strip_prefix(ORO_NS)
            && is_word(local)
        {
            return format!("oro:{local}");
        }
        for (prefix, ns) in PREDECLARED_PREFIXES {
            if let Some(local) = iri.strip_prefix(ns)
                && is_word(local)
            {
                return format!("{prefix}:{local}");
            }
        }
        format!("<{iri}>")
    }

    /// A term (as a client writes one, alone) in the KB's syntax.
    pub fn term(&self, text: &str, known: &dyn Fn(&str) -> bool) -> String {
        match bare(text.trim()) {
            Some(w) => format!("<{}>", self.entity(w, known)),
            None => text.trim().to_owned(),
        }
    }
}

/// The whitespace-separated terms of a statement; quoted literals (with
/// their `@lang` or `^^type`) and `<iri>`s stay whole.
fn tokens(text: &str) -> Vec<&str> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        match bytes[i] {
            q @ (b'"' | b'\'') => {
                i += 1;
                while i < bytes.len() && bytes[i] != q {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
            }
            b'<' => {
                while i < bytes.len() && bytes[i] != b'>' {
                    i += 1;
                }
                i += 1;
            }
            _ => {}
        }
        while i < bytes.len() && !bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        let end = i.min(bytes.len());
        let tok = &text[start..end];
        if tok != "." {
            out.push(tok);
        }
    }
    out
}

/// The word of a bare ORO name (`Human`, `:Human`), `None` for anything
/// the statement syntax reads itself.
fn bare(tok: &str) -> Option<&str> {
    let word = tok.strip_prefix(':').unwrap_or(tok);
    let first = word.chars().next()?;
    if !(first.is_alphabetic() || first == '_') || word.starts_with("_:") {
        return None;
    }
    if matches!(word, "a" | "true" | "false") || word.contains(':') {
        return None;
    }
    is_word(word).then_some(word)
}

/// A name that can stand bare: letters, digits, `_`, `-`, `.` (not last).
fn is_word(s: &str) -> bool {
    !s.is_empty()
        && !s.ends_with('.')
        && s.chars()
            .all(|c| c.is_alphanumeric() || c == '_' || c == '-' || c == '.')
}

/// A prefixed name or `<iri>` as an absolute IRI, when it is one.
fn expand(tok: &str) -> Option<String> {
    if tok == "a" {
        return Some(rdf::TYPE.to_owned());
    }
    if let Some(iri) = tok.strip_prefix('<').and_then(|t| t.strip_suffix('>')) {
        return Some(iri.to_owned());
    }
    let (prefix, local) = tok.split_once(':')?;
    PREDECLARED_PREFIXES
        .iter()
        .find(|(p, _)| *p == prefix)
        .map(|(_, ns)| format!("{ns}{local}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Names {
        Names {
            entity_base: "http://ex.org/kb/".into(),
            world_bases: vec!["http://ex.org/scene/".into()],
            robot: "pr2".into(),
        }
    }

    fn check(input: &str, known: &[&str], expected: &str) {
        let known = |iri: &str| known.contains(&iri);
        let got = names().statement(input, &known);
        assert_eq!(got.as_deref(), Ok(expected), "{input}");
    }

    #[test]
    fn bare_words_resolve_by_position_and_by_what_is_known() {
        let kbns = kb::NS;
        check(
            "johnny rdf:type Human",
            &[],
            &format!("<http://ex.org/kb/johnny> rdf:type <{kbns}Human>"),
        );
        check(
            "cup1 isOn table",
            &["http://ex.org/scene/cup1", &format!("{kbns}isOn")],
            &format!("<http://ex.org/scene/cup1> <{kbns}isOn> <http://ex.org/kb/table>"),
        );
        check(
            "myself sees ?x",
            &["http://ex.org/scene/pr2"],
            &format!("<http://ex.org/scene/pr2> <{kbns}sees> ?x"),
        );
        check(
            "Mug rdfs:subClassOf :Tableware",
            &[],
            &format!("<{kbns}Mug> rdfs:subClassOf <{kbns}Tableware>"),
        );
        check("?x kb:isOn <table> .", &[], "?x kb:isOn <table>");
        check(
            "cup1 rdfs:label \"my cup\"@en",
            &[],
            "<http://ex.org/kb/cup1> rdfs:label \"my cup\"@en",
        );
        check(
            "* isVisible true",
            &[],
            &format!("?__star0 <{kbns}isVisible> true"),
        );
        check(
            "x oro:sees oro:Human",
            &[],
            &format!("<http://ex.org/kb/x> <{ORO_NS}sees> <{ORO_NS}Human>"),
        );
        let err = names()
            .statement("cup1 rdf:type", &|_| false)
            .expect_err("two terms");
        assert!(err.contains("has 2"), "{err}");
    }

    #[test]
    fn short_names_read_back_as_the_same_terms() {
        let n = names();
        assert_eq!(n.short_iri(&format!("{}Human", kb::NS)), "Human");
        assert_eq!(n.short_iri("http://ex.org/scene/cup1"), "cup1");
        assert_eq!(n.short_iri("http://ex.org/scene/pr2"), "myself");
        assert_eq!(n.short_iri(rdf::TYPE), "rdf:type");
        assert_eq!(
            n.short_iri("http://other.org/a/b"),
            "<http://other.org/a/b>"
        );
        let lit = |s: &str, dt: &str| {
            Term::Literal(oxigraph::model::Literal::new_typed_literal(
                s,
                oxigraph::model::NamedNode::new_unchecked(dt),
            ))
        };
        assert_eq!(
            n.short(&lit("40", "http://www.w3.org/2001/XMLSchema#integer")),
            Value::from(40)
        );
        assert_eq!(
            n.short(&lit("true", "http://www.w3.org/2001/XMLSchema#boolean")),
            Value::Bool(true)
        );
        assert_eq!(
            n.short(&Term::Literal(
                oxigraph::model::Literal::new_simple_literal("cup")
            )),
            Value::String("\"cup\"".into())
        );
    }
}
