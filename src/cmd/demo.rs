//! `fleetkb demo`: the seeds' scenarios on an embedded hub.

use clap::Args;
use std::process::ExitCode;

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Keep the hub running afterwards, printing its address and tokens.
    #[arg(long)]
    pub serve: bool,
}

pub fn run(_args: DemoArgs) -> ExitCode {
    super::fail(2, "demo: not built yet")
}
