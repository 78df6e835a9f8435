//! An output directory as one data set: `meta.json` ([`Meta`]), the CSVs and the seeds files
//! ([`Dataset`], read by [`load_dataset`]), the names of the files in it ([`files`]), and the
//! three STL metrics of Tables 8–10 ([`Metric`]) that the report and the plots take from its
//! rows.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context;
use epuckd::seeds::SeedsFile;
use serde::{Deserialize, Serialize};

use super::calibration::{self, CellRow};
use super::{ActingRow, Caps, HistoryRow, LtlRow, StlRow, canonicalise, read_csv};
use crate::paper;
use crate::plan::{Experiment, SetId, SystemId};

/// File names inside an output directory.
pub mod files {
    /// STL trials.
    pub const STL: &str = "stl.csv";
    /// What each STL trial's controller did (acting sets per antigen, penalties).
    pub const ACTING: &str = "stl_acting.csv";
    /// GA runs.
    pub const LTL: &str = "ltl.csv";
    /// GA generations.
    pub const HISTORY: &str = "ltl_history.csv";
    /// Run parameters.
    pub const META: &str = "meta.json";
    /// The report.
    pub const REPORT: &str = "report.md";
}

/// `seeds-<key>.json` (key: [`crate::plan::seeds_key`], e.g. `stl`, `stl-2`).
pub fn seeds_file_name(key: &str) -> String {
    format!("seeds-{key}.json")
}

/// Run parameters recorded in `meta.json` (shards of one sweep must agree on them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    /// Base seed of every derived seed.
    pub base_seed: u64,
    /// Experiments in the sweep (`ltl`, `stl`, `nine`).
    pub experiments: Vec<String>,
    /// STL trials per system and world.
    pub trials: u32,
    /// LTL repeats per scheme and world.
    pub repeats: u32,
    /// Where the seeded systems' behaviour sets came from, per experiment (description and
    /// digest).
    pub seeds: BTreeMap<String, String>,
    /// Command-line options that change results besides the above (`--config FILE`,
    /// `--seeds FILE`, `--stop-at-collision-cap`), as given.
    #[serde(default)]
    pub options: Vec<String>,
    /// Seeds files per STL experiment (`--seed-files`; 1 in data sets made before).
    #[serde(default = "one_file")]
    pub seed_files: u8,
    /// The STL constants of this run that differ from the paper's text (§5.2, §6.4, §3), as
    /// `key = value (paper: value)`; empty = the paper's literal constants.
    #[serde(default)]
    pub deviations: Vec<String>,
    /// The run's `[ais]` section (eqs 3–12 and the seeding), so the report derives the seeded
    /// systems' starting P as the run did; `None` in data sets made before (read as the
    /// defaults).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ais: Option<epuckd::ais::AisConfig>,
}

impl Meta {
    /// The run's `[ais]` section, or the defaults for data sets that did not record it.
    pub fn ais(&self) -> epuckd::ais::AisConfig {
        self.ais
            .clone()
            .unwrap_or_else(|| epuckd::config::Config::default().ais)
    }
}

fn one_file() -> u8 {
    1
}

/// The constants of `cfg` that differ from the paper's text, one `key = value (paper: …)`
/// each: `epuckd::paper`'s list, computed from the run's own configuration.
pub fn paper_deviations(cfg: &epuckd::config::Config) -> Vec<String> {
    epuckd::paper::deviations(cfg)
        .iter()
        .map(ToString::to_string)
        .collect()
}

impl Meta {
    /// The `experiments run` command line equivalent to these parameters.
    pub fn command(&self) -> String {
        let only = if self.experiments.len() == 1 {
            format!(" --only {}", self.experiments[0])
        } else {
            String::new()
        };
        let mut opts = String::new();
        for o in &self.options {
            opts.push(' ');
            opts.push_str(o);
        }
        format!(
            "cargo run --release -p epuck-tools --bin experiments -- run{only} --trials {} --repeats {} --seed {} --seed-files {}{opts} --out DIR",
            self.trials, self.repeats, self.base_seed, self.seed_files
        )
    }
}

/// Everything a report is made from.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Parameters.
    pub meta: Meta,
    /// STL trials (eight and nine antigens), canonical order.
    pub stl: Vec<StlRow>,
    /// What each STL trial's controller did (may be empty for older data sets).
    pub acting: Vec<ActingRow>,
    /// The `experiments calibrate` grids found in the directory (`calibrate.csv`), if any.
    pub calibration: Vec<CellRow>,
    /// LTL GA runs, canonical order.
    pub ltl: Vec<LtlRow>,
    /// GA generations, canonical order.
    pub history: Vec<HistoryRow>,
    /// The seeds files of the seeded systems per experiment (`seeds-<experiment>.json`).
    pub seeds_files: BTreeMap<String, SeedsFile>,
}

/// Read the data set of an output directory.
pub fn load_dataset(dir: &Path) -> anyhow::Result<Dataset> {
    let meta_path = dir.join(files::META);
    let text = std::fs::read_to_string(&meta_path)
        .with_context(|| format!("cannot read {}", meta_path.display()))?;
    let meta: Meta = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a valid meta.json", meta_path.display()))?;
    let mut ds = Dataset {
        meta,
        stl: read_csv(&dir.join(files::STL))?,
        acting: read_csv(&dir.join(files::ACTING))?,
        calibration: calibration::read(dir)?.unwrap_or_default(),
        ltl: read_csv(&dir.join(files::LTL))?,
        history: read_csv(&dir.join(files::HISTORY))?,
        seeds_files: BTreeMap::new(),
    };
    let keys: Vec<String> = ds.meta.seeds.keys().cloned().collect();
    for key in keys {
        let p = dir.join(seeds_file_name(&key));
        if p.exists() {
            let f = SeedsFile::load(&p).map_err(|e| anyhow::anyhow!("{e}"))?;
            ds.seeds_files.insert(key, f);
        }
    }
    canonicalise(&mut ds.stl, files::STL)?;
    canonicalise(&mut ds.acting, files::ACTING)?;
    canonicalise(&mut ds.ltl, files::LTL)?;
    Ok(ds)
}

/// The three STL metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// Collisions ˢC (capped at 100).
    C,
    /// Task time ˢT (capped at 4000 s).
    T,
    /// Solution quality ˢq (eq 14).
    Q,
}

impl Metric {
    /// All, in the paper's column order.
    pub const ALL: [Metric; 3] = [Metric::C, Metric::T, Metric::Q];

    /// Column label.
    pub const fn label(self) -> &'static str {
        match self {
            Metric::C => "ˢC",
            Metric::T => "ˢT",
            Metric::Q => "ˢq",
        }
    }

    /// The metric of one trial (capped as the paper's means are).
    pub fn of(self, r: &StlRow, caps: &Caps) -> f64 {
        match self {
            Metric::C => f64::from(r.c_capped(caps)),
            Metric::T => r.t_capped(caps),
            Metric::Q => r.q(caps),
        }
    }

    /// The paper's mean of this metric in a Table 8 cell.
    pub fn paper(self, m: &paper::StlMeans) -> f64 {
        match self {
            Metric::C => m.c,
            Metric::T => m.t,
            Metric::Q => m.q,
        }
    }
}

/// Values of `metric` for one (experiment, system, set, world) cell.
pub fn cell_values(
    rows: &[StlRow],
    e: Experiment,
    sys: SystemId,
    set: SetId,
    world: &str,
    metric: Metric,
) -> Vec<f64> {
    let caps = Caps::default();
    rows.iter()
        .filter(|r| r.experiment == e && r.system == sys && r.set == set && r.world == world)
        .map(|r| metric.of(r, &caps))
        .collect()
}
