//! Shared plans learned by observing two people (seed 002 IV-D): each
//! recognized action becomes a step performed by the role of the person
//! who did it (roles are named after the people watched, "robert",
//! "larry", to be replaced by the robot and its partner at execution),
//! with the objects as arguments; each step depends on the one before,
//! since that is the order the people were seen to keep.

use super::matcher::Recognition;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::items::{Item, Label, PlanStep, Role, SharedPlan};
use oxigraph::model::{NamedNode, Term, Triple};

/// The shared plan item of `steps` (in the order seen) at `iri`, labelled
/// `name`; object ids become IRIs under `base`; `credit` is added as
/// `prov:wasAttributedTo`. `None` when no step was recognized.
pub fn plan_from(
    steps: &[Recognition],
    iri: &NamedNode,
    name: &str,
    base: &str,
    credit: Option<&NamedNode>,
    genid: &str,
) -> Option<CanonicalGraph> {
    if steps.is_empty() {
        return None;
    }
    let mut roles: Vec<Role> = Vec::new();
    for s in steps {
        if !roles.iter().any(|r| r.name == s.agent) {
            roles.push(Role::new(iri, &s.agent));
        }
    }
    let plan_steps = steps
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let order = i as i64 + 1;
            PlanStep {
                iri: PlanStep::iri_for(iri, order),
                order,
                invokes: s.action.clone(),
                performed_by: Role::new(iri, &s.agent).iri,
                arguments: s
                    .arguments
                    .iter()
                    .filter_map(|(_, id)| NamedNode::new(format!("{base}{id}")).ok())
                    .map(Term::NamedNode)
                    .collect(),
                depends_on: if i == 0 {
                    Vec::new()
                } else {
                    vec![PlanStep::iri_for(iri, order - 1)]
                },
            }
        })
        .collect();
    let mut other = Vec::new();
    if let Some(member) = credit {
        other.push(Triple::new(
            iri.clone(),
            NamedNode::new_unchecked("http://www.w3.org/ns/prov#wasAttributedTo"),
            member.clone(),
        ));
    }
    let plan = SharedPlan {
        iri: iri.clone(),
        labels: vec![Label::tagged(name, "en")],
        roles,
        steps: plan_steps,
        other: CanonicalGraph::from_triples(other, genid),
    };
    Some(Item::Plan(plan).to_graph(genid))
}
