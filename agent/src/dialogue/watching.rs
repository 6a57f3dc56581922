//! "Watch my actions" (seed 002 V-B): the robot watches what it is shown
//! (`Dialogue::watched`, a sequence of snapshots already observed),
//! announces each action it recognizes ("I saw John put the book") and,
//! for one it does not know, says "Need to learn this one." and takes the
//! next utterance as its description ("John puts the coffee cup"), which
//! teaches a perceptual definition staged in the action's item for the
//! next sync. "Stop watching" ends it.

use super::speak::capitalized;
use super::{Dialogue, DialogueError, Reply, Session};
use crate::kb::Kb;
use crate::watch::{self, Label, MatchParams, Observation, Segment, Verdict};
use oxigraph::model::NamedNode;

/// A speaker's watching: the segment waiting for its description.
#[derive(Debug, Default)]
pub(crate) struct Watching {
    unknown: Option<(Segment, Observation)>,
}

fn words(text: &str) -> String {
    text.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .collect::<Vec<_>>()
        .join(" ")
}

/// "I saw Larry cover the ball with the box."
pub(crate) fn sentence(r: &watch::Recognition, obs: &Observation) -> String {
    let mut s = format!("I saw {} {}", capitalized(&r.agent), r.name);
    for (i, (_, who)) in r.arguments.iter().enumerate() {
        let words = who.replace(['-', '_'], " ");
        if obs.humans.contains(who) {
            s.push_str(&format!(" to {}", capitalized(&words)));
        } else if i == 0 {
            s.push_str(&format!(" the {words}"));
        } else {
            s.push_str(&format!(" with the {words}"));
        }
    }
    s.push('.');
    s
}

impl Dialogue {
    /// Handles what belongs to watching: the order to watch, the answer to
    /// "Need to learn this one", stopping. `None`: not about watching.
    pub(crate) fn watch_say(
        &mut self,
        kb: &mut Kb,
        speaker: &str,
        text: &str,
        lang: &str,
    ) -> Result<Option<Reply>, DialogueError> {
        let said = words(text);
        let mut reply = Reply::default();
        if matches!(
            said.as_str(),
            "watch my actions" | "watch me" | "watch what i do"
        ) {
            self.watching
                .insert(speaker.to_owned(), Watching::default());
            reply.say("Ok. Show me something.");
            reply.watching = true;
            return Ok(Some(reply));
        }
        let Some(w) = self.watching.get_mut(speaker) else {
            return Ok(None);
        };
        if matches!(
            said.as_str(),
            "stop watching" | "it is finished" | "that is all"
        ) {
            self.watching.remove(speaker);
            reply.say("Ok.");
            return Ok(Some(reply));
        }
        let Some((segment, obs)) = w.unknown.take() else {
            return Ok(None);
        };
        let session = self.session(kb, speaker, lang)?;
        let taught = Label::parse(text)
            .and_then(|label| session.teach_watched(kb, &segment, &obs, &label, &mut reply));
        match taught {
            Ok(()) => {
                reply.say("Ok. Show me something.");
                reply.watching = true;
            }
            Err(crate::watch::WatchError::Kb(e)) => return Err(e.into()),
            Err(e) => {
                reply.say(format!("{}.", capitalized(&e.to_string())));
                reply.say("Who did what to which object?");
                reply.asks = true;
                if let Some(w) = self.watching.get_mut(speaker) {
                    w.unknown = Some((segment, obs));
                }
            }
        }
        Ok(Some(reply))
    }

    /// The robot watched `obs` while `speaker` showed it something: each
    /// segment recognized is announced; the first it cannot recognize is
    /// asked about (the reply `asks`) and the rest wait.
    pub fn watched(
        &mut self,
        kb: &mut Kb,
        speaker: &str,
        obs: &Observation,
        params: &MatchParams,
    ) -> Result<Reply, DialogueError> {
        let mut reply = Reply::default();
        if !self.watching.contains_key(speaker) {
            reply.say("Tell me to watch your actions first.");
            return Ok(reply);
        }
        let (defs, _) = watch::definitions_in(kb);
        if obs.segments.is_empty() {
            reply.say("I saw nothing happen.");
        }
        'segments: for segment in &obs.segments {
            for verdict in watch::recognize_all(segment, obs, &defs, params) {
                match verdict {
                    Verdict::Recognized(r) => reply.say(sentence(&r, obs)),
                    Verdict::Unknown { .. } => {
                        reply.say("Need to learn this one.");
                        reply.asks = true;
                        if let Some(w) = self.watching.get_mut(speaker) {
                            w.unknown = Some((segment.clone(), obs.clone()));
                        }
                        break 'segments;
                    }
                }
            }
        }
        // Nothing waits for a description: show me more.
        reply.watching = !reply.asks;
        Ok(reply)
    }
}

impl Session {
    /// Stages the example in the action's item, credited to the robot.
    fn teach_watched(
        &mut self,
        kb: &mut Kb,
        segment: &Segment,
        obs: &Observation,
        label: &Label,
        reply: &mut Reply,
    ) -> Result<(), crate::watch::WatchError> {
        let member = NamedNode::new(format!("{}members/{}", self.graph_base, self.me)).ok();
        let item = watch::teach(kb, segment, obs, label, member.as_ref())?;
        if !reply.staged.contains(&item) {
            reply.staged.push(item);
        }
        Ok(())
    }
}
