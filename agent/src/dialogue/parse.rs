//! The parser of the controlled English (seed 001, section 4): an utterance
//! into clauses, each clause into one form (statement, order, question,
//! teaching form, answer fragment), each nominal group into its parts.
//!
//! The one thing to know: the parser knows only function words (articles,
//! pronouns, prepositions, the copula, wh-words); every content word stays
//! a string, and what it means (a class, a colour, an action) is decided
//! later against the knowledge base. So a word the ontology gains tomorrow
//! is understood without changing this file. The grammar is documented in
//! docs/reference/dialogue.md.

/// How a nominal group is determined.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Det {
    /// "the banana", or no article ("toy", "release toy on left").
    Definite,
    /// "a banana", "an apple", "some tape".
    Indefinite,
    /// "this banana", "that box": the speaker's focus.
    Demonstrative,
    /// "the other video tape": not the last referent.
    Other,
}

/// A pronoun standing for a whole nominal group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pronoun {
    /// I, me, my, myself: the speaker.
    Speaker,
    /// you, yourself: the robot.
    Robot,
    /// it, them: the last referent.
    Anaphora,
    /// this, that (alone): the speaker's focus, else the last referent.
    Focus,
}

/// A nominal group as said: "the other video tape", "me", "the green one".
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Group {
    pub det: Det,
    pub pronoun: Option<Pronoun>,
    /// The content words, adjectives then noun, not yet told apart
    /// ("yellow banana", "video tape", "green one").
    pub words: Vec<String>,
    /// A quoted name ("Rosie's mug").
    pub name: Option<String>,
    /// "my banana": the speaker's own.
    pub possessive: bool,
}

impl Group {
    fn pronoun(p: Pronoun) -> Self {
        Group {
            det: Det::Definite,
            pronoun: Some(p),
            words: Vec::new(),
            name: None,
            possessive: false,
        }
    }

    /// The group as it was said, for answers ("the other video tape").
    pub fn said(&self) -> String {
        if let Some(p) = self.pronoun {
            return match p {
                Pronoun::Speaker => "you",
                Pronoun::Robot => "I",
                Pronoun::Anaphora | Pronoun::Focus => "it",
            }
            .to_owned();
        }
        if let Some(n) = &self.name {
            return format!("\"{n}\"");
        }
        let det = match self.det {
            Det::Definite => "the ",
            Det::Indefinite => "a ",
            Det::Demonstrative => "that ",
            Det::Other => "the other ",
        };
        format!("{det}{}", self.words.join(" "))
    }
}

/// A prepositional phrase: "on the left", "to me", "next to the toolbox".
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Phrase {
    pub prep: String,
    pub group: Group,
}

/// The form of one clause.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Clause {
    /// "The yellow banana is big", "The tape is in the box",
    /// "I like it": subject, verb words (`is`, `like`), complement.
    Statement {
        subject: Group,
        /// `None`: the copula; else the verb as said ("like", "likes").
        verb: Option<String>,
        /// Adjective or noun after the copula ("big", "a mug").
        attribute: Option<Group>,
        /// Prepositional complement ("in the box").
        phrase: Option<Phrase>,
        /// Direct object of a verb ("it" in "I like it").
        object: Option<Group>,
        /// "is not".
        negated: bool,
    },
    /// "Give me the banana", "Put the toy on the left", "Robert grasps the
    /// box" (a step of a plan being told: `actor` set).
    Order {
        actor: Option<Group>,
        /// The words, verb first, complements unsplit: the verb's extent
        /// ("pick up") is known only to the action library.
        words: Vec<String>,
    },
    /// "What is on the table?", "What's in the box?"
    WhatRelation { prep: String, group: Group },
    /// "Where is the tape?"
    Where { group: Group },
    /// "What is a mug?"
    WhatIs { group: Group },
    /// "Is the bottle on the table?", "Is it green?"
    YesNo {
        subject: Group,
        attribute: Option<Group>,
        phrase: Option<Phrase>,
    },
    /// "Prepare a glass is like serve water", "Benchmark is like Cranfield
    /// assembly" (seed 000, Algorithms 4 and 5).
    Like {
        new: Vec<String>,
        known: Vec<String>,
    },
    /// "A mug is a kind of tableware".
    KindOf { new: Group, known: Group },
    /// "This is a mug", "This is \"Rosie's mug\"".
    Naming { subject: Group, what: Group },
    /// "I will teach you ...".
    TeachIntro,
    /// "Learn a shared plan [to uncover the toy]".
    PlanIntro { name: Vec<String> },
    /// "It is finished", "That is all".
    Finished,
    /// "Let's play I spy" (seed 001, section 5.2).
    SpyGame,
    /// "Let's swap roles" (seed 002: role reversal).
    SwapRoles,
    /// "Yes" / "No".
    Reply(bool),
    /// A bare nominal group: the answer to a question ("The green one",
    /// "Bottle", "Tableware", "That box").
    Fragment(Group),
}

/// One clause with its mood.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Parsed {
    pub clause: Clause,
    pub question: bool,
    /// The words as said, for messages.
    pub text: String,
}

/// Why an utterance could not be parsed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParseError {
    #[error("nothing was said")]
    Empty,
    #[error("the utterance is {len} characters long; at most {max} are read")]
    TooLong { len: usize, max: usize },
    #[error("a quote opened at character {at} is never closed")]
    Unclosed { at: usize },
}

/// The longest utterance read.
pub const MAX_LEN: usize = 4096;

const PREPS: [&str; 14] = [
    "on", "in", "into", "onto", "to", "at", "from", "under", "near", "behind", "with", "inside",
    "of", "next",
];
const DETS: [&str; 10] = [
    "the", "a", "an", "some", "this", "that", "these", "those", "my", "your",
];

/// Splits an utterance into clauses and parses each.
pub fn parse(text: &str, vocatives: &[&str]) -> Result<Vec<Parsed>, ParseError> {
    if text.len() > MAX_LEN {
        return Err(ParseError::TooLong {
            len: text.len(),
            max: MAX_LEN,
        });
    }
    let mut out = Vec::new();
    for (sentence, question) in sentences(text)? {
        for clause in split_clauses(&sentence) {
            let mut toks = clause;
            strip_politeness(&mut toks, vocatives);
            if toks.is_empty() || (toks.len() == 1 && vocatives.contains(&toks[0].as_str())) {
                continue;
            }
            let text = toks.join(" ");
            out.push(Parsed {
                clause: parse_clause(&toks),
                question,
                text,
            });
        }
    }
    if out.is_empty() {
        return Err(ParseError::Empty);
    }
    Ok(out)
}

/// Sentences as token lists (lower-cased words; a quoted name is one token
/// starting with `"`; a comma is its own token), with whether each ended
/// with a question mark.
fn sentences(text: &str) -> Result<Vec<(Vec<String>, bool)>, ParseError> {
    let mut out = Vec::new();
    let mut cur: Vec<String> = Vec::new();
    let mut word = String::new();
    let mut chars = text.char_indices().peekable();
    let flush = |word: &mut String, cur: &mut Vec<String>| {
        if !word.is_empty() {
            cur.extend(expand(&word.to_lowercase()));
            word.clear();
        }
    };
    while let Some((i, c)) = chars.next() {
        match c {
            '"' | '“' | '”' => {
                flush(&mut word, &mut cur);
                let mut name = String::new();
                let mut closed = false;
                for (_, d) in chars.by_ref() {
                    if d == '"' || d == '”' || d == '“' {
                        closed = true;
                        break;
                    }
                    name.push(d);
                }
                if !closed {
                    return Err(ParseError::Unclosed { at: i });
                }
                cur.push(format!("\"{}", name.trim()));
            }
            '.' | '!' | '?' | ';' => {
                flush(&mut word, &mut cur);
                if !cur.is_empty() {
                    out.push((std::mem::take(&mut cur), c == '?'));
                }
            }
            ',' | ':' => {
                flush(&mut word, &mut cur);
                cur.push(",".into());
            }
            c if c.is_whitespace() => flush(&mut word, &mut cur),
            '’' => word.push('\''),
            c => word.push(c),
        }
    }
    flush(&mut word, &mut cur);
    if !cur.is_empty() {
        out.push((cur, false));
    }
    Ok(out)
}

/// Contractions expanded: "what's" → "what is", "I'm" → "I am".
fn expand(w: &str) -> Vec<String> {
    let pairs: [(&str, &[&str]); 8] = [
        ("what's", &["what", "is"]),
        ("where's", &["where", "is"]),
        ("it's", &["it", "is"]),
        ("that's", &["that", "is"]),
        ("i'm", &["i", "am"]),
        ("let's", &["let", "us"]),
        ("don't", &["do", "not"]),
        ("isn't", &["is", "not"]),
    ];
    for (from, to) in pairs {
        if w == from {
            return to.iter().map(|s| (*s).to_owned()).collect();
        }
    }
    vec![w.to_owned()]
}

/// Clauses split at commas, except a comma right after a vocative.
fn split_clauses(tokens: &[String]) -> Vec<Vec<String>> {
    tokens
        .split(|t| t == ",")
        .map(<[String]>::to_vec)
        .filter(|c| !c.is_empty())
        .collect()
}

/// Drops "please", "can you", "could you", "and" at the start, and the
/// robot's name used as a vocative ("Jido, give me ...").
fn strip_politeness(toks: &mut Vec<String>, vocatives: &[&str]) {
    loop {
        let first = toks.first().map(String::as_str);
        let second = toks.get(1).map(String::as_str);
        match (first, second) {
            (Some("please" | "and" | "then" | "ok" | "so"), _) => {
                toks.remove(0);
            }
            (Some("can" | "could" | "would" | "will"), Some("you")) if toks.len() > 2 => {
                toks.drain(..2);
            }
            (Some(w), _) if vocatives.contains(&w) && toks.len() > 1 => {
                toks.remove(0);
            }
            _ => break,
        }
    }
    if toks.last().is_some_and(|t| t == "please") {
        toks.pop();
    }
}

fn is_copula(w: &str) -> bool {
    matches!(w, "is" | "are" | "am")
}

fn parse_clause(t: &[String]) -> Clause {
    let s: Vec<&str> = t.iter().map(String::as_str).collect();
    match s.as_slice() {
        ["it" | "that" | "this", "is", "finished" | "all" | "done"]
        | ["finished" | "done" | "that's" | "stop"]
        | ["i", "am", "done" | "finished"] => return Clause::Finished,
        ["let", "us", "play", .., "spy"] | ["play", .., "spy"] => return Clause::SpyGame,
        [
            "let",
            "us",
            "swap" | "switch" | "exchange" | "reverse",
            "roles",
        ]
        | ["swap" | "switch" | "exchange" | "reverse", "roles"]
        | ["swap" | "switch" | "exchange" | "reverse", "the", "roles"] => return Clause::SwapRoles,
        ["yes" | "yeah" | "right" | "correct", ..] => return Clause::Reply(true),
        ["no" | "nope", ..] => return Clause::Reply(false),
        ["i", "will", "teach", "you", ..] | ["let", "me", "teach", "you", ..] => {
            return Clause::TeachIntro;
        }
        ["learn", "a" | "the", "shared", "plan", rest @ ..]
        | ["learn", "shared", "plan", rest @ ..] => {
            let rest = rest.strip_prefix(&["to"]).unwrap_or(rest);
            return Clause::PlanIntro {
                name: rest.iter().map(|w| (*w).to_owned()).collect(),
            };
        }
        _ => {}
    }
    if let Some(k) = find_seq(&s, &["is", "like"]).or_else(|| find_seq(&s, &["are", "like"])) {
        return Clause::Like {
            new: strip_dets(&t[..k]),
            known: strip_dets(&t[k + 2..]),
        };
    }
    for kind in [
        ["a", "kind", "of"],
        ["a", "type", "of"],
        ["a", "sort", "of"],
    ] {
        if let Some(k) = find_seq(&s, &kind)
            && k > 0
            && is_copula(s[k - 1])
        {
            return Clause::KindOf {
                new: group(&t[..k - 1]),
                known: group(&t[k + 3..]),
            };
        }
    }
    match s.first().copied() {
        Some("what" | "which") if s.len() > 2 && is_copula(s[1]) => {
            let rest = &t[2..];
            if let Some((prep, n)) = preposition(rest) {
                return Clause::WhatRelation {
                    prep,
                    group: group(&rest[n..]),
                };
            }
            return Clause::WhatIs { group: group(rest) };
        }
        Some("where") if s.len() > 2 && is_copula(s[1]) => {
            return Clause::Where {
                group: group(&t[2..]),
            };
        }
        Some("is" | "are") if s.len() > 1 => {
            let (subject, n) = leading_group(&t[1..]);
            let rest = &t[1 + n..];
            let (attribute, phrase) = complement(rest);
            return Clause::YesNo {
                subject,
                attribute,
                phrase,
            };
        }
        Some("this" | "that") if s.len() > 2 && is_copula(s[1]) => {
            return Clause::Naming {
                subject: Group::pronoun(Pronoun::Focus),
                what: group(&t[2..]),
            };
        }
        _ => {}
    }
    if let Some(k) = s.iter().position(|w| is_copula(w))
        && k > 0
    {
        let subject = group(&t[..k]);
        let negated = s.get(k + 1) == Some(&"not");
        let rest = &t[k + 1 + usize::from(negated)..];
        let (attribute, phrase) = complement(rest);
        return Clause::Statement {
            subject,
            verb: None,
            attribute,
            phrase,
            object: None,
            negated,
        };
    }
    // Subject-verb-object: a pronoun, or a name told in a plan, then a verb.
    if s.len() >= 2 {
        let (subject, n) = leading_group(t);
        let third_person = n == 1
            && subject.words.len() == 1
            && t[1].ends_with('s')
            && pronoun(&t[1]).is_none()
            && preposition(&t[1..]).is_none()
            && !DETS.contains(&t[1].as_str());
        if n > 0
            && n < t.len()
            && (subject.pronoun.is_some() || subject.name.is_some() || third_person)
        {
            let verb = t[n].clone();
            let rest = &t[n + 1..];
            if matches!(subject.pronoun, Some(Pronoun::Speaker | Pronoun::Robot)) {
                return Clause::Statement {
                    subject,
                    verb: Some(verb),
                    attribute: None,
                    phrase: None,
                    object: Some(group(rest)),
                    negated: false,
                };
            }
            let mut words = vec![verb];
            words.extend(rest.iter().cloned());
            return Clause::Order {
                actor: Some(subject),
                words,
            };
        }
    }
    if is_fragment(&s) {
        return Clause::Fragment(group(t));
    }
    Clause::Order {
        actor: None,
        words: t.to_vec(),
    }
}

/// A clause that is only a nominal group: it starts with an article or
/// "one"-ellipsis, or is one or two words ending in "one"/a bare noun
/// answer; the interpreter decides when a lone word is a verb instead.
fn is_fragment(s: &[&str]) -> bool {
    match s.first() {
        Some(w) if DETS.contains(w) => true,
        Some(w) if w.starts_with('"') => true,
        _ => s.last() == Some(&"one"),
    }
}

fn find_seq(s: &[&str], seq: &[&str]) -> Option<usize> {
    s.windows(seq.len()).position(|w| w == seq)
}

fn strip_dets(t: &[String]) -> Vec<String> {
    t.iter()
        .filter(|w| !matches!(w.as_str(), "a" | "an" | "the" | "some"))
        .cloned()
        .collect()
}

/// A preposition at the start (one or two words: "next to", "in front
/// of"), and how many tokens it takes.
pub fn preposition(t: &[String]) -> Option<(String, usize)> {
    let s: Vec<&str> = t.iter().take(3).map(String::as_str).collect();
    match s.as_slice() {
        ["next", "to", ..] => Some(("next to".into(), 2)),
        ["in", "front", "of", ..] => Some(("in front of".into(), 3)),
        ["on", "top", "of", ..] => Some(("on".into(), 3)),
        [p, ..] if PREPS.contains(p) && *p != "next" => Some(((*p).to_owned(), 1)),
        _ => None,
    }
}

/// After the copula: an attribute ("big", "a mug"), a phrase ("in the
/// box"), or both ("green and on the table" is not read).
fn complement(rest: &[String]) -> (Option<Group>, Option<Phrase>) {
    if let Some((prep, n)) = preposition(rest) {
        return (
            None,
            Some(Phrase {
                prep,
                group: group(&rest[n..]),
            }),
        );
    }
    if rest.is_empty() {
        return (None, None);
    }
    match rest
        .iter()
        .position(|w| preposition(std::slice::from_ref(w)).is_some())
    {
        Some(k) if k > 0 => {
            let (prep, n) = preposition(&rest[k..]).unwrap_or_default();
            (
                Some(group(&rest[..k])),
                Some(Phrase {
                    prep,
                    group: group(&rest[k + n..]),
                }),
            )
        }
        _ => (Some(group(rest)), None),
    }
}

/// The first nominal group of `t` and how many tokens it takes: a
/// pronoun, a quoted name, or an article and the words up to the next
/// preposition, article or pronoun.
pub fn leading_group(t: &[String]) -> (Group, usize) {
    let Some(first) = t.first() else {
        return (group(&[]), 0);
    };
    if let Some(p) = pronoun(first) {
        let alone = t.len() == 1 || !matches!(first.as_str(), "this" | "that");
        let next_is_word = t.get(1).is_some_and(|w| {
            pronoun(w).is_none() && preposition(&t[1..]).is_none() && !DETS.contains(&w.as_str())
        });
        if alone || !next_is_word {
            return (Group::pronoun(p), 1);
        }
    }
    if first.starts_with('"') {
        return (group(&t[..1]), 1);
    }
    let mut n = usize::from(DETS.contains(&first.as_str()));
    if first == "the" && t.get(1).is_some_and(|w| w == "other") {
        n = 2;
    }
    while n < t.len() {
        let w = t[n].as_str();
        if pronoun(w).is_some()
            || DETS.contains(&w)
            || preposition(&t[n..]).is_some()
            || w.starts_with('"')
        {
            break;
        }
        n += 1;
    }
    // A name told in a plan ("Robert grasps the box"): one word, then a verb.
    if !DETS.contains(&first.as_str()) && n > 1 {
        n = 1;
    }
    (group(&t[..n]), n)
}

fn pronoun(w: &str) -> Option<Pronoun> {
    match w {
        "i" | "me" | "myself" => Some(Pronoun::Speaker),
        "you" | "yourself" => Some(Pronoun::Robot),
        "it" | "them" => Some(Pronoun::Anaphora),
        "this" | "that" => Some(Pronoun::Focus),
        _ => None,
    }
}

/// A nominal group from its tokens.
pub fn group(t: &[String]) -> Group {
    if t.len() == 1
        && let Some(p) = pronoun(&t[0])
    {
        return Group::pronoun(p);
    }
    let mut g = Group {
        det: Det::Definite,
        pronoun: None,
        words: Vec::new(),
        name: None,
        possessive: false,
    };
    let mut i = 0;
    match t.first().map(String::as_str) {
        Some("the") if t.get(1).is_some_and(|w| w == "other") => {
            g.det = Det::Other;
            i = 2;
        }
        Some("another") => {
            g.det = Det::Other;
            i = 1;
        }
        Some("the") => i = 1,
        Some("a" | "an" | "some") => {
            g.det = Det::Indefinite;
            i = 1;
        }
        Some("this" | "that" | "these" | "those") => {
            g.det = Det::Demonstrative;
            i = 1;
        }
        Some("my") => {
            g.possessive = true;
            i = 1;
        }
        _ => {}
    }
    for w in &t[i..] {
        if let Some(name) = w.strip_prefix('"') {
            g.name = Some(name.to_owned());
        } else {
            g.words.push(w.clone());
        }
    }
    g
}

/// Splits an order's complements ("me the banana", "the toy on the left",
/// "it to me") into bare groups (in order) and phrases.
pub fn complements(t: &[String]) -> (Vec<Group>, Vec<Phrase>) {
    let mut groups = Vec::new();
    let mut phrases = Vec::new();
    let mut i = 0;
    while i < t.len() {
        if let Some((prep, n)) = preposition(&t[i..]) {
            let (g, m) = leading_group(&t[i + n..]);
            phrases.push(Phrase { prep, group: g });
            i += n + m.max(1);
            continue;
        }
        let (g, m) = leading_group(&t[i..]);
        let m = m.max(1);
        // Past a name's first word: bare groups run to the next boundary.
        let mut end = i + m;
        if g.pronoun.is_none() && g.name.is_none() {
            while end < t.len()
                && pronoun(&t[end]).is_none()
                && !DETS.contains(&t[end].as_str())
                && preposition(&t[end..]).is_none()
            {
                end += 1;
            }
        }
        groups.push(if end > i + m { group(&t[i..end]) } else { g });
        i = end;
    }
    (groups, phrases)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(text: &str) -> Clause {
        let mut p = parse(text, &["jido"]).expect("parses");
        assert_eq!(p.len(), 1, "{text}");
        p.remove(0).clause
    }

    fn words(t: &str) -> Vec<String> {
        t.split(' ').map(str::to_owned).collect()
    }

    #[test]
    fn forms_of_the_seed_sentences() {
        assert!(matches!(
            one("The yellow banana is big!"),
            Clause::Statement { verb: None, .. }
        ));
        assert!(matches!(
            one("Give me the banana."),
            Clause::Order { actor: None, .. }
        ));
        assert!(matches!(
            one("Jido, can you give me the video tape"),
            Clause::Order { .. }
        ));
        assert!(matches!(
            one("What's in the box?"),
            Clause::WhatRelation { .. }
        ));
        assert!(matches!(
            one("Where is the other video tape?"),
            Clause::Where {
                group: Group {
                    det: Det::Other,
                    ..
                }
            }
        ));
        assert!(matches!(one("The green one."), Clause::Fragment(_)));
        assert!(matches!(one("It is finished."), Clause::Finished));
        assert!(matches!(
            one("Prepare a glass is like serve water."),
            Clause::Like { .. }
        ));
        assert!(matches!(
            one("A mug is a kind of tableware."),
            Clause::KindOf { .. }
        ));
        assert!(matches!(
            one("Robert grasps the box."),
            Clause::Order { actor: Some(_), .. }
        ));
        assert!(matches!(
            one("Is the bottle on the table?"),
            Clause::YesNo {
                phrase: Some(_),
                ..
            }
        ));
    }

    #[test]
    fn two_clauses_share_the_sentence() {
        let p = parse("Give me the banana, I like it.", &[]).expect("parses");
        assert_eq!(p.len(), 2);
        assert!(matches!(&p[1].clause, Clause::Statement { verb: Some(v), .. } if v == "like"));
    }

    #[test]
    fn complements_split_indirect_direct_and_phrases() {
        let (g, p) = complements(&words("me the banana"));
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].pronoun, Some(Pronoun::Speaker));
        assert_eq!(g[1].words, vec!["banana"]);
        assert!(p.is_empty());
        let (g, p) = complements(&words("toy on left"));
        assert_eq!(g[0].words, vec!["toy"]);
        assert_eq!(p[0].prep, "on");
        assert_eq!(p[0].group.words, vec!["left"]);
        let (g, p) = complements(&words("the other video tape to me"));
        assert_eq!(g[0].det, Det::Other);
        assert_eq!(g[0].words, vec!["video", "tape"]);
        assert_eq!(p[0].group.pronoun, Some(Pronoun::Speaker));
    }

    #[test]
    fn bad_input_is_named() {
        assert_eq!(parse("  ", &[]), Err(ParseError::Empty));
        assert_eq!(
            parse("this is \"open", &[]),
            Err(ParseError::Unclosed { at: 8 })
        );
        assert!(matches!(
            parse(&"a".repeat(5000), &[]),
            Err(ParseError::TooLong { .. })
        ));
    }
}
