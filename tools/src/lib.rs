//! Shared helpers for the epuckd benchmark and experiment binaries.
//!
//! The `experiments` binary reproduces the paper's §6 (Tables 6–10, H1–H4):
//! * [`plan`] — the canonical trial list, `--shard K/N` slices and per-trial seeds;
//! * [`inputs`] — what a run is given (parameters, shard, seeds files, configuration);
//! * [`run`] — running a sweep or shard in parallel, merging shards, writing the outputs;
//! * [`ltl`] — the GA runs of Tables 6 and 7 and the GA that evolves the STL seeds (§6.4);
//! * [`record`] — the CSV row types (one row per trial), an output directory read back as one
//!   data set, and atomic file writing;
//! * [`stats`] — two-tailed t-tests (Student and Welch) and summaries;
//! * [`paper`] — the paper's Tables 6–10 as data;
//! * [`report`] — the markdown report with our tables beside the paper's and the verdicts;
//! * [`plots`] — box plots and GA convergence plots as PNG;
//! * [`heatmap`] — heat maps (plotters, bundled font) for the calibration grids;
//! * [`calibrate`] — `experiments calibrate`: the clone-dynamics grids (b × k3, k1 × k2);
//! * [`trace`] — `experiments trace`: the per-step record of one STL trial, and how the sweep
//!   builds each trial's controller;
//! * [`crosscheck`] — `experiments crosscheck`: the kinematic and rapier backends compared.
//!
//! Dependencies run one way: [`plan`], [`paper`], [`stats`] at the bottom; [`record`] on top of
//! them; [`plots`], [`heatmap`] and [`report`] read records; [`inputs`], [`trace`], [`ltl`],
//! [`calibrate`] run trials; [`run`] and [`crosscheck`] at the top.

pub mod calibrate;
pub mod crosscheck;
pub mod heatmap;
pub mod inputs;
pub mod ltl;
pub mod paper;
pub mod plan;
pub mod plots;
pub mod record;
pub mod report;
pub mod run;
pub mod stats;
pub mod trace;
