//! `fleetkb agent do`: a request (`pick can-1`, `put can-1 --on tray-1`)
//! run by the simulated executor on a world snapshot, against the robot's
//! knowledge base (SPEC section 11, docs/reference/execution.md). Glue:
//! `fleetkb_agent::exec::act` does the work, or the running `agent serve`
//! that holds the folder (`POST /do`).

use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// `--help` of `fleetkb agent do`.
pub const HELP: &str = "\
The request selects an action or a shared plan by its triggers, labels and
synonyms (docs/reference/execution.md); composite actions run as the
platform's atomic actions; experiences are staged for the next sync. The
robot is the KB's own (its id must be a robot of the world). The JSON on
stdout has `success`, `said` (the robot's words), the steps with their
effort, the experiences staged and the world after execution.

Example:
  fleetkb agent do --kb ./kb --world world.json pick can-1

Exit codes:
  0  every step ran
  1  a step could not run (the reason is in `said`, also on stderr)
  2  bad usage, an unusable KB or world, an unknown verb, or a shared plan
     with people's steps (use --autonomous)";

#[derive(Debug, Args)]
pub struct DoArgs {
    /// The knowledge base folder.
    #[arg(long)]
    pub kb: PathBuf,
    /// The world snapshot to act in (JSON, docs/reference/world-json.md).
    #[arg(long)]
    pub world: PathBuf,
    /// Folder of robot platforms [default: ./robots; when it does not
    /// exist, the platforms built into fleetkb].
    #[arg(long)]
    pub robots: Option<PathBuf>,
    /// Where to write the world after execution (world JSON).
    #[arg(long)]
    pub world_out: Option<PathBuf>,
    /// The action or plan IRI, instead of a verb (a grounded order).
    #[arg(long)]
    pub action: Option<String>,
    /// Where to put it (a world id or a class word).
    #[arg(long)]
    pub on: Option<String>,
    /// Run a shared plan with the robot doing every step.
    #[arg(long)]
    pub autonomous: bool,
    /// Stage no experiences.
    #[arg(long)]
    pub no_record: bool,
    /// The verb (pick, put, serve, ...).
    pub verb: Option<String>,
    /// What it acts on (a world id or a class word).
    pub object: Option<String>,
}

pub fn run(args: &DoArgs) -> ExitCode {
    let text = match std::fs::read_to_string(&args.world) {
        Ok(t) => t,
        Err(e) => {
            return super::fail(
                2,
                format!("agent do: {}: cannot read: {e}", args.world.display()),
            );
        }
    };
    let request = fleetkb_agent::exec::ActRequest {
        verb: args.verb.clone(),
        action: args.action.clone(),
        object: args.object.clone(),
        location: args.on.clone(),
        autonomous: args.autonomous,
        no_record: args.no_record,
    };
    let _lock = match super::serve::client::route(&args.kb) {
        Ok(super::serve::client::Route::Direct(lock)) => lock,
        Ok(super::serve::client::Route::Service(addr)) => return via(&addr, &text, args, &request),
        Err(e) => return super::fail(2, format!("agent do: {e}")),
    };
    let world = match fleetkb_agent::assess::World::from_json(&text) {
        Ok(w) => w,
        Err(e) => return super::fail(2, format!("agent do: {}: {e}", args.world.display())),
    };
    let built_in;
    let robots = match &args.robots {
        Some(dir) => dir.clone(),
        None if std::path::Path::new("robots").is_dir() => PathBuf::from("robots"),
        None => {
            built_in = match super::agent::built_in_platforms() {
                Ok(dir) => dir,
                Err(e) => return super::fail(2, format!("agent do: {e:#}")),
            };
            built_in.path().join("robots")
        }
    };
    let platforms = fleetkb_agent::platform::PlatformLibrary::new(&robots);
    let mut kb = match fleetkb_agent::kb::Kb::open(
        &args.kb,
        std::sync::Arc::new(fleetkb_agent::kb::SystemClock),
    ) {
        Ok(k) => k,
        Err(e) => return super::fail(2, format!("agent do: {e}")),
    };
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64);
    let acted = match fleetkb_agent::exec::act(&mut kb, world, &platforms, &request, now) {
        Ok(a) => a,
        Err(e) => return super::fail(2, format!("agent do: {e}")),
    };
    if let Err(e) = kb.sync_to_disk() {
        return super::fail(2, format!("agent do: {e}"));
    }
    finish(serde_json::json!(acted), args)
}

/// Through the running service: `POST /do` with the world and the request.
fn via(
    addr: &str,
    world: &str,
    args: &DoArgs,
    request: &fleetkb_agent::exec::ActRequest,
) -> ExitCode {
    let world: serde_json::Value = match serde_json::from_str(world) {
        Ok(w) => w,
        Err(e) => return super::fail(2, format!("agent do: {}: {e}", args.world.display())),
    };
    let body = serde_json::json!({
        "world": world,
        "verb": request.verb,
        "action": request.action,
        "object": request.object,
        "location": request.location,
        "autonomous": request.autonomous,
        "no_record": request.no_record,
    });
    let answer = super::serve::client::call(
        addr,
        "POST",
        "/do",
        Some("application/json"),
        Some(body.to_string().into_bytes()),
    );
    match answer {
        Err(e) => super::fail(2, format!("agent do: {e}")),
        Ok(a) if a.status == 200 => match serde_json::from_str(&a.body) {
            Ok(v) => finish(v, args),
            Err(e) => super::fail(2, format!("agent do: the service's answer: {e}")),
        },
        Ok(a) => super::fail(2, format!("agent do: {}", a.message())),
    }
}

/// Prints the outcome, writes the world after it; exit 0 or 1.
fn finish(acted: serde_json::Value, args: &DoArgs) -> ExitCode {
    if let Some(out) = &args.world_out {
        let text = serde_json::to_string_pretty(&acted["world"]).unwrap_or_default();
        if let Err(e) = std::fs::write(out, text + "\n") {
            return super::fail(2, format!("agent do: {}: cannot write: {e}", out.display()));
        }
    }
    println!(
        "{}",
        serde_json::to_string_pretty(&acted).unwrap_or_default()
    );
    if acted["success"] == serde_json::json!(true) {
        ExitCode::SUCCESS
    } else {
        super::fail(
            1,
            format!("agent do: {}", acted["said"].as_str().unwrap_or("")),
        )
    }
}
