//! Learning actions by watching and recognizing them on another body
//! (seed 002 CHRIS, sections III-A and V-B; docs/reference/recognition.md).
//!
//! - `observe`: snapshots → perceptual primitives (`assess::primitives`,
//!   not duplicated here) → segments, each with the state before and after;
//!   a JSON-lines reader of snapshots; dropped detections held a few frames;
//! - `definition`: a labelled segment ("Larry takes the ball") → an
//!   object-independent perceptual definition over role variables, and its
//!   RDF in an actions item, which `agent sync` shares;
//! - `matcher`: a segment against every definition: role binding by
//!   search, alignment by a weighted edit distance that tolerates false
//!   motion, missed contacts and near-simultaneous events out of order;
//!   a rejection when nothing matches well;
//! - `split`: a segment explained as two actions one after the other,
//!   when two were done less than the segment gap apart;
//! - `together`: a segment divided by person, when two people act at
//!   once on disjoint things;
//! - `plan`: recognized actions of two people → a shared plan item;
//! - `simulate`: scripted cover, uncover, take, put, touch and give scenes
//!   with random people, objects and trajectories (a tuning cast and a
//!   held-out one), and perception noise models A to E, for the
//!   benchmark and the tests;
//! - `evaluate`: the benchmark's protocol (learn, then recognize a tuning
//!   set and held-out sets), shared by the benchmark and its smoke test.
//!
//! Every threshold is a field of [`WatchParams`] with a documented default.

pub mod definition;
pub mod evaluate;
pub mod label;
pub mod matcher;
pub mod observe;
pub mod plan;
pub mod simulate;
pub mod split;
pub mod together;

pub use definition::{Definition, Example, RoleAtom, definitions_in};
pub use label::Label;
pub use matcher::{MatchParams, Recognition, Verdict, recognize};
pub use observe::{Observation, Segment, observe, read_jsonl, read_series, to_jsonl};
pub use split::recognize_all;

use crate::assess::primitives::PrimitiveParams;
use crate::kb::Kb;
use fleetkb_core::ids::{ItemId, ItemKind, ItemRef};
use oxigraph::model::NamedNode;

/// Every parameter of watching, with the documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct WatchParams {
    /// Primitive detection (contact and motion thresholds, the 1 s gap that
    /// separates actions, the observer).
    pub primitives: PrimitiveParams,
    /// A hand or person missing from a snapshot (a dropped detection)
    /// keeps its last pose for up to this many frames, as an EgoSphere
    /// keeps what it saw (a missing object is kept until seen again, see
    /// `observe`). Default 10.
    pub hold_frames: usize,
    /// A hidden object is carried by a hand whose centre was within
    /// `primitives.hand_radius + primitives.contact_off` plus this of its
    /// surface when it was last seen (and that moved with it), metres: the
    /// calibration error of two detections. Default 0.02.
    pub carry_margin: f64,
    /// A hand and an object move together when both moved more than this
    /// between the object's last two sightings, metres (jitter moves
    /// neither this far). Default 0.015.
    pub carry_motion: f64,
    /// Segments with fewer events than this are noise, not actions. Default 3.
    pub min_events: usize,
    /// A change of `visible`, or of `contact` between two objects, undone
    /// within this many seconds is flicker, not an event. Default 0.5.
    pub flicker: f64,
    /// An object is displaced by a segment when its place after differs
    /// from its place before by more than this, metres. Default 0.05.
    pub displace_threshold: f64,
    /// Places before and after a segment are means over this long,
    /// seconds. Default 0.25.
    pub displace_window: f64,
    /// Cut segments at every gap of `primitives.segment_gap` even while
    /// something moves (seed 002's plain rule). Default false: a segment
    /// stays open while anything moves.
    pub split_while_moving: bool,
    /// The matcher's costs and rejection threshold.
    pub matcher: MatchParams,
}

impl Default for WatchParams {
    fn default() -> WatchParams {
        WatchParams {
            primitives: PrimitiveParams::default(),
            hold_frames: 10,
            carry_margin: 0.02,
            carry_motion: 0.015,
            min_events: 3,
            flicker: 0.5,
            displace_threshold: 0.05,
            displace_window: 0.25,
            split_while_moving: false,
            matcher: MatchParams::default(),
        }
    }
}

/// Why watching failed.
#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    /// A snapshot line is not a usable world.
    #[error("{file}:{line}: {problem}")]
    Snapshot {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        problem: String,
    },
    /// Scene building failed (a platform, a joint).
    #[error(transparent)]
    Assess(#[from] crate::assess::AssessError),
    /// A label does not fit what was seen.
    #[error("{0}")]
    Label(String),
    /// The knowledge base refused the item.
    #[error(transparent)]
    Kb(#[from] crate::kb::KbError),
    /// A stored definition is malformed.
    #[error("item {item}: {problem}")]
    Definition {
        /// The item's root IRI.
        item: String,
        /// What is wrong.
        problem: String,
    },
}

/// An item id and IRI segment from words ("cover" → `cover`, "uncover the
/// toy" → `uncover-the-toy`), as the dialogue names what it is taught.
pub fn slug(words: &str) -> String {
    crate::dialogue::slug(words)
}

/// Learns `segment` as the action `label` describes and stages the example
/// in the action's item, `actions/{verb}` (its other triples and earlier
/// examples kept; a new `kb:Action` at `{entity_base}actions/{verb}` if
/// there is none), credited to `credit`. Returns the item staged.
pub fn teach(
    kb: &mut Kb,
    segment: &Segment,
    obs: &Observation,
    label: &Label,
    credit: Option<&NamedNode>,
) -> Result<ItemRef, WatchError> {
    let example = definition::learn(segment, obs, label)?;
    let id = slug(&label.verb);
    let item_id =
        ItemId::new(&id).map_err(|e| WatchError::Label(format!("{}: {e}", label.verb)))?;
    let item = ItemRef::new(ItemKind::Actions, item_id.clone());
    let root = NamedNode::new(format!("{}actions/{id}", kb.config().entity_base))
        .map_err(|e| WatchError::Label(format!("{}: {e}", label.verb)))?;
    let genid = kb.config().graph_base.genid_prefix();
    let graph = definition::item_with(kb.item(&item), &root, &label.verb, example, credit, &genid)?;
    kb.stage_put(ItemKind::Actions, &item_id, graph)?;
    Ok(item)
}
