//! What the controllers did (beyond the paper's tables): per system, set and world the
//! idiotypic difference rate, the §5.3 penalties and how many sets answered antigens 0 and 1;
//! then, per AIS system, which set acted for each antigen.

use std::fmt::Write as _;

use epuckd::seeds::SeedsFile;

use crate::plan::{Experiment, STL_WORLDS, SetId, SystemId, ais_system, seeds_key, stl_rows};
use crate::record::ActingRow;
use crate::record::dataset::Dataset;
use crate::stats::mean;

/// "What the controllers did" (issue: report honestly): per system, set and world the
/// idiotypic difference rate both ways (pooled over steps and the mean of per-run rates), the
/// §5.3 penalties per 1000 s, and the share of steps that were antigen 0 and 1; then, for
/// every AIS system, how often each set acted per antigen (pooled over worlds) and the set
/// that answered each antigen the first time it was presented (with its antibody, for the
/// seeded systems).
pub fn acting_section(out: &mut String, ds: &Dataset, e: Experiment) {
    let acting: Vec<&ActingRow> = ds.acting.iter().filter(|r| r.experiment == e).collect();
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
    summary_table(out, ds, e, &acting);
    sie_rate_per_file(out, &acting);
    acting_sets(out, ds, e, &acting);
}

/// Per system, set and world: the difference rate both ways, the penalties and the lock-in
/// of antigens 0 and 1.
fn summary_table(out: &mut String, ds: &Dataset, e: Experiment, acting: &[&ActingRow]) {
    let _ = writeln!(
        out,
        "| System | Set | World | rate per trial (mean) | rate pooled | penalties / 1000 s | antigen 0 steps | antigen 1 steps | antigen 0 sets / run · top set | antigen 1 sets / run · top set |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for &(sys, set) in &stl_rows(e) {
        for w in STL_WORLDS {
            let rs: Vec<&&ActingRow> = acting
                .iter()
                .filter(|r| r.system == sys && r.set == set && r.world == w)
                .collect();
            if rs.is_empty() {
                continue;
            }
            summary_row(out, ds, e, (sys, set, w), &rs);
        }
    }
}

/// One row of [`summary_table`]: the runs `rs` of (system, set, world).
fn summary_row(
    out: &mut String,
    ds: &Dataset,
    e: Experiment,
    (sys, set, w): (SystemId, SetId, &str),
    rs: &[&&ActingRow],
) {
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
        if ais_system(sys).is_none() {
            "–".to_string()
        } else {
            format!("{:.0} %", 100.0 * by(a) / steps.max(1) as f64)
        }
    };
    let lock = |a: usize| {
        if ais_system(sys).is_none() {
            return "–".to_string();
        }
        lock_in(rs, a)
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

/// Lock-in of antigen `a`: per run, how many sets answered the antigen at all, and the share
/// of its steps taken by each run's most-used set (pooled over runs).
fn lock_in(rs: &[&&ActingRow], a: usize) -> String {
    let (mut runs, mut sets, mut top, mut total) = (0u64, 0u64, 0u64, 0u64);
    for r in rs {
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
}

/// With several seeds files: SIE's difference rate on each.
fn sie_rate_per_file(out: &mut String, acting: &[&ActingRow]) {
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
                    let rs: Vec<&&ActingRow> = acting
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
}

/// Per AIS system: the share of each antigen's steps each set acted in, and the set that
/// acted first.
fn acting_sets(out: &mut String, ds: &Dataset, e: Experiment, acting: &[&ActingRow]) {
    let _ = writeln!(
        out,
        "\nActing set per antigen, all worlds pooled: the share of the antigen's steps in which \
         each set's antibody acted (β), and the set that acted the first time the antigen was \
         presented (the most common over the runs, with how many runs). The seeded systems on \
         their first seeds file, whose antibody is shown.\n"
    );
    let seeds = ds.seeds_files.get(&seeds_key(e, 0));
    for &(sys, set) in &stl_rows(e) {
        if ais_system(sys).is_none() {
            continue;
        }
        // the seeded systems on the first seeds file (the antibodies are that file's)
        let rs: Vec<&&ActingRow> = acting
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
            antigen_row(out, &rs, a, sets, set, seeds);
        }
        let _ = writeln!(out);
    }
}

/// One antigen's row of an [`acting_sets`] table: the share of its steps each of the `sets`
/// sets acted in, and the set that acted first (with its antibody from `seeds`, for the
/// seeded systems).
fn antigen_row(
    out: &mut String,
    rs: &[&&ActingRow],
    a: usize,
    sets: usize,
    set: SetId,
    seeds: Option<&SeedsFile>,
) {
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
    for r in rs {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::fixture::fixed;

    #[test]
    fn acting_section_measures_lock_in() {
        let mut ds = fixed();
        let acting = |system, trial, a1: Vec<u64>| ActingRow {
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
}
