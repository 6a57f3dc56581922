//! `fleetkb token new`: mint a member token and add the member to its fleet.
//!
//! The token is printed once and never stored; the fleet file gets only its
//! SHA-256. Exit 0 with the token on stdout, 2 (file unchanged) when the id
//! exists, the role is unknown or a name is invalid.

use clap::{Args, Subcommand};
use fleetkb_hub::config::{NewMember, add_member};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Subcommand)]
pub enum TokenCommand {
    /// Print a fresh token and add the member (with its SHA-256) to the fleet file.
    New(NewArgs),
}

#[derive(Debug, Args)]
pub struct NewArgs {
    #[arg(long)]
    pub fleet: String,
    #[arg(long)]
    pub id: String,
    /// robot, operator or reader.
    #[arg(long)]
    pub role: String,
    /// Platform folder under robots/ (robots only).
    #[arg(long)]
    pub platform: Option<String>,
    #[arg(long, default_value = "./fleets")]
    pub fleets: PathBuf,
}

pub fn run(command: TokenCommand) -> ExitCode {
    match command {
        TokenCommand::New(args) => {
            if let Err(e) = std::fs::create_dir_all(&args.fleets) {
                return super::fail(2, format!("{}: {e}", args.fleets.display()));
            }
            let new = NewMember {
                fleet: &args.fleet,
                id: &args.id,
                role: &args.role,
                platform: args.platform.as_deref(),
            };
            match add_member(&args.fleets, &new) {
                Ok(token) => {
                    println!("{token}");
                    eprintln!(
                        "fleetkb: added {} {} to fleet {}; keep the token, it is not stored",
                        args.role, args.id, args.fleet
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => super::fail(2, e),
            }
        }
    }
}
