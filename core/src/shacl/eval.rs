//! Evaluation of parsed shapes over one canonical graph.
//!
//! The graph is indexed once without copying a term: its lines are already
//! sorted by subject, so each subject's triples are one contiguous run
//! (found through a hash map of subject to run, hashed a word at a time)
//! and, within it, each predicate's values are contiguous too (IRIs cannot
//! contain `>`), so a path lookup is a binary search in the run and its
//! values a slice. Only the predicates the targets need get a by-predicate
//! list; the object index for inverse paths is built only when a shape
//! uses one.
//!
//! The one thing to know: values are borrowed from the graph's lines and
//! checks allocate only for a violation's message; keep it so, validation
//! runs on every merge of items of hundreds of thousands of lines.

use super::{Constraint, NodeKind, Path, Shapes, Target};
use crate::canonical::CanonicalGraph;
use crate::ontology::Ontology;
use crate::validate::Violation;
use crate::vocab::{rdf, rdfs, xsd};
use std::collections::{BTreeSet, HashSet};

use crate::fxhash::{FastMap, FastSet};

const RDF_TYPE_NT: &str = "<http://www.w3.org/1999/02/22-rdf-syntax-ns#type>";
const SUB_CLASS_OF_NT: &str = "<http://www.w3.org/2000/01/rdf-schema#subClassOf>";

/// One triple of the graph: (subject, predicate, object), N-Triples terms.
type Terms<'a> = (&'a str, &'a str, &'a str);

/// One canonical graph, indexed for shape evaluation.
#[derive(Debug)]
pub struct Index<'a> {
    /// (subject, predicate, object) in line order, N-Triples terms.
    triples: Vec<Terms<'a>>,
    /// Subject -> its run in `triples`.
    subjects: FastMap<&'a str, (u32, u32)>,
    /// Predicate -> indices into `triples`, for the predicates targets use.
    by_predicate: Vec<(&'a str, Vec<u32>)>,
    /// Object -> indices into `triples`, when inverse paths are used.
    by_object: Option<FastMap<&'a str, Vec<u32>>>,
    /// Data-graph `rdfs:subClassOf` edges, IRIs without brackets.
    sub_class_edges: Vec<(&'a str, &'a str)>,
}

/// The end of the term starting `text` (an IRI `<...>`, a blank node or a
/// literal up to the next space), as a byte offset.
fn term_end(text: &[u8]) -> Option<usize> {
    match text.first()? {
        // IRIs hold neither `>` nor spaces.
        b'<' => text.iter().position(|&b| b == b'>').map(|i| i + 1),
        _ => text.iter().position(|&b| b == b' '),
    }
}

/// Splits a canonical line `<s> <p> o .` into its three terms.
fn split(line: &str) -> Option<Terms<'_>> {
    let s_end = term_end(line.as_bytes())?;
    split_after(line, s_end)
}

/// [`split`] for a line whose subject is known to end at `s_end`.
fn split_after(line: &str, s_end: usize) -> Option<Terms<'_>> {
    let bytes = line.as_bytes();
    if s_end == 0 || bytes.get(s_end) != Some(&b' ') {
        return None;
    }
    let p_start = s_end + 1;
    let p_end = p_start + term_end(bytes.get(p_start..)?)?;
    if bytes.get(p_end) != Some(&b' ') || bytes.get(p_start) != Some(&b'<') {
        return None;
    }
    let object = line.get(p_end + 1..)?.strip_suffix(" .")?;
    if object.is_empty() {
        return None;
    }
    Some((line.get(..s_end)?, line.get(p_start..p_end)?, object))
}

fn strip_brackets(term: &str) -> Option<&str> {
    term.strip_prefix('<')?.strip_suffix('>')
}

impl<'a> Index<'a> {
    /// Indexes the graph for these shapes.
    pub fn new(graph: &'a CanonicalGraph, shapes: &Shapes) -> Self {
        let mut wanted: Vec<&str> = vec![RDF_TYPE_NT];
        for n in &shapes.nodes {
            for t in &n.targets {
                if let Target::SubjectsOf(p) | Target::ObjectsOf(p) = t
                    && !wanted.contains(&p.as_str())
                {
                    wanted.push(p.as_str());
                }
            }
        }
        let lines = graph.lines();
        let mut triples: Vec<Terms<'a>> = Vec::with_capacity(lines.len());
        // Items hold a few lines per subject: size for four, grow if fewer.
        let mut subjects: FastMap<&str, (u32, u32)> =
            FastMap::with_capacity_and_hasher(lines.len() / 4 + 1, Default::default());
        let mut by_predicate: Vec<(&str, Vec<u32>)> = Vec::new();
        let mut sub_class_edges = Vec::new();
        let mut run_start = 0usize;
        for line in lines {
            // Most lines repeat the previous line's subject: compare it
            // rather than scan for the subject's end again.
            let same = triples.last().and_then(|prev: &Terms<'a>| {
                let n = prev.0.len();
                (line.as_bytes().get(n) == Some(&b' ') && line.starts_with(prev.0))
                    .then(|| split_after(line, n))
                    .flatten()
            });
            let continues = same.is_some();
            let Some((s, p, o)) = same.or_else(|| split(line)) else {
                continue;
            };
            let i = triples.len();
            // Lines are sorted, so a subject's lines are one run.
            if !continues && let Some(prev) = triples.last() {
                subjects.insert(prev.0, (run_start as u32, i as u32));
                run_start = i;
            }
            triples.push((s, p, o));
            if wanted.contains(&p) {
                match by_predicate.iter_mut().find(|(q, _)| *q == p) {
                    Some((_, v)) => v.push(i as u32),
                    None => by_predicate.push((p, vec![i as u32])),
                }
            }
            if p == SUB_CLASS_OF_NT
                && let (Some(sub), Some(sup)) = (strip_brackets(s), strip_brackets(o))
            {
                sub_class_edges.push((sub, sup));
            }
        }
        if let Some(last) = triples.last() {
            subjects.insert(last.0, (run_start as u32, triples.len() as u32));
        }
        let by_object = shapes.uses_inverse.then(|| {
            let mut m: FastMap<&str, Vec<u32>> = FastMap::default();
            for (i, (_, _, o)) in triples.iter().enumerate() {
                m.entry(*o).or_default().push(i as u32);
            }
            m
        });
        Index {
            triples,
            subjects,
            by_predicate,
            by_object,
            sub_class_edges,
        }
    }

    /// The triples of `focus` (a subject's run), empty when it has none.
    fn run(&self, focus: &str) -> &[Terms<'a>] {
        match self.subjects.get(focus) {
            Some(&(start, end)) => &self.triples[start as usize..end as usize],
            None => &[],
        }
    }

    /// The triples of `predicate` within a subject's run.
    fn within<'r>(run: &'r [Terms<'a>], predicate: &str) -> &'r [Terms<'a>] {
        let first = run.partition_point(|t| t.1 < predicate);
        let rest = &run[first..];
        let len = rest.partition_point(|t| t.1 == predicate);
        &rest[..len]
    }

    /// The values of `predicate` (N-Triples form) on `focus`.
    pub fn objects(&self, focus: &str, predicate: &str) -> Vec<&'a str> {
        Self::within(self.run(focus), predicate)
            .iter()
            .map(|t| t.2)
            .collect()
    }

    fn by_predicate(&self, predicate: &str) -> &[u32] {
        self.by_predicate
            .iter()
            .find(|(p, _)| *p == predicate)
            .map_or(&[], |(_, v)| v.as_slice())
    }

    /// The values of `path` on the focus whose run is `run`, into `out`.
    fn values_into(&self, focus: &str, run: &[Terms<'a>], path: &Path, out: &mut Vec<&'a str>) {
        out.clear();
        match path {
            Path::Predicate(p) => out.extend(Self::within(run, p).iter().map(|t| t.2)),
            Path::Inverse(p) => {
                let Some(by_object) = &self.by_object else {
                    return;
                };
                out.extend(
                    by_object
                        .get(focus)
                        .into_iter()
                        .flatten()
                        .map(|&i| self.triples[i as usize])
                        .filter(|t| t.1 == p)
                        .map(|t| t.0),
                );
                out.dedup();
            }
        }
    }

    /// Every class that is `class` or below it, through the ontology and
    /// the graph's own `rdfs:subClassOf` triples (IRIs without brackets).
    fn descendants<'o>(&self, class: &'o str, ontology: &'o Ontology) -> BTreeSet<&'o str>
    where
        'a: 'o,
    {
        let mut set = ontology.subclasses(class);
        if self.sub_class_edges.is_empty() {
            return set;
        }
        loop {
            let mut grew = false;
            for &(sub, sup) in &self.sub_class_edges {
                if set.contains(sup) && !set.contains(sub) {
                    for s in ontology.subclasses(sub) {
                        set.insert(s);
                    }
                    set.insert(sub);
                    grew = true;
                }
            }
            if !grew {
                return set;
            }
        }
    }

    /// Subjects typed with `class` or one of its subclasses, N-Triples form.
    pub fn instances_of(&self, class: &str, ontology: &Ontology) -> BTreeSet<&'a str> {
        let mut out = BTreeSet::new();
        self.instances_into(class, ontology, &mut |s| {
            out.insert(s);
        });
        out
    }

    fn instances_into(&self, class: &str, ontology: &Ontology, out: &mut impl FnMut(&'a str)) {
        let classes = self.descendants(class, ontology);
        for &i in self.by_predicate(RDF_TYPE_NT) {
            let (s, _, o) = self.triples[i as usize];
            if strip_brackets(o).is_some_and(|c| classes.contains(c)) {
                out(s);
            }
        }
    }

    fn is_instance_of(&self, node: &str, class: &str, ontology: &Ontology) -> bool {
        let mut seen: HashSet<String> = HashSet::new();
        let mut stack: Vec<String> = Self::within(self.run(node), RDF_TYPE_NT)
            .iter()
            .filter_map(|t| strip_brackets(t.2))
            .map(str::to_owned)
            .collect();
        while let Some(t) = stack.pop() {
            if !seen.insert(t.clone()) {
                continue;
            }
            if t == class || ontology.is_subclass_of(&t, class) {
                return true;
            }
            for s in ontology.superclasses(&t) {
                if !seen.contains(s) {
                    stack.push(s.to_owned());
                }
            }
            for &(sub, sup) in &self.sub_class_edges {
                if sub == t {
                    stack.push(sup.to_owned());
                }
            }
        }
        false
    }

    /// The focus nodes of a target (in no particular order, possibly
    /// repeated), into `out`.
    fn focus_nodes(&self, target: &Target, ontology: &Ontology, out: &mut Vec<&'a str>) {
        match target {
            Target::Class(c) => self.instances_into(c, ontology, &mut |s| out.push(s)),
            Target::Node(_) => {}
            Target::SubjectsOf(p) | Target::ObjectsOf(p) => {
                let subjects = matches!(target, Target::SubjectsOf(_));
                out.extend(self.by_predicate(p).iter().map(|&i| {
                    let (s, _, o) = self.triples[i as usize];
                    if subjects { s } else { o }
                }));
            }
        }
    }
}

/// Every violation of `shapes` in `graph`, sorted and without duplicates.
pub fn validate_graph(
    shapes: &Shapes,
    ontology: &Ontology,
    graph: &CanonicalGraph,
) -> Vec<Violation> {
    let index = Index::new(graph, shapes);
    validate_indexed(shapes, ontology, &index)
}

/// [`validate_graph`] over an index the caller built (and may reuse).
pub fn validate_indexed(shapes: &Shapes, ontology: &Ontology, index: &Index<'_>) -> Vec<Violation> {
    let mut run = Run {
        shapes,
        ontology,
        index,
        done: FastSet::with_capacity_and_hasher(index.subjects.len(), Default::default()),
        out: Vec::new(),
    };
    let mut foci: Vec<&str> = Vec::new();
    for (i, node) in shapes.nodes.iter().enumerate() {
        foci.clear();
        for t in &node.targets {
            match t {
                Target::Node(n) => foci.push(n),
                other => index.focus_nodes(other, ontology, &mut foci),
            }
        }
        // Order does not matter (the violations are sorted below) and
        // `check_node` skips a focus seen twice.
        for &f in &foci {
            run.check_node(i, f);
        }
    }
    let mut out = run.out;
    out.sort_by(|a, b| {
        (&a.focus, &a.path, a.component, &a.message).cmp(&(
            &b.focus,
            &b.path,
            b.component,
            &b.message,
        ))
    });
    out.dedup();
    out
}

struct Run<'x> {
    shapes: &'x Shapes,
    ontology: &'x Ontology,
    index: &'x Index<'x>,
    /// (shape, focus) pairs already checked: stops sh:node cycles and keeps
    /// a node reached twice from reporting twice.
    done: FastSet<(usize, &'x str)>,
    out: Vec<Violation>,
}

impl<'x> Run<'x> {
    fn check_node(&mut self, shape: usize, focus: &'x str) {
        if !self.done.insert((shape, focus)) {
            return;
        }
        let node = &self.shapes.nodes[shape];
        let noun = node.noun.as_deref().unwrap_or("node");
        for c in &node.constraints {
            self.check(c, noun, focus, None, &[focus], node.message.as_deref());
        }
        let run = self.index.run(focus);
        let mut values = Vec::new();
        for ps in &node.properties {
            self.index.values_into(focus, run, &ps.path, &mut values);
            for c in &ps.constraints {
                self.check(
                    c,
                    noun,
                    focus,
                    Some(&ps.path),
                    &values,
                    ps.message.as_deref(),
                );
            }
        }
    }

    fn check(
        &mut self,
        c: &Constraint,
        noun: &str,
        focus: &str,
        path: Option<&Path>,
        values: &[&'x str],
        message: Option<&str>,
    ) {
        // Words are only built for a violation: most checks pass.
        let path_words = || {
            path.map_or_else(String::new, |p| match p {
                Path::Predicate(p) => compact(p),
                Path::Inverse(p) => format!("^{}", compact(p)),
            })
        };
        let tail = |default: String| message.map_or(default, str::to_owned);
        let mut report = |text: String| {
            self.out.push(Violation {
                focus: focus.to_owned(),
                path: path.map(Path::to_ntriples),
                component: c.component(),
                message: text,
            });
        };
        // "has kb:order 1.5" for property values, "is 1.5" for the focus.
        let has = |v: &str| {
            if path.is_some() {
                format!("{noun} {focus} has {} {}", path_words(), show(v))
            } else {
                format!("{noun} {focus} is {}", show(v))
            }
        };
        match c {
            Constraint::MinCount(n) if values.len() < *n => {
                let head = if values.is_empty() {
                    format!("{noun} {focus} has no {}", path_words())
                } else {
                    format!(
                        "{noun} {focus} has {} values for {}, fewer than {n}",
                        values.len(),
                        path_words()
                    )
                };
                report(format!(
                    "{head}; {}",
                    tail(format!("it needs at least {n}"))
                ));
            }
            Constraint::MaxCount(n) if values.len() > *n => {
                let mut shown: Vec<String> = values.iter().take(5).map(|v| show(v)).collect();
                if values.len() > 5 {
                    shown.push("...".to_owned());
                }
                report(format!(
                    "{noun} {focus} has {} values for {} ({}), more than {n}; {}",
                    values.len(),
                    path_words(),
                    shown.join(", "),
                    tail(format!("it allows at most {n}"))
                ));
            }
            Constraint::Datatype(dt) => {
                for v in values.iter().filter(|v| !has_datatype(v, dt)) {
                    report(format!(
                        "{}, which is not a valid {} literal; {}",
                        has(v),
                        compact_iri(dt),
                        tail(format!("it must be a {} literal", compact_iri(dt)))
                    ));
                }
            }
            Constraint::NodeKind(k) => {
                for v in values.iter().filter(|v| !is_kind(v, *k)) {
                    report(format!(
                        "{}, which is not {}; {}",
                        has(v),
                        k.describe(),
                        tail(format!("it must be {}", k.describe()))
                    ));
                }
            }
            Constraint::Class(class) => {
                let bad: Vec<&str> = values
                    .iter()
                    .copied()
                    .filter(|v| !self.index.is_instance_of(v, class, self.ontology))
                    .collect();
                for v in bad {
                    report(format!(
                        "{}, which is not typed {}; {}",
                        has(v),
                        compact_iri(class),
                        tail(format!("it must be an instance of {}", compact_iri(class)))
                    ));
                }
            }
            Constraint::In(allowed) => {
                let names: Vec<String> = allowed.iter().map(|a| show(a)).collect();
                for v in values.iter().filter(|v| !allowed.iter().any(|a| a == *v)) {
                    report(format!(
                        "{}, which is not one of {}; {}",
                        has(v),
                        names.join(", "),
                        tail(format!("it must be one of {}", names.join(", ")))
                    ));
                }
            }
            Constraint::HasValue(required) if !values.contains(&required.as_str()) => {
                let head = if path.is_some() {
                    format!("{noun} {focus} lacks {} {}", path_words(), show(required))
                } else {
                    format!("{noun} {focus} is not {}", show(required))
                };
                report(format!(
                    "{head}; {}",
                    tail(format!("it must have {}", show(required)))
                ));
            }
            Constraint::Node(j) => {
                for v in values {
                    self.check_node(*j, v);
                }
            }
            _ => {}
        }
    }
}

/// Prefixes used to shorten IRIs in messages.
const PREFIXES: [(&str, &str); 7] = [
    ("kb:", crate::vocab::kb::NS),
    ("rdf:", rdf::NS),
    ("rdfs:", rdfs::NS),
    ("xsd:", xsd::NS),
    ("owl:", crate::vocab::owl::NS),
    ("prov:", crate::vocab::prov::NS),
    ("sh:", crate::vocab::sh::NS),
];

/// An IRI without brackets as `kb:x`, or `<iri>` when no prefix fits.
fn compact_iri(iri: &str) -> String {
    for (prefix, ns) in PREFIXES {
        if let Some(local) = iri.strip_prefix(ns)
            && !local.is_empty()
            && local
                .chars()
                .all(|c| c.is_alphanumeric() || c == '_' || c == '-')
        {
            return format!("{prefix}{local}");
        }
    }
    format!("<{iri}>")
}

/// An N-Triples IRI term shortened with [`compact_iri`].
fn compact(term: &str) -> String {
    strip_brackets(term).map_or_else(|| term.to_owned(), compact_iri)
}

/// A value as shown in a message: vocabulary IRIs shortened, other IRIs and
/// literals in N-Triples form (datatype IRIs shortened).
fn show(term: &str) -> String {
    if term.starts_with('<') {
        let c = compact(term);
        // Keep data IRIs whole: people look them up.
        if c.starts_with('<') {
            term.to_owned()
        } else {
            c
        }
    } else if let Some((lex, Suffix::Datatype(dt))) = literal_parts(term) {
        // Numbers and booleans read as Turtle writes them.
        let bare = matches!(dt, xsd::INTEGER | xsd::DECIMAL | xsd::BOOLEAN);
        if bare && lexically_valid(lex, dt) {
            lex.to_owned()
        } else {
            format!("\"{lex}\"^^{}", compact_iri(dt))
        }
    } else {
        term.to_owned()
    }
}

enum Suffix<'a> {
    Plain,
    Lang,
    Datatype(&'a str),
}

/// The (escaped) lexical form and suffix of an N-Triples literal.
fn literal_parts(term: &str) -> Option<(&str, Suffix<'_>)> {
    let body = term.strip_prefix('"')?;
    let close = body.rfind('"')?;
    let (lex, suffix) = (&body[..close], &body[close + 1..]);
    let suffix = if suffix.is_empty() {
        Suffix::Plain
    } else if suffix.starts_with('@') {
        Suffix::Lang
    } else {
        Suffix::Datatype(suffix.strip_prefix("^^<")?.strip_suffix('>')?)
    };
    Some((lex, suffix))
}

fn is_kind(term: &str, kind: NodeKind) -> bool {
    // Canonical graphs hold no blank nodes: skolem IRIs stand for them and
    // count as blank nodes here, as they were blank in the input.
    // The skolem check scans the IRI: only made when the answer needs it.
    let iri = term.starts_with('<');
    let literal = term.starts_with('"');
    let blank = || term.starts_with("_:") || (iri && is_skolem(term));
    match kind {
        NodeKind::Iri => iri && !blank(),
        NodeKind::BlankNode => blank(),
        NodeKind::Literal => literal,
        NodeKind::BlankNodeOrIri => iri || term.starts_with("_:"),
        NodeKind::BlankNodeOrLiteral => literal || blank(),
        NodeKind::IriOrLiteral => literal || (iri && !blank()),
    }
}

/// Whether an IRI is a skolem IRI (`.../.well-known/genid/...`); looks at
/// each `.` only, which IRIs have few of.
fn is_skolem(iri: &str) -> bool {
    const GENID: &str = ".well-known/genid/";
    iri.match_indices('.')
        .any(|(i, _)| iri[i..].starts_with(GENID) && iri[..i].ends_with('/'))
}

fn has_datatype(term: &str, datatype: &str) -> bool {
    let Some((lex, suffix)) = literal_parts(term) else {
        return false;
    };
    let actual = match suffix {
        Suffix::Plain => xsd::STRING,
        Suffix::Lang => rdf::LANG_STRING,
        Suffix::Datatype(dt) => dt,
    };
    actual == datatype && lexically_valid(lex, datatype)
}

/// Whether a lexical form is valid for the XSD types the shapes use; other
/// datatypes are taken as written.
fn lexically_valid(lex: &str, datatype: &str) -> bool {
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    fn unsigned(s: &str) -> &str {
        s.strip_prefix(['+', '-']).unwrap_or(s)
    }
    match datatype {
        xsd::INTEGER => digits(unsigned(lex)),
        xsd::DECIMAL => {
            let u = unsigned(lex);
            match u.split_once('.') {
                Some((a, b)) => {
                    (a.is_empty() || digits(a))
                        && (b.is_empty() || digits(b))
                        && !(a.is_empty() && b.is_empty())
                }
                None => digits(u),
            }
        }
        xsd::DOUBLE => matches!(lex, "INF" | "-INF" | "+INF" | "NaN") || lex.parse::<f64>().is_ok(),
        xsd::BOOLEAN => matches!(lex, "true" | "false" | "1" | "0"),
        xsd::DATE_TIME => valid_date_time(lex),
        _ => true,
    }
}

/// `-?YYYY-MM-DDThh:mm:ss(.s+)?(Z|(+|-)hh:mm)?`
fn valid_date_time(lex: &str) -> bool {
    let Some((date, time)) = lex.split_once('T') else {
        return false;
    };
    let date = date.strip_prefix('-').unwrap_or(date);
    let parts: Vec<&str> = date.split('-').collect();
    let num = |s: &str, len: usize, max: u32| {
        s.len() == len
            && s.bytes().all(|b| b.is_ascii_digit())
            && s.parse::<u32>().is_ok_and(|n| n <= max)
    };
    let [y, m, d] = parts.as_slice() else {
        return false;
    };
    let year_ok = y.len() >= 4 && y.bytes().all(|b| b.is_ascii_digit());
    if !(year_ok && num(m, 2, 12) && num(d, 2, 31) && *m != "00" && *d != "00") {
        return false;
    }
    let (clock, zone) = match time.find(['Z', '+', '-']) {
        Some(i) => (&time[..i], &time[i..]),
        None => (time, ""),
    };
    let zone_ok = match zone {
        "" | "Z" => true,
        z => {
            let z = &z[1..];
            matches!(z.split_once(':'), Some((h, m)) if num(h, 2, 14) && num(m, 2, 59))
        }
    };
    let (hms, frac) = match clock.split_once('.') {
        Some((a, f)) => (a, Some(f)),
        None => (clock, None),
    };
    let hms: Vec<&str> = hms.split(':').collect();
    let clock_ok = matches!(hms.as_slice(), [h, m, s] if num(h, 2, 24) && num(m, 2, 59) && num(s, 2, 60))
        && frac.is_none_or(|f| !f.is_empty() && f.bytes().all(|b| b.is_ascii_digit()));
    zone_ok && clock_ok
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_lines_split_into_terms() {
        assert_eq!(
            split("<http://x/s> <http://x/p> \"a > b .\"@en ."),
            Some(("<http://x/s>", "<http://x/p>", "\"a > b .\"@en"))
        );
        assert_eq!(split("garbage"), None);
        for (line, want) in [
            (
                "_:b1 <http://x/p> _:b2 .",
                Some(("_:b1", "<http://x/p>", "_:b2")),
            ),
            (
                "<http://x/s> <http://x/p> \"two words\"^^<http://x/dt> .",
                Some((
                    "<http://x/s>",
                    "<http://x/p>",
                    "\"two words\"^^<http://x/dt>",
                )),
            ),
            ("<http://x/s> <http://x/p> .", None),
            ("<http://x/s> <http://x/p> <http://x/o>", None),
            ("<http://x/s><http://x/p> <http://x/o> .", None),
            ("<http://x/s> \"p\" <http://x/o> .", None),
            ("<http://x/s", None),
            ("", None),
        ] {
            assert_eq!(split(line), want, "{line}");
        }
    }

    #[test]
    fn skolem_iris_count_as_blank_nodes() {
        for (term, skolem) in [
            ("<https://kb.example.org/demo/.well-known/genid/ab12>", true),
            ("<https://kb.example.org/.well-known/genid/x>", true),
            ("<https://kb.example.org/demo/plans/p#s1>", false),
            ("<https://kb.example.org/x.well-known/genid/ab12>", false),
            ("<https://kb.example.org/.well-known/other/ab12>", false),
        ] {
            assert_eq!(is_skolem(term), skolem, "{term}");
            assert_eq!(is_kind(term, NodeKind::BlankNode), skolem, "{term}");
            assert_eq!(is_kind(term, NodeKind::Iri), !skolem, "{term}");
        }
    }

    #[test]
    fn lexical_forms_are_checked_for_common_xsd_types() {
        for (lex, dt, ok) in [
            ("12", xsd::INTEGER, true),
            ("-3", xsd::INTEGER, true),
            ("1.5", xsd::INTEGER, false),
            ("", xsd::INTEGER, false),
            ("1.5", xsd::DECIMAL, true),
            (".", xsd::DECIMAL, false),
            ("2024-05-01T10:00:00Z", xsd::DATE_TIME, true),
            ("2024-05-01T10:00:00.25+02:00", xsd::DATE_TIME, true),
            ("2024-05-01T10:00:00", xsd::DATE_TIME, true),
            ("2024-05-01", xsd::DATE_TIME, false),
            ("2024-13-01T10:00:00Z", xsd::DATE_TIME, false),
            ("yesterday", xsd::DATE_TIME, false),
            ("true", xsd::BOOLEAN, true),
            ("yes", xsd::BOOLEAN, false),
        ] {
            assert_eq!(lexically_valid(lex, dt), ok, "{lex} {dt}");
        }
    }
}
