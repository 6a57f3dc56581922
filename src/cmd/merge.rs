//! `fleetkb merge BASE OURS THEIRS`: the hub's item merge as a command and a
//! git merge driver. Exit 0 merged, 1 conflict (reasons on stderr), 2 bad input.

use super::item_file;
use clap::Args;
use fleetkb_core::ids::{ItemKind, ItemRef};
use fleetkb_core::merge::{ItemMerge, MergeRules, merge_item};
use fleetkb_core::ontology::Ontology;
use fleetkb_core::rdf_input::{RdfSyntax, parse_triples};
use std::collections::HashSet;
use std::path::PathBuf;
use std::process::ExitCode;

/// `--help` of `fleetkb merge`.
pub const HELP: &str = "\
Each file is N-Triples or Turtle (by extension; an empty file is an absent
item). As a git merge driver, in .git/config:
  [merge \"fleetkb\"]
      driver = fleetkb merge %O %A %B --path %P -o %A
and in .gitattributes: `*.nt merge=fleetkb`.

Example:
  fleetkb merge base.nt ours.nt theirs.nt --kind actions
  fleetkb merge base.nt ours.nt theirs.nt --path actions/3f/pick.nt -o ours.nt

Exit codes:
  0  merged; the canonical N-Triples on stdout (or in the -o file)
  1  conflict; the reasons on stderr, and the plain set merge as output for a
     person to edit
  2  bad usage, or an unreadable or invalid file (file, line and column on stderr)";

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The common ancestor's file (empty: the item did not exist).
    pub base: PathBuf,
    /// Our side's file (empty: deleted on our side).
    pub ours: PathBuf,
    /// Their side's file (empty: deleted on their side).
    pub theirs: PathBuf,
    /// The item's kind; validates the merged item against its shapes.
    #[arg(long)]
    pub kind: Option<ItemKind>,
    /// The item's repository path (`{kind}/{shard}/{id}.nt`, or the earlier
    /// flat `{kind}/{id}.nt`; git's %P); sets the kind when --kind is absent.
    #[arg(long)]
    pub path: Option<String>,
    /// Write the result to this file instead of stdout (git's %A). On a
    /// conflict the file gets the plain set merge for a person to edit.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// An ontology file (Turtle, N-Triples, RDF/XML or JSON-LD, by its
    /// extension) whose functional properties count besides the bundled
    /// ontology's, e.g. the fleet's own `ontology/*/*.nt`; may be repeated.
    #[arg(long)]
    pub ontology: Vec<PathBuf>,
    /// Graph base under which blank nodes are skolemized.
    #[arg(long, default_value = "https://kb.example.org/local/")]
    pub graph_base: String,
}

pub fn run(args: MergeArgs) -> ExitCode {
    let genid = format!("{}.well-known/genid/", args.graph_base);
    let base = match item_file::read(&args.base, &genid) {
        Ok(b) => b,
        Err(e) => return super::fail(2, e),
    };
    // Ours and theirs mostly repeat base: read them side by side, checking
    // only the lines they changed.
    let read = |p: &PathBuf| item_file::read_against(p, &genid, base.as_ref());
    let (ours, theirs) = std::thread::scope(|s| {
        let theirs = s.spawn(|| read(&args.theirs));
        let ours = read(&args.ours);
        (
            ours,
            theirs
                .join()
                .unwrap_or_else(|_| Err("reading theirs failed".into())),
        )
    });
    let (ours, theirs) = match (ours, theirs) {
        (Ok(o), Ok(t)) => (o, t),
        (Err(e), _) | (_, Err(e)) => return super::fail(2, e),
    };
    let kind = args.kind.or_else(|| {
        args.path
            .as_deref()
            .and_then(ItemRef::from_repo_path)
            .map(|item| item.kind)
    });
    let functional = match functional_properties(&args.ontology) {
        Ok(f) => f,
        Err(e) => return super::fail(2, e),
    };
    let rules = MergeRules::with_functional(&functional);
    let (text, code) = match merge_item(kind, base.as_ref(), ours.as_ref(), theirs.as_ref(), &rules)
    {
        ItemMerge::Clean(merged) => (merged.map(|g| g.to_ntriples()).unwrap_or_default(), 0),
        ItemMerge::Conflict { reasons, candidate } => {
            eprintln!("fleetkb: merge conflict ({} reasons):", reasons.len());
            for reason in &reasons {
                eprintln!("  {}: {reason}", reason.code());
            }
            let kept = candidate.as_ref().or(ours.as_ref());
            (kept.map(|g| g.to_ntriples()).unwrap_or_default(), 1)
        }
    };
    let written = match &args.output {
        Some(path) => std::fs::write(path, &text)
            .map_err(|e| format!("{}: cannot write: {e}", path.display())),
        None => {
            use std::io::Write;
            std::io::stdout()
                .write_all(text.as_bytes())
                .map_err(|e| format!("stdout: {e}"))
        }
    };
    match written {
        Ok(()) => ExitCode::from(code),
        Err(e) => super::fail(2, e),
    }
}

/// The bundled ontology's functional properties plus those of each
/// `--ontology` file.
fn functional_properties(files: &[PathBuf]) -> Result<HashSet<String>, String> {
    let mut out = Ontology::bundled().functional_properties().clone();
    for path in files {
        let name = path.display().to_string();
        let syntax = RdfSyntax::from_path(&name).ok_or_else(|| {
            format!("{name}: unknown RDF syntax (use .ttl, .nt, .rdf, .owl or .jsonld)")
        })?;
        let data = std::fs::read(path).map_err(|e| format!("{name}: cannot read: {e}"))?;
        let triples = parse_triples(&data, syntax, None).map_err(|e| match e.position {
            Some((line, column)) => format!("{name}:{line}:{column}: {}", e.message),
            None => format!("{name}: {}", e.message),
        })?;
        out.extend(
            Ontology::from_triples(triples)
                .functional_properties()
                .iter()
                .cloned(),
        );
    }
    Ok(out)
}
