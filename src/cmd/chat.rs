//! `fleetkb agent chat`: talk to the robot (SPEC section 10). One
//! utterance a line on stdin, the robot's answer to each on one line of
//! stdout (`--json`: the whole reply, what was stated, ordered and
//! staged). Through a running `agent serve` when one holds the KB (its
//! `POST /world`, `POST /say` and `POST /watch`), else on the folder
//! directly. `--watch FILE` shows the robot a sequence of snapshots each
//! time it waits to be shown something ("Watch my actions.").
//!
//! Exit codes: 0 when stdin ends; 2 bad usage, an unusable knowledge base
//! or world, or an utterance that could not be read (named by its line on
//! stderr; the others are still answered).

use clap::Args;
use std::io::BufRead;
use std::path::PathBuf;
use std::process::ExitCode;

pub const HELP: &str = "\
Each line of stdin is one utterance of --speaker in the controlled English
of docs/reference/dialogue.md; each answer is one line of stdout. What the
speaker states goes into the speaker's model (and the robot's, when it
contradicts nothing the robot knows); an order becomes a desire; what is
taught is staged for the next sync, credited to the robot. Query what was
stated with `agent query --model SPEAKER`. With --world, the snapshot is
assessed into the models first (as `agent assess` computes it).

Watching: after \"Watch my actions.\" the robot waits to be shown something;
each --watch FILE (JSON lines of snapshots, as `agent watch` reads) is shown
in turn whenever it waits, and its answer (what it recognized, or \"Need to
learn this one.\") is one more line of stdout; the next utterance describes
an action it did not know (\"Tom takes the cup.\").

Example:
  printf 'The yellow banana is big!\\nGive me the banana.\\n' |
    fleetkb agent chat --kb ./kb --speaker tom --world scene.json
  printf 'Watch my actions.\\nTom takes the cup.\\nStop watching.\\n' |
    fleetkb agent chat --kb ./kb --speaker tom --watch take.jsonl

Exit codes:
  0  stdin ended
  2  bad usage, an unusable knowledge base or world, or an utterance that
     could not be read (its line on stderr; the others are answered)";

#[derive(Debug, Args)]
pub struct ChatArgs {
    /// The knowledge base folder.
    #[arg(long)]
    pub kb: PathBuf,
    /// Who speaks: the agent whose model the words are grounded in.
    #[arg(long)]
    pub speaker: String,
    /// A world snapshot to assess into the models first.
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// The speaker's language: labels are looked up and answered in it.
    #[arg(long, default_value = "en", value_parser = ["en", "fr", "es"])]
    pub lang: String,
    /// Print each reply as one line of JSON instead of the answer alone.
    #[arg(long)]
    pub json: bool,
    /// Snapshots (JSON lines) to show the robot, in turn, each time it
    /// waits to be shown something after "Watch my actions.".
    #[arg(long)]
    pub watch: Vec<PathBuf>,
}

pub fn run(args: &ChatArgs) -> ExitCode {
    use super::serve::client::{Route, route};
    let world = match &args.world {
        Some(p) => match std::fs::read_to_string(p) {
            Ok(t) => Some(t),
            Err(e) => return super::fail(2, format!("agent chat: {}: {e}", p.display())),
        },
        None => None,
    };
    let mut shows = std::collections::VecDeque::new();
    for p in &args.watch {
        match std::fs::read_to_string(p) {
            Ok(t) => shows.push_back((p.display().to_string(), t)),
            Err(e) => return super::fail(2, format!("agent chat: --watch {}: {e}", p.display())),
        }
    }
    match route(&args.kb) {
        Ok(Route::Service(addr)) => via_service(&addr, args, world.as_deref(), shows),
        Ok(Route::Direct(_lock)) => direct(args, world.as_deref(), shows),
        Err(e) => super::fail(2, format!("agent chat: {e}")),
    }
}

fn print(args: &ChatArgs, reply: &serde_json::Value) {
    if args.json {
        println!("{reply}");
    } else {
        println!("{}", reply["answer"].as_str().unwrap_or_default());
    }
}

fn lines(mut each: impl FnMut(usize, &str) -> Result<(), String>) -> ExitCode {
    let mut failed = false;
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let line = match line {
            Ok(l) => l,
            Err(e) => return super::fail(2, format!("agent chat: stdin line {}: {e}", n + 1)),
        };
        if line.trim().is_empty() {
            continue;
        }
        if let Err(e) = each(n + 1, &line) {
            eprintln!("fleetkb: agent chat: stdin line {}: {e}", n + 1);
            failed = true;
        }
    }
    if failed {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    }
}

/// The files still to show the robot: (name, JSON lines).
type Shows = std::collections::VecDeque<(String, String)>;

fn direct(args: &ChatArgs, world: Option<&str>, mut shows: Shows) -> ExitCode {
    use fleetkb_agent::kb::{Kb, SystemClock};
    use fleetkb_agent::watch;
    let mut kb = match Kb::open(&args.kb, std::sync::Arc::new(SystemClock)) {
        Ok(k) => k,
        Err(e) => return super::fail(2, format!("agent chat: {e}")),
    };
    let (_held, robots) = match super::agent::platforms_dir(None) {
        Ok(r) => r,
        Err(e) => return super::fail(2, format!("agent chat: {e:#}")),
    };
    let platforms = fleetkb_agent::platform::PlatformLibrary::new(&robots);
    if let Some(text) = world
        && let Err(e) = fleetkb_agent::service::assess_into(&mut kb, text, &platforms)
    {
        return super::fail(2, format!("agent chat: --world: {e}"));
    }
    let params = watch::WatchParams::default();
    let mut dialogue = fleetkb_agent::dialogue::Dialogue::new();
    let code = lines(|_, line| {
        let mut reply = dialogue
            .say(&mut kb, &args.speaker, line, &args.lang)
            .map_err(|e| e.to_string())?;
        print(args, &reply.to_json());
        while reply.watching
            && let Some((file, text)) = shows.pop_front()
        {
            let obs = watch::read_jsonl(&text, &file)
                .and_then(|seq| watch::observe(&seq, &platforms, &params))
                .map_err(|e| format!("--watch: {e}"))?;
            reply = dialogue
                .watched(&mut kb, &args.speaker, &obs, &params.matcher)
                .map_err(|e| e.to_string())?;
            print(args, &reply.to_json());
        }
        Ok(())
    });
    if let Err(e) = kb.sync_to_disk() {
        return super::fail(2, format!("agent chat: {e}"));
    }
    code
}

fn via_service(addr: &str, args: &ChatArgs, world: Option<&str>, mut shows: Shows) -> ExitCode {
    use super::serve::client::call;
    if let Some(text) = world {
        match call(
            addr,
            "POST",
            "/world",
            Some("application/json"),
            Some(text.as_bytes().to_vec()),
        ) {
            Ok(a) if a.status == 200 => {}
            Ok(a) => return super::fail(2, format!("agent chat: --world: {}", a.message())),
            Err(e) => return super::fail(2, format!("agent chat: {e}")),
        }
    }
    // One JSON request to the service, its JSON answer.
    let post = |path: &str, body: serde_json::Value| -> Result<serde_json::Value, String> {
        let a = call(
            addr,
            "POST",
            path,
            Some("application/json"),
            Some(body.to_string().into_bytes()),
        )?;
        if a.status != 200 {
            return Err(a.message());
        }
        serde_json::from_str(&a.body).map_err(|e| e.to_string())
    };
    lines(|_, line| {
        let mut v = post(
            "/say",
            serde_json::json!({"speaker": args.speaker, "text": line, "lang": args.lang}),
        )?;
        print(args, &v);
        while v["watching"] == serde_json::Value::Bool(true)
            && let Some((file, text)) = shows.pop_front()
        {
            v = post(
                "/watch",
                serde_json::json!({"speaker": args.speaker, "snapshots": text}),
            )
            .map_err(|e| format!("--watch {file}: {e}"))?;
            print(args, &v);
        }
        Ok(())
    })
}
