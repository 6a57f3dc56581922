//! The description a person gives of a watched action: "Larry takes the
//! ball", "John put the coffee cup", "Larry covers the ball with the box",
//! "Larry gives the ball to Robert". The first word is the agent, the
//! second the verb (its base form is the action's name), then the objects
//! in the order spoken; articles and prepositions only separate them.
//!
//! `fleetkb agent watch --teach` also takes SPEC section 8's order,
//! "ACTION AGENT OBJECT..." ("take larry ball"): [`Label::parse_seen`]
//! tells the two apart by who was seen (the agent is a person in the
//! series), so neither order needs a keyword.

use super::WatchError;

/// A parsed description.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Label {
    /// The agent, lower case ("larry").
    pub agent: String,
    /// The verb's base form ("take").
    pub verb: String,
    /// The object phrases in order ("ball", "coffee cup"), lower case.
    pub objects: Vec<String>,
}

const SEPARATORS: [&str; 16] = [
    "the", "a", "an", "with", "to", "on", "onto", "from", "into", "in", "under", "over", "off",
    "of", "and", "up",
];

/// The base form of a verb as people inflect it ("takes", "touches", "took").
pub fn base_form(word: &str) -> String {
    let irregular = [
        ("took", "take"),
        ("gave", "give"),
        ("put", "put"),
        ("puts", "put"),
    ];
    if let Some((_, b)) = irregular.iter().find(|(w, _)| *w == word) {
        return (*b).to_owned();
    }
    for suffix in ["ches", "shes", "xes", "sses"] {
        if let Some(stem) = word.strip_suffix(suffix) {
            return format!("{stem}{}", &suffix[..suffix.len() - 2]);
        }
    }
    if let Some(stem) = word.strip_suffix("ies") {
        return format!("{stem}y");
    }
    if let Some(stem) = word.strip_suffix("ed")
        && stem.len() > 2
    {
        return if stem.ends_with("ch") || stem.ends_with("er") {
            stem.to_owned()
        } else {
            format!("{stem}e")
        };
    }
    match word.strip_suffix('s') {
        Some(stem) if !stem.ends_with('s') && !stem.is_empty() => stem.to_owned(),
        _ => word.to_owned(),
    }
}

impl Label {
    /// Parses a description; an error says what is missing.
    pub fn parse(text: &str) -> Result<Label, WatchError> {
        let words: Vec<String> = text
            .split(|c: char| !(c.is_alphanumeric() || c == '-' || c == '_' || c == '\''))
            .filter(|w| !w.is_empty())
            .map(str::to_lowercase)
            .collect();
        let [agent, verb, rest @ ..] = words.as_slice() else {
            return Err(WatchError::Label(format!(
                "\"{}\" is not \"WHO does WHAT\": say who did it, the action and the object (\"Larry takes the ball\")",
                text.trim()
            )));
        };
        let mut objects: Vec<String> = Vec::new();
        let mut current: Vec<&str> = Vec::new();
        for w in rest {
            if SEPARATORS.contains(&w.as_str()) {
                if !current.is_empty() {
                    objects.push(current.join(" "));
                    current.clear();
                }
            } else {
                current.push(w);
            }
        }
        if !current.is_empty() {
            objects.push(current.join(" "));
        }
        if objects.is_empty() {
            return Err(WatchError::Label(format!(
                "\"{}\" names no object: say what {agent} {verb} (\"Larry takes the ball\")",
                text.trim()
            )));
        }
        Ok(Label {
            agent: agent.clone(),
            verb: base_form(verb),
            objects,
        })
    }
}

impl Label {
    /// Parses a description in either order, "WHO does WHAT" or "ACTION
    /// WHO WHAT..." (each word after WHO one object): the order is the one
    /// whose agent is among `people` (the people seen), the first when
    /// both or neither are. An error says what is missing.
    pub fn parse_seen(
        text: &str,
        people: &std::collections::BTreeSet<String>,
    ) -> Result<Label, WatchError> {
        let words: Vec<String> = text
            .split_whitespace()
            .map(|w| {
                w.trim_matches(|c: char| !c.is_alphanumeric())
                    .to_lowercase()
            })
            .filter(|w| !w.is_empty())
            .collect();
        let action_first = match words.as_slice() {
            [first, second, _, ..] => !people.contains(first) && people.contains(second),
            _ => false,
        };
        if !action_first {
            return Label::parse(text);
        }
        let objects: Vec<String> = words[2..]
            .iter()
            .filter(|w| !SEPARATORS.contains(&w.as_str()))
            .cloned()
            .collect();
        if objects.is_empty() {
            return Err(WatchError::Label(format!(
                "\"{}\" names no object: \"ACTION AGENT OBJECT...\" (\"take larry ball\")",
                text.trim()
            )));
        }
        Ok(Label {
            agent: words[1].clone(),
            verb: base_form(&words[0]),
            objects,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each case: the text, then "AGENT VERB OBJECT..." as read; the
    /// people seen are larry and robert.
    #[test]
    fn both_orders_of_a_label_are_read_by_who_was_seen() {
        let people = ["larry".to_owned(), "robert".to_owned()].into();
        let cases = [
            ("take larry ball", "larry take ball"),
            ("cover larry ball box", "larry cover ball box"),
            ("give larry ball robert", "larry give ball robert"),
            ("Larry takes the ball", "larry take ball"),
            ("Larry gives the ball to Robert", "larry give ball robert"),
        ];
        for (text, want) in cases {
            let l = Label::parse_seen(text, &people).expect(text);
            let got = format!("{} {} {}", l.agent, l.verb, l.objects.join(" "));
            assert_eq!(got, want, "{text}");
        }
        let e = Label::parse_seen("take larry the", &people).expect_err("no object");
        assert!(e.to_string().contains("ACTION AGENT OBJECT"), "{e}");
    }

    #[test]
    fn descriptions_give_agent_base_verb_and_objects_in_order() {
        let cases = [
            ("Larry takes the ball", "larry", "take", vec!["ball"]),
            (
                "John put the coffee cup.",
                "john",
                "put",
                vec!["coffee cup"],
            ),
            (
                "Larry covers the ball with the box",
                "larry",
                "cover",
                vec!["ball", "box"],
            ),
            (
                "Mary gives the ball to Robert",
                "mary",
                "give",
                vec!["ball", "robert"],
            ),
            ("Ann touches the mug", "ann", "touch", vec!["mug"]),
            ("Tom uncovered the toy", "tom", "uncover", vec!["toy"]),
        ];
        for (text, agent, verb, objects) in cases {
            let l = Label::parse(text).expect(text);
            assert_eq!((l.agent.as_str(), l.verb.as_str()), (agent, verb), "{text}");
            assert_eq!(l.objects, objects, "{text}");
        }
    }

    #[test]
    fn a_description_without_object_is_refused_with_an_example() {
        for text in ["Larry", "Larry takes", "Larry takes the"] {
            let e = Label::parse(text).expect_err(text);
            assert!(e.to_string().contains("Larry takes the ball"), "{e}");
        }
    }
}
