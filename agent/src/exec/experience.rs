//! Experiences (SPEC section 11, seed 004): every executed skill becomes
//! a `kb:Situation` item staged for the next sync, and before a skill the
//! robot retrieves the stored situations of the same skill ranked by
//! Wu-Palmer similarity with part matching over the class taxonomy.
//!
//! Similarity follows SkillMaN: simple entities (participants) compare by
//! `ln(2 depth(lca) / (depth(a) + depth(b)))` over the ontology's class
//! hierarchy (depth = number of superclasses, the class included; `lca`
//! the deepest common superclass); a situation is a compound entity, so
//! each of the query's parts is matched to the stored part that maximizes
//! the score and the scores are summed (0 is identical, lower is further).
//! Filtering by skill first keeps retrieval to the situations that matter.

use super::motion::{Dmp, Effort};
use super::sim::GraspType;
use super::skills::local_name;
use crate::kb::{Kb, KbError};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{ItemId, ItemKind, ItemRef};
use fleetkb_core::items::{Outcome, Situation};
use fleetkb_core::ontology::Ontology;
use fleetkb_core::vocab::{kb, prov, rdf, rdfs, xsd};
use oxigraph::model::{Literal, NamedNode, Term, Triple};
use std::collections::{BTreeSet, HashMap};

/// What a robot records of one execution.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// The skill (the action the request selected).
    pub skill: NamedNode,
    /// The robot's member id.
    pub robot: String,
    /// Its platform.
    pub platform: String,
    /// Participants: IRI and class IRI.
    pub participants: Vec<(NamedNode, Option<NamedNode>)>,
    /// Relations between participants the robot's model held (can isIn drawer).
    pub relations: Vec<Triple>,
    /// How it ended.
    pub outcome: Outcome,
    /// The grasp it used, if it grasped.
    pub grasp: Option<GraspType>,
    /// The planning effort.
    pub effort: Effort,
    /// The motion, learned from the executed trajectory.
    pub motion: Option<Dmp>,
    /// Why it failed, in words.
    pub reason: Option<String>,
    /// `prov:generatedAtTime`, RFC 3339.
    pub time: String,
}

impl Record {
    /// The item's triples with `root` as its root.
    pub fn triples(&self, root: &NamedNode, performer: &NamedNode) -> Vec<Triple> {
        let mut out = Vec::new();
        let mut add = |s: &NamedNode, p: &str, o: Term| {
            out.push(Triple::new(s.clone(), NamedNode::new_unchecked(p), o));
        };
        add(
            root,
            rdf::TYPE,
            NamedNode::new_unchecked(kb::SITUATION).into(),
        );
        add(root, kb::SKILL, self.skill.clone().into());
        add(root, kb::PERFORMED_BY, performer.clone().into());
        add(
            root,
            kb::ON_PLATFORM,
            Literal::new_simple_literal(&self.platform).into(),
        );
        let outcome = match self.outcome {
            Outcome::Success => kb::SUCCESS,
            Outcome::Failure => kb::FAILURE,
        };
        add(root, kb::OUTCOME, NamedNode::new_unchecked(outcome).into());
        let typed = |v: String, t: &str| -> Term {
            Literal::new_typed_literal(v, NamedNode::new_unchecked(t)).into()
        };
        add(
            root,
            prov::GENERATED_AT_TIME,
            typed(self.time.clone(), xsd::DATE_TIME),
        );
        for (p, class) in &self.participants {
            add(root, kb::PARTICIPANT, p.clone().into());
            if let Some(c) = class {
                add(p, rdf::TYPE, c.clone().into());
            }
        }
        if let Some(g) = self.grasp {
            add(
                root,
                kb::GRASP_TYPE,
                NamedNode::new_unchecked(g.iri()).into(),
            );
        }
        add(
            root,
            kb::COLLISION_CHECKS,
            typed(self.effort.collision_checks.to_string(), xsd::INTEGER),
        );
        add(
            root,
            kb::IK_SOLVES,
            typed(self.effort.ik_solves.to_string(), xsd::INTEGER),
        );
        add(
            root,
            kb::PLANNING_TIME,
            typed(
                format!("{:.3}", self.effort.micros as f64 / 1000.0),
                xsd::DECIMAL,
            ),
        );
        if let Some(m) = &self.motion
            && let Ok(json) = serde_json::to_string(m)
        {
            add(root, kb::MOTION, Literal::new_simple_literal(json).into());
        }
        if let Some(r) = &self.reason {
            add(
                root,
                rdfs::COMMENT,
                Literal::new_language_tagged_literal_unchecked(r, "en").into(),
            );
        }
        out.extend(self.relations.iter().cloned());
        out
    }

    /// Stages the record as a new experiences item, named
    /// `{robot}-{skill}-{n}` with the first free `n`; returns its id.
    pub fn stage(&self, kb: &mut Kb) -> Result<ItemRef, KbError> {
        let base = kb.config().graph_base.clone();
        let stem = format!("{}-{}", self.robot, slug(local_name(self.skill.as_str())));
        let mut n = 1;
        let item = loop {
            let id = ItemId::new(&format!("{stem}-{n}"))?;
            let item = ItemRef::new(ItemKind::Experiences, id);
            if kb.item(&item).is_none() && !kb.synced().contains_key(&item) {
                break item;
            }
            n += 1;
        };
        let root = NamedNode::new_unchecked(base.item_graph(&item));
        let performer =
            NamedNode::new_unchecked(format!("{}members/{}", base.as_str(), self.robot));
        let graph =
            CanonicalGraph::from_triples(self.triples(&root, &performer), &base.genid_prefix());
        kb.stage_put(ItemKind::Experiences, &item.id, graph)?;
        Ok(item)
    }
}

fn slug(s: &str) -> String {
    let out: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    out.trim_matches('-').to_owned()
}

/// One stored situation, as retrieval sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Stored {
    /// The situation's IRI.
    pub iri: String,
    /// The skill's IRI.
    pub skill: String,
    /// The performer's IRI.
    pub performer: String,
    /// The performer's platform, when recorded.
    pub platform: Option<String>,
    /// How it ended.
    pub outcome: Outcome,
    /// The grasp used.
    pub grasp: Option<GraspType>,
    /// Participant classes (IRIs), one per typed participant.
    pub classes: Vec<String>,
    /// The stored motion.
    pub motion: Option<Dmp>,
}

impl Stored {
    /// Reads a situation item; `None` when it is not one.
    pub fn from_graph(graph: &CanonicalGraph) -> Option<Stored> {
        let s = Situation::from_graph(graph).ok()?;
        let triples = s.other.triples();
        let root = s.iri.as_str();
        let value = |p: &str| {
            triples
                .iter()
                .find(|t| t.subject.to_string() == format!("<{root}>") && t.predicate.as_str() == p)
                .map(|t| t.object.clone())
        };
        let grasp = match value(kb::GRASP_TYPE) {
            Some(Term::NamedNode(n)) => GraspType::from_iri(n.as_str()),
            _ => None,
        };
        let literal = |p: &str| match value(p) {
            Some(Term::Literal(l)) => Some(l.value().to_owned()),
            _ => None,
        };
        let participants: BTreeSet<String> = s
            .participants
            .iter()
            .map(|p| format!("<{}>", p.as_str()))
            .collect();
        let mut classes: Vec<String> = triples
            .iter()
            .filter(|t| {
                t.predicate.as_str() == rdf::TYPE && participants.contains(&t.subject.to_string())
            })
            .filter_map(|t| match &t.object {
                Term::NamedNode(c) => Some(c.as_str().to_owned()),
                _ => None,
            })
            .collect();
        classes.sort();
        Some(Stored {
            iri: root.to_owned(),
            skill: s.skill.as_str().to_owned(),
            performer: s.performed_by.as_str().to_owned(),
            platform: literal(kb::ON_PLATFORM),
            outcome: s.outcome,
            grasp,
            classes,
            motion: literal(kb::MOTION).and_then(|j| serde_json::from_str(&j).ok()),
        })
    }
}

/// The class taxonomy Wu-Palmer similarity runs over: every pair of the
/// bundled ontology's classes scored once, so a comparison is a lookup.
#[derive(Debug, Default)]
pub struct Taxonomy {
    index: HashMap<String, usize>,
    depth: Vec<usize>,
    /// `ln(wu_palmer)` of every pair, row-major.
    score: Vec<f64>,
}

impl Taxonomy {
    /// The bundled ontology's hierarchy, built once.
    pub fn bundled() -> &'static Taxonomy {
        static T: std::sync::OnceLock<Taxonomy> = std::sync::OnceLock::new();
        T.get_or_init(|| Taxonomy::of(Ontology::bundled()))
    }

    /// The hierarchy of an ontology.
    pub fn of(ont: &Ontology) -> Taxonomy {
        let classes: Vec<&str> = ont.classes().collect();
        let index: HashMap<String, usize> = classes
            .iter()
            .enumerate()
            .map(|(i, c)| ((*c).to_owned(), i))
            .collect();
        // Superclasses (itself included) that are not also subclasses:
        // equivalent classes count once.
        let ancestors: Vec<BTreeSet<usize>> = classes
            .iter()
            .map(|c| {
                ont.superclasses(c)
                    .into_iter()
                    .filter(|s| s == c || !ont.is_subclass_of(s, c))
                    .filter_map(|s| index.get(s).copied())
                    .collect()
            })
            .collect();
        let depth: Vec<usize> = ancestors.iter().map(BTreeSet::len).collect();
        let n = classes.len();
        let mut score = vec![0.0; n * n];
        for a in 0..n {
            for b in 0..n {
                let wp = if a == b {
                    1.0
                } else {
                    let lca = ancestors[a]
                        .intersection(&ancestors[b])
                        .map(|&c| depth[c])
                        .max()
                        .unwrap_or(0);
                    (2 * lca + 1) as f64 / (depth[a] + depth[b] + 1) as f64
                };
                score[a * n + b] = wp.ln();
            }
        }
        Taxonomy {
            index,
            depth,
            score,
        }
    }

    /// The index of a class (`None`: not in the ontology).
    pub fn id(&self, class: &str) -> Option<usize> {
        self.index.get(class).copied()
    }

    /// `ln(wu_palmer)` of two class indices. A class outside the ontology
    /// sits under a virtual root (depth 0) with depth 1: a stranger to
    /// every class, itself included (names are not compared).
    fn ln_wp(&self, a: Option<usize>, b: Option<usize>) -> f64 {
        let n = self.depth.len();
        match (a, b) {
            (Some(a), Some(b)) => self.score[a * n + b],
            (Some(x), None) | (None, Some(x)) => (1.0 / (self.depth[x] + 2) as f64).ln(),
            (None, None) => (1.0f64 / 3.0).ln(),
        }
    }

    /// Wu-Palmer similarity of two classes, in (0, 1] (1 when equal;
    /// classes with no common superclass share the virtual root, depth 0,
    /// so they score a small positive value rather than zero).
    pub fn wu_palmer(&self, a: &str, b: &str) -> f64 {
        if a == b {
            return 1.0;
        }
        self.ln_wp(self.id(a), self.id(b)).exp()
    }

    /// SkillMaN's situation similarity: for each query part, the best
    /// `ln(wu_palmer)` against the stored parts, summed (0 = identical).
    pub fn similarity(&self, query: &[String], stored: &[String]) -> f64 {
        let q: Vec<Option<usize>> = query.iter().map(|c| self.id(c)).collect();
        let s: Vec<Option<usize>> = stored.iter().map(|c| self.id(c)).collect();
        self.similarity_ids(&q, &s)
    }

    /// [`Taxonomy::similarity`] over class indices.
    pub fn similarity_ids(&self, query: &[Option<usize>], stored: &[Option<usize>]) -> f64 {
        query
            .iter()
            .map(|&q| {
                stored
                    .iter()
                    .map(|&s| self.ln_wp(q, s))
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .map(|s| if s.is_finite() { s } else { -10.0 })
            .sum()
    }
}

/// The stored situations, indexed by skill.
#[derive(Debug, Default)]
pub struct Library {
    /// Every stored situation.
    pub situations: Vec<Stored>,
    /// Each situation's participant classes as taxonomy indices.
    parts: Vec<Vec<Option<usize>>>,
    by_skill: HashMap<String, Vec<usize>>,
}

impl Library {
    /// Every experiences item the robot has (staged over synced).
    pub fn from_kb(kb: &Kb) -> Library {
        let mut lib = Library::default();
        for graph in super::items_of(kb, ItemKind::Experiences) {
            if let Some(s) = Stored::from_graph(graph) {
                lib.push(s);
            }
        }
        lib
    }

    /// Adds one situation.
    pub fn push(&mut self, s: Stored) {
        self.by_skill
            .entry(s.skill.clone())
            .or_default()
            .push(self.situations.len());
        let t = Taxonomy::bundled();
        self.parts.push(s.classes.iter().map(|c| t.id(c)).collect());
        self.situations.push(s);
    }

    /// The situations of `skill`, most similar to `classes` first (ties:
    /// successes first, then in the order they were added, which
    /// [`Library::from_kb`] makes the items' order), with their scores,
    /// over the bundled taxonomy.
    pub fn retrieve(&self, skill: &str, classes: &[String]) -> Vec<(f64, &Stored)> {
        let taxonomy = Taxonomy::bundled();
        let query: Vec<Option<usize>> = classes.iter().map(|c| taxonomy.id(c)).collect();
        let mut scored: Vec<(f64, bool, usize)> = self
            .by_skill
            .get(skill)
            .into_iter()
            .flatten()
            .map(|&i| {
                (
                    taxonomy.similarity_ids(&query, &self.parts[i]),
                    self.situations[i].outcome != Outcome::Success,
                    i,
                )
            })
            .collect();
        scored.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        scored
            .into_iter()
            .map(|(score, _, i)| (score, &self.situations[i]))
            .collect()
    }

    /// The grasp types to try, in order, given the retrieved situations:
    /// the ones that worked in the most similar situations first, then
    /// untried ones in `default` order, then the ones that failed.
    pub fn grasp_order(ranked: &[(f64, &Stored)], default: &[GraspType]) -> Vec<GraspType> {
        let mut worked = Vec::new();
        let mut failed = Vec::new();
        for (_, s) in ranked {
            let Some(g) = s.grasp else { continue };
            let list = if s.outcome == Outcome::Success {
                &mut worked
            } else {
                &mut failed
            };
            if !list.contains(&g) {
                list.push(g);
            }
        }
        let mut order: Vec<GraspType> = worked.clone();
        order.extend(
            default
                .iter()
                .filter(|g| !worked.contains(g) && !failed.contains(g)),
        );
        order.extend(failed.iter().filter(|g| !worked.contains(g)));
        order
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn k(local: &str) -> String {
        kb::iri(local)
    }

    #[test]
    fn wu_palmer_ranks_a_sibling_class_above_a_stranger() {
        let t = Taxonomy::bundled();
        assert_eq!(t.wu_palmer(&k("Can"), &k("Can")), 1.0);
        let sibling = t.wu_palmer(&k("Can"), &k("Bottle"));
        let stranger = t.wu_palmer(&k("Can"), &k("Table"));
        assert!(sibling > stranger, "{sibling} vs {stranger}");
    }

    #[test]
    fn part_matching_prefers_the_situation_with_the_same_parts() {
        let t = Taxonomy::bundled();
        let q = [k("Can"), k("Drawer")];
        let same = t.similarity(&q, &[k("Drawer"), k("Can")]);
        let other = t.similarity(&q, &[k("Can"), k("Table")]);
        assert_eq!(same, 0.0);
        assert!(other < same);
    }

    #[test]
    fn the_grasp_that_worked_comes_first_and_the_one_that_failed_last() {
        let s = |g, outcome| Stored {
            iri: String::new(),
            skill: String::new(),
            performer: String::new(),
            platform: None,
            outcome,
            grasp: Some(g),
            classes: Vec::new(),
            motion: None,
        };
        let a = s(GraspType::Side, Outcome::Failure);
        let b = s(GraspType::Top, Outcome::Success);
        let order = Library::grasp_order(&[(0.0, &a), (0.0, &b)], &GraspType::ALL);
        assert_eq!(order, [GraspType::Top, GraspType::Side]);
        assert_eq!(Library::grasp_order(&[], &GraspType::ALL), GraspType::ALL);
    }
}
