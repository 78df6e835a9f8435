//! What a GA run is and what it did, as plain data: its parameters ([`GaParams`]) and the
//! summary of each evaluated generation ([`GenerationRecord`], §4.2–4.3 and eq 13).
//!
//! Both the generation loop (`engine`), which produces them, and the checkpoint format
//! (`checkpoint`), which stores them, depend on this module; it depends on neither, so the
//! checkpoint can sit below the engine.

use serde::{Deserialize, Serialize};

use super::error::GaError;
use super::knobs::GaKnobs;
use super::stopping::{Assessed, StopReason, StoppingRule};

/// The GA parameters of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaParams {
    /// Number of autonomous populations (1, or 5 as in the paper's preferred scheme).
    pub populations: usize,
    /// Robots per population (`x` in §4.2; at least 2 to pick two distinct parents).
    pub size: usize,
    /// The run seed; every random stream is derived from it.
    pub seed: u64,
    /// Which stopping criteria apply.
    pub rule: StoppingRule,
    /// The GA knobs.
    #[serde(default)]
    pub knobs: GaKnobs,
    /// An extra cap on the number of generations evaluated (not in the paper; for smoke
    /// tests). `None` for none.
    #[serde(default)]
    pub max_generations: Option<u32>,
}

impl GaParams {
    /// Check the parameters; the error names the field and value.
    pub fn validate(&self) -> Result<(), GaError> {
        if self.populations == 0 {
            return Err(GaError::BadParam {
                field: "populations",
                value: "0".into(),
                why: "must be ≥ 1",
            });
        }
        if self.size < 2 {
            return Err(GaError::BadParam {
                field: "size",
                value: self.size.to_string(),
                why: "must be ≥ 2 (two distinct parents per child)",
            });
        }
        if self.max_generations == Some(0) {
            return Err(GaError::BadParam {
                field: "max_generations",
                value: "0".into(),
                why: "must be ≥ 1",
            });
        }
        self.knobs.validate()
    }
}

/// What one generation looked like.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationRecord {
    /// Generation number (0-based).
    pub generation: u32,
    /// Mean T, C, f of the robots assessed for convergence.
    pub assessed: Assessed,
    /// T, C, f of the single fittest robot of the generation.
    pub best: Assessed,
    /// Mean absolute fitness over every robot of every population.
    pub mean_f: f64,
    /// Solution quality `^L q = (T + 8C)/2` of the assessed robots' means (§6.1).
    pub quality: f64,
    /// Type diversity `Z_U` of the assessed robots (eq 13).
    pub z_u: f64,
    /// Speed diversity `Z_S` of the assessed robots (eq 13).
    pub z_s: f64,
    /// Robots that reached the finish line.
    pub finished: usize,
    /// Simulated seconds summed over every evaluation run of the generation.
    #[serde(default)]
    pub sim_s: f64,
    /// The criterion that stopped the GA after this generation, if any.
    pub stop: Option<StopReason>,
}
