//! The GA checkpoint: everything needed to continue a run exactly where it stopped.
//!
//! A checkpoint is the state **before** generation `generation` is evaluated: that
//! generation's individuals and the record of every earlier generation. Every random stream
//! is derived from (run seed, generation, population, individual), so no RNG state is
//! stored, and resuming from any checkpoint gives the same result as an uninterrupted run.
//! It is serde JSON, written atomically (temp file in the same directory, then rename).

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::error::GaError;
use super::record::{GaParams, GenerationRecord};

/// The `format` tag of the current checkpoint version.
pub const CHECKPOINT_FORMAT: &str = "epuckd-ga-checkpoint/1";

/// A resumable GA state (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint<G> {
    /// Always [`CHECKPOINT_FORMAT`].
    pub format: String,
    /// The GA parameters of the run (populations, size, seed, stopping rule, knobs).
    pub params: GaParams,
    /// The problem's own description (world, antigens, limits, ...); must match on resume.
    pub problem: serde_json::Value,
    /// The generation to evaluate next (0-based).
    pub generation: u32,
    /// Its individuals: `populations[p][i]`.
    pub populations: Vec<Vec<G>>,
    /// One record per generation already evaluated.
    pub history: Vec<GenerationRecord>,
}

fn err(path: &Path, why: impl ToString) -> GaError {
    GaError::Checkpoint {
        path: path.display().to_string(),
        why: why.to_string(),
    }
}

/// Write `value` as pretty JSON to `path` atomically: a temporary file in the same
/// directory, flushed and synced, then renamed over `path`.
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<(), GaError> {
    crate::atomic::write_with(path, |w| {
        serde_json::to_writer(&mut *w, value).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })
    .map_err(|e| err(path, e))
}

impl<G: Serialize + DeserializeOwned> Checkpoint<G> {
    /// Save atomically to `path`.
    pub fn save(&self, path: &Path) -> Result<(), GaError> {
        write_json_atomic(path, self)
    }

    /// Load from `path`, checking the format tag and the shape (one list of individuals per
    /// population, each of the configured size, and one history record per generation).
    pub fn load(path: &Path) -> Result<Self, GaError> {
        let text = std::fs::read_to_string(path).map_err(|e| err(path, e))?;
        let cp: Checkpoint<G> = serde_json::from_str(&text).map_err(|e| err(path, e))?;
        if cp.format != CHECKPOINT_FORMAT {
            return Err(err(
                path,
                format!(
                    "field format = {:?}, expected {CHECKPOINT_FORMAT:?}",
                    cp.format
                ),
            ));
        }
        if cp.populations.len() != cp.params.populations {
            return Err(err(
                path,
                format!(
                    "field populations has {} entries but params.populations = {}",
                    cp.populations.len(),
                    cp.params.populations
                ),
            ));
        }
        if let Some((p, pop)) = cp
            .populations
            .iter()
            .enumerate()
            .find(|(_, pop)| pop.len() != cp.params.size)
        {
            return Err(err(
                path,
                format!(
                    "field populations[{p}] has {} individuals but params.size = {}",
                    pop.len(),
                    cp.params.size
                ),
            ));
        }
        if cp.history.len() != cp.generation as usize {
            return Err(err(
                path,
                format!(
                    "field history has {} records but generation = {}",
                    cp.history.len(),
                    cp.generation
                ),
            ));
        }
        Ok(cp)
    }
}
