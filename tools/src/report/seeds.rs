//! The seeded systems' behaviour sets: how the GA that evolved each seeds file ended (§6.4),
//! what each antigen starts with (eqs 3, 4), and — with several seeds files — Tables 8 and 10
//! and H2 / H4 on each file alone.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::plan::{Experiment, STL_WORLDS, SetId, SystemId, parse_seeds_key, seeds_key};
use crate::record::dataset::Dataset;
use crate::record::{Caps, StlRow};

use super::common::cell_rows;
use super::verdicts::{Line, verdicts};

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

fn seeded(r: &StlRow) -> bool {
    matches!(r.system, SystemId::Sie | SystemId::Srl)
}

/// The data set with the seeded systems' trials on seeds file `k` only (the other systems'
/// trials unchanged).
fn only_file(ds: &Dataset, k: u8) -> Dataset {
    let mut d = ds.clone();
    d.stl.retain(|r| !seeded(r) || r.file == k);
    d.seeds_files
        .retain(|key, _| parse_seeds_key(key).is_some_and(|(_, f)| f == k));
    d
}

/// Per seeds file: the seeded systems' Tables 8 and 10 cells (mean ˢT / ˢC / ˢq, failures) on
/// each file, and H2 / H4 decided on each file alone; the tables and verdicts above pool
/// every file.
pub(super) fn seed_files_section(out: &mut String, ds: &Dataset) {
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
    let _ = writeln!(
        out,
        "## Per seeds file ({files} independent GA runs per experiment)\n\n\
         SIE and SRL ran every trial on each of the {files} seeds files of an experiment (each \
         evolved by its own §6.4 GA, re-run until ᴸT < 500 and ᴸC < 25); the unseeded systems \
         and HDC ran once. The tables and verdicts above pool the files (the seeded cells hold \
         {files} × the trials); here each file on its own. Cell: mean ˢT s / ˢC / ˢq, and \
         failures (of the cell's trials).\n"
    );
    per_file_tables(out, ds, files);
    per_file_verdicts(out, ds, files);
}

/// Per experiment: the seeded systems' mean ˢT / ˢC / ˢq and failures on each of the `files`
/// seeds files.
fn per_file_tables(out: &mut String, ds: &Dataset, files: u8) {
    let caps = Caps::default();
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
            let key = seeds_key(e, k);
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
}

/// H2 and H4 decided on each of the `files` seeds files alone, and how they add up.
fn per_file_verdicts(out: &mut String, ds: &Dataset, files: u8) {
    let _ = writeln!(
        out,
        "Verdicts per seeds file (H4 pairs eight-antigen file k with nine-antigen file k):\n\n| file | H2 | H4 |\n|---|---|---|"
    );
    let pick = |v: &[Line], h: &str| {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
