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

A shared plan runs with its roles bound (`--role larry=larry --role
robot=panda-1`) or balanced with a person (`--balanced-with larry`); at a
person's step the robot says what they are to do and waits: on a terminal
it asks, and Enter (or `done`) closes the step; `--done 1,3` answers for
steps 1 and 3 in advance (for scripts). Without a terminal and without
that answer it stops, prints `waiting` and exits 1:
`fleetkb agent do --kb ./kb --world w.json --role robert=panda-1 --role
larry=larry --done 2 uncover toy` answers larry's step 2 in advance.

Example:
  fleetkb agent do --kb ./kb --world world.json pick can-1

Exit codes:
  0  every step ran
  1  a step could not run (the reason is in `said`, also on stderr), or a
     shared plan waits for a person's step nobody answered for (`waiting`)
  2  bad usage, an unusable KB or world, an unknown verb, or a shared plan
     whose roles are bound to nobody";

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
    /// Bind a shared plan's role to an agent (NAME=AGENT; the KB's own id
    /// is the robot, any other id a person); repeatable.
    #[arg(long = "role", value_name = "NAME=AGENT")]
    pub roles: Vec<String>,
    /// Share a plan's steps balanced with this person (seed 000
    /// Algorithm 2) instead of by its roles.
    #[arg(long, value_name = "PERSON")]
    pub balanced_with: Option<String>,
    /// Steps (kb:order) the people are done with when the plan reaches
    /// them, comma-separated (non-interactive answers).
    #[arg(long, value_delimiter = ',', value_name = "STEPS")]
    pub done: Vec<i64>,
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
    let mut roles = std::collections::BTreeMap::new();
    for r in &args.roles {
        match r.split_once('=') {
            Some((name, agent)) if !name.is_empty() && !agent.is_empty() => {
                roles.insert(name.to_owned(), agent.to_owned());
            }
            _ => return super::fail(2, format!("agent do: --role {r}: expected NAME=AGENT")),
        }
    }
    let request = fleetkb_agent::exec::ActRequest {
        verb: args.verb.clone(),
        action: args.action.clone(),
        object: args.object.clone(),
        location: args.on.clone(),
        autonomous: args.autonomous,
        no_record: args.no_record,
        roles,
        balanced_with: args.balanced_with.clone(),
        done: args.done.clone(),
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
    let mut started = match fleetkb_agent::exec::start(&mut kb, world, &platforms, &request, now) {
        Ok(a) => a,
        Err(e) => return super::fail(2, format!("agent do: {e}")),
    };
    let mut reports = Vec::new();
    // A person's step: ask on the terminal, go on when they are done.
    while let Some(pending) = started.pending.take() {
        let Some(waiting) = started.acted.waiting.clone() else {
            break;
        };
        if !ask(&waiting.said) {
            break;
        }
        reports.append(&mut started.acted.reports);
        let world = match fleetkb_agent::assess::World::from_json(&started.acted.world.to_string())
        {
            Ok(w) => w,
            Err(e) => return super::fail(2, format!("agent do: {e}")),
        };
        started = match fleetkb_agent::exec::resume(
            &mut kb,
            world,
            &platforms,
            pending,
            &waiting.person,
            &request.done,
            now,
        ) {
            Ok(a) => a,
            Err(e) => return super::fail(2, format!("agent do: {e}")),
        };
    }
    reports.append(&mut started.acted.reports);
    let mut acted = started.acted;
    acted.experiences = reports.iter().flat_map(|r| r.experiences.clone()).collect();
    acted.reports = reports;
    if let Err(e) = kb.sync_to_disk() {
        return super::fail(2, format!("agent do: {e}"));
    }
    finish(serde_json::json!(acted), args)
}

/// Says a person's turn on stderr and, on a terminal, waits for their
/// answer: true when they are done (Enter or "done"), false otherwise
/// (no terminal, end of input, anything else).
fn ask(said: &str) -> bool {
    use std::io::IsTerminal;
    if !std::io::stdin().is_terminal() {
        return false;
    }
    eprint!("{said} [done] ");
    let mut line = String::new();
    match std::io::stdin().read_line(&mut line) {
        Ok(0) | Err(_) => false,
        Ok(_) => matches!(line.trim(), "" | "done" | "Done" | "yes" | "ok"),
    }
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
        "roles": request.roles,
        "balanced_with": request.balanced_with,
        "done": request.done,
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
            Ok(v) => answered(addr, v, args),
            Err(e) => super::fail(2, format!("agent do: the service's answer: {e}")),
        },
        Ok(a) => super::fail(2, format!("agent do: {}", a.message())),
    }
}

/// The service's answer: while its plan waits for a person who answers
/// on the terminal, `POST /do/{run}/done` goes on with it.
fn answered(addr: &str, mut acted: serde_json::Value, args: &DoArgs) -> ExitCode {
    loop {
        let (Some(run), Some(person), Some(said)) = (
            acted["run"].as_str().map(str::to_owned),
            acted["waiting"]["person"].as_str().map(str::to_owned),
            acted["waiting"]["said"].as_str().map(str::to_owned),
        ) else {
            return finish(acted, args);
        };
        if !ask(&said) {
            return finish(acted, args);
        }
        let body = serde_json::json!({ "person": person, "done": args.done });
        let answer = super::serve::client::call(
            addr,
            "POST",
            &format!("/do/{run}/done"),
            Some("application/json"),
            Some(body.to_string().into_bytes()),
        );
        acted = match answer {
            Ok(a) if a.status == 200 => match serde_json::from_str(&a.body) {
                Ok(v) => v,
                Err(e) => return super::fail(2, format!("agent do: the service's answer: {e}")),
            },
            Ok(a) => return super::fail(2, format!("agent do: {}", a.message())),
            Err(e) => return super::fail(2, format!("agent do: {e}")),
        };
    }
}

/// Prints the outcome, writes the world after it; exit 0, or 1 (also
/// while a plan waits for a person).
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
    } else if acted["waiting"].is_object() {
        super::fail(
            1,
            format!(
                "agent do: {} (answer with --done {})",
                acted["said"].as_str().unwrap_or(""),
                acted["waiting"]["step"]
            ),
        )
    } else {
        super::fail(
            1,
            format!("agent do: {}", acted["said"].as_str().unwrap_or("")),
        )
    }
}
