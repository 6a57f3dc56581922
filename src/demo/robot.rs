//! One robot of the demo: its platform, its local knowledge base and its
//! sync client, with the few verbs the scenes use.
//!
//! The one thing to know: these are the agent library's own calls (stage,
//! sync, query, add to a model), the same a robot program makes; the demo
//! adds only narration-friendly results (rows of lexical values).

use anyhow::Context;
use fleetkb_agent::kb::{Kb, KbConfig, Profile, SystemClock};
use fleetkb_agent::platform::Platform;
use fleetkb_agent::sync::{HubClient, Row, SyncClient, SyncSummary};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{FleetId, ItemId, ItemKind, ItemRef, MemberId};
use fleetkb_core::rdf_input::RdfSyntax;
use oxigraph::model::{Term, Triple};
use oxigraph::sparql::QueryResults;
use std::path::Path;
use std::sync::Arc;

pub struct DemoRobot {
    pub id: String,
    pub platform: Arc<Platform>,
    pub kb: Kb,
    sync: SyncClient,
}

impl DemoRobot {
    /// `agent init` and open: a fresh knowledge base in `dir` for member
    /// `id` of the demo fleet at `hub_url`.
    pub fn create(
        dir: &Path,
        hub_url: &str,
        id: &str,
        platform: Arc<Platform>,
    ) -> anyhow::Result<Self> {
        let mut config = KbConfig::new(hub_url, FleetId::new("demo")?, MemberId::new(id)?);
        config.token = Some(super::stage::token(id));
        Kb::create(dir, &config).with_context(|| format!("{id}: agent init"))?;
        let kb = Kb::open(dir, Arc::new(SystemClock))
            .with_context(|| format!("{id}: open its knowledge base"))?;
        let sync = SyncClient::new(kb.config()).with_context(|| format!("{id}: sync client"))?;
        Ok(DemoRobot {
            id: id.to_owned(),
            platform,
            kb,
            sync,
        })
    }

    /// Parses Turtle into the item's canonical graph and stages it
    /// (validated against its shapes at once).
    pub fn stage(
        &mut self,
        kind: ItemKind,
        id: &str,
        turtle: &str,
    ) -> anyhow::Result<CanonicalGraph> {
        let genid = self.kb.config().graph_base.genid_prefix();
        let graph = CanonicalGraph::parse(turtle.as_bytes(), RdfSyntax::Turtle, &genid)
            .with_context(|| format!("{}: {kind}/{id} is not Turtle", self.id))?;
        self.kb
            .stage_put(kind, &ItemId::new(id)?, graph.clone())
            .with_context(|| format!("{}: stage {kind}/{id}", self.id))?;
        Ok(graph)
    }

    /// Pushes what is staged, then pulls.
    pub fn sync(&mut self) -> anyhow::Result<SyncSummary> {
        self.sync
            .sync(&mut self.kb)
            .with_context(|| format!("{}: sync", self.id))
    }

    /// The item as this robot sees it.
    pub fn item(&self, kind: ItemKind, id: &str) -> anyhow::Result<Option<CanonicalGraph>> {
        Ok(self.kb.item(&ItemRef::new(kind, ItemId::new(id)?)).cloned())
    }

    /// The hub, with this robot's token.
    pub fn hub(&self) -> &HubClient {
        self.sync.hub()
    }

    /// Adds facts to the robot's own model; returns how many it newly
    /// asserts and how many more reasoning adds.
    pub fn believe(
        &mut self,
        triples: &[Triple],
        profile: Profile,
    ) -> anyhow::Result<(usize, usize)> {
        let me = self.kb.me();
        let change = self
            .kb
            .add_triples(&me, triples, profile)
            .with_context(|| format!("{}: add to its model", self.id))?;
        Ok((change.asserted.len(), change.inferred.len()))
    }

    /// A SPARQL SELECT over the robot's local knowledge (items, models,
    /// inferences), as rows of lexical values.
    pub fn select(&mut self, sparql: &str) -> anyhow::Result<Vec<Row>> {
        let results = self
            .kb
            .query(sparql)
            .with_context(|| format!("{}: local query", self.id))?;
        let QueryResults::Solutions(solutions) = results else {
            anyhow::bail!("{}: the local query is not a SELECT", self.id);
        };
        let mut rows = Vec::new();
        for solution in solutions {
            let solution = solution.with_context(|| format!("{}: local query", self.id))?;
            rows.push(
                solution
                    .iter()
                    .map(|(var, term)| (var.as_str().to_owned(), lexical(term)))
                    .collect(),
            );
        }
        Ok(rows)
    }
}

/// A term as a person reads it: the IRI, the literal's text.
fn lexical(term: &Term) -> String {
    match term {
        Term::NamedNode(n) => n.as_str().to_owned(),
        Term::BlankNode(b) => b.as_str().to_owned(),
        Term::Literal(l) => l.value().to_owned(),
    }
}
