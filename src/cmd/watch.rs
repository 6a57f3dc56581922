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
with its `time` in seconds, strictly increasing (several files are read in
order as one series; a file may also hold one world over several lines).
Primitives (moving, contact, visible to the observing robot) are cut into
segments at gaps of 1 s. Each action segmented is one JSON line on stdout:
  {\"action\": \"take\", \"agent\": \"larry\", \"objects\": [\"ball\"], \"start\": 1.2, \"end\": 3.4}
with `action` and `agent` null (and no objects) when no definition matches
well. --text prints `START-END ACTION agent=WHO ROLE=WHAT ... score=S` lines
instead. --teach labels the one action the series shows (its longest
segment), as \"ACTION AGENT OBJECT...\" (\"take larry ball\") or as a
sentence (\"Larry takes the ball\"), prints it as a JSON line and stages its
definition in the item actions/{action} for the next `agent sync`; --plan
stages the recognized actions as a shared plan (plans/{name}). What is staged
is said on stderr.

Example:
  fleetkb agent watch --kb ./kb take.jsonl --teach \"take larry ball\"
  fleetkb agent watch --kb ./kb other-take.jsonl

Exit codes:
  0  every segment was recognized (or the example was taught)
  1  some segment matched no definition well (its action is null)
  2  bad usage, an unreadable or invalid snapshot (file and line on stderr), a
     label that does not fit what was seen, or an unusable knowledge base
     (also when a running `agent serve` holds it: stop it first)";

#[derive(Debug, Args)]
pub struct WatchArgs {
    /// The knowledge base folder.
    #[arg(long)]
    pub kb: PathBuf,
    /// The snapshot files, read in order as one series (JSON lines, each
    /// with `time`).
    #[arg(required = true)]
    pub snapshots: Vec<PathBuf>,
    /// Learn the longest segment as this action: "ACTION AGENT OBJECT..."
    /// ("take larry ball") or a sentence ("Larry takes the ball").
    #[arg(long)]
    pub teach: Option<String>,
    /// Print human-readable lines instead of JSON lines.
    #[arg(long)]
    pub text: bool,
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
    let mut files = Vec::new();
    for path in &args.snapshots {
        let file = path.display().to_string();
        match std::fs::read_to_string(path) {
            Ok(t) => files.push((t, file)),
            Err(e) => return super::fail(2, format!("agent watch: {file}: cannot read: {e}")),
        }
    }
    let file = files
        .iter()
        .map(|(_, f)| f.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    let seq = match watch::read_series(&files) {
        Ok(s) => s,
        Err(e) => return super::fail(2, format!("agent watch: {e}")),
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
    let label = match args
        .teach
        .as_deref()
        .map(|t| watch::Label::parse_seen(t, &obs.humans))
        .transpose()
    {
        Ok(l) => l,
        Err(e) => return super::fail(2, format!("agent watch: --teach: {e}")),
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
                if args.text {
                    println!(
                        "{:.2}-{:.2} taught {}",
                        segment.start, segment.end, label.verb
                    );
                } else {
                    let objects = label.objects.iter().map(String::as_str).collect();
                    let line = action_line(
                        Some(&label.verb),
                        Some(&label.agent),
                        objects,
                        segment.start,
                        segment.end,
                    );
                    println!("{line}");
                }
                eprintln!(
                    "fleetkb: agent watch: taught {} (staged {item}; `fleetkb agent sync` shares it)",
                    label.verb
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
                if args.text {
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
                } else {
                    let objects = r.arguments.iter().map(|(_, v)| v.as_str()).collect();
                    println!(
                        "{}",
                        action_line(Some(&r.name), Some(&r.agent), objects, r.start, r.end)
                    );
                }
                seen.push(r);
            }
            Verdict::Unknown { best } => {
                unknown = true;
                let why = match best {
                    Some((name, score)) => format!("closest: {name}, score {score:.2}"),
                    None => "no definitions".to_owned(),
                };
                if args.text {
                    println!("{:.2}-{:.2} unknown ({why})", segment.start, segment.end);
                } else {
                    println!(
                        "{}",
                        action_line(None, None, Vec::new(), segment.start, segment.end)
                    );
                    eprintln!(
                        "fleetkb: agent watch: {:.2}-{:.2} unknown ({why})",
                        segment.start, segment.end
                    );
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
            Ok(()) => eprintln!("fleetkb: agent watch: staged plans/{id}"),
            Err(e) => return super::fail(2, format!("agent watch: --plan: {e}")),
        }
    }
    if unknown {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// One action as SPEC section 8 prints it: `{action, agent, objects[],
/// start, end}` in that order, `action` and `agent` null when unknown.
fn action_line(
    action: Option<&str>,
    agent: Option<&str>,
    objects: Vec<&str>,
    start: f64,
    end: f64,
) -> String {
    use serde_json::json;
    format!(
        "{{\"action\":{},\"agent\":{},\"objects\":{},\"start\":{},\"end\":{}}}",
        json!(action),
        json!(agent),
        json!(objects),
        json!(start),
        json!(end)
    )
}
