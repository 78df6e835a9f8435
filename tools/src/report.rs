//! The markdown report: our tables beside the paper's (Tables 6–10), the nine-antigen
//! comparison (§6.6), and verdicts on H1–H4 computed from the data with the numbers that
//! decide them. Where our results differ from the paper's, the report says so and gives the
//! likely reason.
//!
//! The report is a pure function of the [`Dataset`] (the CSVs and `meta.json`), so a report
//! made from merged shards is byte-identical to one made from an unsharded run.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::paper;
use crate::plan::{Experiment, STL_WORLDS, Scheme, SetId, SystemId, stl_rows};
use crate::record::{Caps, HistoryRow, LtlRow, StlRow};
use crate::stats::{SIGNIFICANCE_PCT, TTest, TTestKind, mean, std_dev, t_test};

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
    pub acting: Vec<crate::record::ActingRow>,
    /// The `experiments calibrate` grids found in the directory (`calibrate.csv`), if any.
    pub calibration: Vec<crate::calibrate::CellRow>,
    /// LTL GA runs, canonical order.
    pub ltl: Vec<LtlRow>,
    /// GA generations, canonical order.
    pub history: Vec<HistoryRow>,
    /// The seeds files of the seeded systems per experiment (`seeds-<experiment>.json`).
    pub seeds_files: BTreeMap<String, epuckd::seeds::SeedsFile>,
}

/// How the GA that evolved an experiment's seeds ended (§6.4 criterion:
/// `g > 0 AND T < 500 AND C < 25`, or the cap `g > 30`).
#[derive(Debug, Clone, PartialEq)]
pub struct SeedNote {
    /// The GA's stop reason (`stl_target`, `generation_limit`, …).
    pub stop_reason: String,
    /// Generations run.
    pub generations: u32,
    /// Mean ᴸT of the five chosen sets.
    pub t: f64,
    /// Mean ᴸC of the five chosen sets.
    pub c: f64,
}

impl SeedNote {
    /// Read from a seeds file's `knobs` (as written by the GA); `None` when absent.
    pub fn from_seeds(f: &epuckd::seeds::SeedsFile) -> Option<SeedNote> {
        let k = &f.knobs;
        let a = k.get("assessed")?;
        Some(SeedNote {
            stop_reason: k.get("stop_reason")?.as_str().unwrap_or("none").to_string(),
            generations: f.generations,
            t: a.get("T")?.as_f64()?,
            c: a.get("C")?.as_f64()?,
        })
    }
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

    fn paper(self, m: &paper::StlMeans) -> f64 {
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

fn cell_rows<'a>(
    rows: &'a [StlRow],
    e: Experiment,
    sys: SystemId,
    set: SetId,
    world: &str,
) -> Vec<&'a StlRow> {
    rows.iter()
        .filter(|r| r.experiment == e && r.system == sys && r.set == set && r.world == world)
        .collect()
}

fn fmt_num(x: f64) -> String {
    if x.is_nan() {
        "–".into()
    } else if x.abs() >= 100.0 {
        format!("{x:.0}")
    } else {
        format!("{x:.1}")
    }
}

fn fmt_conf(t: Option<TTest>) -> String {
    match t {
        None => "–".into(),
        Some(t) => {
            let c = t.confidence_pct();
            if t.significant_at(SIGNIFICANCE_PCT) {
                format!("**{c:.1}**")
            } else {
                format!("{c:.1}")
            }
        }
    }
}

fn paper_conf(c: Option<f64>) -> String {
    match c {
        None => "–".into(),
        Some(c) if c >= SIGNIFICANCE_PCT => format!("**{c}**"),
        Some(c) => format!("{c}"),
    }
}

/// One comparison "A is better than B" (lower is better for every metric) and its outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// What is compared, for people.
    pub what: String,
    /// Mean of A.
    pub mean_a: f64,
    /// Mean of B.
    pub mean_b: f64,
    /// Student's t-test of A against B.
    pub test: Option<TTest>,
}

impl Comparison {
    /// A's mean is lower (better) than B's.
    pub fn favours(&self) -> bool {
        self.mean_a < self.mean_b
    }

    /// Significant at 99 % in A's favour.
    pub fn significant_for(&self) -> bool {
        self.favours()
            && self
                .test
                .is_some_and(|t| t.significant_at(SIGNIFICANCE_PCT))
    }

    /// Significant at 99 % against A.
    pub fn significant_against(&self) -> bool {
        self.mean_a > self.mean_b
            && self
                .test
                .is_some_and(|t| t.significant_at(SIGNIFICANCE_PCT))
    }
}

/// A verdict on a hypothesis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Every comparison's mean favours it and at least half are significant at 99 %.
    Supported,
    /// Neither supported nor contradicted by the rule.
    PartlySupported,
    /// No comparison is significantly for it, or at least as many are significantly against
    /// it as for it.
    NotSupported,
    /// No data.
    NoData,
}

impl Verdict {
    /// For people.
    pub const fn label(self) -> &'static str {
        match self {
            Verdict::Supported => "**supported**",
            Verdict::PartlySupported => "**partly supported**",
            Verdict::NotSupported => "**not supported**",
            Verdict::NoData => "**no data**",
        }
    }
}

/// Tally of a set of comparisons.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tally {
    /// Comparisons made.
    pub n: usize,
    /// Whose mean favours the hypothesis.
    pub favour: usize,
    /// Significant at 99 % in favour.
    pub sig_for: usize,
    /// Significant at 99 % against.
    pub sig_against: usize,
}

impl Tally {
    /// Count comparisons.
    pub fn of(cs: &[Comparison]) -> Tally {
        Tally {
            n: cs.len(),
            favour: cs.iter().filter(|c| c.favours()).count(),
            sig_for: cs.iter().filter(|c| c.significant_for()).count(),
            sig_against: cs.iter().filter(|c| c.significant_against()).count(),
        }
    }

    /// The verdict rule of [`Verdict`].
    pub fn verdict(&self) -> Verdict {
        if self.n == 0 {
            Verdict::NoData
        } else if self.sig_for == 0 || self.sig_against >= self.sig_for {
            Verdict::NotSupported
        } else if self.favour == self.n && 2 * self.sig_for >= self.n {
            Verdict::Supported
        } else {
            Verdict::PartlySupported
        }
    }

    fn describe(&self) -> String {
        format!(
            "{} comparisons: mean better in {}, significantly better (99 %) in {}, significantly worse in {}",
            self.n, self.favour, self.sig_for, self.sig_against
        )
    }
}

fn compare(what: String, a: &[f64], b: &[f64]) -> Option<Comparison> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    Some(Comparison {
        what,
        mean_a: mean(a),
        mean_b: mean(b),
        test: t_test(a, b, TTestKind::Student),
    })
}

/// The Table 9 pairs for an experiment: (A, B, set of the unseeded member or `-`).
fn table9_pairs(e: Experiment) -> Vec<(SystemId, SetId, SystemId, SetId)> {
    use SetId::{None as N, R1, R2};
    use SystemId::*;
    let mut v = vec![(Sie, N, Srl, N)];
    if e == Experiment::Stl {
        v.push((Sie, N, Hdc, N));
    }
    let sets: &[SetId] = if e == Experiment::Stl {
        &[R1, R2]
    } else {
        &[R1]
    };
    for seeded in [Sie, Srl] {
        for &s in sets {
            v.push((seeded, N, Uie, s));
            v.push((seeded, N, Url, s));
        }
    }
    for &s in sets {
        v.push((Uie, s, Url, s));
    }
    v
}

fn pair_set(sa: SetId, sb: SetId) -> SetId {
    if sa == SetId::None { sb } else { sa }
}

/// Renders the whole report.
pub fn render(ds: &Dataset) -> String {
    let mut out = String::new();
    let m = &ds.meta;
    let _ = writeln!(
        out,
        "# Reproduction of Whitbrook, Aickelin & Garibaldi, §6: Tables 6–10 and H1–H4\n"
    );
    let _ = writeln!(
        out,
        "Generated by `experiments report` from the CSVs in this directory (one row per trial). \
         Parameters: base seed {}, {} STL trials per system and world, {} LTL repeats per scheme \
         and world, experiments: {}. Equivalent command:\n\n```\n{}\n```\n",
        m.base_seed,
        m.trials,
        m.repeats,
        m.experiments.join(", "),
        m.command()
    );
    let _ = writeln!(
        out,
        "Trials in this data set: {} STL (8 antigens), {} STL (9 antigens), {} GA runs.\n",
        ds.stl
            .iter()
            .filter(|r| r.experiment == Experiment::Stl)
            .count(),
        ds.stl
            .iter()
            .filter(|r| r.experiment == Experiment::Nine)
            .count(),
        ds.ltl.len()
    );
    if m.deviations.is_empty() {
        let _ = writeln!(
            out,
            "Constants: every one of epuckd's list of the paper's values is at the paper's \
             value in this run (config/paper-literal.toml: §6.4 b = 100, k3 = 0, k1 = 0.85, \
             k2 = 1.10; §5.1 seeding by eq 4 alone; §5.3 penalties as worded; Table 4 as \
             printed; §3 the HDC only wanders).\n"
        );
    } else {
        let _ = writeln!(
            out,
            "Constants that deviate from the paper's text in this run (computed from its \
             configuration): {}. `--config config/paper-literal.toml` sets every one to the \
             paper's value (docs/stl.md).\n",
            m.deviations.join("; ")
        );
    }
    if !m.seeds.is_empty() {
        let _ = writeln!(out, "Behaviour sets of the seeded systems:\n");
        for (k, v) in &m.seeds {
            let _ = writeln!(out, "* `{k}`: {v}");
            if let Some(n) = ds.seeds_files.get(k).and_then(SeedNote::from_seeds) {
                let _ = writeln!(
                    out,
                    "  — the GA stopped by `{}` after {} generations; the five chosen sets' mean \
                     ᴸT = {:.0} s, ᴸC = {:.1} (§6.4 target: ᴸT < 500 and ᴸC < 25).",
                    n.stop_reason, n.generations, n.t, n.c
                );
            }
            if let Some(f) = ds.seeds_files.get(k) {
                seeds_start(&mut out, f, &ds.meta.ais());
            }
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(
        out,
        "Conventions. Statistics: two-tailed Student's t-tests (pooled variance, the paper's \
         \"standard\" test); \"confidence\" = (1 − p)·100 as in Tables 7 and 9; **bold** = \
         significant at the paper's 99 % level. Our numbers come first, the paper's follow in \
         parentheses. ˢT and ˢC are capped at 4000 s and 100 in the means and in eq 14 \
         (ˢq = (ˢT + 8 ˢC)/2), as the paper's Table 8 does; a run continues past 100 collisions \
         until it finds the target or reaches 4000 s, so Table 10 can count both causes. The \
         paper's \"Real World\" column is compared with our simulated `pen`. In Table 9 a † \
         marks a difference in the opposite direction (the first system is worse).\n"
    );

    let verdicts = verdicts(ds);
    let _ = writeln!(out, "## Verdicts\n");
    for v in &verdicts {
        let _ = writeln!(out, "* **{}** — {}: {}. {}", v.0, v.1, v.2.label(), v.3);
    }
    let _ = writeln!(
        out,
        "\nHow a verdict is reached: *supported* = every comparison's mean favours the \
         hypothesis and at least half are significant at 99 %; *not supported* = none is \
         significantly for it, or at least as many are significantly against it as for it; \
         *partly supported* otherwise (mixed evidence: the counts say how mixed). H3 is *supported* when SIE fails no run in any world, *partly* \
         when its failure rate is never above any other system's.\n"
    );

    if !ds.ltl.is_empty() {
        ltl_section(&mut out, ds);
    }
    if ds.stl.iter().any(|r| r.experiment == Experiment::Stl) {
        stl_section(&mut out, ds, Experiment::Stl);
        acting_section(&mut out, ds, Experiment::Stl);
    }
    calibration_section(&mut out, ds);
    if ds.stl.iter().any(|r| r.experiment == Experiment::Nine) {
        stl_section(&mut out, ds, Experiment::Nine);
        nine_vs_eight(&mut out, ds);
    }
    seed_files_section(&mut out, ds);
    differences(&mut out, ds);
    out
}

fn seeded(r: &StlRow) -> bool {
    matches!(r.system, SystemId::Sie | SystemId::Srl)
}

/// The data set with the seeded systems' trials on seeds file `k` only (the other systems'
/// trials unchanged).
fn only_file(ds: &Dataset, k: u8) -> Dataset {
    let mut d = ds.clone();
    d.stl.retain(|r| !seeded(r) || r.file == k);
    d.seeds_files
        .retain(|key, _| crate::plan::parse_seeds_key(key).is_some_and(|(_, f)| f == k));
    d
}

/// Per seeds file: the seeded systems' Tables 8 and 10 cells (mean ˢT / ˢC / ˢq, failures) on
/// each file, and H2 / H4 decided on each file alone; the tables and verdicts above pool
/// every file.
fn seed_files_section(out: &mut String, ds: &Dataset) {
    let files = ds
        .stl
        .iter()
        .filter(|r| seeded(r))
        .map(|r| r.file)
        .max()
        .map_or(0, |k| k + 1);
    if files < 2 {
        return;
    }
    let caps = Caps::default();
    let _ = writeln!(
        out,
        "## Per seeds file ({files} independent GA runs per experiment)\n\n\
         SIE and SRL ran every trial on each of the {files} seeds files of an experiment (each \
         evolved by its own §6.4 GA, re-run until ᴸT < 500 and ᴸC < 25); the unseeded systems \
         and HDC ran once. The tables and verdicts above pool the files (the seeded cells hold \
         {files} × the trials); here each file on its own. Cell: mean ˢT s / ˢC / ˢq, and \
         failures (of the cell's trials).\n"
    );
    for e in [Experiment::Stl, Experiment::Nine] {
        if !ds.stl.iter().any(|r| r.experiment == e && seeded(r)) {
            continue;
        }
        let _ = writeln!(
            out,
            "### {} antigens\n\n| file | GA seed (attempts) | system | {} |\n|---|---|---|{}",
            if e == Experiment::Nine {
                "Nine"
            } else {
                "Eight"
            },
            STL_WORLDS.join(" | "),
            "---|".repeat(STL_WORLDS.len())
        );
        for k in 0..files {
            let key = crate::plan::seeds_key(e, k);
            let ga = ds.seeds_files.get(&key).map_or("–".to_string(), |f| {
                format!("{} ({})", f.rng_seed, f.attempts.len().max(1))
            });
            for sys in [SystemId::Sie, SystemId::Srl] {
                let mut cells = Vec::new();
                for w in STL_WORLDS {
                    let rows: Vec<&StlRow> = cell_rows(&ds.stl, e, sys, SetId::None, w)
                        .into_iter()
                        .filter(|r| r.file == k)
                        .collect();
                    if rows.is_empty() {
                        cells.push("–".to_string());
                        continue;
                    }
                    let n = rows.len() as f64;
                    let t = rows.iter().map(|r| r.t_capped(&caps)).sum::<f64>() / n;
                    let c = rows
                        .iter()
                        .map(|r| f64::from(r.c_capped(&caps)))
                        .sum::<f64>()
                        / n;
                    let q = rows.iter().map(|r| r.q(&caps)).sum::<f64>() / n;
                    let f = rows.iter().filter(|r| r.failed(&caps)).count();
                    cells.push(format!("{t:.0} / {c:.1} / {q:.0}, {f}"));
                }
                let _ = writeln!(
                    out,
                    "| {} | {ga} | {} | {} |",
                    k + 1,
                    sys.label(),
                    cells.join(" | ")
                );
            }
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(
        out,
        "Verdicts per seeds file (H4 pairs eight-antigen file k with nine-antigen file k):\n\n| file | H2 | H4 |\n|---|---|---|"
    );
    let pick = |v: &[(&'static str, &'static str, Verdict, String)], h: &str| {
        v.iter()
            .find(|x| x.0 == h)
            .map_or("–".to_string(), |x| x.2.label().to_string())
    };
    let mut tally: BTreeMap<&str, Vec<String>> = BTreeMap::new();
    for k in 0..files {
        let v = verdicts(&only_file(ds, k));
        let (h2, h4) = (pick(&v, "H2"), pick(&v, "H4"));
        tally.entry("H2").or_default().push(h2.clone());
        tally.entry("H4").or_default().push(h4.clone());
        let _ = writeln!(out, "| {} | {h2} | {h4} |", k + 1);
    }
    let all = verdicts(ds);
    let _ = writeln!(
        out,
        "| all files pooled | {} | {} |\n",
        pick(&all, "H2"),
        pick(&all, "H4")
    );
    for (h, list) in &tally {
        let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
        for x in list {
            *counts.entry(x.as_str()).or_default() += 1;
        }
        let summary: Vec<String> = counts.iter().map(|(k, n)| format!("{k} on {n}")).collect();
        let _ = writeln!(out, "* {h} over the {files} files: {}.", summary.join(", "));
    }
    let _ = writeln!(out);
}

/// The GA attempts recorded in a seeds file and, per antigen, the antibody the seeded
/// systems start with and its P (eqs 3, 4 with the run's `[ais]` / `[ais.seeding]`).
pub fn seeds_start(out: &mut String, f: &epuckd::seeds::SeedsFile, ais: &epuckd::ais::AisConfig) {
    use rand::SeedableRng;
    if !f.attempts.is_empty() {
        let list: Vec<String> = f
            .attempts
            .iter()
            .map(|a| {
                format!(
                    "seed {} → {} generations, `{}`, ᴸT = {:.0} s, ᴸC = {:.1}{}",
                    a.seed,
                    a.generations,
                    a.stop_reason,
                    a.t,
                    a.c,
                    if a.met { " (met)" } else { "" }
                )
            })
            .collect();
        let _ = writeln!(
            out,
            "  — GA attempts ({}): {}.",
            f.attempts.len(),
            list.join("; ")
        );
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    if let Ok(t) = f.starting_table(&ais.eq4(), &ais.seeding, &mut rng) {
        let _ = writeln!(
            out,
            "\n  What each antigen starts with (`epuckd seeds show`; a \"random\" row differs \
             from trial to trial):\n"
        );
        for line in t.lines() {
            let _ = writeln!(out, "  {line}");
        }
        let _ = writeln!(out);
    }
}

fn ltl_values(ds: &Dataset, world: &str, scheme: Scheme, f: fn(&LtlRow) -> f64) -> Vec<f64> {
    ds.ltl
        .iter()
        .filter(|r| r.world == world && r.scheme == scheme)
        .map(f)
        .collect()
}

type LtlMetric = (
    &'static str,
    fn(&LtlRow) -> f64,
    fn(&paper::LtlMeans) -> f64,
);

const LTL_METRICS: [LtlMetric; 4] = [
    ("τ (sim s)", |r| r.tau_sim_s, |p| p.tau_s),
    ("ᴸq", |r| r.lq, |p| p.lq),
    ("Z_U (%)", |r| 100.0 * r.z_u, |p| p.z_u_pct),
    ("Z_S (%)", |r| 100.0 * r.z_s, |p| p.z_s_pct),
];

fn ltl_section(out: &mut String, ds: &Dataset) {
    let _ = writeln!(out, "## Long-term learning (Tables 6 and 7)\n");
    let _ = writeln!(
        out,
        "τ is the GA's convergence time. Ours is given as simulated time (the sum of all \
         evaluation runs, as Webots ran them one after another) and as our wall time; the \
         paper's τ is Webots wall time at about 200× (World 1) and 100× (World 2) real time, so \
         paper τ × 200 (× 100) is its simulated time. ᴸq = half of eq 2 with ρ = 8 (lower is \
         better); Z_U, Z_S = eq 13 diversity (100 % = random).\n"
    );
    for (wi, world) in crate::plan::LTL_WORLDS.iter().enumerate() {
        let _ = writeln!(out, "### Table 6, {world}: means over repeats\n");
        let _ = writeln!(
            out,
            "| Scheme | n | generations | τ sim (s) | τ wall (s) | τ paper (s) | ᴸq | Z_U (%) | Z_S (%) |\n|---|---|---|---|---|---|---|---|---|"
        );
        for (si, scheme) in Scheme::TABLE6.iter().enumerate() {
            let p = if wi == 0 {
                paper::TABLE6[si].1
            } else {
                paper::TABLE6[si].2
            };
            let n = ltl_values(ds, world, *scheme, |r| r.lq).len();
            if n == 0 {
                continue;
            }
            let g = mean(&ltl_values(ds, world, *scheme, |r| {
                f64::from(r.generations)
            }));
            let _ = writeln!(
                out,
                "| {} | {n} | {:.1} | {:.0} | {:.2} | {} | {} ({}) | {:.0} ({}) | {:.0} ({}) |",
                scheme.label(),
                g,
                mean(&ltl_values(ds, world, *scheme, |r| r.tau_sim_s)),
                mean(&ltl_values(ds, world, *scheme, |r| r.tau_wall_s)),
                p.tau_s,
                fmt_num(mean(&ltl_values(ds, world, *scheme, |r| r.lq))),
                p.lq,
                mean(&ltl_values(ds, world, *scheme, |r| 100.0 * r.z_u)),
                p.z_u_pct,
                mean(&ltl_values(ds, world, *scheme, |r| 100.0 * r.z_s)),
                p.z_s_pct,
            );
        }
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "### Table 7, {world}: confidence (%) single vs five populations, ours (paper); † = the \
             five populations are worse (slower, higher ᴸq or lower diversity)\n"
        );
        let _ = writeln!(
            out,
            "| Single | Five | τ | ᴸq | Z_U | Z_S |\n|---|---|---|---|---|---|"
        );
        for (single, multi, w1, w2) in paper::TABLE7 {
            let (Ok(a), Ok(b)) = (single.parse::<Scheme>(), multi.parse::<Scheme>()) else {
                continue;
            };
            let pv = if wi == 0 { w1 } else { w2 };
            let mut cells = Vec::new();
            for (k, (_, f, _)) in LTL_METRICS.iter().enumerate() {
                let (va, vb) = (ltl_values(ds, world, a, *f), ltl_values(ds, world, b, *f));
                let t = t_test(&va, &vb, TTestKind::Student);
                // τ and ᴸq: lower is better; Z: higher is better.
                let five_worse = !va.is_empty()
                    && !vb.is_empty()
                    && if k < 2 {
                        mean(&vb) > mean(&va)
                    } else {
                        mean(&vb) < mean(&va)
                    };
                let dagger = if five_worse { "†" } else { "" };
                cells.push(format!(
                    "{}{dagger} ({})",
                    fmt_conf(t),
                    paper_conf(Some(pv[k]))
                ));
            }
            let _ = writeln!(out, "| {single} | {multi} | {} |", cells.join(" | "));
        }
        let _ = writeln!(out);
        ltl_diagnostics(out, ds, world);
        let _ = writeln!(
            out,
            "![GA convergence, {world}](ga_convergence_{world}.png)\n\n*Figure: best (solid) and \
             mean (faint) absolute fitness per generation of repeat 0 of each scheme in {world}; \
             colours: 25 red, 40 orange, 50 yellow, 5x5 blue, 5x8 cyan, 5x10 green. Lower is \
             better.*\n"
        );
    }
}

/// `reason n, …` over the runs of single (or five) population schemes.
fn reason_counts(rows: &[&LtlRow], single: bool) -> String {
    let mut m: BTreeMap<&str, usize> = BTreeMap::new();
    for r in rows
        .iter()
        .filter(|r| (r.scheme.populations == 1) == single)
    {
        *m.entry(r.stop_reason.as_str()).or_default() += 1;
    }
    let v: Vec<String> = m.iter().map(|(k, n)| format!("{k} {n}")).collect();
    v.join(", ")
}

/// Why Tables 6 and 7 come out as they do in `world`: how each scheme's GA stopped, and ᴸq
/// of the chosen robots re-run on fresh seeds beside the ᴸq that selected them; then a
/// paragraph per Table 7 direction that differs from the paper, with those numbers.
fn ltl_diagnostics(out: &mut String, ds: &Dataset, world: &str) {
    let rows: Vec<&LtlRow> = ds.ltl.iter().filter(|r| r.world == world).collect();
    if rows.is_empty() || rows.iter().all(|r| r.stop_reason.is_empty()) {
        return;
    }
    let _ = writeln!(
        out,
        "#### Why, {world}: stop reasons and ᴸq on fresh runs\n\nᴸq (assessed) is the one the GA \
         stopped on: the mean of the five fittest of a single population, or of the single \
         fittest of each of the five populations (§4.2, Table 3), each from one evaluation run. \
         ᴸq (re-run) evaluates the same chosen robots {} more times each on fresh seeds.\n\n\
         | Scheme | stop reasons | generations | ᴸq assessed | ᴸq re-run | re-run / assessed |\n\
         |---|---|---|---|---|---|",
        crate::ltl::RERUNS
    );
    // single population? → (ᴸq assessed, ᴸq re-run, generations) of every run
    type Columns = (Vec<f64>, Vec<f64>, Vec<f64>);
    let mut by: BTreeMap<bool, Columns> = BTreeMap::new();
    for scheme in Scheme::TABLE6 {
        let sr: Vec<&&LtlRow> = rows.iter().filter(|r| r.scheme == scheme).collect();
        if sr.is_empty() {
            continue;
        }
        let mut reasons: BTreeMap<&str, usize> = BTreeMap::new();
        for r in &sr {
            *reasons.entry(r.stop_reason.as_str()).or_default() += 1;
        }
        let reasons: Vec<String> = reasons.iter().map(|(k, n)| format!("{k} {n}")).collect();
        let a: Vec<f64> = sr.iter().map(|r| r.lq).collect();
        let b: Vec<f64> = sr.iter().map(|r| r.lq_rerun).collect();
        let g: Vec<f64> = sr.iter().map(|r| f64::from(r.generations)).collect();
        let e = by.entry(scheme.populations == 1).or_default();
        e.0.extend(&a);
        e.1.extend(&b);
        e.2.extend(&g);
        let _ = writeln!(
            out,
            "| {} | {} | {:.1} | {:.0} | {:.0} | {:.2} |",
            scheme.label(),
            reasons.join(", "),
            mean(&g),
            mean(&a),
            mean(&b),
            mean(&b) / mean(&a)
        );
    }
    let _ = writeln!(out);
    let (Some(single), Some(five)) = (by.get(&true), by.get(&false)) else {
        return;
    };
    let w2 = world == "world2";
    let paper_of = |single: bool| {
        let v: Vec<f64> = paper::TABLE6
            .iter()
            .filter(|(label, _, _)| label.contains('x') != single)
            .map(|(_, a, b)| if w2 { b.lq } else { a.lq })
            .collect();
        mean(&v)
    };
    let (paper_single, paper_five) = (paper_of(true), paper_of(false));
    let _ = writeln!(
        out,
        "* **Generations.** Single populations stop after {:.1} generations on average ({}), \
         five populations after {:.1} ({}). A single population's assessed robots are its five \
         best out of 25–50 single noisy runs, so their mean ᴸT and ᴸC meet a Table 3 criterion \
         within a few generations. The five populations' are one best per population of 5–10 (a \
         smaller pick, and a population that has not yet reached the finish line keeps the mean \
         high), so they rarely meet rows 1 or 3 and most end by row 4 (`stalled`: g > 15 and \
         a small |Δf|).",
        mean(&single.2),
        reason_counts(&rows, true),
        mean(&five.2),
        reason_counts(&rows, false)
    );
    let _ = writeln!(
        out,
        "* **ᴸq.** Assessed, single populations average {:.0} and five populations {:.0} (paper: \
         five populations better, significantly so in World 1). Among the same robots the five best of one pool \
         can never average worse than one best from each of five sub-pools, so with one run per \
         evaluation the single population's assessed ᴸq is the more optimistic. Re-run on fresh \
         seeds the chosen robots give {:.0} (single) and {:.0} (five): the selection luck is \
         {:.0} % of the single populations' re-run ᴸq and {:.0} % of the five populations'. \
         On fresh runs the five populations are still worse, by {:.0} % instead of {:.0} %: the \
         assessment explains part of the gap, the rest is the small populations' weaker \
         robots. The paper's single populations average ᴸq = {paper_single:.0} and its five \
         populations {paper_five:.0} here; our re-run single-population value is {}.",
        mean(&single.0),
        mean(&five.0),
        mean(&single.1),
        mean(&five.1),
        100.0 * (1.0 - mean(&single.0) / mean(&single.1)),
        100.0 * (1.0 - mean(&five.0) / mean(&five.1)),
        100.0 * (mean(&five.1) / mean(&single.1) - 1.0),
        100.0 * (mean(&five.0) / mean(&single.0) - 1.0),
        if (mean(&single.1) - paper_single).abs() < (mean(&single.0) - paper_single).abs() {
            "closer to the paper's than our assessed one"
        } else {
            "not closer to the paper's than our assessed one"
        }
    );
    let _ = writeln!(
        out,
        "* **τ.** Five populations evaluate as many robots per generation and run {:.1}× as \
         many generations, so their τ is longer; the paper found the two comparable.\n",
        mean(&five.2) / mean(&single.2).max(1e-9)
    );
}

fn stl_section(out: &mut String, ds: &Dataset, e: Experiment) {
    let caps = Caps::default();
    let nine = e == Experiment::Nine;
    let title = if nine {
        "## Short-term learning with nine antigens (§6.6, Tables 11 and 12)\n\nThe paper gives no \
         table for nine antigens; the paper columns below are its eight-antigen Table 8–10 \
         values, for orientation.\n"
    } else {
        "## Short-term learning (Tables 8–10)\n"
    };
    let _ = writeln!(out, "{title}");
    let rows = stl_rows(e);
    for (w, wname) in STL_WORLDS.iter().zip(paper::STL_WORLDS.iter().map(|x| x.1)) {
        let col = paper::stl_world_column(w).unwrap_or(0);
        let _ = writeln!(
            out,
            "### Table 8 ({}), {w} — paper: {wname}: mean ˢC, ˢT, ˢq, ours (paper)\n",
            e.name()
        );
        let _ = writeln!(
            out,
            "| System | Set | n | ˢC | ˢT (s) | ˢq | sd ˢq | contacts | idiotypic difference rate (mean per trial · pooled) |\n|---|---|---|---|---|---|---|---|---|"
        );
        for &(sys, set) in &rows {
            let cr = cell_rows(&ds.stl, e, sys, set, w);
            if cr.is_empty() {
                continue;
            }
            let p = paper::table8(sys.label(), set.label()).and_then(|v| v[col]);
            let mut cells = Vec::new();
            for metric in Metric::ALL {
                let v = cell_values(&ds.stl, e, sys, set, w, metric);
                let pv = p.map(|p| fmt_num(metric.paper(&p))).unwrap_or("–".into());
                cells.push(format!("{} ({pv})", fmt_num(mean(&v))));
            }
            let q = cell_values(&ds.stl, e, sys, set, w, Metric::Q);
            let contacts: Vec<f64> = cr.iter().map(|r| f64::from(r.contacts)).collect();
            let diff: Vec<f64> = cr.iter().map(|r| 100.0 * r.difference_rate).collect();
            let (d, n) = cr.iter().fold((0.0, 0u64), |(d, n), r| {
                (d + r.difference_rate * r.cycles as f64, n + r.cycles)
            });
            let pooled = if n > 0 { 100.0 * d / n as f64 } else { 0.0 };
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {:.1} | {:.1} % · {pooled:.1} % |",
                sys.label(),
                set.label(),
                cr.len(),
                cells.join(" | "),
                fmt_num(std_dev(&q)),
                mean(&contacts),
                mean(&diff)
            );
        }
        let _ = writeln!(out);
    }
    for metric in Metric::ALL {
        let file = format!("box_{}_{}.png", e.name(), metric_file(metric));
        let _ = writeln!(
            out,
            "![{} per system and world]({file})\n\n*Figure: box plots (min, quartiles, median, \
             max) of {} per trial; one panel per world (left to right: world3, world4, pen); \
             boxes left to right in the table order ({}).*\n",
            metric.label(),
            metric.label(),
            rows.iter()
                .map(|(s, k)| {
                    if *k == SetId::None {
                        s.label().to_string()
                    } else {
                        format!("{} {}", s.label(), k.label())
                    }
                })
                .collect::<Vec<_>>()
                .join(", ")
        );
    }

    let _ = writeln!(
        out,
        "### Table 9 ({}): confidence (%) of the pairwise differences, ours (paper)\n",
        e.name()
    );
    let mut header = "| A | B | Set |".to_string();
    let mut rule = "|---|---|---|".to_string();
    for w in STL_WORLDS {
        for metric in Metric::ALL {
            let _ = write!(header, " {w} {} |", metric.label());
            rule.push_str("---|");
        }
    }
    let _ = writeln!(out, "{header}\n{rule}");
    for (a, sa, b, sb) in table9_pairs(e) {
        let set = pair_set(sa, sb);
        let p = paper::table9(a.label(), b.label(), set.label());
        let mut cells = Vec::new();
        for w in STL_WORLDS {
            let col = paper::stl_world_column(w).unwrap_or(0);
            for (k, metric) in Metric::ALL.iter().enumerate() {
                let va = cell_values(&ds.stl, e, a, sa, w, *metric);
                let vb = cell_values(&ds.stl, e, b, sb, w, *metric);
                let t = t_test(&va, &vb, TTestKind::Student);
                let dagger = if !va.is_empty() && !vb.is_empty() && mean(&va) > mean(&vb) {
                    "†"
                } else {
                    ""
                };
                let pc = p.and_then(|v| v[col]).map(|v| v[k]);
                cells.push(format!("{}{dagger} ({})", fmt_conf(t), paper_conf(pc)));
            }
        }
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} |",
            a.label(),
            b.label(),
            set.label(),
            cells.join(" | ")
        );
    }
    let _ = writeln!(out);

    let _ = writeln!(
        out,
        "### Table 10 ({}): failure rates (%) by collisions, by time, total, ours (paper)\n",
        e.name()
    );
    let mut header = "| System | Set |".to_string();
    let mut rule = "|---|---|".to_string();
    for w in STL_WORLDS.iter().chain(["mean"].iter()) {
        let _ = write!(header, " {w} ˢC | {w} ˢT | {w} total |");
        rule.push_str("---|---|---|");
    }
    let _ = writeln!(out, "{header}\n{rule}");
    for &(sys, set) in &rows {
        let p = paper::table10(sys.label(), set.label());
        let mut cells = Vec::new();
        let mut sums = [0.0f64; 3];
        let mut worlds = 0.0;
        for w in STL_WORLDS {
            let col = paper::stl_world_column(w).unwrap_or(0);
            let cr = cell_rows(&ds.stl, e, sys, set, w);
            let rates = failure_rates(&cr, &caps);
            if let Some(r) = rates {
                worlds += 1.0;
                for k in 0..3 {
                    sums[k] += r[k];
                }
            }
            for k in 0..3 {
                let ours = rates.map(|r| format!("{:.0}", r[k])).unwrap_or("–".into());
                let pv = p
                    .and_then(|v| v[col])
                    .map(|v| format!("{}", v[k]))
                    .unwrap_or("–".into());
                cells.push(format!("{ours} ({pv})"));
            }
        }
        for k in 0..3 {
            let ours = if worlds > 0.0 {
                format!("{:.0}", sums[k] / worlds)
            } else {
                "–".into()
            };
            let pv = p
                .and_then(|v| v[3])
                .map(|v| format!("{}", v[k]))
                .unwrap_or("–".into());
            cells.push(format!("{ours} ({pv})"));
        }
        let _ = writeln!(
            out,
            "| {} | {} | {} |",
            sys.label(),
            set.label(),
            cells.join(" | ")
        );
    }
    let _ = writeln!(out);
}

fn metric_file(m: Metric) -> &'static str {
    match m {
        Metric::C => "C",
        Metric::T => "T",
        Metric::Q => "q",
    }
}

/// Failure rates in percent: [by collisions, by time, total]; `None` for no trials.
pub fn failure_rates(rows: &[&StlRow], caps: &Caps) -> Option<[f64; 3]> {
    if rows.is_empty() {
        return None;
    }
    let n = rows.len() as f64;
    let pct = |k: usize| 100.0 * k as f64 / n;
    Some([
        pct(rows.iter().filter(|r| r.fail_collisions(caps)).count()),
        pct(rows.iter().filter(|r| r.fail_time(caps)).count()),
        pct(rows.iter().filter(|r| r.failed(caps)).count()),
    ])
}

fn nine_vs_eight(out: &mut String, ds: &Dataset) {
    let _ = writeln!(
        out,
        "### Eight vs nine antigens (§6.6): means 8 → 9 and confidence of the difference\n"
    );
    let _ = writeln!(
        out,
        "| System | Set | World | ˢC | ˢT | ˢq |\n|---|---|---|---|---|---|"
    );
    for (sys, set) in stl_rows(Experiment::Nine) {
        for w in STL_WORLDS {
            let mut cells = Vec::new();
            for metric in Metric::ALL {
                let a = cell_values(&ds.stl, Experiment::Stl, sys, set, w, metric);
                let b = cell_values(&ds.stl, Experiment::Nine, sys, set, w, metric);
                let t = t_test(&a, &b, TTestKind::Student);
                cells.push(format!(
                    "{} → {} ({})",
                    fmt_num(mean(&a)),
                    fmt_num(mean(&b)),
                    fmt_conf(t)
                ));
            }
            let _ = writeln!(
                out,
                "| {} | {} | {w} | {} |",
                sys.label(),
                set.label(),
                cells.join(" | ")
            );
        }
    }
    let _ = writeln!(
        out,
        "\nThe paper's qualitative findings for nine antigens (it gives no table), each with \
         what our data says (comparisons significant at 99 %):\n"
    );
    let nine = Experiment::Nine;
    let sig = |cs: &[Comparison]| {
        let t = Tally::of(cs);
        format!(
            "{} of {} significant in favour, {} against",
            t.sig_for, t.n, t.sig_against
        )
    };
    // 8 vs 9 per system.
    let eight_nine = |sys: SystemId, set: SetId, worlds: &[&str], metrics: &[Metric]| {
        let mut v = Vec::new();
        for w in worlds {
            for m in metrics {
                let a = cell_values(&ds.stl, nine, sys, set, w, *m);
                let b = cell_values(&ds.stl, Experiment::Stl, sys, set, w, *m);
                if let Some(c) = compare(String::new(), &a, &b) {
                    v.push(c);
                }
            }
        }
        v
    };
    let pairs =
        |a: SystemId, sa: SetId, b: SystemId, sb: SetId, worlds: &[&str], metrics: &[Metric]| {
            let mut v = Vec::new();
            for w in worlds {
                for m in metrics {
                    let x = cell_values(&ds.stl, nine, a, sa, w, *m);
                    let y = cell_values(&ds.stl, nine, b, sb, w, *m);
                    if let Some(c) = compare(String::new(), &x, &y) {
                        v.push(c);
                    }
                }
            }
            v
        };
    let all = Metric::ALL;
    let tq = [Metric::T, Metric::Q];
    let (n, r1) = (SetId::None, SetId::R1);
    let ours = [
        format!(
            "SIE nine vs eight: {}; UIE R1 nine vs eight: {}.",
            sig(&eight_nine(SystemId::Sie, n, &STL_WORLDS, &all)),
            sig(&eight_nine(SystemId::Uie, r1, &STL_WORLDS, &all))
        ),
        format!(
            "SRL nine vs eight in world3: {}.",
            sig(&eight_nine(SystemId::Srl, n, &["world3"], &all))
        ),
        format!(
            "URL nine vs eight, world3 ˢC: {}; pen ˢT and ˢq: {}.",
            sig(&eight_nine(SystemId::Url, r1, &["world3"], &[Metric::C])),
            sig(&eight_nine(SystemId::Url, r1, &["pen"], &tq))
        ),
        format!(
            "SIE vs UIE R1 and URL R1 (nine), ˢT and ˢq: {}; ˢC in world3 and world4: {}.",
            sig(&[
                pairs(SystemId::Sie, n, SystemId::Uie, r1, &STL_WORLDS, &tq),
                pairs(SystemId::Sie, n, SystemId::Url, r1, &STL_WORLDS, &tq)
            ]
            .concat()),
            sig(&[
                pairs(
                    SystemId::Sie,
                    n,
                    SystemId::Uie,
                    r1,
                    &["world3", "world4"],
                    &[Metric::C]
                ),
                pairs(
                    SystemId::Sie,
                    n,
                    SystemId::Url,
                    r1,
                    &["world3", "world4"],
                    &[Metric::C]
                )
            ]
            .concat())
        ),
        format!(
            "SIE vs SRL (nine): world4 ˢT and ˢq: {}; all worlds and metrics: {}.",
            sig(&pairs(SystemId::Sie, n, SystemId::Srl, n, &["world4"], &tq)),
            sig(&pairs(
                SystemId::Sie,
                n,
                SystemId::Srl,
                n,
                &STL_WORLDS,
                &all
            ))
        ),
        format!(
            "UIE R1 vs URL R1 (nine): {}.",
            sig(&pairs(
                SystemId::Uie,
                r1,
                SystemId::Url,
                r1,
                &STL_WORLDS,
                &all
            ))
        ),
    ];
    for (f, o) in paper::NINE_ANTIGEN_FINDINGS.iter().zip(ours.iter()) {
        let _ = writeln!(out, "* Paper: {f} — Ours: {o}");
    }
    let _ = writeln!(out);
}

fn verdicts(ds: &Dataset) -> Vec<(&'static str, &'static str, Verdict, String)> {
    let e = Experiment::Stl;
    let mut v = Vec::new();
    // H1: seeded (SIE, SRL) vs unseeded (UIE, URL; R1, R2), every world and metric.
    let mut h1 = Vec::new();
    let mut h1_sie = Vec::new();
    for seeded in [SystemId::Sie, SystemId::Srl] {
        for un in [SystemId::Uie, SystemId::Url] {
            for set in [SetId::R1, SetId::R2] {
                for w in STL_WORLDS {
                    for metric in Metric::ALL {
                        let a = cell_values(&ds.stl, e, seeded, SetId::None, w, metric);
                        let b = cell_values(&ds.stl, e, un, set, w, metric);
                        if let Some(c) = compare(
                            format!(
                                "{} vs {} {} {w} {}",
                                seeded.label(),
                                un.label(),
                                set.label(),
                                metric.label()
                            ),
                            &a,
                            &b,
                        ) {
                            if seeded == SystemId::Sie {
                                h1_sie.push(c.clone());
                            }
                            h1.push(c);
                        }
                    }
                }
            }
        }
    }
    let t1 = Tally::of(&h1);
    let ts = Tally::of(&h1_sie);
    v.push((
        "H1",
        "seeded STL systems outperform unseeded ones",
        t1.verdict(),
        format!(
            "SIE and SRL vs UIE and URL (R1, R2), ˢC/ˢT/ˢq in each world: {}. SIE alone: {}.",
            t1.describe(),
            ts.describe()
        ),
    ));
    // H2: SIE vs SRL.
    let mut h2 = Vec::new();
    for w in STL_WORLDS {
        for metric in Metric::ALL {
            let a = cell_values(&ds.stl, e, SystemId::Sie, SetId::None, w, metric);
            let b = cell_values(&ds.stl, e, SystemId::Srl, SetId::None, w, metric);
            if let Some(c) = compare(format!("SIE vs SRL {w} {}", metric.label()), &a, &b) {
                h2.push(c);
            }
        }
    }
    let t2 = Tally::of(&h2);
    let detail2: Vec<String> = h2
        .iter()
        .map(|c| {
            format!(
                "{}: {} vs {} ({})",
                c.what,
                fmt_num(c.mean_a),
                fmt_num(c.mean_b),
                fmt_conf(c.test)
            )
        })
        .collect();
    v.push((
        "H2",
        "seeded systems with idiotypic effects outperform seeded RL-only systems",
        t2.verdict(),
        format!("SIE vs SRL: {}. {}.", t2.describe(), detail2.join("; ")),
    ));
    // H3: replacement not needed with diverse seeds: SIE (no replacement) fails no run and
    // fails no more than any system (the unseeded ones replace antibodies).
    let caps = Caps::default();
    let mut sie_total = Vec::new();
    let mut others_min = f64::INFINITY;
    let mut text = Vec::new();
    for w in STL_WORLDS {
        if let Some(r) = failure_rates(&cell_rows(&ds.stl, e, SystemId::Sie, SetId::None, w), &caps)
        {
            sie_total.push(r[2]);
            text.push(format!("SIE fails {:.0} % in {w}", r[2]));
        }
        for (sys, set) in stl_rows(e) {
            // the paper's systems only (HDC-T is our extra row)
            if sys == SystemId::Sie || sys == SystemId::HdcTrack {
                continue;
            }
            if let Some(r) = failure_rates(&cell_rows(&ds.stl, e, sys, set, w), &caps) {
                others_min = others_min.min(r[2]);
            }
        }
    }
    let h3 = if sie_total.is_empty() {
        Verdict::NoData
    } else if sie_total.iter().all(|x| *x == 0.0) {
        Verdict::Supported
    } else if sie_total.iter().all(|x| *x <= others_min) {
        Verdict::PartlySupported
    } else {
        Verdict::NotSupported
    };
    let mut z = String::new();
    let nine: Vec<String> = STL_WORLDS
        .iter()
        .filter_map(|w| {
            failure_rates(
                &cell_rows(&ds.stl, Experiment::Nine, SystemId::Sie, SetId::None, w),
                &caps,
            )
            .map(|r| format!("{:.0} % in {w}", r[2]))
        })
        .collect();
    if !nine.is_empty() {
        z = format!(
            " With the nine-antigen seeds (another GA run) SIE fails {}.",
            nine.join(", ")
        );
    }
    if !ds.meta.seeds.is_empty() {
        z.push_str(" Seeds: see the behaviour-set provenance above.");
    }
    v.push((
        "H3",
        "with diverse LTL behaviours, antibody replacement is not needed in the STL (evidence: \
         the seeded idiotypic system, which never replaces, has a 0 % failure rate)",
        h3,
        format!(
            "{}; the lowest total failure rate of any other system in any world is {}.{z}",
            text.join(", "),
            if others_min.is_finite() {
                format!("{others_min:.0} %")
            } else {
                "–".into()
            }
        ),
    ));
    // H4: nine antigens better than eight, per system, world, metric.
    let mut h4 = Vec::new();
    for (sys, set) in stl_rows(Experiment::Nine) {
        for w in STL_WORLDS {
            for metric in Metric::ALL {
                let nine = cell_values(&ds.stl, Experiment::Nine, sys, set, w, metric);
                let eight = cell_values(&ds.stl, Experiment::Stl, sys, set, w, metric);
                if let Some(c) = compare(
                    format!("{} {} {w} {}", sys.label(), set.label(), metric.label()),
                    &nine,
                    &eight,
                ) {
                    h4.push(c);
                }
            }
        }
    }
    let t4 = Tally::of(&h4);
    let part = |p: &[&str]| -> Vec<Comparison> {
        h4.iter()
            .filter(|c| p.iter().any(|x| c.what.starts_with(x)))
            .cloned()
            .collect()
    };
    let seeded4 = Tally::of(&part(&["SIE", "SRL"]));
    let unseeded4 = Tally::of(&part(&["UIE", "URL"]));
    v.push((
        "H4",
        "task performance improves with nine antigens instead of eight",
        t4.verdict(),
        format!(
            "nine vs eight for SIE, SRL, UIE R1, URL R1, ˢC/ˢT/ˢq in each world: {}. Seeded \
             systems (their seeds come from a separate nine-antigen GA run, so the seed set \
             changes with the antigen space, as in the paper): {}. Unseeded systems (the same \
             R1 extended by the new antigen, so only the antigen space changes): {} — {} on \
             its own.",
            t4.describe(),
            seeded4.describe(),
            unseeded4.describe(),
            unseeded4.verdict().label()
        ),
    ));
    v
}

/// Where our results differ from the paper's, with the likely reasons.
fn differences(out: &mut String, ds: &Dataset) {
    let _ = writeln!(out, "## Where our results differ from the paper's\n");
    let mut items: Vec<String> = Vec::new();
    let e = Experiment::Stl;
    // Ranking of SIE among the systems, per world and metric.
    for w in STL_WORLDS {
        let col = paper::stl_world_column(w).unwrap_or(0);
        for metric in Metric::ALL {
            let mut ours: Vec<(String, f64)> = Vec::new();
            let mut theirs: Vec<(String, f64)> = Vec::new();
            for (sys, set) in stl_rows(e) {
                // the paper's systems only; HDC-T (our extension) is compared below
                if sys == SystemId::HdcTrack {
                    continue;
                }
                let v = cell_values(&ds.stl, e, sys, set, w, metric);
                let p = paper::table8(sys.label(), set.label()).and_then(|r| r[col]);
                if v.is_empty() {
                    continue;
                }
                let name = if set == SetId::None {
                    sys.label().to_string()
                } else {
                    format!("{} {}", sys.label(), set.label())
                };
                ours.push((name.clone(), mean(&v)));
                if let Some(p) = p {
                    theirs.push((name, metric.paper(&p)));
                }
            }
            let best = |v: &[(String, f64)]| {
                v.iter()
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|x| x.0.clone())
            };
            let pmin = theirs.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
            if let (Some(o), Some(t)) = (best(&ours), best(&theirs))
                && theirs.iter().find(|x| x.0 == o).map(|x| x.1) != Some(pmin)
            {
                items.push(format!(
                    "{w} {}: the best system is {o} in our data, {t} in the paper's.",
                    metric.label()
                ));
            }
        }
    }
    // The tracking HDC (not the paper's) against SIE.
    for w in STL_WORLDS {
        let t = |sys| mean(&cell_values(&ds.stl, e, sys, SetId::None, w, Metric::T));
        let (sie, hdc, hdct) = (t(SystemId::Sie), t(SystemId::Hdc), t(SystemId::HdcTrack));
        if hdct.is_finite() && sie.is_finite() && hdct < sie {
            items.push(format!(
                "{w}: the tracking HDC (HDC-T, `hdc.track_target = true`, not the paper's) needs \
                 ˢT {hdct:.0} s against SIE's {sie:.0} s and the paper's wander-only HDC's \
                 {hdc:.0} s: steering straight at a seen target is the behaviour the seeded \
                 antibodies must have evolved for antigen 1, and a hand-written one does it \
                 from the first step."
            ));
        }
    }
    // Significance disagreements in Table 9.
    let mut flips = Vec::new();
    for (a, sa, b, sb) in table9_pairs(e) {
        let set = pair_set(sa, sb);
        let Some(p) = paper::table9(a.label(), b.label(), set.label()) else {
            continue;
        };
        for w in STL_WORLDS {
            let col = paper::stl_world_column(w).unwrap_or(0);
            let Some(pw) = p[col] else { continue };
            for (k, metric) in Metric::ALL.iter().enumerate() {
                let va = cell_values(&ds.stl, e, a, sa, w, *metric);
                let vb = cell_values(&ds.stl, e, b, sb, w, *metric);
                let Some(t) = t_test(&va, &vb, TTestKind::Student) else {
                    continue;
                };
                let ours = t.significant_at(SIGNIFICANCE_PCT);
                let theirs = pw[k] >= SIGNIFICANCE_PCT;
                if ours != theirs || (ours && mean(&va) > mean(&vb)) {
                    flips.push(format!(
                        "| {} | {} | {} | {w} | {} | {:.1}{} | {} |",
                        a.label(),
                        b.label(),
                        set.label(),
                        metric.label(),
                        t.confidence_pct(),
                        if mean(&va) > mean(&vb) { " †" } else { "" },
                        pw[k]
                    ));
                }
            }
        }
    }
    if !flips.is_empty() {
        items.push(format!(
            "Table 9: {} of the paper's significance calls come out differently at 99 % (or \
             significant in the opposite direction, †); they are listed in the table below.",
            flips.len()
        ));
    }
    // Student vs Welch.
    let (mut calls, mut changed) = (0, 0);
    for (a, sa, b, sb) in table9_pairs(e) {
        for w in STL_WORLDS {
            for metric in Metric::ALL {
                let va = cell_values(&ds.stl, e, a, sa, w, metric);
                let vb = cell_values(&ds.stl, e, b, sb, w, metric);
                if let (Some(s), Some(wt)) = (
                    t_test(&va, &vb, TTestKind::Student),
                    t_test(&va, &vb, TTestKind::Welch),
                ) {
                    calls += 1;
                    if s.significant_at(SIGNIFICANCE_PCT) != wt.significant_at(SIGNIFICANCE_PCT) {
                        changed += 1;
                    }
                }
            }
        }
    }
    if calls > 0 {
        items.push(format!(
            "Test choice: with Welch's unequal-variance test instead of Student's, {changed} of \
             our {calls} Table 9 significance calls at 99 % would change."
        ));
    }
    // Failure-rate differences of more than 15 points.
    let caps = Caps::default();
    for (sys, set) in stl_rows(e) {
        for w in STL_WORLDS {
            let col = paper::stl_world_column(w).unwrap_or(0);
            let Some(ours) = failure_rates(&cell_rows(&ds.stl, e, sys, set, w), &caps) else {
                continue;
            };
            let Some(p) = paper::table10(sys.label(), set.label()).and_then(|v| v[col]) else {
                continue;
            };
            if (ours[2] - p[2]).abs() > 15.0 {
                items.push(format!(
                    "Table 10 {} {} {w}: total failure rate {:.0} % vs the paper's {} %.",
                    sys.label(),
                    set.label(),
                    ours[2],
                    p[2]
                ));
            }
        }
    }
    // Task-time scale.
    let mut ratios = Vec::new();
    for (sys, set) in stl_rows(e) {
        for w in STL_WORLDS {
            let col = paper::stl_world_column(w).unwrap_or(0);
            let v = cell_values(&ds.stl, e, sys, set, w, Metric::T);
            if let (false, Some(p)) = (
                v.is_empty(),
                paper::table8(sys.label(), set.label()).and_then(|r| r[col]),
            ) {
                ratios.push(mean(&v) / p.t);
            }
        }
    }
    if !ratios.is_empty() {
        let r = mean(&ratios);
        if !(0.67..=1.5).contains(&r) {
            items.push(format!(
                "Scale: our mean ˢT is on average {r:.2}× the paper's (over all systems and worlds)."
            ));
        }
    }
    // Seeds that missed the §6.4 target.
    for (k, f) in &ds.seeds_files {
        if let Some(n) = SeedNote::from_seeds(f)
            && n.stop_reason == "generation_limit"
        {
            items.push(format!(
                "Seeds ({k}): the GA that evolved them stopped at the g > 30 cap without \
                 meeting the §6.4 target (its five sets average ᴸT = {:.0} s, ᴸC = {:.1}; target \
                 ᴸT < 500, ᴸC < 25), so SIE and SRL start from weaker behaviours than the \
                 paper's. One GA run decides every seeded result; compare the other \
                 experiment's seeded systems, whose GA may have met the target.",
                n.t, n.c
            ));
        }
    }
    // LTL: Table 7 calls and direction.
    let mut ltl_flips = Vec::new();
    for (wi, world) in crate::plan::LTL_WORLDS.iter().enumerate() {
        for (single, multi, w1, w2) in paper::TABLE7 {
            let (Ok(a), Ok(b)) = (single.parse::<Scheme>(), multi.parse::<Scheme>()) else {
                continue;
            };
            let pv = if wi == 0 { w1 } else { w2 };
            for (k, (name, f, _)) in LTL_METRICS.iter().enumerate() {
                let (va, vb) = (ltl_values(ds, world, a, *f), ltl_values(ds, world, b, *f));
                let Some(t) = t_test(&va, &vb, TTestKind::Student) else {
                    continue;
                };
                let five_worse = if k < 2 {
                    mean(&vb) > mean(&va)
                } else {
                    mean(&vb) < mean(&va)
                };
                let ours = t.significant_at(SIGNIFICANCE_PCT);
                if ours != (pv[k] >= SIGNIFICANCE_PCT) || (ours && five_worse) {
                    ltl_flips.push(format!(
                        "{world} {single} vs {multi} {name}: ours {:.1}{} vs paper {}",
                        t.confidence_pct(),
                        if five_worse {
                            " (five populations worse)"
                        } else {
                            ""
                        },
                        pv[k]
                    ));
                }
            }
        }
    }
    if !ltl_flips.is_empty() {
        items.push(format!(
            "Table 7: {} significance calls differ from the paper's — {}. Measured in the \
             \"Why\" sections under each Table 7: a single population's assessed robots are its \
             five best of one noisy run each, the five populations' one best each, so the single \
             population meets Table 3 within a few generations with an optimistic ᴸq (its chosen \
             robots re-run on fresh seeds come out worse), while five populations need more \
             generations (τ) and keep a population that has not reached the finish line in \
             their mean. The GA's open rules (docs/algorithm.md §5: failure time = limit + \
             penalty, relative |Δf| tolerance, no elitism) and our worlds also differ.",
            ltl_flips.len(),
            ltl_flips.join("; ")
        ));
    }
    // Idiotypic difference rate (the paper tuned b, k1, k2 for ≈ 20 %, §6.4).
    let sie: Vec<f64> = ds
        .stl
        .iter()
        .filter(|r| r.experiment == e && r.system == SystemId::Sie)
        .map(|r| 100.0 * r.difference_rate)
        .collect();
    let uie: Vec<f64> = ds
        .stl
        .iter()
        .filter(|r| r.experiment == e && r.system == SystemId::Uie)
        .map(|r| 100.0 * r.difference_rate)
        .collect();
    if !sie.is_empty() && !(10.0..=30.0).contains(&mean(&sie)) {
        // Does SRL match or beat SIE (in q) in most worlds?
        let srl_wins = STL_WORLDS
            .iter()
            .filter(|w| {
                let a = cell_values(&ds.stl, e, SystemId::Sie, SetId::None, w, Metric::Q);
                let b = cell_values(&ds.stl, e, SystemId::Srl, SetId::None, w, Metric::Q);
                !a.is_empty() && !b.is_empty() && mean(&b) <= mean(&a)
            })
            .count();
        let tail = if 2 * srl_wins > STL_WORLDS.len() {
            format!(
                " SRL matches or beats SIE in ˢq in {srl_wins} of {} worlds: with so few idiotypic \
                 differences the idiotypic system mostly acts as its RL-only twin, so H2 has \
                 little to work with.",
                STL_WORLDS.len()
            )
        } else {
            " Idiotypic effects are therefore rarer than in the paper; where SIE still beats SRL \
             they matter even at this rate."
                .to_string()
        };
        items.push(format!(
            "Idiotypic difference rate: {:.1} % for SIE and {} for UIE (the mean of the \
             per-trial rates), against the ≈ 20 % the paper tuned b = 100, k1 = 0.85, \
             k2 = 1.10, k3 = 0 to (§6.4).{tail}",
            mean(&sie),
            if uie.is_empty() {
                "–".to_string()
            } else {
                format!("{:.1} %", mean(&uie))
            }
        ));
    }
    // Ground-truth contacts far above the IR collision count.
    for (sys, set) in stl_rows(e) {
        for w in STL_WORLDS {
            let cr = cell_rows(&ds.stl, e, sys, set, w);
            if cr.is_empty() {
                continue;
            }
            let ir = mean(
                &cr.iter()
                    .map(|r| f64::from(r.collisions))
                    .collect::<Vec<_>>(),
            );
            let ct = mean(&cr.iter().map(|r| f64::from(r.contacts)).collect::<Vec<_>>());
            if ct > 10.0 * ir.max(1.0) {
                items.push(format!(
                    "{} {} {w}: the simulator counts {ct:.0} physical contacts per run on average \
                     but the IR sees only {ir:.1} collisions (Vmax ≥ 2400 rising edges, what ˢC \
                     counts, as on a real robot): the simulator counts a contact at every rising \
                     edge of touching per 16 ms substep, so a robot sliding along a wall or \
                     pressing into a corner flickers in and out of contact, and its IR does \
                     not always reach 2400 there (blind spots between the sensors). ˢC follows \
                     the paper (IR), so this does not enter the tables.",
                    sys.label(),
                    set.label()
                ));
            }
        }
    }
    // HDC much faster than the paper's.
    for w in STL_WORLDS {
        let col = paper::stl_world_column(w).unwrap_or(0);
        let v = cell_values(&ds.stl, e, SystemId::Hdc, SetId::None, w, Metric::T);
        if let (false, Some(p)) = (v.is_empty(), paper::table8("HDC", "-").and_then(|r| r[col]))
            && mean(&v) < 0.5 * p.t
        {
            items.push(format!(
                "HDC in {w}: ˢT {:.0} s against the paper's {:.0} s. Our arenas are small and open \
                 ([PROPOSED] layouts), so random wander with obstacle avoidance covers them \
                 quickly; the paper's HDC parameters are not published (docs/algorithm.md §7 \
                 gives ours).",
                mean(&v),
                p.t
            ));
        }
    }
    if items.is_empty() {
        let _ = writeln!(
            out,
            "No difference beyond the rules below was detected (best system per world and \
             metric, Table 9 significance at 99 %, Table 10 totals within 15 points, ˢT within \
             a factor 1.5).\n"
        );
    } else {
        for i in &items {
            let _ = writeln!(out, "* {i}");
        }
        let _ = writeln!(out);
        if !flips.is_empty() {
            let _ = writeln!(
                out,
                "| A | B | Set | World | Metric | ours (%) | paper (%) |\n|---|---|---|---|---|---|---|"
            );
            for f in &flips {
                let _ = writeln!(out, "{f}");
            }
            let _ = writeln!(out);
        }
    }
    let _ = writeln!(
        out,
        "Likely reasons, in order of weight:\n\n\
         1. **Worlds.** The paper's worlds exist only as figures; ours are the parametric \
         layouts of docs/algorithm.md §8.2 (1.5 m arena, four pillars, 0.06 m target; World 4 with \
         six extra obstacles; a 1.26 m pen with three obstacles and a wanderer). Arena size, \
         clutter and target size set ˢT and ˢC directly.\n\
         2. **Simulator.** Our kinematic 2D simulator with the Webots IR table and a 15 × 3 \
         camera is not Webots 5, and the pen is simulated, not the real pen, so the paper's \
         sim-to-real gap (much worse real-world results for every system but SIE) cannot \
         appear in our `pen` column.\n\
         3. **Seeds.** The seeded systems use behaviours our GA evolved in our World 1 with the \
         §6.4 reduced limits; their quality depends on every LTL rule the paper leaves open \
         (docs/algorithm.md §5).\n\
         4. **Open rules.** RL scores where the paper is silent (docs/algorithm.md §2), the HDC's \
         parameters (§7), the unseeded systems' random sets (drawn within Table 2 limits), the \
         wheel-speed semantics (§3.2) — each is a [PROPOSED] default.\n\
         5. **Sampling.** 30 trials per cell (as the paper): confidence levels near 99 % flip \
         with the seed."
    );
    if let Some(item) = seeds_scale_reason(ds) {
        let _ = writeln!(out, "6. {item}");
    }
}

/// Item 6 of the likely reasons: how the seeds' largest E·μ compares with the paper's
/// "approximately 20" (§5.1, the reason for φ = 20 in eq 4), and so whether eq 4 clamps the
/// seeded P at 1 (docs/stl.md). `None` without seeds files.
fn seeds_scale_reason(ds: &Dataset) -> Option<String> {
    /// §5.1: "the maximum value E_ij μ_i can take is approximately 20".
    const PAPER_MAX_E_MU: f64 = 20.0;
    let ais = ds.meta.ais();
    let eq = ais.eq4();
    let maxima: Vec<f64> = ds
        .seeds_files
        .values()
        .filter_map(|f| f.largest_e_mu(eq.rho).ok())
        .filter(|m| m.is_finite())
        .collect();
    if maxima.is_empty() {
        return None;
    }
    let lo = maxima.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = maxima.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // `lo–hi` divided by `unit`, or one number when they round alike.
    let span = |unit: f64| {
        let (a, b) = (format!("{:.0}", lo / unit), format!("{:.0}", hi / unit));
        if a == b { b } else { format!("{a}–{b}") }
    };
    let range = span(1.0);
    let own_scale = ais.seeding.scaling != epuckd::seeds::Eq4Scaling::Fixed;
    Some(if own_scale {
        format!(
            "**Seeds' scale (H2).** The seeds' largest E·μ is {range} (the paper's ≈ 20); this run \
             scales eq 4 by the seeds themselves (`ais.seeding.scaling` above), so no seeded P \
             starts clamped at 1 and SRL can repeat its best antibody, as the paper's does (the \
             *sets / run · top set* columns of \"What the controllers did\"); measured in \
             docs/stl.md."
        )
    } else if hi > 2.0 * PAPER_MAX_E_MU {
        format!(
            "**Clamped seeds (H2).** With eq 4's fixed φ = {phi:.0} and the seeds' largest E·μ at \
             {range} ({r} times the paper's ≈ 20), several seeded P of a column start at 1; any \
             negative score then hands the antigen to the next set, so SRL rotates among its best \
             antibodies instead of repeating one (the *sets / run · top set* columns of \"What \
             the controllers did\"). `[ais.seeding] scaling = \"file_max\"` removes the clamp; \
             measured in docs/stl.md.",
            phi = eq.phi,
            r = span(PAPER_MAX_E_MU),
        )
    } else {
        format!(
            "**Seeds near the paper's scale (H2).** The seeds' largest E·μ is {range}, near the \
             paper's ≈ 20 (as when the seeds store the capped E, `config/capped-e.toml`), so \
             eq 4 with φ = {phi:.0} clamps at 1 only the P whose E·μ is above {phi:.0}; measured \
             in docs/stl.md.",
            phi = eq.phi,
        )
    })
}

/// "What the controllers did" (issue: report honestly): per system, set and world the
/// idiotypic difference rate both ways (pooled over steps and the mean of per-run rates), the
/// §5.3 penalties per 1000 s, and the share of steps that were antigen 0 and 1; then, for
/// every AIS system, how often each set acted per antigen (pooled over worlds) and the set
/// that answered each antigen the first time it was presented (with its antibody, for the
/// seeded systems).
pub fn acting_section(out: &mut String, ds: &Dataset, e: Experiment) {
    let acting: Vec<&crate::record::ActingRow> =
        ds.acting.iter().filter(|r| r.experiment == e).collect();
    if acting.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "### What the controllers did ({})\n\nDifference rate = share of steps with α ≠ β: \
         *per trial (mean)* = the mean of the runs' own rates (the figure compared with the \
         paper's ≈ 20 %, as the paper reports means over trials), *pooled* = Σ differences / \
         Σ steps over the world's runs. Penalties = the §5.3 adjustments (more than 250 \
         consecutive antigen-0 readings or more than 15 consecutive obstacle readings) per \
         1000 s of run time. *Sets / run · top set*: how many of the five sets answered the \
         antigen in a run (mean over the runs that met it) and the share of those steps taken \
         by each run's most-used set; 1.00 · 100 % is a system locked onto one antibody.\n",
        e.name()
    );
    let _ = writeln!(
        out,
        "| System | Set | World | rate per trial (mean) | rate pooled | penalties / 1000 s | antigen 0 steps | antigen 1 steps | antigen 0 sets / run · top set | antigen 1 sets / run · top set |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for &(sys, set) in &stl_rows(e) {
        for w in STL_WORLDS {
            let rs: Vec<&&crate::record::ActingRow> = acting
                .iter()
                .filter(|r| r.system == sys && r.set == set && r.world == w)
                .collect();
            if rs.is_empty() {
                continue;
            }
            let steps: u64 = rs.iter().map(|r| r.steps).sum();
            let diffs: u64 = rs.iter().map(|r| r.differences).sum();
            let pens: u64 = rs.iter().map(|r| r.penalties).sum();
            let per_run: Vec<f64> = rs
                .iter()
                .map(|r| r.differences as f64 / r.steps.max(1) as f64)
                .collect();
            let time: f64 = ds
                .stl
                .iter()
                .filter(|r| r.experiment == e && r.system == sys && r.set == set && r.world == w)
                .map(|r| r.t_s)
                .sum();
            let by = |a: usize| -> f64 {
                rs.iter()
                    .map(|r| r.acted.get(a).map_or(0, |x| x.iter().sum::<u64>()))
                    .sum::<u64>() as f64
            };
            let share = |a: usize| {
                if crate::trace::ais_system(sys).is_none() {
                    "–".to_string()
                } else {
                    format!("{:.0} %", 100.0 * by(a) / steps.max(1) as f64)
                }
            };
            // Lock-in: per run, how many sets answered the antigen at all, and the share of
            // its steps taken by each run's most-used set (pooled over runs).
            let lock = |a: usize| {
                if crate::trace::ais_system(sys).is_none() {
                    return "–".to_string();
                }
                let (mut runs, mut sets, mut top, mut total) = (0u64, 0u64, 0u64, 0u64);
                for r in &rs {
                    let Some(c) = r.acted.get(a) else { continue };
                    let t: u64 = c.iter().sum();
                    if t == 0 {
                        continue;
                    }
                    runs += 1;
                    sets += c.iter().filter(|&&x| x > 0).count() as u64;
                    top += c.iter().copied().max().unwrap_or(0);
                    total += t;
                }
                if runs == 0 {
                    "–".to_string()
                } else {
                    format!(
                        "{:.2} · {:.0} %",
                        sets as f64 / runs as f64,
                        100.0 * top as f64 / total as f64
                    )
                }
            };
            let _ = writeln!(
                out,
                "| {} | {} | {w} | {:.1} % | {:.1} % | {:.2} | {} | {} | {} | {} |",
                sys.label(),
                set.label(),
                100.0 * mean(&per_run),
                100.0 * diffs as f64 / steps.max(1) as f64,
                if time > 0.0 {
                    1000.0 * pens as f64 / time
                } else {
                    0.0
                },
                share(0),
                share(1),
                lock(0),
                lock(1)
            );
        }
    }
    let files = acting.iter().map(|r| r.file).max().map_or(1, |k| k + 1);
    if files > 1 {
        let _ = writeln!(
            out,
            "\nSIE's difference rate on each seeds file (per run / pooled; the paper's target \
             ≈ 20 %):\n\n| file | {} |\n|---|{}",
            STL_WORLDS.join(" | "),
            "---|".repeat(STL_WORLDS.len())
        );
        for k in 0..files {
            let cells: Vec<String> = STL_WORLDS
                .iter()
                .map(|w| {
                    let rs: Vec<&&crate::record::ActingRow> = acting
                        .iter()
                        .filter(|r| r.system == SystemId::Sie && r.file == k && r.world == *w)
                        .collect();
                    if rs.is_empty() {
                        return "–".to_string();
                    }
                    let per_run: Vec<f64> = rs
                        .iter()
                        .map(|r| r.differences as f64 / r.steps.max(1) as f64)
                        .collect();
                    let steps: u64 = rs.iter().map(|r| r.steps).sum();
                    let d: u64 = rs.iter().map(|r| r.differences).sum();
                    format!(
                        "{:.1} / {:.1} %",
                        100.0 * mean(&per_run),
                        100.0 * d as f64 / steps.max(1) as f64
                    )
                })
                .collect();
            let _ = writeln!(out, "| {} | {} |", k + 1, cells.join(" | "));
        }
    }
    let _ = writeln!(
        out,
        "\nActing set per antigen, all worlds pooled: the share of the antigen's steps in which \
         each set's antibody acted (β), and the set that acted the first time the antigen was \
         presented (the most common over the runs, with how many runs). The seeded systems on \
         their first seeds file, whose antibody is shown.\n"
    );
    let seeds = ds.seeds_files.get(&crate::plan::seeds_key(e, 0));
    for &(sys, set) in &stl_rows(e) {
        if crate::trace::ais_system(sys).is_none() {
            continue;
        }
        // the seeded systems on the first seeds file (the antibodies are that file's)
        let rs: Vec<&&crate::record::ActingRow> = acting
            .iter()
            .filter(|r| r.system == sys && r.set == set && r.file == 0)
            .collect();
        let Some(first_row) = rs.first() else {
            continue;
        };
        let antigens = first_row.acted.len();
        let sets = first_row.acted.first().map_or(0, Vec::len);
        if sets == 0 {
            continue;
        }
        let label = if set == SetId::None {
            sys.label().to_string()
        } else {
            format!("{} {}", sys.label(), set.label())
        };
        let head: Vec<String> = (0..sets).map(|s| format!("set {s}")).collect();
        let _ = writeln!(
            out,
            "**{label}**\n\n| antigen | steps | {} | first acting set | its antibody |\n|---|---|{}---|---|",
            head.join(" | "),
            "---|".repeat(sets)
        );
        for a in 0..antigens {
            let counts: Vec<u64> = (0..sets)
                .map(|s| {
                    rs.iter()
                        .map(|r| r.acted.get(a).and_then(|x| x.get(s)).copied().unwrap_or(0))
                        .sum()
                })
                .collect();
            let total: u64 = counts.iter().sum();
            let cells: Vec<String> = counts
                .iter()
                .map(|&c| {
                    if total == 0 {
                        "–".into()
                    } else {
                        format!("{:.1} %", 100.0 * c as f64 / total as f64)
                    }
                })
                .collect();
            let mut firsts = vec![0usize; sets];
            for r in &rs {
                if let Some(Some(s)) = r.first.get(a)
                    && *s < sets
                {
                    firsts[*s] += 1;
                }
            }
            let (best, n) = firsts
                .iter()
                .enumerate()
                .max_by_key(|&(i, n)| (*n, std::cmp::Reverse(i)))
                .map_or((0, 0), |(i, n)| (i, *n));
            let (first, ab) = if n == 0 {
                ("–".to_string(), "–".to_string())
            } else {
                let ab = if set == SetId::None {
                    seeds
                        .and_then(|f| f.sets.get(best))
                        .and_then(|s| s.antibodies.get(a))
                        .map_or("–".to_string(), |x| {
                            x.as_ref().map_or("null (random at seeding)".into(), |x| {
                                format!("`{}`", x.antibody)
                            })
                        })
                } else {
                    "random set".into()
                };
                (format!("{best} ({n} of {} runs)", rs.len()), ab)
            };
            let _ = writeln!(
                out,
                "| {a} | {total} | {} | {first} | {ab} |",
                cells.join(" | ")
            );
        }
        let _ = writeln!(out);
    }
}

/// The calibration section: the `experiments calibrate` grids (tables and heat maps) and the
/// chosen point.
pub fn calibration_section(out: &mut String, ds: &Dataset) {
    if ds.calibration.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "## Calibration of the idiotypic constants (`experiments calibrate`)\n\n\
         The paper chose b, k3, k1 and k2 \"to yield a mean idiotypic difference rate of \
         approximately 20 %\" (§6.4) but published only the values (b = 100, k3 = 0, \
         k1 = 0.85, k2 = 1.10), not the map. Each cell below is a batch of SIE trials (the \
         sweep's SIE trial identities: the same layouts and controller seeds in every cell) with \
         every other knob at its default; the rate maps show each trial's share of selections \
         with α ≠ β averaged over the trials (the calibration target: the paper reports every \
         figure as a mean over trials), the band 15–25 % framed and the default framed thick; \
         the tables give the rate pooled over steps beside it. The data: `calibrate.csv` in this directory.\n"
    );
    for kind in [
        crate::calibrate::GridKind::BK3,
        crate::calibrate::GridKind::K1K2,
    ] {
        if !ds.calibration.iter().any(|r| r.grid == kind) {
            continue;
        }
        let (ry, cx) = kind.axes();
        let _ = writeln!(
            out,
            "### Grid {ry} × {cx}\n\n![difference rate, {ry} × {cx}]({})\n\n![mean ˢT, {ry} × {cx}]({})\n",
            crate::calibrate::png_name(kind, "rate"),
            crate::calibrate::png_name(kind, "T")
        );
        let rows: Vec<crate::calibrate::CellRow> = ds
            .calibration
            .iter()
            .filter(|r| r.grid == kind)
            .cloned()
            .collect();
        let _ = writeln!(out, "{}", crate::calibrate::markdown(&rows));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::TrialEnd;

    fn row(
        e: Experiment,
        system: SystemId,
        set: SetId,
        world: &'static str,
        trial: u32,
        t_s: f64,
        collisions: u32,
    ) -> StlRow {
        StlRow {
            experiment: e,
            system,
            set,
            world,
            trial,
            seed: u64::from(trial),
            layout_seed: 0,
            set_digest: "-".into(),
            end: if t_s >= 4000.0 {
                TrialEnd::TimeCap
            } else {
                TrialEnd::Found
            },
            t_s,
            collisions,
            contacts: collisions,
            cycles: (t_s / 0.192) as u64,
            difference_rate: 0.2,
            file: 0,
        }
    }

    /// A small fixed data set: 4 trials per cell, SIE clearly best, SRL second, unseeded
    /// worst, nine antigens no different.
    pub(crate) fn fixed() -> Dataset {
        let mut stl = Vec::new();
        for e in [Experiment::Stl, Experiment::Nine] {
            for (sys, set) in stl_rows(e) {
                let (t, c) = match sys {
                    SystemId::Sie => (500.0, 1),
                    SystemId::Srl => (1200.0, 6),
                    SystemId::Hdc => (1300.0, 2),
                    _ => (2000.0, 40),
                };
                for w in STL_WORLDS {
                    for i in 0..4u32 {
                        let jitter = f64::from(i) * 10.0;
                        let tt = if sys == SystemId::Url && i == 3 {
                            4000.5
                        } else {
                            t + jitter
                        };
                        let cc = if sys == SystemId::Uie && i == 3 {
                            150
                        } else {
                            c + i
                        };
                        stl.push(row(e, sys, set, w, i, tt, cc));
                    }
                }
            }
        }
        Dataset {
            meta: Meta {
                base_seed: 1,
                experiments: vec!["stl".into(), "nine".into()],
                trials: 4,
                repeats: 0,
                seeds: BTreeMap::new(),
                options: vec![],
                seed_files: 1,
                deviations: vec![],
                ais: None,
            },
            stl,
            acting: vec![],
            calibration: vec![],
            ltl: vec![],
            history: vec![],
            seeds_files: BTreeMap::new(),
        }
    }

    /// Item 6 follows the seeds: clamped (largest E·μ above 2φ), near the paper's ≈ 20, or
    /// scaled by the seeds themselves.
    #[test]
    fn seeds_scale_reason_follows_the_seeds() {
        let mut ds = fixed();
        assert_eq!(seeds_scale_reason(&ds), None);
        let shipped = epuckd::seeds::SeedsFile::shipped().unwrap();
        let rho = epuckd::config::Config::default().ais.rho;
        let m = shipped.largest_e_mu(rho).unwrap();
        // The same file with every E scaled so that its largest E·μ is `target`.
        let scaled = |target: f64| {
            let mut f = shipped.clone();
            for a in f
                .sets
                .iter_mut()
                .flat_map(|s| s.antibodies.iter_mut().flatten())
            {
                a.e *= target / m;
            }
            f
        };
        ds.seeds_files.insert("stl".into(), scaled(300.0));
        ds.seeds_files.insert("stl-2".into(), scaled(100.0));
        let clamped = seeds_scale_reason(&ds).unwrap();
        assert!(clamped.starts_with("**Clamped seeds (H2).**"), "{clamped}");
        assert!(clamped.contains("at 100–300 (5–15 times"), "{clamped}");
        ds.seeds_files.insert("stl".into(), scaled(30.0));
        ds.seeds_files.insert("stl-2".into(), scaled(30.0));
        let near = seeds_scale_reason(&ds).unwrap();
        assert!(near.starts_with("**Seeds near the paper's scale"), "{near}");
        assert!(near.contains("largest E·μ is 30,"), "{near}");
        let mut ais = epuckd::config::Config::default().ais;
        ais.seeding.scaling = epuckd::seeds::Eq4Scaling::FileMax;
        ds.meta.ais = Some(ais);
        let own = seeds_scale_reason(&ds).unwrap();
        assert!(own.starts_with("**Seeds' scale (H2).**"), "{own}");
    }

    /// The starting-P table derives P with the run's `[ais]`, not the defaults: the shipped
    /// seeds clamp at 1 with φ = 20 and do not with `scaling = "file_max"`.
    #[test]
    fn seeds_start_uses_the_runs_seeding() {
        let shipped = epuckd::seeds::SeedsFile::shipped().unwrap();
        let fixed = epuckd::config::Config::default().ais;
        let mut own = fixed.clone();
        own.seeding.scaling = epuckd::seeds::Eq4Scaling::FileMax;
        let (mut a, mut b) = (String::new(), String::new());
        seeds_start(&mut a, &shipped, &fixed);
        seeds_start(&mut b, &shipped, &own);
        assert!(a.contains("| 1.000 | 1.000 | E·μ (tied P) |"), "{a}");
        assert!(!b.contains("| 1.000 | 1.000 |"), "{b}");
    }

    #[test]
    fn acting_section_measures_lock_in() {
        let mut ds = fixed();
        let acting = |system, trial, a1: Vec<u64>| crate::record::ActingRow {
            experiment: Experiment::Stl,
            system,
            set: SetId::None,
            world: "world3",
            trial,
            file: 0,
            steps: 100,
            differences: 10,
            penalties: 0,
            first: vec![None; 8],
            acted: {
                let mut v = vec![vec![0; 5]; 8];
                v[0] = vec![50, 0, 0, 0, 0];
                v[1] = a1;
                v
            },
        };
        // SRL: one set answers antigen 1 in both runs → 1.00 sets per run, 100 %.
        // SIE: run 0 uses sets 0, 1 (30 + 10), run 1 uses 0, 2, 4 (20 + 5 + 15):
        // (2 + 3) / 2 = 2.50 sets per run, top sets (30 + 20) / 80 = 62 %.
        ds.acting = vec![
            acting(SystemId::Srl, 0, vec![40, 0, 0, 0, 0]),
            acting(SystemId::Srl, 1, vec![0, 0, 25, 0, 0]),
            acting(SystemId::Sie, 0, vec![30, 10, 0, 0, 0]),
            acting(SystemId::Sie, 1, vec![20, 0, 5, 0, 15]),
        ];
        let mut out = String::new();
        acting_section(&mut out, &ds, Experiment::Stl);
        let line = |sys: &str| {
            out.lines()
                .find(|l| l.starts_with(&format!("| {sys} | - | world3 |")))
                .unwrap_or_default()
                .to_string()
        };
        assert!(
            line("SRL").ends_with("| 1.00 · 100 % | 1.00 · 100 % |"),
            "{out}"
        );
        assert!(
            line("SIE").ends_with("| 1.00 · 100 % | 2.50 · 62 % |"),
            "{out}"
        );
    }

    #[test]
    fn report_on_a_fixed_data_set() {
        let ds = fixed();
        let r = render(&ds);
        // Table 8 row for SIE in world3: mean T = 515, C = 2.5, q = (515 + 20)/2 = 267.5.
        assert!(
            r.contains("| SIE | - | 4 | 2.5 (1.0) | 515 (562) | 268 (284) |"),
            "{r}"
        );
        // UIE R1: one run with 150 collisions → capped at 100 and a collision failure.
        assert!(
            r.contains("| UIE | R1 | 25 (23) | 0 (17) | 25 (30) |"),
            "{r}"
        );
        // URL R1: one run past 4000 s → a time failure.
        assert!(
            r.contains("| URL | R1 | 0 (43) | 25 (30) | 25 (57) |"),
            "{r}"
        );
        assert!(
            r.contains("* **H1** — seeded STL systems outperform unseeded ones: **supported**"),
            "{r}"
        );
        assert!(r.contains("* **H2** — seeded systems with idiotypic effects outperform seeded RL-only systems: **supported**"), "{r}");
        assert!(
            r.contains("* **H3**") && r.contains("**supported**. SIE fails 0 % in world3"),
            "{r}"
        );
        // Nine identical to eight: no significant difference anywhere → H4 not supported.
        assert!(r.contains("* **H4** — task performance improves with nine antigens instead of eight: **not supported**"), "{r}");
        assert!(r.contains("## Where our results differ from the paper's"));
        // Deterministic.
        assert_eq!(r, render(&ds));
    }

    #[test]
    fn verdict_rule() {
        let c = |a: f64, b: f64, p: f64| Comparison {
            what: String::new(),
            mean_a: a,
            mean_b: b,
            test: Some(TTest { t: 0.0, df: 1.0, p }),
        };
        assert_eq!(
            Tally::of(&[c(1., 2., 0.001), c(1., 2., 0.5)]).verdict(),
            Verdict::Supported
        );
        assert_eq!(
            Tally::of(&[c(1., 2., 0.001), c(3., 2., 0.5), c(1., 2., 0.5)]).verdict(),
            Verdict::PartlySupported
        );
        assert_eq!(
            Tally::of(&[c(1., 2., 0.001), c(3., 2., 0.001)]).verdict(),
            Verdict::NotSupported
        );
        assert_eq!(
            Tally::of(&[c(1., 2., 0.5)]).verdict(),
            Verdict::NotSupported
        );
        assert_eq!(Tally::of(&[]).verdict(), Verdict::NoData);
    }

    #[test]
    fn table9_pairs_follow_the_paper() {
        let p: Vec<String> = table9_pairs(Experiment::Stl)
            .iter()
            .map(|(a, sa, b, sb)| {
                format!("{} {} {}", a.label(), b.label(), pair_set(*sa, *sb).label())
            })
            .collect();
        let paper: Vec<String> = paper::TABLE9
            .iter()
            .map(|(a, b, s, _)| format!("{a} {b} {s}"))
            .collect();
        assert_eq!(p, paper);
        assert_eq!(table9_pairs(Experiment::Nine).len(), 6);
    }
}
