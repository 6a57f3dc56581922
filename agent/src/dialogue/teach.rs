//! Teaching forms: what people teach becomes items staged for the next
//! sync, validated like any other change and credited to the robot
//! (`prov:wasAttributedTo`), so every robot of the fleet understands it
//! after its next sync.
//!
//! - composite actions explained step by step (seed 002 IV-C): an unknown
//!   order, its steps as orders, "It is finished" → an actions item;
//! - shared plans told step by step with their roles (seed 002 IV-D) →
//!   a plans item, each step depending on the one before;
//! - "X is like Y" (seed 000, Algorithm 4: a new trigger on the known
//!   action; Algorithm 5: a new class equivalent to the known one) and
//!   "X is a kind of Y" (a subclass) → an ontology item per taught class;
//! - naming (seed 001, section 5.1): "This is a mug.", the robot's
//!   recursive "What is a X?" until a known class is reached.

use super::interpret::article;
use super::lexicon::{self, ActionDef};
use super::parse::{Clause, Group, Parsed};
use super::speak;
use super::{DialogueError, GroundedOrder, Mode, Pending, Reply, RoleBinding, Session};
use crate::kb::Kb;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{ItemId, ItemKind, ItemRef};
use fleetkb_core::items::{
    Action, ActionStep, Item, Label, Parameter, PlanStep, Role, SharedPlan, Trigger,
};
use fleetkb_core::vocab::{owl, rdf, rdfs};
use oxigraph::model::{Literal, NamedNode, NamedOrBlankNode, Term, Triple};

const ATTRIBUTED: &str = "http://www.w3.org/ns/prov#wasAttributedTo";

/// A name as an item id and IRI segment: lower-case words joined by '-'.
pub(crate) fn slug(words: &str) -> String {
    let mut out = String::new();
    for c in words.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') && !out.is_empty() {
            out.push('-');
        }
    }
    out.trim_end_matches('-').to_owned()
}

/// `new` with the `prov:wasAttributedTo` of `old` on the subjects `new`
/// describes: an item taught again (a plan told with one more step) keeps
/// the credit of whoever taught it first, beside the robot's own.
fn keep_credits(old: Option<&CanonicalGraph>, new: CanonicalGraph, genid: &str) -> CanonicalGraph {
    let Some(old) = old else {
        return new;
    };
    let mut triples = new.triples();
    let subjects: std::collections::HashSet<_> =
        triples.iter().map(|t| t.subject.clone()).collect();
    let credits: Vec<Triple> = old
        .triples()
        .into_iter()
        .filter(|t| t.predicate.as_str() == ATTRIBUTED && subjects.contains(&t.subject))
        .filter(|t| !triples.contains(t))
        .collect();
    if credits.is_empty() {
        return new;
    }
    triples.extend(credits);
    CanonicalGraph::from_triples(triples, genid)
}

/// "cranfield assembly" → "CranfieldAssembly".
fn camel(words: &str) -> String {
    words
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(speak::capitalized)
        .collect()
}

fn nn(iri: String) -> Result<NamedNode, DialogueError> {
    NamedNode::new(iri).map_err(|e| DialogueError::Query(e.to_string()))
}

impl Session {
    /// `prov:wasAttributedTo` the robot as a fleet member,
    /// `{graph_base}members/{robot}` (the fleet's convention, docs/demo.md).
    pub(crate) fn attribution(&self, subject: &NamedNode) -> Option<Triple> {
        let robot = NamedNode::new(format!("{}members/{}", self.graph_base, self.me)).ok()?;
        Some(Triple::new(
            subject.clone(),
            NamedNode::new_unchecked(ATTRIBUTED),
            robot,
        ))
    }

    pub(crate) fn stage(
        &mut self,
        kb: &mut Kb,
        kind: ItemKind,
        id: &str,
        graph: CanonicalGraph,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let id = ItemId::new(id).map_err(|e| DialogueError::Query(e.to_string()))?;
        let r = ItemRef::new(kind, id.clone());
        let genid = kb.config().graph_base.genid_prefix();
        let graph = keep_credits(kb.item(&r), graph, &genid);
        kb.stage_put(kind, &id, graph)?;
        if !reply.staged.contains(&r) {
            reply.staged.push(r);
        }
        Ok(())
    }

    /// Teaches a class (a new one named `noun`, or adds to a taught one):
    /// its label in the speaker's language, and `extra` triples about it.
    fn teach_class(
        &mut self,
        kb: &mut Kb,
        noun: &str,
        extra: &[(&str, Term)],
        reply: &mut Reply,
    ) -> Result<Term, DialogueError> {
        let class = match self.lexicon().class(kb, noun)? {
            Some(Term::NamedNode(c)) => c,
            _ => nn(format!("{}classes/{}", self.entity_base, camel(noun)))?,
        };
        let id = format!("taught-{}", slug(noun));
        let item = ItemRef::new(
            ItemKind::Ontology,
            ItemId::new(&id).map_err(|e| DialogueError::Query(e.to_string()))?,
        );
        let mut triples: Vec<Triple> = kb
            .item(&item)
            .map(CanonicalGraph::triples)
            .unwrap_or_default();
        let s = NamedOrBlankNode::NamedNode(class.clone());
        let mut add = |p: &str, o: Term| {
            let t = Triple::new(s.clone(), NamedNode::new_unchecked(p), o);
            if !triples.contains(&t) {
                triples.push(t);
            }
        };
        if !class.as_str().starts_with(fleetkb_core::vocab::kb::NS) {
            add(
                rdf::TYPE,
                Term::NamedNode(NamedNode::new_unchecked(owl::CLASS)),
            );
            add(
                rdfs::LABEL,
                Literal::new_language_tagged_literal_unchecked(noun, &self.lang).into(),
            );
        }
        for (p, o) in extra {
            add(p, o.clone());
        }
        if let Some(t) = self.attribution(&class)
            && !triples.contains(&t)
        {
            triples.push(t);
        }
        let graph = CanonicalGraph::from_triples(triples, &kb.config().graph_base.genid_prefix());
        self.stage(kb, ItemKind::Ontology, &id, graph, reply)?;
        Ok(Term::NamedNode(class))
    }

    /// "X is like Y": a new trigger on a known action (Algorithm 4), or a
    /// class equivalent to a known one (Algorithm 5).
    pub(crate) fn like(
        &mut self,
        kb: &mut Kb,
        new: &[String],
        known: &[String],
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        self.mode = Mode::Listening;
        let lex = self.lexicon();
        let known_words = known.join(" ");
        if let Some(c) = lex.class(kb, &known_words)? {
            let noun = new.join(" ");
            self.teach_class(kb, &noun, &[(owl::EQUIVALENT_CLASS, c)], reply)?;
            reply.say("Understood.");
            return Ok(());
        }
        // Algorithm 4: the known side is a request (verb, target).
        let library = lexicon::actions(kb)?;
        let (Some(kverb), Some(nverb)) = (known.first(), new.first()) else {
            reply.say("I don't understand what is like what.");
            return Ok(());
        };
        let ktarget = known[1..].join(" ");
        let forms = lexicon::lemmas(kverb);
        let found = library.iter().find(|a| {
            a.triggers.iter().any(|(v, t)| {
                forms.contains(v)
                    && match t {
                        None => ktarget.is_empty(),
                        Some(Term::Literal(l)) => l.value().eq_ignore_ascii_case(&ktarget),
                        Some(t) => speak::local_words(t) == ktarget,
                    }
            })
        });
        let found = found.or_else(|| {
            library
                .iter()
                .find(|a| forms.iter().any(|f| a.words.contains(f)))
        });
        let Some(action) = found.cloned() else {
            reply.say(format!("I am sorry, I don't know what {known_words} is."));
            return Ok(());
        };
        let ntarget = new[1..].join(" ");
        let target = if ntarget.is_empty() {
            None
        } else {
            Some(match lex.class(kb, &ntarget)? {
                Some(c) => c,
                None => Literal::new_simple_literal(&ntarget).into(),
            })
        };
        let Some((id, mut a)) = self.action_item(kb, &action)? else {
            reply.say(format!(
                "I cannot change {}: it is not one of the fleet's action items.",
                action.label
            ));
            return Ok(());
        };
        a.triggers.push(Trigger {
            verb: Literal::new_simple_literal(nverb).into(),
            target,
        });
        self.credit(&mut a.other, &a.iri.clone(), kb);
        let graph = Item::Action(a).to_graph(&kb.config().graph_base.genid_prefix());
        self.stage(kb, ItemKind::Actions, &id, graph, reply)?;
        reply.say("Understood.");
        Ok(())
    }

    fn credit(&self, other: &mut CanonicalGraph, subject: &NamedNode, kb: &Kb) {
        if let Some(t) = self.attribution(subject) {
            let mut ts = other.triples();
            if !ts.contains(&t) {
                ts.push(t);
            }
            *other = CanonicalGraph::from_triples(ts, &kb.config().graph_base.genid_prefix());
        }
    }

    /// The actions item holding an action, and its typed view.
    fn action_item(
        &self,
        kb: &Kb,
        action: &ActionDef,
    ) -> Result<Option<(String, Action)>, DialogueError> {
        let refs: Vec<ItemRef> = kb
            .synced()
            .keys()
            .chain(kb.staged().keys())
            .filter(|r| r.kind == ItemKind::Actions)
            .cloned()
            .collect();
        for r in refs {
            let Some(g) = kb.item(&r) else { continue };
            if let Ok(a) = Action::from_graph(g)
                && a.iri == action.iri
            {
                return Ok(Some((r.id.to_string(), a)));
            }
        }
        Ok(None)
    }

    /// "A mug is a kind of tableware."
    pub(crate) fn kind_of(
        &mut self,
        kb: &mut Kb,
        new: &Group,
        known: &Group,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        self.mode = Mode::Listening;
        self.subclass_of(kb, &new.words.join(" "), &known.words.join(" "), reply)
    }

    /// `noun` is a kind of `parent`; asks "What is a {parent}?" while the
    /// parent is unknown (seed 001, figure 11).
    fn subclass_of(
        &mut self,
        kb: &mut Kb,
        noun: &str,
        parent: &str,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let (parent_class, known) = match self.lexicon().class(kb, parent)? {
            Some(c) => (c, true),
            None => (self.teach_class(kb, parent, &[], reply)?, false),
        };
        self.teach_class(
            kb,
            noun,
            &[(rdfs::SUB_CLASS_OF, parent_class.clone())],
            reply,
        )?;
        if known {
            reply.say("Ok.");
        } else {
            reply.say(format!("What is {}?", article(parent)));
            reply.asks = true;
            self.pending = Some(Pending::Parent {
                class: parent_class,
            });
        }
        Ok(())
    }

    /// "This is a mug." / "This is \"Rosie's mug\"." while pointing.
    pub(crate) fn naming(
        &mut self,
        kb: &mut Kb,
        p: &Parsed,
        subject: &Group,
        what: &Group,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let Ok(object) = self.one(kb, p, 0, subject, reply)? else {
            return Ok(());
        };
        if let Some(name) = &what.name {
            return self.name_object(kb, &object, name, reply);
        }
        self.type_object(kb, &object, &what.words.join(" "), reply)
    }

    fn name_object(
        &mut self,
        kb: &mut Kb,
        object: &Term,
        name: &str,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let label: Term = Literal::new_simple_literal(name).into();
        self.state(
            kb,
            &[(
                object.clone(),
                Term::NamedNode(NamedNode::new_unchecked(rdfs::LABEL)),
                label,
            )],
            true,
            reply,
        )?;
        reply.say(format!("What kind of object is \"{name}\"?"));
        reply.asks = true;
        self.pending = Some(Pending::KindOf {
            object: object.clone(),
        });
        Ok(())
    }

    fn type_object(
        &mut self,
        kb: &mut Kb,
        object: &Term,
        noun: &str,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let (class, known) = match self.lexicon().class(kb, noun)? {
            Some(c) => (c, true),
            None => (self.teach_class(kb, noun, &[], reply)?, false),
        };
        self.state(
            kb,
            &[(
                object.clone(),
                Term::NamedNode(NamedNode::new_unchecked(rdf::TYPE)),
                class.clone(),
            )],
            true,
            reply,
        )?;
        if known {
            reply.say("Ok.");
        } else {
            reply.say(format!("What is {}?", article(noun)));
            reply.asks = true;
            self.pending = Some(Pending::Parent { class });
        }
        Ok(())
    }

    /// The robot starts naming an object: "What is the name of ...?"
    pub(crate) fn ask_name(
        &mut self,
        kb: &mut Kb,
        object: &Term,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        // "the white physical object on the table": colour, class, support.
        let mut what = speak::name(kb, &self.model, &self.lang, object)?;
        let colour = kb.find(
            &self.model,
            &["?c"],
            &[&format!("{object} kb:hasColor ?c")],
            &[],
        )?;
        if let Some(c) = colour
            .into_iter()
            .filter_map(|b| b.get("c").cloned())
            .next()
            && let Some(rest) = what.strip_prefix("the ")
        {
            what = format!(
                "the {} {rest}",
                speak::label(kb, &self.model, &self.lang, &c)?
            );
        }
        let on = kb.find(
            &self.model,
            &["?s"],
            &[&format!("{object} kb:isOn ?s")],
            &[],
        )?;
        if let Some(s) = on.into_iter().filter_map(|b| b.get("s").cloned()).next() {
            what = format!(
                "{what} on {}",
                speak::name(kb, &self.model, &self.lang, &s)?
            );
        }
        reply.say(format!("What is the name of {what}?"));
        reply.asks = true;
        self.mention(object);
        self.pending = Some(Pending::Name {
            object: object.clone(),
        });
        Ok(())
    }

    /// The answer to a naming question.
    pub(crate) fn answer_teaching(
        &mut self,
        kb: &mut Kb,
        pending: Pending,
        p: Parsed,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let words = match &p.clause {
            Clause::Fragment(g) => g.name.clone().unwrap_or_else(|| g.words.join(" ")),
            Clause::Order { actor: None, words } => words.join(" "),
            Clause::KindOf { known, .. } => known.words.join(" "),
            _ => return self.hear(kb, p, reply),
        };
        match pending {
            Pending::Name { object } => self.name_object(kb, &object, &words, reply),
            Pending::KindOf { object } => self.type_object(kb, &object, &words, reply),
            Pending::Parent { class } => {
                let noun = speak::label(kb, &self.model, &self.lang, &class)?;
                self.subclass_of(kb, &noun, &words, reply)
            }
            Pending::PlanRole { order, roles } => {
                let said = words.to_lowercase();
                let mine = match said.as_str() {
                    "you" | "you start" => Some(0),
                    _ => roles.iter().position(|(n, _)| *n == said),
                };
                match mine {
                    Some(i) => self.bind_roles(order, roles, i, reply),
                    None => {
                        let names: Vec<String> = roles.iter().map(|(n, _)| n.clone()).collect();
                        reply.say(format!(
                            "Please choose {}.",
                            super::interpret::or_list(&names)
                        ));
                        reply.asks = true;
                        self.pending = Some(Pending::PlanRole { order, roles });
                    }
                }
                Ok(())
            }
            Pending::Discriminate { .. } => Ok(()),
        }
    }

    /// "It is finished": the action or plan being taught is stored.
    pub(crate) fn finished(&mut self, kb: &mut Kb, reply: &mut Reply) -> Result<(), DialogueError> {
        match std::mem::take(&mut self.mode) {
            Mode::Action { verb, order, steps } => {
                if steps.is_empty() {
                    reply.say(format!("You did not tell me how to {verb}."));
                    return Ok(());
                }
                let id = slug(&verb);
                let iri = nn(format!("{}actions/{id}", self.entity_base))?;
                let mut params: Vec<Parameter> = Vec::new();
                for (_, roles) in &steps {
                    for r in roles {
                        let name = match r.role.as_str().rsplit('#').next() {
                            Some("actsOnObject") => "object".to_owned(),
                            Some("receivedBy") => "recipient".to_owned(),
                            Some(other) => other.to_owned(),
                            None => continue,
                        };
                        if !params.iter().any(|p| p.thematic_role == r.role) {
                            params.push(Parameter {
                                name,
                                thematic_role: r.role.clone(),
                                expects_type: None,
                            });
                        }
                    }
                }
                let mut action = Action {
                    iri: iri.clone(),
                    labels: vec![Label::tagged(&verb, &self.lang)],
                    synonyms: Vec::new(),
                    parameters: params,
                    steps: steps
                        .iter()
                        .enumerate()
                        .map(|(i, (a, _))| ActionStep {
                            order: i as i64 + 1,
                            invokes: a.clone(),
                        })
                        .collect(),
                    preconditions: Vec::new(),
                    effects: Vec::new(),
                    triggers: Vec::new(),
                    composite: true,
                    other: CanonicalGraph::default(),
                };
                self.credit(&mut action.other, &iri, kb);
                let graph = Item::Action(action).to_graph(&kb.config().graph_base.genid_prefix());
                self.stage(kb, ItemKind::Actions, &id, graph, reply)?;
                // The order that started it is now understood: its desire
                // is stated (the steps just did it).
                let mut inner = Reply::default();
                self.hear(kb, *order, &mut inner)?;
                reply.stated.extend(inner.stated);
                reply.orders.extend(inner.orders);
                reply.say(format!(
                    "Ok, I know what \"{verb}\" means. What should I do now?"
                ));
                Ok(())
            }
            Mode::Plan { name, steps } => {
                if steps.is_empty() {
                    reply.say("You did not tell me any step.");
                    return Ok(());
                }
                let n = kb.staged().len() + kb.synced().len();
                let name = if name.is_empty() {
                    format!("shared plan {n}")
                } else {
                    name
                };
                let id = slug(&name);
                let iri = nn(format!("{}plans/{id}", self.entity_base))?;
                let mut roles: Vec<Role> = Vec::new();
                for (who, _, _) in &steps {
                    if !roles.iter().any(|r| r.name == *who) {
                        roles.push(Role::new(&iri, who));
                    }
                }
                let plan_steps = steps
                    .iter()
                    .enumerate()
                    .map(|(i, (who, a, args))| {
                        let order = i as i64 + 1;
                        PlanStep {
                            iri: PlanStep::iri_for(&iri, order),
                            order,
                            invokes: a.clone(),
                            performed_by: Role::new(&iri, who).iri,
                            arguments: args.clone(),
                            depends_on: if i == 0 {
                                Vec::new()
                            } else {
                                vec![PlanStep::iri_for(&iri, order - 1)]
                            },
                        }
                    })
                    .collect();
                let mut plan = SharedPlan {
                    iri: iri.clone(),
                    labels: vec![Label::tagged(&name, &self.lang)],
                    roles,
                    steps: plan_steps,
                    other: CanonicalGraph::default(),
                };
                self.credit(&mut plan.other, &iri, kb);
                let graph = Item::Plan(plan).to_graph(&kb.config().graph_base.genid_prefix());
                self.stage(kb, ItemKind::Plans, &id, graph, reply)?;
                reply.say(format!("Ok, I know how to {name}."));
                Ok(())
            }
            _ => {
                reply.say("Ok.");
                Ok(())
            }
        }
    }

    /// An order that names a shared plan ("Uncover the toy."): a desire
    /// for the plan, its roles to be bound by the executor.
    pub(crate) fn plan_order(
        &mut self,
        kb: &mut Kb,
        plan: &ActionDef,
        reply: &mut Reply,
    ) -> Result<(), DialogueError> {
        let robot = self.robot_iri.clone();
        let order = self.desire(kb, plan, robot, Vec::new(), reply)?;
        let rows = kb.query(&format!(
            "SELECT DISTINCT ?r ?n WHERE {{ <{}> kb:hasRole ?r . ?r kb:name ?n }} ORDER BY ?n",
            plan.iri.as_str()
        ))?;
        let mut roles: Vec<(String, NamedNode)> = Vec::new();
        if let oxigraph::sparql::QueryResults::Solutions(sols) = rows {
            for s in sols {
                let s = s.map_err(|e| DialogueError::Query(e.to_string()))?;
                if let (Some(Term::NamedNode(r)), Some(Term::Literal(n))) = (s.get("r"), s.get("n"))
                {
                    roles.push((n.value().to_owned(), r.clone()));
                }
            }
        }
        reply.orders.push(order.clone());
        if roles.len() < 2 {
            reply.say("I will.");
            return Ok(());
        }
        let names: Vec<String> = roles.iter().map(|(n, _)| n.clone()).collect();
        reply.say(format!(
            "I will. Which role do I take: {}?",
            super::interpret::or_list(&names)
        ));
        reply.asks = true;
        self.pending = Some(Pending::PlanRole { order, roles });
        Ok(())
    }

    /// Binds the plan's roles: the robot takes `mine`, the speaker the
    /// other (two roles; with more, the robot takes one and the speaker
    /// the rest).
    fn bind_roles(
        &mut self,
        mut order: GroundedOrder,
        roles: Vec<(String, NamedNode)>,
        mine: usize,
        reply: &mut Reply,
    ) {
        order.roles = roles
            .iter()
            .enumerate()
            .map(|(i, (_, r))| RoleBinding {
                role: r.clone(),
                holder: if i == mine {
                    self.robot_iri.clone()
                } else {
                    self.speaker_iri.clone()
                },
            })
            .collect();
        let others: Vec<String> = roles
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != mine)
            .map(|(_, (n, _))| n.clone())
            .collect();
        reply.say(format!(
            "Ok, I am {} and you are {}.",
            roles[mine].0,
            speak::list(&others)
        ));
        reply.orders.push(order.clone());
        self.plan = Some((order, roles, mine));
    }

    /// Role reversal (seed 002): the robot takes the next role.
    pub(crate) fn swap_roles(&mut self, reply: &mut Reply) -> Result<(), DialogueError> {
        match self.plan.take() {
            Some((order, roles, mine)) => {
                let next = (mine + 1) % roles.len();
                self.bind_roles(order, roles, next, reply);
            }
            None => reply.say("We are not doing a shared plan."),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph(lines: &str) -> CanonicalGraph {
        CanonicalGraph::parse_ntriples(lines, "https://x/.well-known/genid/").expect("n-triples")
    }

    #[test]
    fn an_item_taught_again_keeps_the_first_teachers_credit_beside_the_new_one() {
        let plan = "<https://x/plans/p> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <https://w3id.org/fleetkb#SharedPlan> .\n";
        let old = graph(&format!(
            "{plan}<https://x/plans/p> <{ATTRIBUTED}> <https://x/members/icub-1> .\n<https://x/other> <{ATTRIBUTED}> <https://x/members/nobody> .\n"
        ));
        let new = graph(&format!(
            "{plan}<https://x/plans/p> <{ATTRIBUTED}> <https://x/members/panda-1> .\n"
        ));
        let kept = keep_credits(Some(&old), new.clone(), "https://x/.well-known/genid/");
        let text = kept.to_ntriples();
        assert!(text.contains("members/icub-1"), "{text}");
        assert!(text.contains("members/panda-1"), "{text}");
        // Credits of subjects the new version no longer describes stay out.
        assert!(!text.contains("members/nobody"), "{text}");
        assert_eq!(keep_credits(None, new.clone(), ""), new);
    }
}
