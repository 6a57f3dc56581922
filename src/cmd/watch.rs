//! `fleetkb agent watch`: recognize the actions in a sequence of snapshots
//! against the action definitions the robot knows (learned here or pulled
//! from the fleet), or learn one (`--teach`). Glue over
//! `fleetkb_agent::watch` (docs/reference/recognition.md).

use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// `--help` of `fleetkb agent watch`.
pub const HELP: &str = "\
The snapshots are JSON lines: one world (docs/reference/world-json.md) a line,
with its `time` in seconds, strictly increasing. Primitives (moving, contact,
visible to the observing robot) are cut into segments at gaps of 1 s; each
segment is printed on stdout as `START-END ACTION agent=WHO ROLE=WHAT ...
score=S`, or `START-END unknown` when no definition matches well. --teach
learns the longest segment as the action described (\"Larry takes the ball\")
and stages it in the item actions/{verb} for the next `agent sync`; --plan
stages the recognized actions as a shared plan (plans/{name}).

Example:
  fleetkb agent watch --kb ./kb take.jsonl --teach \"Larry takes the ball\"
  fleetkb agent watch --kb ./kb other-take.jsonl

Exit codes:
  0  every segment was recognized (or the example was taught)
  1  some segment matched no definition well (printed as unknown)
  2  bad usage, an unreadable or invalid snapshot (file and line on stderr), a
     description that does not fit what was seen, or an unusable knowledge base
     (also when a running `agent serve` holds it: stop it first)";

#[derive(Debug, Args)]
pub struct WatchArgs {
    /// The knowledge base folder.
    #[arg(long)]
    pub kb: PathBuf,
    /// The snapshots (JSON lines, each with `time`).
    pub snapshots: PathBuf,
    /// Learn the longest segment as this description ("Larry takes the ball").
    #[arg(long)]
    pub teach: Option<String>,
    /// Stage the recognized actions as a shared plan of this name.
    #[arg(long)]
    pub plan: Option<String>,
    /// Whose eyes `visible` is seen with [default: the first robot].
    #[arg(long)]
    pub observer: Option<String>,
    /// Folder of robot platforms [default: ./robots; when it does not
    /// exist, the platforms built into fleetkb].
    #[arg(long)]
    pub robots: Option<PathBuf>,
}

pub fn run(args: &WatchArgs) -> ExitCode {
    use fleetkb_agent::watch::{self, Verdict, WatchParams};
    let file = args.snapshots.display().to_string();
    let text = match std::fs::read_to_string(&args.snapshots) {
        Ok(t) => t,
        Err(e) => return super::fail(2, format!("agent watch: {file}: cannot read: {e}")),
    };
    let seq = match watch::read_jsonl(&text, &file) {
        Ok(s) => s,
        Err(e) => return super::fail(2, format!("agent watch: {e}")),
    };
    let label = match args.teach.as_deref().map(watch::Label::parse).transpose() {
        Ok(l) => l,
        Err(e) => return super::fail(2, format!("agent watch: --teach: {e}")),
    };
    let _lock = match super::serve::client::route(&args.kb) {
        Ok(super::serve::client::Route::Direct(lock)) => lock,
        Ok(super::serve::client::Route::Service(addr)) => {
            return super::fail(
                2,
                format!("agent watch: the agent serving at {addr} holds --kb; stop it first"),
            );
        }
        Err(e) => return super::fail(2, format!("agent watch: {e}")),
    };
    let (_held, robots) = match super::agent::platforms_dir(args.robots.as_deref()) {
        Ok(r) => r,
        Err(e) => return super::fail(2, format!("agent watch: {e:#}")),
    };
    let platforms = fleetkb_agent::platform::PlatformLibrary::new(&robots);
    let mut params = WatchParams::default();
    params.primitives.observer = args.observer.clone();
    let obs = match watch::observe(&seq, &platforms, &params) {
        Ok(o) => o,
        Err(e) => return super::fail(2, format!("agent watch: {file}: {e}")),
    };
    let mut kb = match fleetkb_agent::kb::Kb::open(
        &args.kb,
        std::sync::Arc::new(fleetkb_agent::kb::SystemClock),
    ) {
        Ok(k) => k,
        Err(e) => return super::fail(2, format!("agent watch: {e}")),
    };
    let robot = kb.config().robot.to_string();
    let member = oxigraph::model::NamedNode::new(format!(
        "{}members/{robot}",
        kb.config().graph_base.as_str()
    ))
    .ok();
    let genid = kb.config().graph_base.genid_prefix();
    let entity_base = kb.config().entity_base.clone();
    if let Some(label) = label {
        let Some(segment) = obs.segments.iter().max_by_key(|s| s.events.len()) else {
            return super::fail(
                2,
                format!("agent watch: {file}: nothing happens in it to learn"),
            );
        };
        let taught = watch::teach(&mut kb, segment, &obs, &label, member.as_ref());
        return match taught {
            Ok(item) => {
                if let Err(e) = kb.sync_to_disk() {
                    return super::fail(2, format!("agent watch: {e}"));
                }
                println!(
                    "{:.2}-{:.2} taught {} (staged {item}; `fleetkb agent sync` shares it)",
                    segment.start, segment.end, label.verb
                );
                ExitCode::SUCCESS
            }
            Err(e) => super::fail(2, format!("agent watch: --teach: {e}")),
        };
    }
    let (defs, problems) = watch::definitions_in(&kb);
    for p in &problems {
        eprintln!("fleetkb: agent watch: warning: {p}");
    }
    let mut unknown = false;
    let mut seen = Vec::new();
    // A segment may hold two actions done less than the gap apart.
    let verdicts = obs.segments.iter().flat_map(|segment| {
        watch::recognize_all(segment, &obs, &defs, &params.matcher)
            .into_iter()
            .map(move |v| (segment, v))
    });
    for (segment, verdict) in verdicts {
        match verdict {
            Verdict::Recognized(r) => {
                let args: Vec<String> = r
                    .arguments
                    .iter()
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect();
                println!(
                    "{:.2}-{:.2} {} agent={} {} score={:.2}",
                    r.start,
                    r.end,
                    r.name,
                    r.agent,
                    args.join(" "),
                    r.score
                );
                seen.push(r);
            }
            Verdict::Unknown { best } => {
                unknown = true;
                match best {
                    Some((name, score)) => println!(
                        "{:.2}-{:.2} unknown (closest: {name}, score {score:.2})",
                        segment.start, segment.end
                    ),
                    None => println!(
                        "{:.2}-{:.2} unknown (no definitions)",
                        segment.start, segment.end
                    ),
                }
            }
        }
    }
    if let Some(name) = &args.plan {
        let id = watch::slug(name);
        let iri = match oxigraph::model::NamedNode::new(format!("{entity_base}plans/{id}")) {
            Ok(i) => i,
            Err(e) => return super::fail(2, format!("agent watch: --plan: {e}")),
        };
        let base = seq.base.clone();
        let Some(graph) = watch::plan::plan_from(&seen, &iri, name, &base, member.as_ref(), &genid)
        else {
            return super::fail(1, "agent watch: --plan: no action was recognized");
        };
        let staged = fleetkb_core::ids::ItemId::new(&id)
            .map_err(|e| e.to_string())
            .and_then(|id| {
                kb.stage_put(fleetkb_core::ids::ItemKind::Plans, &id, graph)
                    .map_err(|e| e.to_string())
            })
            .and_then(|()| kb.sync_to_disk().map_err(|e| e.to_string()));
        match staged {
            Ok(()) => println!("staged plans/{id}"),
            Err(e) => return super::fail(2, format!("agent watch: --plan: {e}")),
        }
    }
    if unknown {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}
