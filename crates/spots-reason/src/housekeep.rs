//! Scoring a reasoner on Housekeep's human annotations with Housekeep's own metric.
//!
//! The data file (`housekeep-dev.json`) holds, for each object and room, ten annotators'
//! votes on every receptacle of that room. A receptacle is relevant when at least
//! [`RELEVANT_VOTES`] of them call it correct. For each (object, room) pair with a relevant
//! receptacle, the reasoner ranks the room's receptacles and the pair scores the average
//! precision of that ranking; the figure is the mean over those pairs (mAP).

use std::collections::{BTreeMap, HashSet};
use std::path::Path;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::{ObjectDesc, ReasonError, ReasonQuery, Reasoner, Receptacle};

/// Votes (of 10) that make a receptacle relevant.
pub const RELEVANT_VOTES: u32 = 6;

#[derive(Debug, Deserialize)]
struct Dataset {
    objects: Vec<DatasetObject>,
}

#[derive(Debug, Deserialize)]
struct DatasetObject {
    object: String,
    rooms: BTreeMap<String, Vec<Vote>>,
}

#[derive(Debug, Deserialize)]
struct Vote {
    receptacle: String,
    correct: u32,
}

/// The outcome of [`housekeep_map`].
#[derive(Debug, Clone, Serialize)]
pub struct HousekeepReport {
    /// Which reasoner was scored.
    pub reasoner: String,
    /// Mean average precision over the scored pairs.
    pub map: f64,
    /// (object, room) pairs scored (those with a relevant receptacle).
    pub pairs: usize,
    /// (object, room) pairs left out because no receptacle was relevant.
    pub pairs_without_relevant: usize,
    /// Distinct objects.
    pub objects: usize,
    /// mAP and pair count per room.
    pub per_room: BTreeMap<String, RoomScore>,
    /// Prompt and completion tokens over all queries.
    pub tokens: crate::TokenUsage,
    /// Wall time of the ranking, in seconds.
    pub seconds: f64,
}

/// mAP within one room.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct RoomScore {
    /// Mean average precision over this room's pairs.
    pub map: f64,
    /// Pairs scored in this room.
    pub pairs: usize,
}

/// Options of [`housekeep_map_with`].
#[derive(Debug, Clone, Default)]
pub struct HousekeepOptions {
    /// Score only every `stride`-th object (1 or 0: all of them), for quicker runs.
    pub stride: usize,
}

/// The query for one (object, room) pair: the object and the room's receptacles, named and
/// labelled as in the data, with the room as an attribute of each; no instruction.
pub fn housekeep_query(object: &str, room: &str, receptacles: &[&str]) -> ReasonQuery {
    ReasonQuery {
        id: None,
        target: ObjectDesc::new(object),
        receptacles: receptacles
            .iter()
            .map(|r| Receptacle::new(*r, *r).with("room", room.replace('_', " ")))
            .collect(),
        instruction: String::new(),
    }
}

/// Average precision of `ranked` (best first) against the set `relevant`; 0 when it is empty.
pub fn average_precision(ranked: &[&str], relevant: &HashSet<&str>) -> f64 {
    if relevant.is_empty() {
        return 0.0;
    }
    let mut hits = 0usize;
    let mut sum = 0.0;
    for (k, name) in ranked.iter().enumerate() {
        if relevant.contains(name) {
            hits += 1;
            sum += hits as f64 / (k + 1) as f64;
        }
    }
    sum / relevant.len() as f64
}

/// Scores `reasoner` on the Housekeep file at `path` (see the module docs).
///
/// # Errors
/// [`ReasonError::Io`] or [`ReasonError::Json`] for the file, or the reasoner's own errors.
pub fn housekeep_map(path: &Path, reasoner: &dyn Reasoner) -> Result<HousekeepReport, ReasonError> {
    housekeep_map_with(path, reasoner, &HousekeepOptions::default())
}

/// [`housekeep_map`] with options.
///
/// # Errors
/// As [`housekeep_map`].
pub fn housekeep_map_with(
    path: &Path,
    reasoner: &dyn Reasoner,
    options: &HousekeepOptions,
) -> Result<HousekeepReport, ReasonError> {
    let text = std::fs::read_to_string(path).map_err(|source| ReasonError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let data: Dataset = serde_json::from_str(&text).map_err(|e| ReasonError::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let stride = options.stride.max(1);
    let start = Instant::now();
    let mut tokens = crate::TokenUsage::default();
    let mut sum = 0.0;
    let mut pairs = 0usize;
    let mut without = 0usize;
    let mut objects = 0usize;
    let mut rooms: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    for o in data.objects.iter().step_by(stride) {
        objects += 1;
        for (room, votes) in &o.rooms {
            let relevant: HashSet<&str> = votes
                .iter()
                .filter(|v| v.correct >= RELEVANT_VOTES)
                .map(|v| v.receptacle.as_str())
                .collect();
            if relevant.is_empty() {
                without += 1;
                continue;
            }
            let names: Vec<&str> = votes.iter().map(|v| v.receptacle.as_str()).collect();
            let ranking = reasoner.rank(&housekeep_query(&o.object, room, &names))?;
            tokens += ranking.tokens;
            let ap = average_precision(&ranking.names(), &relevant);
            sum += ap;
            pairs += 1;
            let e = rooms.entry(room.clone()).or_default();
            e.0 += ap;
            e.1 += 1;
        }
    }
    let elapsed: Duration = start.elapsed();
    Ok(HousekeepReport {
        reasoner: reasoner.name().to_owned(),
        map: if pairs == 0 { 0.0 } else { sum / pairs as f64 },
        pairs,
        pairs_without_relevant: without,
        objects,
        per_room: rooms
            .into_iter()
            .map(|(k, (s, n))| {
                (
                    k,
                    RoomScore {
                        map: s / n as f64,
                        pairs: n,
                    },
                )
            })
            .collect(),
        tokens,
        seconds: elapsed.as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn average_precision_follows_the_definition() {
        let rel: HashSet<&str> = ["a", "c"].into_iter().collect();
        // Hits at ranks 1 and 3: (1/1 + 2/3) / 2.
        let ap = average_precision(&["a", "b", "c"], &rel);
        assert!((ap - (1.0 + 2.0 / 3.0) / 2.0).abs() < 1e-12);
        assert!((average_precision(&["c", "a", "b"], &rel) - 1.0).abs() < 1e-12);
        assert_eq!(average_precision(&["a"], &HashSet::new()), 0.0);
    }
}
