//! `fleetkb demo [--serve]`: the seeds' scenarios on an embedded hub with
//! three robots (SPEC.md section 8); the scenes live in `crate::demo`.
//!
//! Exit 0 when every scene ran and its checks held; 1 when the demo could
//! not start (say, the port of `--serve` is taken), a step errored or a
//! check failed, with the scene and what was expected on stderr.

use clap::Args;
use std::process::ExitCode;

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Keep the hub running afterwards, printing its address and tokens.
    #[arg(long)]
    pub serve: bool,
    /// Where the hub listens (default: a free loopback port; with --serve, 127.0.0.1:7878).
    #[arg(long)]
    pub listen: Option<String>,
}

pub fn run(args: DemoArgs) -> ExitCode {
    let options = crate::demo::DemoOptions {
        serve: args.serve,
        listen: args.listen,
    };
    let mut out = std::io::stdout();
    match crate::demo::run(&options, &mut out) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => super::fail(1, format!("demo: {e:#}")),
    }
}
