//! Skolemization: every blank node becomes an IRI under the fleet's genid
//! prefix, named by a hash of its neighbourhood, never of its label.
//!
//! The algorithm is colour refinement (1-dimensional Weisfeiler-Leman) run
//! separately on each connected component of blank nodes, to a stable
//! partition, followed by individualization while two nodes of one
//! component still share a colour. Consequences a reader must keep:
//! - a component's IRIs depend only on the triples that touch its blank
//!   nodes, so adding unrelated `[ ... ]` elsewhere changes nothing, and
//!   skolemizing the added triples of a patch gives the same IRIs as
//!   skolemizing the whole item (the patch module relies on this);
//! - two nodes of one component never merge (cycles stay cycles); two whole
//!   components that are identical (same shape, same IRIs and literals
//!   around them) get the same IRIs and so collapse into one, which is
//!   simple-entailment equivalent (a lean duplicate);
//! - every hash is SHA-256 over fixed byte layouts, so names are stable
//!   across runs, machines and Rust versions. Changing any byte layout here
//!   renames every skolem IRI in every fleet repository.

use oxigraph::model::{BlankNode, NamedNode, NamedOrBlankNode, Term, Triple};
use sha2::{Digest, Sha256};
use std::collections::HashMap;

type Color = [u8; 16];

/// One end of an edge: a blank node (by index) or a fixed term (by hash).
#[derive(Clone, Copy)]
enum End {
    Blank(usize),
    Fixed(Color),
}

struct Edge {
    subject: End,
    predicate: Color,
    object: End,
}

fn hash16(parts: &[&[u8]]) -> Color {
    let mut h = Sha256::new();
    for p in parts {
        h.update(p);
    }
    let full: [u8; 32] = h.finalize().into();
    let mut out = [0; 16];
    out.copy_from_slice(&full[..16]);
    out
}

fn term_hash(ntriples: &str) -> Color {
    hash16(&[b"t", ntriples.as_bytes()])
}

/// Replaces every blank node of `triples` with a skolem IRI under
/// `genid_prefix`; triples without blank nodes pass unchanged.
pub fn skolemize(triples: Vec<Triple>, genid_prefix: &str) -> Vec<Triple> {
    let iris = skolem_iris(&triples, genid_prefix);
    triples.into_iter().map(|t| rename(t, &iris)).collect()
}

/// The skolem IRI each blank node of `triples` gets.
pub fn skolem_iris(triples: &[Triple], genid_prefix: &str) -> HashMap<BlankNode, NamedNode> {
    let mut index: HashMap<&BlankNode, usize> = HashMap::new();
    let mut nodes: Vec<&BlankNode> = Vec::new();
    let mut edges = Vec::new();
    let mut fixed_cache: HashMap<String, Color> = HashMap::new();
    let mut fixed = |s: String| -> Color {
        if let Some(c) = fixed_cache.get(&s) {
            return *c;
        }
        let c = term_hash(&s);
        fixed_cache.insert(s, c);
        c
    };
    for t in triples {
        let subject = match &t.subject {
            NamedOrBlankNode::BlankNode(b) => Some(b),
            NamedOrBlankNode::NamedNode(_) => None,
        };
        let object = match &t.object {
            Term::BlankNode(b) => Some(b),
            _ => None,
        };
        if subject.is_none() && object.is_none() {
            continue;
        }
        let s = match subject {
            Some(b) => End::Blank(intern(&mut index, &mut nodes, b)),
            None => End::Fixed(fixed(t.subject.to_string())),
        };
        let o = match object {
            Some(b) => End::Blank(intern(&mut index, &mut nodes, b)),
            None => End::Fixed(fixed(t.object.to_string())),
        };
        edges.push(Edge {
            subject: s,
            predicate: fixed(t.predicate.to_string()),
            object: o,
        });
    }
    let n = nodes.len();
    let colors = color_nodes(n, &edges);
    nodes
        .into_iter()
        .enumerate()
        .map(|(i, b)| {
            let hex: String = colors[i].iter().map(|x| format!("{x:02x}")).collect();
            (
                b.clone(),
                NamedNode::new_unchecked(format!("{genid_prefix}{hex}")),
            )
        })
        .collect()
}

fn intern<'a>(
    index: &mut HashMap<&'a BlankNode, usize>,
    nodes: &mut Vec<&'a BlankNode>,
    b: &'a BlankNode,
) -> usize {
    *index.entry(b).or_insert_with(|| {
        nodes.push(b);
        nodes.len() - 1
    })
}

fn rename(t: Triple, iris: &HashMap<BlankNode, NamedNode>) -> Triple {
    let subject = match t.subject {
        NamedOrBlankNode::BlankNode(b) => match iris.get(&b) {
            Some(iri) => NamedOrBlankNode::NamedNode(iri.clone()),
            None => NamedOrBlankNode::BlankNode(b),
        },
        s => s,
    };
    let object = match t.object {
        Term::BlankNode(b) => match iris.get(&b) {
            Some(iri) => Term::NamedNode(iri.clone()),
            None => Term::BlankNode(b),
        },
        o => o,
    };
    Triple::new(subject, t.predicate, object)
}

/// The final colour of every node: refined per component to a stable
/// partition, then individualized until each node of a component is alone
/// in its colour.
fn color_nodes(n: usize, edges: &[Edge]) -> Vec<Color> {
    // Components by union-find over blank-to-blank edges.
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    let mut incident: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, e) in edges.iter().enumerate() {
        if let End::Blank(s) = e.subject {
            incident[s].push(i);
        }
        if let End::Blank(o) = e.object
            && !matches!(e.subject, End::Blank(s) if s == o)
        {
            incident[o].push(i);
        }
        if let (End::Blank(s), End::Blank(o)) = (e.subject, e.object) {
            let (a, b) = (find(&mut parent, s), find(&mut parent, o));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut components: HashMap<usize, Vec<usize>> = HashMap::new();
    for v in 0..n {
        let root = find(&mut parent, v);
        components.entry(root).or_default().push(v);
    }
    let mut colors = vec![hash16(&[b"blank"]); n];
    let mut scratch = Scratch::default();
    for members in components.values() {
        refine(members, edges, &incident, &mut colors, &mut scratch);
        let mut step: u64 = 0;
        while let Some(v) = first_tied(members, &colors) {
            colors[v] = hash16(&[b"individual", &colors[v], &step.to_be_bytes()]);
            step += 1;
            refine(members, edges, &incident, &mut colors, &mut scratch);
        }
        name_component(members, edges, &incident, &mut colors);
    }
    colors
}

/// Replaces the colours of one discretely coloured component with names
/// that cover the whole component: a stable partition only says that
/// colours carry as many hops as the rounds that ran, so two components
/// differing further out would otherwise share names. The nodes are ranked
/// by colour (a label-free order), every triple of the component is written
/// with ranks, and each node's name hashes that text with its rank.
fn name_component(
    members: &[usize],
    edges: &[Edge],
    incident: &[Vec<usize>],
    colors: &mut [Color],
) {
    let mut ranked: Vec<(Color, usize)> = members.iter().map(|&v| (colors[v], v)).collect();
    ranked.sort_unstable();
    let mut rank = HashMap::with_capacity(members.len());
    for (r, &(_, v)) in ranked.iter().enumerate() {
        rank.insert(v, r as u64);
    }
    let mut edge_ids: Vec<usize> = members
        .iter()
        .flat_map(|&v| incident[v].iter().copied())
        .collect();
    edge_ids.sort_unstable();
    edge_ids.dedup();
    let end_bytes = |end: End| -> [u8; 17] {
        let mut out = [0; 17];
        match end {
            End::Blank(x) => {
                out[0] = b'b';
                out[1..9].copy_from_slice(&rank.get(&x).copied().unwrap_or(u64::MAX).to_be_bytes());
            }
            End::Fixed(c) => {
                out[0] = b't';
                out[1..].copy_from_slice(&c);
            }
        }
        out
    };
    let mut rows: Vec<[u8; 50]> = edge_ids
        .iter()
        .map(|&e| {
            let edge = &edges[e];
            let mut row = [0; 50];
            row[..17].copy_from_slice(&end_bytes(edge.subject));
            row[17..33].copy_from_slice(&edge.predicate);
            row[33..].copy_from_slice(&end_bytes(edge.object));
            row
        })
        .collect();
    rows.sort_unstable();
    let mut h = Sha256::new();
    h.update(b"component");
    for row in &rows {
        h.update(row);
    }
    let component: [u8; 32] = h.finalize().into();
    for (r, &(_, v)) in ranked.iter().enumerate() {
        colors[v] = hash16(&[b"node", &component, &(r as u64).to_be_bytes()]);
    }
}

#[derive(Default)]
struct Scratch {
    items: Vec<[u8; 33]>,
    next: Vec<Color>,
    distinct: Vec<Color>,
}

fn distinct_count(members: &[usize], colors: &[Color], distinct: &mut Vec<Color>) -> usize {
    distinct.clear();
    distinct.extend(members.iter().map(|&v| colors[v]));
    distinct.sort_unstable();
    distinct.dedup();
    distinct.len()
}

/// Colour refinement of one component until the partition stops changing.
/// The previous colour is part of the new one, so partitions only refine
/// and the loop ends after at most `members.len()` rounds (cycles too).
fn refine(
    members: &[usize],
    edges: &[Edge],
    incident: &[Vec<usize>],
    colors: &mut [Color],
    s: &mut Scratch,
) {
    let mut classes = distinct_count(members, colors, &mut s.distinct);
    loop {
        s.next.clear();
        for &v in members {
            s.items.clear();
            for &e in &incident[v] {
                let edge = &edges[e];
                let end_color = |end: End| match end {
                    End::Blank(x) => colors[x],
                    End::Fixed(c) => c,
                };
                if matches!(edge.subject, End::Blank(x) if x == v) {
                    s.items
                        .push(item(b'>', &edge.predicate, &end_color(edge.object)));
                }
                if matches!(edge.object, End::Blank(x) if x == v) {
                    s.items
                        .push(item(b'<', &edge.predicate, &end_color(edge.subject)));
                }
            }
            s.items.sort_unstable();
            let mut h = Sha256::new();
            h.update(colors[v]);
            for it in &s.items {
                h.update(it);
            }
            let full: [u8; 32] = h.finalize().into();
            let mut c = [0; 16];
            c.copy_from_slice(&full[..16]);
            s.next.push(c);
        }
        for (&v, c) in members.iter().zip(&s.next) {
            colors[v] = *c;
        }
        let now = distinct_count(members, colors, &mut s.distinct);
        if now == classes {
            return;
        }
        classes = now;
    }
}

fn item(dir: u8, predicate: &Color, other: &Color) -> [u8; 33] {
    let mut out = [0; 33];
    out[0] = dir;
    out[1..17].copy_from_slice(predicate);
    out[17..].copy_from_slice(other);
    out
}

/// A node of the smallest colour that more than one member shares, the
/// lowest-indexed of them; `None` when every colour is unique.
fn first_tied(members: &[usize], colors: &[Color]) -> Option<usize> {
    let mut by_color: Vec<(Color, usize)> = members.iter().map(|&v| (colors[v], v)).collect();
    by_color.sort_unstable();
    by_color
        .windows(2)
        .find(|w| w[0].0 == w[1].0)
        .map(|w| w[0].1)
}
