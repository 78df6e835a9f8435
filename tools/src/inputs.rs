//! What a run is given besides its output directory: the plan's parameters and shard, the
//! seeds files of the seeded systems ([`SeedsSource`]), the learning core's configuration and
//! the trial settings ([`RunConfig`]). Shared by the STL runner (`run`) and the GA runs
//! (`ltl`), which sit above it.

use epuckd::config::Config;
use epuckd::seeds::SeedsFile;
use epuckd::trial::TrialSettings;

use crate::plan::{Experiment, PlanParams, Shard, name_id};

/// Where the seeded systems' behaviour sets come from.
#[derive(Debug, Clone)]
pub struct SeedsSource {
    /// The seeds file.
    pub file: SeedsFile,
    /// For people: path or how it was made.
    pub origin: String,
}

impl SeedsSource {
    /// FNV-1a digest (hex) of the file's canonical JSON.
    pub fn digest(&self) -> String {
        format!("{:016x}", name_id(&self.file.to_json_string()))
    }
}

/// Everything a run needs besides the output directory.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// What to run.
    pub params: PlanParams,
    /// Which slice.
    pub shard: Shard,
    /// Seeds files of the eight-antigen seeded systems, one per `params.seed_files`
    /// (required for `stl`).
    pub seeds_stl: Vec<SeedsSource>,
    /// Seeds files of the nine-antigen seeded systems (required for `nine`).
    pub seeds_nine: Vec<SeedsSource>,
    /// The learning core's knobs (antigen scheme is set per experiment).
    pub config: Config,
    /// Trial caps and accounting.
    pub settings: TrialSettings,
    /// Show progress bars.
    pub progress: bool,
    /// Result-changing command-line options, recorded in `meta.json` and the report.
    pub options: Vec<String>,
    /// Camera range of the simulated e-puck (m); `None` = the simulator's default. The
    /// modelling choice of how far the target can be seen (docs/stl.md).
    pub camera_range_m: Option<f64>,
}

impl RunConfig {
    /// The seeds files of `e`'s seeded systems.
    pub fn seeds_for(&self, e: Experiment) -> &[SeedsSource] {
        match e {
            Experiment::Nine => &self.seeds_nine,
            _ => &self.seeds_stl,
        }
    }
}
