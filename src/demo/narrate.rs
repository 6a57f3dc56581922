//! The demo's voice: scene headings, who-said-or-did-what lines, and the
//! checks that make each scene's outcome part of the demo's exit code.
//!
//! The one thing to know: a failed check is an error carrying the scene
//! and what was expected, so `?` stops the demo at the first surprise.

use anyhow::bail;
use std::fmt::Display;
use std::io::Write;

/// Writes the narration and counts the checks that held.
pub struct Narrator<'a> {
    out: &'a mut dyn Write,
    scene: String,
    checks: usize,
}

impl<'a> Narrator<'a> {
    pub fn new(out: &'a mut dyn Write) -> Self {
        Narrator {
            out,
            scene: String::new(),
            checks: 0,
        }
    }

    /// The number of checks that held so far.
    pub fn checks(&self) -> usize {
        self.checks
    }

    /// A plain line.
    pub fn line(&mut self, text: &str) -> anyhow::Result<()> {
        writeln!(self.out, "{text}")?;
        self.out.flush()?;
        Ok(())
    }

    /// Starts scene `number`, with where it comes from in the seeds.
    pub fn scene(&mut self, number: usize, title: &str, source: &str) -> anyhow::Result<()> {
        self.scene = format!("scene {number} ({title})");
        self.line("")?;
        self.line(&format!("Scene {number}. {title}"))?;
        self.line(&format!("         [{source}]"))
    }

    /// `who` says or does `what`.
    pub fn say(&mut self, who: &str, what: impl Display) -> anyhow::Result<()> {
        let mut lines = what.to_string();
        if lines.is_empty() {
            lines.push(' ');
        }
        for (i, l) in lines.lines().enumerate() {
            let who = if i == 0 { who } else { "" };
            self.line(&format!("  {who:<9}{l}"))?;
        }
        Ok(())
    }

    /// Checks an outcome of the scene: prints it when it holds, fails the
    /// demo with `expected` when it does not.
    pub fn check(&mut self, holds: bool, expected: impl Display) -> anyhow::Result<()> {
        if !holds {
            let _ = self.line(&format!("  CHECK FAILED: {expected}"));
            bail!("{}: check failed: {expected}", self.scene);
        }
        self.checks += 1;
        self.line(&format!("  ok       {expected}"))
    }
}

/// The first seven hex digits of a commit, as git shows it.
pub fn short(commit: &str) -> &str {
    commit.get(..7).unwrap_or(commit)
}

/// The local name of an IRI: what follows the last `#` or `/`.
pub fn local(iri: &str) -> &str {
    iri.rsplit(['#', '/']).next().unwrap_or(iri)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_check_names_the_scene_and_stops() {
        let mut out = Vec::new();
        let mut n = Narrator::new(&mut out);
        n.scene(2, "perception", "seed 001").expect("write");
        n.check(true, "one holds").expect("holds");
        let err = n.check(false, "two holds").expect_err("fails");
        assert_eq!(n.checks(), 1);
        assert_eq!(
            err.to_string(),
            "scene 2 (perception): check failed: two holds"
        );
        let text = String::from_utf8(out).expect("utf-8");
        assert!(text.contains("  ok       one holds\n"), "{text}");
        assert!(text.contains("  CHECK FAILED: two holds\n"), "{text}");
    }

    #[test]
    fn names_are_shortened_as_people_read_them() {
        assert_eq!(short("3f2a1c9d0e"), "3f2a1c9");
        assert_eq!(short("abc"), "abc");
        assert_eq!(local("https://w3id.org/fleetkb#grasp"), "grasp");
        assert_eq!(local("http://example.org/london/videoTape2"), "videoTape2");
    }
}
