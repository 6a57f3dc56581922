//! Every `fleetkb` command's `--help` ends with an `Example:` block and an
//! `Exit codes:` block, and every example parses as an invocation of that
//! very command. The commands are enumerated from the CLI's own definition
//! (`fleetkb::Cli`), so a new command without both blocks fails here.
//! `docs/reference/cli.md` is those help texts, rendered here.

mod shell_words;

use clap::CommandFactory;
use fleetkb::Cli;
use shell_words::shell_words;
use std::process::Command;

/// Every command as its path of names (`[]` is `fleetkb` itself), skipping
/// clap's generated `help` subcommands.
fn commands() -> Vec<Vec<String>> {
    fn walk(cmd: &clap::Command, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
        out.push(path.clone());
        for sub in cmd.get_subcommands() {
            if sub.get_name() == "help" {
                continue;
            }
            path.push(sub.get_name().to_owned());
            walk(sub, path, out);
            path.pop();
        }
    }
    let mut out = Vec::new();
    walk(&Cli::command(), &mut Vec::new(), &mut out);
    out
}

/// The indented lines under a heading line `heading` (up to a blank line).
fn block<'a>(help: &'a str, heading: &str) -> Option<Vec<&'a str>> {
    let mut lines = help.lines();
    lines.find(|l| l.trim_end().starts_with(heading))?;
    Some(
        lines
            .take_while(|l| !l.trim().is_empty())
            .map(str::trim)
            .collect(),
    )
}

/// The subcommand path an argument list selects.
fn selected(args: &[String]) -> Result<Vec<String>, String> {
    let argv = std::iter::once("fleetkb".to_owned()).chain(args.iter().cloned());
    let matches = Cli::command()
        .try_get_matches_from(argv)
        .map_err(|e| e.to_string())?;
    let mut path = Vec::new();
    let mut m = &matches;
    while let Some((name, sub)) = m.subcommand() {
        path.push(name.to_owned());
        m = sub;
    }
    Ok(path)
}

#[test]
fn every_help_has_an_example_that_parses_and_its_exit_codes() {
    let all = commands();
    assert!(all.len() >= 10, "found the commands: {all:?}");
    let mut failures = Vec::new();
    for path in &all {
        let name = std::iter::once("fleetkb")
            .chain(path.iter().map(String::as_str))
            .collect::<Vec<_>>()
            .join(" ");
        let out = Command::new(env!("CARGO_BIN_EXE_fleetkb"))
            .args(path)
            .arg("--help")
            .output()
            .expect("the fleetkb binary runs");
        let help = String::from_utf8_lossy(&out.stdout);
        if !out.status.success() {
            failures.push(format!("{name} --help exits {:?}", out.status.code()));
            continue;
        }
        match block(&help, "Example:") {
            None => failures.push(format!("{name} --help has no `Example:` block")),
            Some(lines) => {
                let examples: Vec<Vec<String>> = lines
                    .iter()
                    .map(|l| shell_words(l.trim_start_matches("$ ")))
                    .filter(|w| w.first().is_some_and(|w| w == "fleetkb"))
                    .collect();
                if examples.is_empty() {
                    failures.push(format!(
                        "{name}: the Example block shows no fleetkb command"
                    ));
                }
                for words in examples {
                    let args = &words[1..];
                    match selected(args) {
                        // A group's example may run any of its subcommands.
                        Ok(p) if p.starts_with(path) => {}
                        Ok(p) => failures.push(format!(
                            "{name}: example `{}` runs `fleetkb {}`, another command",
                            words.join(" "),
                            p.join(" ")
                        )),
                        Err(e) => failures.push(format!(
                            "{name}: example `{}` does not parse: {e}",
                            words.join(" ")
                        )),
                    }
                }
            }
        }
        let exit = help
            .lines()
            .find(|l| l.starts_with("Exit codes"))
            .map(|first| {
                let rest = block(&help, first.trim_end()).unwrap_or_default();
                std::iter::once(first)
                    .chain(rest)
                    .collect::<Vec<_>>()
                    .join("\n")
            });
        match exit {
            None => failures.push(format!("{name} --help has no `Exit codes` block")),
            Some(text) => {
                // Codes are the contract's: 0, 1, 2, 3 and nothing else.
                let codes: Vec<&str> = text
                    .lines()
                    .skip(1)
                    .filter_map(|l| l.split_whitespace().next())
                    .filter(|w| w.chars().all(|c| c.is_ascii_digit()))
                    .collect();
                if codes.iter().any(|c| !["0", "1", "2", "3"].contains(c)) {
                    failures.push(format!("{name}: exit codes {codes:?} outside 0-3"));
                }
                let is_group = help.contains("Exit codes: those of the subcommand");
                if !is_group && !codes.contains(&"0") {
                    failures.push(format!(
                        "{name}: the Exit codes block does not say what 0 means"
                    ));
                }
                if !is_group && !codes.contains(&"2") && !text.contains("2 ") {
                    failures.push(format!(
                        "{name}: the Exit codes block does not say what 2 means"
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_block_reader_reads_indented_lines_up_to_a_blank_line() {
    let help = "Usage: x\n\nExample:\n  fleetkb demo\n  $ fleetkb check a --kind actions\n\nExit codes:\n  0  ok\n";
    assert_eq!(
        block(help, "Example:"),
        Some(vec!["fleetkb demo", "$ fleetkb check a --kind actions"])
    );
    assert_eq!(block(help, "Exit codes:"), Some(vec!["0  ok"]));
    assert_eq!(block(help, "Nothing:"), None);
}

/// `fleetkb <path> --help` as the binary prints it.
fn help_of(path: &[String]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_fleetkb"))
        .args(path)
        .arg("--help")
        .output()
        .expect("the fleetkb binary runs");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// docs/reference/cli.md: an introduction, then every command's `--help`.
fn render_cli_page() -> String {
    let mut out = String::from(
        "# Command-line reference\n\n\
         <!-- Rendered from the `--help` of every command by tests/cli_help.rs; do not edit \
         by hand. After changing a command run `FLEETKB_BLESS=1 cargo test --test cli_help`. -->\n\n\
         `fleetkb` is one binary with subcommands. Every command prints `--help` with an \
         example and its exit codes, and the exit codes mean the same everywhere:\n\n\
         | code | meaning |\n|---|---|\n\
         | 0 | success |\n\
         | 1 | what the command checked does not hold: a merge conflict, an item that violates its shapes, a failed demo check |\n\
         | 2 | bad input or usage: an unreadable or invalid file (named, with line and column where it has them), a bad flag, an error answer of the hub |\n\
         | 3 | a needed server cannot be reached (the hub, for `agent sync`); nothing is lost |\n\n\
         Errors go to stderr as one line starting `fleetkb: `. A command whose standard output \
         is closed early (`fleetkb ... | head`) stops quietly with 141, a shell's code for SIGPIPE. `hub serve` logs to stderr; \
         `RUST_LOG` filters the log (default `info`) and `FLEETKB_LOG=json` writes JSON lines. \
         The formats the commands read and write are in [fleet-toml.md](fleet-toml.md), \
         [world-json.md](world-json.md), [rdf-patch.md](rdf-patch.md) and \
         [vocabulary.md](vocabulary.md); the hub's API is [http-api.md](http-api.md).\n\n\
         ## Commands\n\n",
    );
    let all = commands();
    for path in &all {
        let name = std::iter::once("fleetkb")
            .chain(path.iter().map(String::as_str))
            .collect::<Vec<_>>()
            .join(" ");
        let anchor = name.replace(' ', "-");
        out.push_str(&format!("- [`{name}`](#{anchor})\n"));
    }
    for path in &all {
        let name = std::iter::once("fleetkb")
            .chain(path.iter().map(String::as_str))
            .collect::<Vec<_>>()
            .join(" ");
        out.push_str(&format!(
            "\n## {name}\n\n```text\n{}\n```\n",
            help_of(path).trim_end()
        ));
    }
    out
}

#[test]
fn the_cli_page_is_rendered_from_every_help() {
    let page = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/reference/cli.md");
    let rendered = render_cli_page();
    if std::env::var("FLEETKB_BLESS").is_ok_and(|v| v == "1") {
        std::fs::write(&page, &rendered).expect("write docs/reference/cli.md");
        return;
    }
    let on_disk = std::fs::read_to_string(&page).unwrap_or_default();
    assert!(
        on_disk == rendered,
        "docs/reference/cli.md is not what the commands' --help render to; \
         run `FLEETKB_BLESS=1 cargo test --test cli_help` and commit the page"
    );
}

/// `fleetkb ... | head`: a reader that has gone ends the command quietly
/// with 141 (a shell's code for SIGPIPE), not a panic and a backtrace.
#[test]
fn a_closed_stdout_ends_a_command_quietly_with_141() {
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    let out = Command::new(env!("CARGO_BIN_EXE_fleetkb"))
        .args([
            "check",
            "tests/fixtures/merge/only_ours_changed/ours.ttl",
            "--kind",
            "actions",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .expect("the fleetkb binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(141), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
}
