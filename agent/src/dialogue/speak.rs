//! Verbalization: terms back into words for the robot's answers, with
//! labels in the speaker's language where the ontology has them ("the
//! video tape", "Jido-E", "the cardboard box"), relations as phrases ("on
//! the table", "next to the toolbox", "on your left"), verbs as gerunds
//! ("Grasping...").

use super::DialogueError;
use crate::kb::{Kb, ModelId};
use oxigraph::model::Term;

/// The best label of a resource in `lang`, else English, else any, else
/// its IRI's local name (lower-cased words for a CamelCase class).
pub fn label(kb: &mut Kb, model: &ModelId, lang: &str, t: &Term) -> Result<String, DialogueError> {
    let found = kb.find(model, &["?l"], &[&format!("{t} rdfs:label ?l")], &[])?;
    let mut best: Option<(u8, String)> = None;
    for b in found {
        let Some(Term::Literal(l)) = b.get("l") else {
            continue;
        };
        let rank = match l.language() {
            Some(x) if x.eq_ignore_ascii_case(lang) => 0,
            Some("en") => 1,
            None => 2,
            Some(_) => 3,
        };
        if best
            .as_ref()
            .is_none_or(|(r, v)| (rank, l.value()) < (*r, v.as_str()))
        {
            best = Some((rank, l.value().to_owned()));
        }
    }
    Ok(best.map_or_else(|| local_words(t), |(_, v)| v))
}

/// The local name of an IRI as words: `VideoTape` → "video tape".
pub fn local_words(t: &Term) -> String {
    let s = match t {
        Term::NamedNode(n) => n.as_str(),
        Term::Literal(l) => return l.value().to_owned(),
        _ => return t.to_string(),
    };
    let local = s.rsplit(['#', '/']).next().unwrap_or(s);
    let mut out = String::new();
    for (i, c) in local.chars().enumerate() {
        if c.is_uppercase() && i > 0 {
            out.push(' ');
        }
        out.extend(c.to_lowercase());
    }
    out
}

/// An individual as the speaker would name it: its own label ("Jido-E"),
/// else "the" and its most specific class's label ("the video tape").
pub fn name(kb: &mut Kb, model: &ModelId, lang: &str, t: &Term) -> Result<String, DialogueError> {
    let own = kb.find(model, &["?l"], &[&format!("{t} rdfs:label ?l")], &[])?;
    if !own.is_empty() {
        return label(kb, model, lang, t);
    }
    match most_specific_class(kb, model, t)? {
        Some(c) => Ok(format!("the {}", label(kb, model, lang, &c)?)),
        None => Ok(local_words(t)),
    }
}

/// The class of `t` with the most superclasses (ties: by IRI).
pub fn most_specific_class(
    kb: &mut Kb,
    model: &ModelId,
    t: &Term,
) -> Result<Option<Term>, DialogueError> {
    let rows = kb.find(
        model,
        &["?c", "?s"],
        &[&format!("{t} a ?c"), "?c rdfs:subClassOf ?s"],
        &[],
    )?;
    let mut counts: std::collections::BTreeMap<String, (usize, Term)> = Default::default();
    for b in rows {
        if let Some(c @ Term::NamedNode(_)) = b.get("c") {
            let e = counts.entry(c.to_string()).or_insert((0, c.clone()));
            e.0 += 1;
        }
    }
    let best = counts
        .into_iter()
        .filter(|(k, _)| k.contains(fleetkb_core::vocab::kb::NS) || !k.contains("openrobots"))
        .max_by(|a, b| a.1.0.cmp(&b.1.0).then(b.0.cmp(&a.0)));
    Ok(best.map(|(_, (_, c))| c))
}

/// Words joined as English lists: "a", "a and b", "a, b and c".
pub fn list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [a] => a.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

/// The first letter upper-cased.
pub fn capitalized(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}

/// The -ing form of a verb: grasp → grasping, release → releasing,
/// put → putting.
pub fn gerund(verb: &str) -> String {
    let v = verb.split(' ').next().unwrap_or(verb);
    let b = v.as_bytes();
    if let Some(stem) = v.strip_suffix("ie") {
        return format!("{stem}ying");
    }
    if let Some(stem) = v.strip_suffix('e')
        && !v.ends_with("ee")
        && v.len() > 2
    {
        return format!("{stem}ing");
    }
    let vowel = |c: u8| b"aeiou".contains(&c);
    if b.len() == 3 && !vowel(b[0]) && vowel(b[1]) && !vowel(b[2]) && !b"wxy".contains(&b[2]) {
        return format!("{v}{}ing", char::from(b[2]));
    }
    format!("{v}ing")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gerunds_and_lists_read_as_english() {
        assert_eq!(gerund("grasp"), "grasping");
        assert_eq!(gerund("release"), "releasing");
        assert_eq!(gerund("put"), "putting");
        assert_eq!(list(&["a".into(), "b".into(), "c".into()]), "a, b and c");
        assert_eq!(
            local_words(&Term::NamedNode(oxigraph::model::NamedNode::new_unchecked(
                "https://w3id.org/fleetkb#VideoTape"
            ))),
            "video tape"
        );
    }
}
