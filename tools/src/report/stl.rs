//! Short-term learning, Tables 8–10 (§6.4, §6.5; with nine antigens §6.6): the means ˢC, ˢT,
//! ˢq per system and world (Table 8), the confidence of the pairwise differences (Table 9) and
//! the failure rates (Table 10), each beside the paper's.

use std::fmt::Write as _;

use crate::paper;
use crate::plan::{Experiment, STL_WORLDS, SetId, SystemId, stl_rows};
use crate::record::dataset::{Dataset, Metric, cell_values};
use crate::record::{Caps, StlRow};
use crate::stats::{TTestKind, mean, std_dev, t_test};

use super::common::{cell_rows, fmt_conf, fmt_num, paper_conf};

/// The Table 9 pairs for an experiment: (A, B, set of the unseeded member or `-`).
pub(super) fn table9_pairs(e: Experiment) -> Vec<(SystemId, SetId, SystemId, SetId)> {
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

/// The set of a Table 9 pair: the unseeded member's, or `-`.
pub(super) fn pair_set(sa: SetId, sb: SetId) -> SetId {
    if sa == SetId::None { sb } else { sa }
}

/// The Tables 8–10 section of experiment `e` (`stl` or `nine`).
pub(super) fn stl_section(out: &mut String, ds: &Dataset, e: Experiment) {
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
    table8(out, ds, e, &rows);
    box_plot_figures(out, e, &rows);
    table9(out, ds, e);
    table10(out, ds, e, &rows);
}

/// Table 8: mean ˢC, ˢT, ˢq per system and world, with sd ˢq, contacts and the difference rate.
fn table8(out: &mut String, ds: &Dataset, e: Experiment, rows: &[(SystemId, SetId)]) {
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
        for &(sys, set) in rows {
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
}

/// The box plots of ˢC, ˢT and ˢq (drawn by [`crate::plots`]) with their captions.
fn box_plot_figures(out: &mut String, e: Experiment, rows: &[(SystemId, SetId)]) {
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
}

/// Table 9: the confidence of each pairwise difference.
fn table9(out: &mut String, ds: &Dataset, e: Experiment) {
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
}

/// Table 10: failure rates by collisions, by time and in total, per world and on average.
fn table10(out: &mut String, ds: &Dataset, e: Experiment, rows: &[(SystemId, SetId)]) {
    let caps = Caps::default();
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
    for &(sys, set) in rows {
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

#[cfg(test)]
mod tests {
    use super::*;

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
