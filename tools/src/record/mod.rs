//! The CSV files of a reproduction: one row per trial with all its parameters and results.
//!
//! * `stl.csv` — one row per STL trial (experiments `stl` and `nine`), [`StlRow`];
//! * `ltl.csv` — one row per GA run, [`LtlRow`];
//! * `ltl_history.csv` — one row per GA generation of every run, [`HistoryRow`] (for the
//!   convergence plots);
//! * `stl_acting.csv` — what each STL trial's controller did, [`ActingRow`];
//! * `calibrate.csv` — the calibration grids, [`calibration`];
//! * the whole output directory read back as one data set, [`dataset`].
//!
//! Floats are written in Rust's shortest round-trip form, so reading a file back and writing
//! it again gives the same bytes, and a report made from merged shard files is identical to
//! one made from an unsharded run. Files are written atomically (temp file + rename).

use std::path::Path;

use anyhow::{Context, bail};

pub use epuckd::trial::TrialEnd;

use crate::plan::{Experiment, Scheme, SetId, SystemId, TrialSpec};

pub mod calibration;
pub mod dataset;

/// The caps and weight of §6.4 / eq 14.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Caps {
    /// Time cap ˢT (4000 s).
    pub max_time_s: f64,
    /// Collision cap ˢC (100).
    pub max_collisions: u32,
    /// ρ of eq 14 (8).
    pub rho: f64,
}

impl Default for Caps {
    fn default() -> Self {
        Caps {
            max_time_s: 4000.0,
            max_collisions: 100,
            rho: 8.0,
        }
    }
}

/// A row type of one of our CSV files.
pub trait CsvRow: Sized {
    /// The header fields.
    const HEADER: &'static [&'static str];
    /// The row's fields, in header order.
    fn to_fields(&self) -> Vec<String>;
    /// Parse a row; the error names the offending field and value.
    fn from_fields(f: &[&str]) -> Result<Self, String>;
    /// Canonical sort key (the order of rows in the file).
    fn key(&self) -> TrialSpec;
}

fn parse<T: std::str::FromStr>(name: &str, v: &str) -> Result<T, String> {
    v.parse()
        .map_err(|_| format!("field {name}: cannot parse {v:?}"))
}

fn parse_bool(name: &str, v: &str) -> Result<bool, String> {
    match v {
        "1" | "true" => Ok(true),
        "0" | "false" => Ok(false),
        _ => Err(format!("field {name}: expected 0 or 1, got {v:?}")),
    }
}

fn static_world(name: &str, v: &str) -> Result<&'static str, String> {
    crate::plan::STL_WORLDS
        .iter()
        .chain(crate::plan::LTL_WORLDS.iter())
        .find(|w| **w == v)
        .copied()
        .ok_or_else(|| format!("field {name}: unknown world {v:?}"))
}

/// One STL trial (§6.4): a run until the target is found or the time cap; collisions keep
/// being counted past the collision cap, as the paper's Table 10 counts a run that exceeded
/// both caps under both causes.
#[derive(Debug, Clone, PartialEq)]
pub struct StlRow {
    /// `stl` (8 antigens) or `nine`.
    pub experiment: Experiment,
    /// Controller.
    pub system: SystemId,
    /// Starting behaviour set.
    pub set: SetId,
    /// World.
    pub world: &'static str,
    /// Trial index (0-based).
    pub trial: u32,
    /// Controller RNG seed.
    pub seed: u64,
    /// World layout seed.
    pub layout_seed: u64,
    /// Digest of the behaviour set used (seeds file or random set), `-` for HDC.
    pub set_digest: String,
    /// How the run ended.
    pub end: TrialEnd,
    /// Task time ˢT (s), uncapped.
    pub t_s: f64,
    /// Collisions ˢC, rising edges of max(IR) ≥ 2400, uncapped.
    pub collisions: u32,
    /// Physical contacts counted by the simulator (ground truth).
    pub contacts: u32,
    /// Control cycles.
    pub cycles: u64,
    /// Idiotypic difference rate (α ≠ β share); 0 for HDC and RL-only systems.
    pub difference_rate: f64,
    /// Which seeds file the seeded systems used (0-based; 0 otherwise). CSV column
    /// `seeds_file`: 1, 2, … for SIE and SRL, `-` for the others.
    pub file: u8,
}

impl StlRow {
    /// The trial this row belongs to.
    pub fn spec(&self) -> TrialSpec {
        TrialSpec::Stl {
            experiment: self.experiment,
            system: self.system,
            set: self.set,
            world: self.world,
            trial: self.trial,
            file: self.file,
        }
    }

    /// ˢT capped at the time cap (the value the paper's means use).
    pub fn t_capped(&self, caps: &Caps) -> f64 {
        self.t_s.min(caps.max_time_s)
    }

    /// ˢC capped at the collision cap.
    pub fn c_capped(&self, caps: &Caps) -> u32 {
        self.collisions.min(caps.max_collisions)
    }

    /// ˢq of eq 14 from the capped T and C: `(T + ρC) / 2`.
    pub fn q(&self, caps: &Caps) -> f64 {
        (self.t_capped(caps) + caps.rho * f64::from(self.c_capped(caps))) / 2.0
    }

    /// Failure by collisions: ˢC reached the cap.
    pub fn fail_collisions(&self, caps: &Caps) -> bool {
        self.collisions >= caps.max_collisions
    }

    /// Failure by time: ˢT reached the cap.
    pub fn fail_time(&self, caps: &Caps) -> bool {
        self.t_s >= caps.max_time_s || self.end == TrialEnd::TimeCap
    }

    /// A failure for either reason (§6.4).
    pub fn failed(&self, caps: &Caps) -> bool {
        self.fail_collisions(caps) || self.fail_time(caps)
    }
}

impl CsvRow for StlRow {
    const HEADER: &'static [&'static str] = &[
        "experiment",
        "system",
        "set",
        "world",
        "trial",
        "seed",
        "layout_seed",
        "set_digest",
        "end",
        "t_s",
        "collisions",
        "contacts",
        "cycles",
        "difference_rate",
        "t_capped",
        "c_capped",
        "q",
        "fail_collisions",
        "fail_time",
        "seeds_file",
    ];

    fn to_fields(&self) -> Vec<String> {
        let caps = Caps::default();
        vec![
            self.experiment.name().into(),
            self.system.label().into(),
            self.set.label().into(),
            self.world.into(),
            self.trial.to_string(),
            self.seed.to_string(),
            self.layout_seed.to_string(),
            self.set_digest.clone(),
            self.end.name().into(),
            self.t_s.to_string(),
            self.collisions.to_string(),
            self.contacts.to_string(),
            self.cycles.to_string(),
            self.difference_rate.to_string(),
            self.t_capped(&caps).to_string(),
            self.c_capped(&caps).to_string(),
            self.q(&caps).to_string(),
            u8::from(self.fail_collisions(&caps)).to_string(),
            u8::from(self.fail_time(&caps)).to_string(),
            if matches!(self.system, SystemId::Sie | SystemId::Srl) {
                (u32::from(self.file) + 1).to_string()
            } else {
                "-".into()
            },
        ]
    }

    fn from_fields(f: &[&str]) -> Result<Self, String> {
        let h = Self::HEADER;
        let end = match f[8] {
            "found" => TrialEnd::Found,
            "time_cap" => TrialEnd::TimeCap,
            "collision_cap" => TrialEnd::CollisionCap,
            v => {
                return Err(format!(
                    "field end: expected found, time_cap or collision_cap, got {v:?}"
                ));
            }
        };
        let row = StlRow {
            experiment: f[0].parse().map_err(|e| format!("field experiment: {e}"))?,
            system: f[1].parse().map_err(|e| format!("field system: {e}"))?,
            set: f[2].parse().map_err(|e| format!("field set: {e}"))?,
            world: static_world(h[3], f[3])?,
            trial: parse(h[4], f[4])?,
            seed: parse(h[5], f[5])?,
            layout_seed: parse(h[6], f[6])?,
            set_digest: f[7].to_string(),
            end,
            t_s: parse(h[9], f[9])?,
            collisions: parse(h[10], f[10])?,
            contacts: parse(h[11], f[11])?,
            cycles: parse(h[12], f[12])?,
            difference_rate: parse(h[13], f[13])?,
            file: match f[19] {
                "-" => 0,
                v => v
                    .parse::<u8>()
                    .ok()
                    .and_then(|k| k.checked_sub(1))
                    .ok_or_else(|| format!("field {}: expected 1, 2, … or -, got {v:?}", h[19]))?,
            },
        };
        // The derived columns are for people and other tools; check they agree.
        let caps = Caps::default();
        let q: f64 = parse(h[16], f[16])?;
        if q.to_bits() != row.q(&caps).to_bits() {
            return Err(format!(
                "field q: {q} does not match eq 14 of t_s and collisions ({})",
                row.q(&caps)
            ));
        }
        parse_bool(h[17], f[17])?;
        parse_bool(h[18], f[18])?;
        if row.experiment == Experiment::Ltl {
            return Err("field experiment: ltl rows belong in ltl.csv".into());
        }
        Ok(row)
    }

    fn key(&self) -> TrialSpec {
        self.spec()
    }
}

/// Fresh evaluation runs of each chosen robot after a Table 6 GA run, for
/// [`LtlRow::lq_rerun`].
pub const RERUNS: u32 = 3;

/// One GA run (one repeat of a Table 6 cell).
#[derive(Debug, Clone, PartialEq)]
pub struct LtlRow {
    /// `world1` or `world2`.
    pub world: &'static str,
    /// Population scheme.
    pub scheme: Scheme,
    /// Repeat index.
    pub repeat: u32,
    /// GA seed.
    pub seed: u64,
    /// Generations to convergence.
    pub generations: u32,
    /// True when a stopping criterion fired (false: generation limit).
    pub converged: bool,
    /// Convergence time τ as simulated time: the sum of every evaluation run's simulated
    /// seconds (Webots evaluated robots one after another).
    pub tau_sim_s: f64,
    /// Convergence time τ as wall time of this GA run on our machine (s).
    pub tau_wall_s: f64,
    /// Solution quality ᴸq (half of eq 2 with ρ = 8, mean over the five chosen).
    pub lq: f64,
    /// Type diversity Z_U (eq 13), fraction (1 = random).
    pub z_u: f64,
    /// Speed diversity Z_S (eq 13), fraction.
    pub z_s: f64,
    /// The criterion that stopped the GA (`converged`, `good_enough`, `stalled`,
    /// `generation_limit`, …).
    pub stop_reason: String,
    /// ᴸq of the same chosen robots re-evaluated [`RERUNS`] times each with fresh
    /// seeds (mean T and C over the re-runs): ᴸq without the luck of the run that selected
    /// them.
    pub lq_rerun: f64,
}

impl CsvRow for LtlRow {
    const HEADER: &'static [&'static str] = &[
        "world",
        "scheme",
        "repeat",
        "seed",
        "generations",
        "converged",
        "tau_sim_s",
        "tau_wall_s",
        "lq",
        "z_u",
        "z_s",
        "stop_reason",
        "lq_rerun",
    ];

    fn to_fields(&self) -> Vec<String> {
        vec![
            self.world.into(),
            self.scheme.label(),
            self.repeat.to_string(),
            self.seed.to_string(),
            self.generations.to_string(),
            u8::from(self.converged).to_string(),
            self.tau_sim_s.to_string(),
            self.tau_wall_s.to_string(),
            self.lq.to_string(),
            self.z_u.to_string(),
            self.z_s.to_string(),
            self.stop_reason.clone(),
            self.lq_rerun.to_string(),
        ]
    }

    fn from_fields(f: &[&str]) -> Result<Self, String> {
        let h = Self::HEADER;
        Ok(LtlRow {
            world: static_world(h[0], f[0])?,
            scheme: f[1].parse()?,
            repeat: parse(h[2], f[2])?,
            seed: parse(h[3], f[3])?,
            generations: parse(h[4], f[4])?,
            converged: parse_bool(h[5], f[5])?,
            tau_sim_s: parse(h[6], f[6])?,
            tau_wall_s: parse(h[7], f[7])?,
            lq: parse(h[8], f[8])?,
            z_u: parse(h[9], f[9])?,
            z_s: parse(h[10], f[10])?,
            stop_reason: f[11].to_string(),
            lq_rerun: parse(h[12], f[12])?,
        })
    }

    fn key(&self) -> TrialSpec {
        TrialSpec::Ltl {
            world: self.world,
            scheme: self.scheme,
            repeat: self.repeat,
        }
    }
}

/// One generation of one GA run.
#[derive(Debug, Clone, PartialEq)]
pub struct HistoryRow {
    /// World.
    pub world: &'static str,
    /// Population scheme.
    pub scheme: Scheme,
    /// Repeat index.
    pub repeat: u32,
    /// Generation (0-based).
    pub generation: u32,
    /// Best absolute fitness (eq 2, ρ = 1) of the generation; lower is better.
    pub best_f: f64,
    /// Mean absolute fitness.
    pub mean_f: f64,
    /// Z_U of the assessed robots.
    pub z_u: f64,
    /// Z_S of the assessed robots.
    pub z_s: f64,
}

impl CsvRow for HistoryRow {
    const HEADER: &'static [&'static str] = &[
        "world",
        "scheme",
        "repeat",
        "generation",
        "best_f",
        "mean_f",
        "z_u",
        "z_s",
    ];

    fn to_fields(&self) -> Vec<String> {
        vec![
            self.world.into(),
            self.scheme.label(),
            self.repeat.to_string(),
            self.generation.to_string(),
            self.best_f.to_string(),
            self.mean_f.to_string(),
            self.z_u.to_string(),
            self.z_s.to_string(),
        ]
    }

    fn from_fields(f: &[&str]) -> Result<Self, String> {
        let h = Self::HEADER;
        Ok(HistoryRow {
            world: static_world(h[0], f[0])?,
            scheme: f[1].parse()?,
            repeat: parse(h[2], f[2])?,
            generation: parse(h[3], f[3])?,
            best_f: parse(h[4], f[4])?,
            mean_f: parse(h[5], f[5])?,
            z_u: parse(h[6], f[6])?,
            z_s: parse(h[7], f[7])?,
        })
    }

    fn key(&self) -> TrialSpec {
        TrialSpec::Ltl {
            world: self.world,
            scheme: self.scheme,
            repeat: self.repeat,
        }
    }
}

/// Render rows as CSV text (header first).
pub fn to_csv<T: CsvRow>(rows: &[T]) -> String {
    let mut s = T::HEADER.join(",");
    s.push('\n');
    for r in rows {
        s.push_str(&r.to_fields().join(","));
        s.push('\n');
    }
    s
}

/// Parse CSV text; `origin` names the source in errors (`file:line: field …`).
pub fn from_csv<T: CsvRow>(text: &str, origin: &str) -> anyhow::Result<Vec<T>> {
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default();
    if header != T::HEADER.join(",") {
        bail!(
            "{origin}:1: unexpected header {header:?}; expected {:?}",
            T::HEADER.join(",")
        );
    }
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != T::HEADER.len() {
            bail!(
                "{origin}:{}: {} fields, expected {}",
                i + 2,
                f.len(),
                T::HEADER.len()
            );
        }
        out.push(T::from_fields(&f).map_err(|e| anyhow::anyhow!("{origin}:{}: {e}", i + 2))?);
    }
    Ok(out)
}

/// Read a CSV file (missing file: no rows).
pub fn read_csv<T: CsvRow>(path: &Path) -> anyhow::Result<Vec<T>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    from_csv(&text, &path.display().to_string())
}

/// Write `bytes` to `path` atomically (the library's one writer, [`epuckd::atomic::write`]:
/// temp file in the same directory, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    epuckd::atomic::write(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// Sort rows into canonical order and reject duplicates (the same trial twice, e.g. from
/// overlapping shards).
pub fn canonicalise<T: CsvRow>(rows: &mut [T], what: &str) -> anyhow::Result<()> {
    rows.sort_by_key(|r| r.key());
    for w in rows.windows(2) {
        if w[0].key() == w[1].key() {
            bail!("{what}: trial {:?} appears twice", w[0].key());
        }
    }
    Ok(())
}

/// What one STL trial's controller did (`stl_acting.csv`): the per-run tallies of
/// [`epuckd::trial::ActingTally`] for the report's "what the controllers did" tables.
#[derive(Debug, Clone, PartialEq)]
pub struct ActingRow {
    /// `stl` or `nine`.
    pub experiment: Experiment,
    /// Controller.
    pub system: SystemId,
    /// Starting behaviour set.
    pub set: SetId,
    /// World.
    pub world: &'static str,
    /// Trial index.
    pub trial: u32,
    /// Seeds file of the seeded systems (0-based; 0 for the others).
    pub file: u8,
    /// Steps.
    pub steps: u64,
    /// Steps with α ≠ β.
    pub differences: u64,
    /// §5.3 penalties.
    pub penalties: u64,
    /// Acting set the first time each antigen was presented (`None`: never presented or HDC).
    pub first: Vec<Option<usize>>,
    /// `acted[antigen][set]` step counts.
    pub acted: Vec<Vec<u64>>,
}

impl ActingRow {
    /// A row from a trial's tally (`antigens` × `sets` counts, padded with zeros).
    pub fn from_tally(
        spec: &TrialSpec,
        tally: &epuckd::trial::ActingTally,
        antigens: usize,
        sets: usize,
    ) -> Option<ActingRow> {
        let TrialSpec::Stl {
            experiment,
            system,
            set,
            world,
            trial,
            file,
        } = *spec
        else {
            return None;
        };
        let acted = (0..antigens)
            .map(|a| {
                (0..sets)
                    .map(|s| {
                        tally
                            .acted
                            .get(a)
                            .and_then(|r| r.get(s))
                            .copied()
                            .unwrap_or(0)
                    })
                    .collect()
            })
            .collect();
        let first = (0..antigens)
            .map(|a| tally.first.get(a).copied().flatten())
            .collect();
        Some(ActingRow {
            experiment,
            system,
            set,
            world,
            trial,
            file,
            steps: tally.steps,
            differences: tally.differences,
            penalties: tally.penalties,
            first,
            acted,
        })
    }
}

impl CsvRow for ActingRow {
    const HEADER: &'static [&'static str] = &[
        "experiment",
        "system",
        "set",
        "world",
        "trial",
        "file",
        "steps",
        "differences",
        "penalties",
        "first_set_per_antigen",
        "acted_per_antigen_and_set",
    ];

    fn to_fields(&self) -> Vec<String> {
        let first: Vec<String> = self
            .first
            .iter()
            .map(|f| f.map_or_else(|| "-".to_string(), |s| s.to_string()))
            .collect();
        let acted: Vec<String> = self
            .acted
            .iter()
            .map(|r| {
                r.iter()
                    .map(|n| n.to_string())
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .collect();
        vec![
            self.experiment.name().into(),
            self.system.label().into(),
            self.set.label().into(),
            self.world.into(),
            self.trial.to_string(),
            if matches!(self.system, SystemId::Sie | SystemId::Srl) {
                (u16::from(self.file) + 1).to_string()
            } else {
                "-".into()
            },
            self.steps.to_string(),
            self.differences.to_string(),
            self.penalties.to_string(),
            first.join(" "),
            acted.join(" | "),
        ]
    }

    fn from_fields(f: &[&str]) -> Result<Self, String> {
        let h = Self::HEADER;
        let first = f[9]
            .split(' ')
            .filter(|s| !s.is_empty())
            .map(|s| match s {
                "-" => Ok(None),
                v => parse::<usize>(h[9], v).map(Some),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let acted = f[10]
            .split('|')
            .map(|r| {
                r.split(' ')
                    .filter(|s| !s.is_empty())
                    .map(|v| parse::<u64>(h[10], v))
                    .collect::<Result<Vec<_>, _>>()
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(ActingRow {
            experiment: parse(h[0], f[0])?,
            system: parse(h[1], f[1])?,
            set: parse(h[2], f[2])?,
            world: static_world(h[3], f[3])?,
            trial: parse(h[4], f[4])?,
            file: match f[5] {
                "-" => 0,
                v => v
                    .parse::<u8>()
                    .ok()
                    .and_then(|k| k.checked_sub(1))
                    .ok_or_else(|| format!("field {}: expected 1, 2, … or -, got {v:?}", h[5]))?,
            },
            steps: parse(h[6], f[6])?,
            differences: parse(h[7], f[7])?,
            penalties: parse(h[8], f[8])?,
            first,
            acted,
        })
    }

    fn key(&self) -> TrialSpec {
        TrialSpec::Stl {
            experiment: self.experiment,
            system: self.system,
            set: self.set,
            world: self.world,
            trial: self.trial,
            file: self.file,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn row(t_s: f64, collisions: u32, end: TrialEnd) -> StlRow {
        StlRow {
            experiment: Experiment::Stl,
            system: SystemId::Uie,
            set: SetId::R2,
            world: "world4",
            trial: 4,
            seed: 1,
            layout_seed: 2,
            set_digest: "abc".into(),
            end,
            t_s,
            collisions,
            contacts: 3,
            cycles: 77,
            difference_rate: 0.2,
            file: 0,
        }
    }

    /// Failure accounting at the caps (§6.4, Table 10).
    #[test]
    fn failure_accounting_at_the_caps() {
        let caps = Caps::default();
        let ok = row(3999.9, 99, TrialEnd::Found);
        assert!(!ok.failed(&caps));
        assert_eq!(ok.q(&caps), (3999.9 + 8.0 * 99.0) / 2.0);
        let c = row(1000.0, 100, TrialEnd::Found);
        assert!(c.fail_collisions(&caps) && !c.fail_time(&caps) && c.failed(&caps));
        let many = row(1678.0, 2500, TrialEnd::Found);
        assert_eq!(many.c_capped(&caps), 100);
        assert_eq!(
            many.q(&caps),
            1239.0,
            "Table 8 URL R1 real world: C 100, T 1678"
        );
        let t = row(4000.0, 12, TrialEnd::TimeCap);
        assert!(t.fail_time(&caps) && !t.fail_collisions(&caps));
        let both = row(4000.128, 140, TrialEnd::TimeCap);
        assert!(both.fail_time(&caps) && both.fail_collisions(&caps));
        assert_eq!(both.t_capped(&caps), 4000.0);
        assert_eq!(both.q(&caps), (4000.0 + 800.0) / 2.0);
    }

    #[test]
    fn csv_round_trip_is_byte_identical() {
        let rows = vec![
            row(12.288, 3, TrialEnd::Found),
            row(4000.128, 140, TrialEnd::TimeCap),
        ];
        let text = to_csv(&rows);
        let back: Vec<StlRow> = from_csv(&text, "x.csv").unwrap();
        assert_eq!(back, rows);
        assert_eq!(to_csv(&back), text);
    }

    #[test]
    fn bad_csv_names_line_and_field() {
        let mut text = to_csv(&[row(12.0, 3, TrialEnd::Found)]);
        text = text.replace(",world4,", ",world9,");
        let e = from_csv::<StlRow>(&text, "s.csv").unwrap_err().to_string();
        assert!(e.contains("s.csv:2") && e.contains("world9"), "{e}");
        let e = from_csv::<StlRow>("a,b\n", "s.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("s.csv:1") && e.contains("header"), "{e}");
        let good = to_csv(&[row(12.0, 3, TrialEnd::Found)]);
        let tampered = good.replace(",18,0,0", ",19,0,0");
        assert_ne!(tampered, good);
        let e = from_csv::<StlRow>(&tampered, "s.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("field q"), "{e}");
    }

    #[test]
    fn duplicates_rejected() {
        let mut rows = vec![row(1.0, 0, TrialEnd::Found), row(2.0, 0, TrialEnd::Found)];
        let e = canonicalise(&mut rows, "stl.csv").unwrap_err().to_string();
        assert!(e.contains("twice"), "{e}");
    }
}

#[cfg(test)]
mod acting_tests {
    use super::*;

    #[test]
    fn acting_row_round_trips() {
        let r = ActingRow {
            experiment: Experiment::Stl,
            system: SystemId::Sie,
            set: SetId::None,
            world: "world3",
            trial: 4,
            file: 1,
            steps: 100,
            differences: 20,
            penalties: 1,
            first: vec![Some(4), None, Some(0)],
            acted: vec![vec![1, 2, 3], vec![0, 0, 0], vec![5, 0, 9]],
        };
        let text = to_csv(std::slice::from_ref(&r));
        let back: Vec<ActingRow> = from_csv(&text, "t").unwrap();
        assert_eq!(back, vec![r]);
        let bad = text.replace("| 0 0 0 |", "| 0 x 0 |");
        let e = from_csv::<ActingRow>(&bad, "t").unwrap_err().to_string();
        assert!(e.contains("acted_per_antigen_and_set"), "{e}");
    }
}
