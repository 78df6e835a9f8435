//! Running a sweep (or a shard of one), merging shards, and writing the outputs: the CSVs,
//! `meta.json`, `report.md` and the PNG plots.
//!
//! Trials run in parallel with rayon; each trial builds its own controller and simulator from
//! seeds derived from its identity ([`crate::plan`]), and results are written in canonical
//! order, so the output does not depend on the thread count or on sharding.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use epuck_sim::{Sim, World};
use epuckd::ais::IdiotypicNetwork;
use epuckd::antigen::AntigenScheme;
use epuckd::config::Config;
use epuckd::trial::run_stl_trial_observed;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::plan::{
    Experiment, PlanParams, SetId, SystemId, TrialSpec, ais_system, full_plan, name_id, seeds_key,
};
use crate::record::dataset::{Dataset, Meta, paper_deviations};
use crate::record::{
    ActingRow, CsvRow, HistoryRow, LtlRow, StlRow, canonicalise, to_csv, write_atomic,
};
use crate::report::render;
use crate::trace::{controller_for, random_set};

/// What a run is given, the names of an output directory's files and how to read one back:
/// they live below the runner, so that the GA runs and the report can use them too.
pub use crate::inputs::{RunConfig, SeedsSource};
pub use crate::record::dataset::{files, load_dataset, seeds_file_name};

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunStats {
    /// Trials run in this shard.
    pub trials: usize,
    /// Wall time in seconds.
    pub wall_s: f64,
    /// Simulated seconds of all STL trials.
    pub sim_s: f64,
}

fn progress_bar(n: usize, show: bool, what: &str) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(n as u64);
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>5} [{elapsed_precise}] {wide_bar} {pos}/{len} eta {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    pb.set_prefix(what.to_string());
    pb
}

fn scheme_of(e: Experiment) -> AntigenScheme {
    if e == Experiment::Nine {
        AntigenScheme::Nine
    } else {
        AntigenScheme::Eight
    }
}

fn network_digest(net: &IdiotypicNetwork) -> String {
    let text = format!("{:?}|{:?}", net.antibodies(), net.paratope().as_slice());
    format!("{:016x}", name_id(&text))
}

/// Shared, read-only inputs of the STL trials.
struct StlInputs<'a> {
    cfg: &'a RunConfig,
    configs: BTreeMap<Experiment, Config>,
    worlds: BTreeMap<&'static str, World>,
    random_sets: BTreeMap<(Experiment, SystemId, SetId), IdiotypicNetwork>,
}

impl StlInputs<'_> {
    fn seeds(&self, e: Experiment, file: u8) -> anyhow::Result<&SeedsSource> {
        self.cfg
            .seeds_for(e)
            .get(usize::from(file))
            .with_context(|| format!("experiment {e} needs seeds file {} for SIE/SRL", file + 1))
    }

    fn run(&self, spec: &TrialSpec) -> anyhow::Result<(StlRow, ActingRow)> {
        let TrialSpec::Stl {
            experiment,
            system,
            set,
            world,
            trial,
            file,
        } = *spec
        else {
            bail!("not an STL trial: {spec:?}");
        };
        let base = self.cfg.params.base_seed;
        let seed = spec.seed(base);
        let layout_seed = spec.layout_seed(base);
        let cfg = &self.configs[&experiment];
        let random = match set {
            SetId::None => None,
            _ => Some(
                self.random_sets
                    .get(&(experiment, system, set))
                    .with_context(|| format!("{spec:?}: no random set"))?,
            ),
        };
        let seeds = match (ais_system(system), set) {
            (Some(_), SetId::None) => Some(self.seeds(experiment, file)?),
            _ => None,
        };
        let digest = match (seeds, random) {
            (Some(s), _) => s.digest(),
            (None, Some(net)) => network_digest(net),
            (None, None) => "-".into(),
        };
        let mut controller = controller_for(cfg, system, set, seeds.map(|s| &s.file), random, seed)
            .with_context(|| format!("{spec:?}"))?;
        let w = self
            .worlds
            .get(world)
            .with_context(|| format!("world {world} not loaded"))?;
        let mut sim_cfg = cfg.sim;
        if let Some(r) = self.cfg.camera_range_m {
            sim_cfg.camera_range = r;
        }
        let mut sim = Sim::with_config(w, layout_seed, sim_cfg);
        let mut tally = epuckd::trial::ActingTally::default();
        let r = run_stl_trial_observed(&mut controller, &mut sim, &self.cfg.settings, |_, step| {
            tally.observe(&step.record)
        });
        let sets = match (seeds, random) {
            (Some(s), _) => s.file.sets.len(),
            (None, Some(net)) => net.sets(),
            (None, None) => 0,
        };
        let acting = ActingRow::from_tally(spec, &tally, cfg.perception.antigens.count(), sets)
            .with_context(|| format!("{spec:?}: not an STL trial"))?;
        let row = StlRow {
            experiment,
            system,
            set,
            world,
            trial,
            seed,
            layout_seed,
            set_digest: digest,
            end: r.end,
            t_s: r.t_s,
            collisions: r.collisions,
            contacts: r.contacts,
            cycles: r.cycles,
            difference_rate: r.difference_rate,
            file,
        };
        Ok((row, acting))
    }
}

fn build_stl_inputs<'a>(cfg: &'a RunConfig, specs: &[TrialSpec]) -> anyhow::Result<StlInputs<'a>> {
    let mut configs = BTreeMap::new();
    let mut worlds = BTreeMap::new();
    let mut random_sets = BTreeMap::new();
    for spec in specs {
        let TrialSpec::Stl {
            experiment,
            system,
            set,
            world,
            ..
        } = *spec
        else {
            continue;
        };
        configs.entry(experiment).or_insert_with(|| {
            let mut c = cfg.config.clone();
            c.perception.antigens = scheme_of(experiment);
            c
        });
        if !worlds.contains_key(world) {
            worlds.insert(
                world,
                World::builtin(world).with_context(|| format!("world {world}"))?,
            );
        }
        if set != SetId::None
            && let Some(sys) = ais_system(system)
            && !random_sets.contains_key(&(experiment, system, set))
        {
            let c = &configs[&experiment];
            let net = random_set(c, cfg.params.base_seed, experiment, sys, set)
                .with_context(|| format!("random set {} for {}", set.label(), system.label()))?;
            random_sets.insert((experiment, system, set), net);
        }
    }
    for e in [Experiment::Stl, Experiment::Nine] {
        for spec in specs {
            let TrialSpec::Stl {
                experiment,
                system: SystemId::Sie | SystemId::Srl,
                file,
                ..
            } = *spec
            else {
                continue;
            };
            if experiment != e {
                continue;
            }
            let Some(s) = cfg.seeds_for(e).get(usize::from(file)) else {
                bail!("experiment {e} needs seeds file {} for SIE/SRL", file + 1);
            };
            if s.file.antigens != scheme_of(e) {
                bail!(
                    "seeds {}: antigens {:?}, but experiment {e} needs {:?}",
                    s.origin,
                    s.file.antigens,
                    scheme_of(e)
                );
            }
        }
    }
    Ok(StlInputs {
        cfg,
        configs,
        worlds,
        random_sets,
    })
}

/// Run the STL trials among `specs` in parallel; rows in the order of `specs`.
pub fn run_stl_trials(
    cfg: &RunConfig,
    specs: &[TrialSpec],
) -> anyhow::Result<(Vec<StlRow>, Vec<ActingRow>)> {
    let stl: Vec<TrialSpec> = specs
        .iter()
        .filter(|t| matches!(t, TrialSpec::Stl { .. }))
        .cloned()
        .collect();
    if stl.is_empty() {
        return Ok((Vec::new(), Vec::new()));
    }
    let inputs = build_stl_inputs(cfg, &stl)?;
    let pb = progress_bar(stl.len(), cfg.progress, "stl");
    let rows: anyhow::Result<Vec<(StlRow, ActingRow)>> = stl
        .par_iter()
        .map(|t| {
            let r = inputs.run(t);
            pb.inc(1);
            r
        })
        .collect();
    pb.finish();
    Ok(rows?.into_iter().unzip())
}

/// The LTL runner: implemented in [`crate::ltl`].
pub type LtlRunner = fn(&RunConfig, &[TrialSpec]) -> anyhow::Result<(Vec<LtlRow>, Vec<HistoryRow>)>;

/// Run a sweep or shard and write its outputs into `out`.
pub fn run(cfg: &RunConfig, out: &Path, ltl: Option<LtlRunner>) -> anyhow::Result<RunStats> {
    let start = Instant::now();
    let plan = full_plan(&cfg.params);
    let specs = cfg.shard.select(&plan);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let (ltl_rows, history) = if specs.iter().any(|t| matches!(t, TrialSpec::Ltl { .. })) {
        match ltl {
            Some(f) => f(cfg, &specs)?,
            None => bail!("this build has no LTL runner"),
        }
    } else {
        (Vec::new(), Vec::new())
    };
    let (stl, acting) = run_stl_trials(cfg, &specs)?;
    let sim_s = stl.iter().map(|r| r.t_s).sum();
    let mut seeds_files = BTreeMap::new();
    for e in [Experiment::Stl, Experiment::Nine] {
        if !cfg.params.experiments.contains(&e) {
            continue;
        }
        for (k, s) in cfg.seeds_for(e).iter().enumerate() {
            seeds_files.insert(seeds_key(e, k as u8), s.file.clone());
        }
    }
    let ds = Dataset {
        meta: meta_of(cfg),
        stl,
        acting,
        // a calibration already in the output directory stays in its report
        calibration: crate::record::calibration::read(out)?.unwrap_or_default(),
        ltl: ltl_rows,
        history,
        seeds_files,
    };
    write_outputs(&ds, out)?;
    Ok(RunStats {
        trials: specs.len(),
        wall_s: start.elapsed().as_secs_f64(),
        sim_s,
    })
}

/// The `meta.json` of a run configuration.
pub fn meta_of(cfg: &RunConfig) -> Meta {
    let mut seeds = BTreeMap::new();
    for e in [Experiment::Stl, Experiment::Nine] {
        if !cfg.params.experiments.contains(&e) {
            continue;
        }
        for (k, s) in cfg.seeds_for(e).iter().enumerate() {
            seeds.insert(
                seeds_key(e, k as u8),
                format!(
                    "{} (world {}, {} sets, limits {:?}, GA seed {}, {} generations, digest {})",
                    s.origin,
                    s.file.world,
                    s.file.sets.len(),
                    s.file.limits,
                    s.file.rng_seed,
                    s.file.generations,
                    s.digest()
                ),
            );
        }
    }
    Meta {
        base_seed: cfg.params.base_seed,
        experiments: cfg
            .params
            .experiments
            .iter()
            .map(|e| e.name().to_string())
            .collect(),
        trials: cfg.params.trials,
        repeats: cfg.params.repeats,
        seeds,
        options: cfg.options.clone(),
        seed_files: cfg.params.seed_files,
        deviations: paper_deviations(&cfg.config),
        ais: Some(cfg.config.ais.clone()),
    }
}

fn write_rows<T: CsvRow>(dir: &Path, name: &str, rows: &[T]) -> anyhow::Result<()> {
    write_atomic(&dir.join(name), to_csv(rows).as_bytes())
}

/// Write the CSVs, `meta.json`, `report.md` and the plots of a data set (rows are put into
/// canonical order first).
pub fn write_outputs(ds: &Dataset, out: &Path) -> anyhow::Result<()> {
    let mut ds = ds.clone();
    canonicalise(&mut ds.stl, files::STL)?;
    canonicalise(&mut ds.acting, files::ACTING)?;
    canonicalise(&mut ds.ltl, files::LTL)?;
    ds.history.sort_by_key(|h| (h.key(), h.generation));
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    write_rows(out, files::STL, &ds.stl)?;
    if !ds.acting.is_empty() {
        write_rows(out, files::ACTING, &ds.acting)?;
    }
    if !ds.ltl.is_empty() {
        write_rows(out, files::LTL, &ds.ltl)?;
        write_rows(out, files::HISTORY, &ds.history)?;
    }
    for (k, f) in &ds.seeds_files {
        f.save(&out.join(seeds_file_name(k)))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let meta = serde_json::to_string_pretty(&ds.meta)? + "\n";
    write_atomic(&out.join(files::META), meta.as_bytes())?;
    write_report(&ds, out)
}

/// Write `report.md` and the plots of a (canonical) data set.
pub fn write_report(ds: &Dataset, out: &Path) -> anyhow::Result<()> {
    write_atomic(&out.join(files::REPORT), render(ds).as_bytes())?;
    if !ds.calibration.is_empty() {
        // the maps mark the built-in defaults (what the report's calibration section names)
        let chosen = crate::calibrate::chosen_of(&Config::default());
        crate::calibrate::write_maps(&ds.calibration, &chosen, out)?;
    }
    crate::plots::write_all(ds, out)
}

/// Merge the output directories of shards into `out` (CSVs, meta, report, plots). The shards
/// must share their parameters; a trial present twice is an error. Returns the number of
/// trials merged and how many the full plan has.
pub fn merge(dirs: &[PathBuf], out: &Path) -> anyhow::Result<(usize, usize)> {
    let Some(first) = dirs.first() else {
        bail!("merge needs at least one directory");
    };
    let mut all = load_dataset(first)?;
    for d in &dirs[1..] {
        let ds = load_dataset(d)?;
        let same = ds.meta.base_seed == all.meta.base_seed
            && ds.meta.trials == all.meta.trials
            && ds.meta.repeats == all.meta.repeats
            && ds.meta.seed_files == all.meta.seed_files
            && ds.meta.options == all.meta.options
            && ds.meta.deviations == all.meta.deviations;
        let seeds_agree = ds
            .meta
            .seeds
            .iter()
            .all(|(k, v)| all.meta.seeds.get(k).is_none_or(|w| w == v));
        if !same || !seeds_agree {
            bail!(
                "{}: parameters differ from {}: {:?} vs {:?}",
                d.display(),
                first.display(),
                ds.meta,
                all.meta
            );
        }
        // Runs of different experiments of one sweep (e.g. `--only ltl` on a cluster and
        // `--only stl,nine` here) merge too.
        for e in ds.meta.experiments {
            if !all.meta.experiments.contains(&e) {
                all.meta.experiments.push(e);
            }
        }
        all.meta.seeds.extend(ds.meta.seeds);
        for (k, f) in ds.seeds_files {
            all.seeds_files.entry(k).or_insert(f);
        }
        all.stl.extend(ds.stl);
        all.acting.extend(ds.acting);
        if all.calibration.is_empty() {
            all.calibration = ds.calibration;
        }
        all.ltl.extend(ds.ltl);
        all.history.extend(ds.history);
    }
    all.meta.experiments.sort_by_key(|e| {
        e.parse::<Experiment>()
            .map(|x| x as usize)
            .unwrap_or(usize::MAX)
    });
    let experiments: Vec<Experiment> = all
        .meta
        .experiments
        .iter()
        .map(|e| e.parse::<Experiment>().map_err(anyhow::Error::msg))
        .collect::<anyhow::Result<_>>()?;
    let params = PlanParams {
        base_seed: all.meta.base_seed,
        experiments,
        trials: all.meta.trials,
        repeats: all.meta.repeats,
        seed_files: all.meta.seed_files,
    };
    let expected = full_plan(&params).len();
    write_outputs(&all, out)?;
    Ok((all.stl.len() + all.ltl.len(), expected))
}
