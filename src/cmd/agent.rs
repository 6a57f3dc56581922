//! `fleetkb agent ...`: the robot's local knowledge base and its tools.
//!
//! Exit codes: 0 success; 1 an item refused by its shapes (`put`); 2 bad
//! input, an unusable KB folder or an error answer of the hub (at `init`: a
//! token the hub does not know or that belongs to another member); 3 the
//! hub cannot be reached or stalled (`sync`, `status`), with every staged
//! change kept. `init` with the hub unreachable still makes the KB (exit 0,
//! a note on stderr): the first sync learns the fleet's graph base.
//! Each subcommand's `--help` lists its own. `query`, `put`, `rm`, `status`
//! and `sync` hold the folder's lock while they run, or go through the
//! running `agent serve` that holds it (`super::serve::client`).

use clap::{Args, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// `--help` of `fleetkb agent`.
pub const GROUP_HELP: &str = "\
Example:
  fleetkb agent sync --kb ./kb

Exit codes: those of the subcommand; 2 for bad usage.";

const ASSESS_HELP: &str = "\
The world format is docs/reference/world-json.md; the relations stated are in
docs/reference/vocabulary.md.

Example:
  fleetkb agent assess --world world.json --robots ./robots

Exit codes:
  0  the N-Quads are on stdout, one graph per agent model
  2  bad usage, an unreadable or invalid world (file and JSON path on stderr), or
     a robot whose platform cannot be loaded";

const INIT_HELP: &str = "\
Asks the hub for the fleet's graph base and checks that the token belongs to
--robot. When the hub cannot be reached, the KB is still made (a note on
stderr) and the first sync learns the graph base and checks the token.

Example:
  fleetkb agent init --kb ./kb --hub http://127.0.0.1:7878 --fleet demo --robot panda-1 --token demo-panda-1-token

Exit codes:
  0  the knowledge base is made (also when the hub cannot be reached)
  2  bad usage, an invalid fleet or robot id or hub URL, a token the hub does not
     know or that belongs to another member, or a folder that already holds a
     knowledge base or cannot be written; nothing is made";

const PUT_HELP: &str = "\
When a running `agent serve` holds --kb, the item is staged there and pushed by
its background sync.

Example:
  fleetkb agent put --kb ./kb actions pick pick.ttl

Exit codes:
  0  staged for the next sync
  1  the item violates its kind's shapes (each violation on stderr); nothing staged
  2  bad usage, an invalid kind or id, an empty or unreadable file (file, line and
     column on stderr), or an unusable knowledge base";

const RM_HELP: &str = "\
Example:
  fleetkb agent rm --kb ./kb objects old-cup

Exit codes:
  0  the deletion is staged for the next sync
  2  bad usage, an invalid kind or id, or an unusable knowledge base";

const SYNC_HELP: &str = "\
Prints {pushed, pulled, head, conflicts[], skipped[]} as JSON on stdout. A push
that opened conflicts still succeeds: their ids are in `conflicts` and the items
stay held until an operator resolves them. An item larger than the item limit
(a literal or IRI over 1 MiB, from a hub that allows more) is not kept: it is
listed in `skipped` and on stderr, and every other item syncs.

Example:
  fleetkb agent sync --kb ./kb

Exit codes:
  0  pushed and pulled; the summary is on stdout
  2  bad usage, an unusable knowledge base, or the hub refused the change (its
     error on stderr); every staged change is kept
  3  the hub cannot be reached or stalled; every staged change is kept";

const STATUS_HELP: &str = "\
Reads the folder only; it does not contact the hub. When a running `agent serve`
holds --kb, the status comes from it and adds `models` and `service` (pid,
addresses, the background sync's state).

Example:
  fleetkb agent status --kb ./kb

Exit codes:
  0  the status is on stdout as JSON
  2  bad usage or an unusable knowledge base";

const QUERY_HELP: &str = "\
Runs over the fleet's items as last synced plus staged changes, the agents'
models and their inferences (docs/agent.md); with --model, over that agent's
model, its inferences and the ontology. When a running `agent serve` holds
--kb, the query goes through it.

Example:
  fleetkb agent query --kb ./kb \"SELECT ?a WHERE { ?a a <https://w3id.org/fleetkb#Action> }\"

Exit codes:
  0  SPARQL JSON results on stdout
  2  bad usage, an unusable knowledge base, a query that does not parse, or a
     CONSTRUCT or DESCRIBE (use SELECT or ASK)";

#[derive(Debug, Subcommand)]
pub enum AgentCommand {
    /// Situation assessment of one world snapshot; N-Quads on stdout.
    #[command(after_help = ASSESS_HELP)]
    Assess(AssessArgs),
    /// Make a robot's local knowledge base.
    #[command(after_help = INIT_HELP)]
    Init(InitArgs),
    /// Stage a new version of an item, validated at once.
    #[command(after_help = PUT_HELP)]
    Put(PutArgs),
    /// Stage the deletion of an item.
    #[command(after_help = RM_HELP)]
    Rm(RmArgs),
    /// Push staged changes, then pull; JSON summary on stdout.
    #[command(after_help = SYNC_HELP)]
    Sync(KbArgs),
    /// Base commit, staged changes, held conflicts and skipped items, as JSON.
    #[command(after_help = STATUS_HELP)]
    Status(KbArgs),
    /// SPARQL over the local knowledge, inference and models; JSON results.
    #[command(after_help = QUERY_HELP)]
    Query(QueryArgs),
    /// Run the robot's agent as a service: KB-API socket, local HTTP, sync.
    #[command(after_help = super::serve::HELP)]
    Serve(super::serve::ServeArgs),
    /// Carry out a request in a world snapshot (simulated); JSON on stdout.
    #[command(after_help = super::agent_do::HELP)]
    Do(super::agent_do::DoArgs),
    /// Talk to the robot: one utterance a line on stdin, one answer a line.
    #[command(after_help = super::chat::HELP)]
    Chat(super::chat::ChatArgs),
    /// Recognize (or learn) the actions people do in a sequence of snapshots.
    #[command(after_help = super::watch::HELP)]
    Watch(super::watch::WatchArgs),
}

#[derive(Debug, Args)]
pub struct KbArgs {
    /// The knowledge base folder.
    #[arg(long)]
    pub kb: PathBuf,
}

#[derive(Debug, Args)]
pub struct InitArgs {
    /// The knowledge base folder to make.
    #[arg(long)]
    pub kb: PathBuf,
    /// The hub's base URL, e.g. http://127.0.0.1:7878.
    #[arg(long)]
    pub hub: String,
    /// The fleet id.
    #[arg(long)]
    pub fleet: String,
    /// This robot's member id.
    #[arg(long)]
    pub robot: String,
    /// The robot's bearer token.
    #[arg(long)]
    pub token: String,
}

#[derive(Debug, Args)]
pub struct PutArgs {
    /// The knowledge base folder.
    #[arg(long)]
    pub kb: PathBuf,
    /// actions, objects, plans, experiences or ontology.
    pub kind: String,
    /// The item id.
    pub id: String,
    /// The item file (Turtle, N-Triples, ...; the extension picks).
    pub file: PathBuf,
}

#[derive(Debug, Args)]
pub struct RmArgs {
    /// The knowledge base folder.
    #[arg(long)]
    pub kb: PathBuf,
    /// The item's kind.
    pub kind: String,
    /// The item id.
    pub id: String,
}

#[derive(Debug, Args)]
pub struct QueryArgs {
    /// The knowledge base folder.
    #[arg(long)]
    pub kb: PathBuf,
    /// Query one agent's model (its facts, inferences and the ontology) as
    /// the default graph, instead of every graph.
    #[arg(long)]
    pub model: Option<String>,
    /// The SPARQL query.
    pub query: String,
}

#[derive(Debug, Args)]
pub struct AssessArgs {
    /// The world snapshot (JSON, docs/reference/world-json.md).
    #[arg(long)]
    pub world: PathBuf,
    /// Folder of robot platforms [default: ./robots; when it does not
    /// exist, the platforms built into fleetkb: panda, tiago, icub].
    #[arg(long)]
    pub robots: Option<PathBuf>,
}

pub fn run(command: AgentCommand) -> ExitCode {
    match command {
        AgentCommand::Assess(args) => assess(&args),
        AgentCommand::Init(args) => init(&args),
        AgentCommand::Put(args) => put(&args),
        AgentCommand::Rm(args) => rm(&args),
        AgentCommand::Sync(args) => sync(&args),
        AgentCommand::Status(args) => status(&args),
        AgentCommand::Query(args) => query(&args),
        AgentCommand::Serve(args) => super::serve::run(&args),
        AgentCommand::Do(args) => super::agent_do::run(&args),
        AgentCommand::Chat(args) => super::chat::run(&args),
        AgentCommand::Watch(args) => super::watch::run(&args),
    }
}

/// Opens the KB; every file in it that is too large to load is reported on
/// stderr, and the command goes on without it. (The hub's items a sync
/// skipped are reported by that sync and listed by `agent status`.)
fn open(dir: &std::path::Path) -> Result<fleetkb_agent::kb::Kb, String> {
    use fleetkb_agent::kb::{Kb, SkippedFrom, SystemClock};
    let kb = Kb::open(dir, std::sync::Arc::new(SystemClock)).map_err(|e| e.to_string())?;
    for s in kb
        .skipped()
        .into_iter()
        .filter(|s| s.from != SkippedFrom::Hub)
    {
        eprintln!("fleetkb: warning: {s}");
    }
    Ok(kb)
}

fn print_json(value: &serde_json::Value) -> ExitCode {
    match serde_json::to_string_pretty(value) {
        Ok(s) => {
            println!("{s}");
            ExitCode::SUCCESS
        }
        Err(e) => super::fail(2, format!("writing JSON: {e}")),
    }
}

fn init(args: &InitArgs) -> ExitCode {
    use fleetkb_agent::kb::{Kb, KbConfig};
    use fleetkb_core::ids::{FleetId, MemberId};
    let fleet = match FleetId::new(&args.fleet) {
        Ok(f) => f,
        Err(e) => return super::fail(2, format!("agent init: --fleet: {e}")),
    };
    let robot = match MemberId::new(&args.robot) {
        Ok(r) => r,
        Err(e) => return super::fail(2, format!("agent init: --robot: {e}")),
    };
    if let Err(e) = reqwest_free_url_check(&args.hub) {
        return super::fail(2, format!("agent init: --hub: {e}"));
    }
    let mut config = KbConfig::new(&args.hub, fleet, robot);
    config.token = Some(args.token.clone());
    if args.kb.join("kb.toml").exists() {
        return super::fail(
            2,
            format!(
                "agent init: {} already holds a knowledge base",
                args.kb.display()
            ),
        );
    }
    let mut note = None;
    match learn_fleet(&config) {
        Ok(info) => {
            if let Err(e) = fleetkb_agent::sync::check_member(&config, &info) {
                return super::fail(2, format!("agent init: {e}; nothing was made"));
            }
            if info.you.as_ref().is_some_and(|y| y.role == "reader") {
                note = Some(format!(
                    "{} is a reader: the KB can pull the fleet's knowledge but its pushes will be refused",
                    config.robot
                ));
            }
            config.entity_base = info.graph_base.as_str().to_owned();
            config.graph_base = info.graph_base;
        }
        Err(e) if e.is_unreachable() => {
            note = Some(format!(
                "{e}; the KB is made with the provisional graph base {}: the first `agent sync` learns the fleet's own and checks the token",
                config.graph_base
            ));
        }
        Err(e) => {
            return super::fail(
                2,
                format!("agent init: {}; nothing was made", init_hint(&e, &config)),
            );
        }
    }
    match Kb::create(&args.kb, &config) {
        Ok(()) => {
            if let Some(n) = note {
                eprintln!("fleetkb: agent init: {n}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => super::fail(2, format!("agent init: {e}")),
    }
}

/// Asks the hub for the fleet's graph base and who the token is.
fn learn_fleet(
    config: &fleetkb_agent::kb::KbConfig,
) -> Result<fleetkb_agent::sync::FleetInfo, fleetkb_agent::sync::SyncError> {
    let client = fleetkb_agent::sync::HubClient::new(
        &config.hub_url,
        config.fleet.as_str(),
        config.token.as_deref(),
        fleetkb_agent::sync::Timeouts::default(),
    )?;
    client.fleet_info()
}

/// The hub's refusal at init, said for the person running it.
fn init_hint(e: &fleetkb_agent::sync::SyncError, config: &fleetkb_agent::kb::KbConfig) -> String {
    use fleetkb_agent::sync::SyncError;
    match e {
        SyncError::Hub { status: 401, .. } => format!(
            "the hub at {} does not know this token ({e}); mint one with `fleetkb token new --fleet {} --id {} --role robot`",
            config.hub_url, config.fleet, config.robot
        ),
        SyncError::Hub { status: 404, .. } => format!(
            "the hub at {} has no fleet {} ({e})",
            config.hub_url, config.fleet
        ),
        other => other.to_string(),
    }
}

/// The hub URL must be http(s)://host...; checked at init so a typo is
/// caught before the first sync.
fn reqwest_free_url_check(url: &str) -> Result<(), String> {
    let rest = url
        .strip_prefix("http://")
        .or_else(|| url.strip_prefix("https://"))
        .ok_or_else(|| format!("{url:?} is not an http:// or https:// URL"))?;
    if rest.is_empty() || rest.starts_with('/') {
        return Err(format!("{url:?} has no host"));
    }
    Ok(())
}

fn put(args: &PutArgs) -> ExitCode {
    use fleetkb_agent::kb::KbError;
    use fleetkb_core::ids::{ItemId, ItemKind};
    let kind: ItemKind = match args.kind.parse() {
        Ok(k) => k,
        Err(e) => return super::fail(2, format!("agent put: {e}")),
    };
    let id = match ItemId::new(&args.id) {
        Ok(i) => i,
        Err(e) => return super::fail(2, format!("agent put: {e}")),
    };
    let _lock = match super::serve::client::route(&args.kb) {
        Ok(super::serve::client::Route::Direct(lock)) => lock,
        Ok(super::serve::client::Route::Service(addr)) => return put_via(&addr, args, kind, &id),
        Err(e) => return super::fail(2, format!("agent put: {e}")),
    };
    let mut kb = match open(&args.kb) {
        Ok(k) => k,
        Err(e) => return super::fail(2, format!("agent put: {e}")),
    };
    let genid = kb.config().graph_base.genid_prefix();
    let graph = match super::item_file::read(&args.file, &genid) {
        Ok(Some(g)) => g,
        Ok(None) => {
            return super::fail(
                2,
                format!(
                    "agent put: {}: the file is empty; use `agent rm` to delete",
                    args.file.display()
                ),
            );
        }
        Err(e) => return super::fail(2, format!("agent put: {e}")),
    };
    match kb.stage_put(kind, &id, graph) {
        Ok(()) => ExitCode::SUCCESS,
        Err(KbError::InvalidItem { item, violations }) => {
            eprintln!("fleetkb: agent put: item {item} is not valid; nothing staged:");
            for v in &violations {
                eprintln!("  {}", v.message);
            }
            ExitCode::from(1)
        }
        Err(e) => super::fail(2, format!("agent put: {e}")),
    }
}

fn rm(args: &RmArgs) -> ExitCode {
    use fleetkb_core::ids::{ItemId, ItemKind};
    let kind: ItemKind = match args.kind.parse() {
        Ok(k) => k,
        Err(e) => return super::fail(2, format!("agent rm: {e}")),
    };
    let id = match ItemId::new(&args.id) {
        Ok(i) => i,
        Err(e) => return super::fail(2, format!("agent rm: {e}")),
    };
    let _lock = match super::serve::client::route(&args.kb) {
        Ok(super::serve::client::Route::Direct(lock)) => lock,
        Ok(super::serve::client::Route::Service(addr)) => return rm_via(&addr, kind, &id),
        Err(e) => return super::fail(2, format!("agent rm: {e}")),
    };
    let mut kb = match open(&args.kb) {
        Ok(k) => k,
        Err(e) => return super::fail(2, format!("agent rm: {e}")),
    };
    match kb.stage_delete(kind, &id) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => super::fail(2, format!("agent rm: {e}")),
    }
}

fn sync(args: &KbArgs) -> ExitCode {
    use fleetkb_agent::sync::SyncClient;
    let _lock = match super::serve::client::route(&args.kb) {
        Ok(super::serve::client::Route::Direct(lock)) => lock,
        Ok(super::serve::client::Route::Service(addr)) => {
            return super::serve::client::finish(
                "agent sync",
                super::serve::client::call(&addr, "POST", "/sync", None, None),
                |s| if s == 503 { 3 } else { 2 },
                true,
            );
        }
        Err(e) => return super::fail(2, format!("agent sync: {e}")),
    };
    let mut kb = match open(&args.kb) {
        Ok(k) => k,
        Err(e) => return super::fail(2, format!("agent sync: {e}")),
    };
    let progress = crate::progress::stderr_reporter();
    kb.set_progress(progress.clone());
    let client = match SyncClient::new(kb.config()) {
        Ok(c) => c.with_progress(progress),
        Err(e) => return super::fail(2, format!("agent sync: {e}")),
    };
    let base_before = kb.config().graph_base.clone();
    // Reported by `open` already; what the pull skips anew is told below.
    let told: Vec<fleetkb_agent::kb::Skipped> = kb.skipped().into_iter().cloned().collect();
    match client.sync(&mut kb) {
        Ok(summary) => {
            for s in summary.skipped.iter().filter(|s| !told.contains(s)) {
                eprintln!("fleetkb: agent sync: warning: {s}");
            }
            if kb.config().graph_base != base_before {
                eprintln!(
                    "fleetkb: agent sync: learned the fleet's graph base {} from the hub (the KB had {})",
                    kb.config().graph_base,
                    base_before
                );
            }
            let code = print_json(&serde_json::json!(summary));
            if let Some(sentence) = conflict_sentence(&kb, &summary.conflicts) {
                eprintln!("sync: {sentence}");
            }
            code
        }
        Err(e) if e.is_unreachable() => super::fail(
            3,
            format!(
                "agent sync: {e}; {} staged change(s) kept for the next sync",
                kb.staged().len()
            ),
        ),
        Err(e) => super::fail(
            2,
            format!(
                "agent sync: {e}; {} staged change(s) kept",
                kb.staged().len()
            ),
        ),
    }
}

/// "1 conflict on plans/x (conflict 000001); your version is kept staged
/// until an operator resolves it", for a person reading stderr beside the
/// JSON; `None` when nothing is held.
fn conflict_sentence(kb: &fleetkb_agent::kb::Kb, conflicts: &[String]) -> Option<String> {
    if conflicts.is_empty() {
        return None;
    }
    let held = fleetkb_agent::sync::held(kb).unwrap_or_default();
    let on: Vec<String> = conflicts
        .iter()
        .map(|id| match held.iter().find(|h| &h.conflict == id) {
            Some(h) => format!("{} (conflict {id})", h.item),
            None => format!("an item (conflict {id})"),
        })
        .collect();
    Some(if on.len() == 1 {
        format!(
            "1 conflict on {}; your version is kept staged until an operator resolves it",
            on[0]
        )
    } else {
        format!(
            "{} conflicts on {}; your versions are kept staged until an operator resolves them",
            on.len(),
            on.join(", ")
        )
    })
}

fn status(args: &KbArgs) -> ExitCode {
    let _lock = match super::serve::client::route(&args.kb) {
        Ok(super::serve::client::Route::Direct(lock)) => lock,
        Ok(super::serve::client::Route::Service(addr)) => {
            return super::serve::client::finish(
                "agent status",
                super::serve::client::call(&addr, "GET", "/status", None, None),
                |_| 2,
                true,
            );
        }
        Err(e) => return super::fail(2, format!("agent status: {e}")),
    };
    let kb = match open(&args.kb) {
        Ok(k) => k,
        Err(e) => return super::fail(2, format!("agent status: {e}")),
    };
    match fleetkb_agent::service::kb_status(&kb) {
        Ok(v) => print_json(&v),
        Err(e) => super::fail(2, format!("agent status: {e}")),
    }
}

fn query(args: &QueryArgs) -> ExitCode {
    let _lock = match super::serve::client::route(&args.kb) {
        Ok(super::serve::client::Route::Direct(lock)) => lock,
        Ok(super::serve::client::Route::Service(addr)) => return query_via(&addr, args),
        Err(e) => return super::fail(2, format!("agent query: {e}")),
    };
    let mut kb = match open(&args.kb) {
        Ok(k) => k,
        Err(e) => return super::fail(2, format!("agent query: {e}")),
    };
    let results = match &args.model {
        None => kb.query(&args.query),
        Some(m) => match fleetkb_agent::kb::ModelId::new(m) {
            Ok(m) => kb.query_model(&m, &args.query),
            Err(e) => return super::fail(2, format!("agent query: --model: {e}")),
        },
    };
    let results = match results {
        Ok(r) => r,
        Err(e) => return super::fail(2, format!("agent query: {e}")),
    };
    match fleetkb_agent::service::results_json(results) {
        Ok(bytes) => {
            use std::io::Write;
            let mut stdout = std::io::stdout().lock();
            match stdout
                .write_all(&bytes)
                .and_then(|()| stdout.write_all(b"\n"))
            {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => super::fail(2, format!("agent query: writing the output: {e}")),
            }
        }
        Err(e) => super::fail(2, format!("agent query: {e}")),
    }
}

fn query_via(addr: &str, args: &QueryArgs) -> ExitCode {
    let path = match &args.model {
        Some(m) => format!("/query?model={m}"),
        None => "/query".to_owned(),
    };
    let answer = super::serve::client::call(
        addr,
        "POST",
        &path,
        Some("application/sparql-query"),
        Some(args.query.clone().into_bytes()),
    );
    super::serve::client::finish("agent query", answer, |_| 2, false)
}

/// `agent put` through a running service: the file is read here (the
/// error names its line and column), staged there.
fn put_via(
    addr: &str,
    args: &PutArgs,
    kind: fleetkb_core::ids::ItemKind,
    id: &fleetkb_core::ids::ItemId,
) -> ExitCode {
    use super::serve::client::call;
    let status = match call(addr, "GET", "/status", None, None) {
        Ok(a) if a.status == 200 => a,
        Ok(a) => return super::fail(2, format!("agent put: {}", a.message())),
        Err(e) => return super::fail(2, format!("agent put: {e}")),
    };
    let base = serde_json::from_str::<serde_json::Value>(&status.body)
        .ok()
        .and_then(|v| {
            v.get("graph_base")
                .and_then(|b| b.as_str())
                .map(str::to_owned)
        })
        .and_then(|b| fleetkb_core::ids::GraphBase::new(&b).ok());
    let Some(base) = base else {
        return super::fail(2, "agent put: the service's status has no graph_base");
    };
    let graph = match super::item_file::read(&args.file, &base.genid_prefix()) {
        Ok(Some(g)) => g,
        Ok(None) => {
            return super::fail(
                2,
                format!(
                    "agent put: {}: the file is empty; use `agent rm` to delete",
                    args.file.display()
                ),
            );
        }
        Err(e) => return super::fail(2, format!("agent put: {e}")),
    };
    let path = format!("/items/{}/{}", kind.as_str(), id.as_str());
    match call(
        addr,
        "PUT",
        &path,
        Some("application/n-triples"),
        Some(graph.to_ntriples().into_bytes()),
    ) {
        Ok(a) if (200..300).contains(&a.status) => ExitCode::SUCCESS,
        Ok(a) if a.status == 422 => {
            eprintln!("fleetkb: agent put: {}:", a.message());
            if let Ok(v) = serde_json::from_str::<serde_json::Value>(&a.body) {
                for d in v["details"].as_array().into_iter().flatten() {
                    eprintln!("  {}", d["message"].as_str().unwrap_or_default());
                }
            }
            ExitCode::from(1)
        }
        Ok(a) => super::fail(2, format!("agent put: {}", a.message())),
        Err(e) => super::fail(2, format!("agent put: {e}")),
    }
}

fn rm_via(
    addr: &str,
    kind: fleetkb_core::ids::ItemKind,
    id: &fleetkb_core::ids::ItemId,
) -> ExitCode {
    let path = format!("/items/{}/{}", kind.as_str(), id.as_str());
    let answer = super::serve::client::call(addr, "DELETE", &path, None, None);
    super::serve::client::finish("agent rm", answer, |_| 2, true)
}

/// Reads the world, assesses it and prints N-Quads; exit 2 names the file
/// and the problem. Warnings (unknown classes, repaired URDF deviations,
/// unresolved meshes) go to stderr, so stdout stays N-Quads only.
fn assess(args: &AssessArgs) -> ExitCode {
    use fleetkb_agent::assess::{Thresholds, World, assess, write_nquads};
    use fleetkb_agent::platform::PlatformLibrary;
    let file = args.world.display();
    let text = match std::fs::read_to_string(&args.world) {
        Ok(t) => t,
        Err(e) => return super::fail(2, format!("agent assess: {file}: cannot read: {e}")),
    };
    let (world, warnings) = match World::parse(&text) {
        Ok(w) => w,
        Err(e) => return super::fail(2, format!("agent assess: {file}: {e}")),
    };
    for w in &warnings {
        eprintln!("fleetkb: agent assess: warning: {file}: {w}");
    }
    // Held until the end: the built-in platforms live in this folder.
    let built_in;
    let robots = match &args.robots {
        Some(dir) => dir.clone(),
        None if std::path::Path::new("robots").is_dir() => PathBuf::from("robots"),
        None => {
            built_in = match built_in_platforms() {
                Ok(dir) => dir,
                Err(e) => return super::fail(2, format!("agent assess: {e:#}")),
            };
            built_in.path().join("robots")
        }
    };
    let platforms = PlatformLibrary::new(&robots);
    let assessment = match assess(&world, &platforms, &Thresholds::default()) {
        Ok(a) => a,
        Err(e) => return super::fail(2, format!("agent assess: {file}: {e}")),
    };
    let mut used: Vec<&str> = world.robots.iter().map(|r| r.platform.as_str()).collect();
    used.sort_unstable();
    used.dedup();
    for name in used {
        if let Ok(platform) = platforms.get(name) {
            for d in &platform.diagnostics {
                eprintln!("fleetkb: agent assess: platform {name}: {d}");
            }
        }
    }
    let quads = match assessment.quads() {
        Ok(q) => q,
        Err(e) => return super::fail(2, format!("agent assess: {file}: {e}")),
    };
    let stdout = std::io::stdout();
    match write_nquads(std::io::BufWriter::new(stdout.lock()), &quads) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => super::fail(2, format!("agent assess: writing the output: {e}")),
    }
}

/// The platforms compiled into the binary (the demo's), written to a
/// temporary folder as `robots/{name}/...`; removed when dropped.
pub(crate) fn built_in_platforms() -> anyhow::Result<tempfile::TempDir> {
    use anyhow::Context;
    let dir = tempfile::Builder::new()
        .prefix("fleetkb-robots-")
        .tempdir()
        .context("cannot make a temporary folder for the built-in platforms")?;
    crate::demo::write_platforms(&dir.path().join("robots"))?;
    Ok(dir)
}

/// The platforms folder: `explicit`, else `./robots` when it exists, else
/// the built-in platforms in a temporary folder (held by the first value).
pub(crate) fn platforms_dir(
    explicit: Option<&std::path::Path>,
) -> anyhow::Result<(Option<tempfile::TempDir>, PathBuf)> {
    match explicit {
        Some(dir) => Ok((None, dir.to_path_buf())),
        None if std::path::Path::new("robots").is_dir() => Ok((None, PathBuf::from("robots"))),
        None => {
            let dir = built_in_platforms()?;
            let path = dir.path().join("robots");
            Ok((Some(dir), path))
        }
    }
}
