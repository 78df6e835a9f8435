//! Where our results differ from the paper's: each difference the data shows (best system,
//! Table 9 and Table 7 significance calls, Table 10 failure rates, the ˢT scale, the seeds,
//! the idiotypic difference rate, contacts, the HDC), then the likely reasons.

use std::fmt::Write as _;

use crate::paper;
use crate::plan::{Experiment, LTL_WORLDS, STL_WORLDS, Scheme, SetId, SystemId, stl_rows};
use crate::record::Caps;
use crate::record::dataset::{Dataset, Metric, cell_values};
use crate::stats::{SIGNIFICANCE_PCT, TTestKind, mean, t_test};

use super::common::cell_rows;
use super::ltl::{LTL_METRICS, ltl_values};
use super::seeds::SeedNote;
use super::stl::{failure_rates, pair_set, table9_pairs};

/// Where our results differ from the paper's, with the likely reasons.
pub(super) fn differences(out: &mut String, ds: &Dataset) {
    let _ = writeln!(out, "## Where our results differ from the paper's\n");
    let mut items: Vec<String> = Vec::new();
    let e = Experiment::Stl;
    best_system(ds, e, &mut items);
    tracking_hdc(ds, e, &mut items);
    let flips = table9_calls(ds, e, &mut items);
    student_vs_welch(ds, e, &mut items);
    failure_rates_apart(ds, e, &mut items);
    task_time_scale(ds, e, &mut items);
    seeds_off_target(ds, &mut items);
    table7_calls(ds, &mut items);
    difference_rate(ds, e, &mut items);
    contacts(ds, e, &mut items);
    fast_hdc(ds, e, &mut items);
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
    likely_reasons(out, ds);
}

/// The best system per world and metric, where it is not the paper's best (among the paper's
/// systems).
fn best_system(ds: &Dataset, e: Experiment, items: &mut Vec<String>) {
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
}

/// Worlds where the tracking HDC (our extra row) is faster than SIE.
fn tracking_hdc(ds: &Dataset, e: Experiment, items: &mut Vec<String>) {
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
}

/// Table 9 significance calls that differ from the paper's (or are significant the other way);
/// returns the rows of the table that lists them.
fn table9_calls(ds: &Dataset, e: Experiment, items: &mut Vec<String>) -> Vec<String> {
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
    flips
}

/// How many Table 9 calls would change with Welch's test.
fn student_vs_welch(ds: &Dataset, e: Experiment, items: &mut Vec<String>) {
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
}

/// Table 10 totals more than 15 points from the paper's.
fn failure_rates_apart(ds: &Dataset, e: Experiment, items: &mut Vec<String>) {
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
}

/// Our ˢT against the paper's on average, when outside a factor 1.5.
fn task_time_scale(ds: &Dataset, e: Experiment, items: &mut Vec<String>) {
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
}

/// Seeds files whose GA stopped at the cap without meeting the §6.4 target.
fn seeds_off_target(ds: &Dataset, items: &mut Vec<String>) {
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
}

/// Table 7 significance calls that differ from the paper's.
fn table7_calls(ds: &Dataset, items: &mut Vec<String>) {
    let mut ltl_flips = Vec::new();
    for (wi, world) in LTL_WORLDS.iter().enumerate() {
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
}

/// The difference rates (%) of every trial of `sys` in experiment `e`.
fn difference_rates(ds: &Dataset, e: Experiment, sys: SystemId) -> Vec<f64> {
    ds.stl
        .iter()
        .filter(|r| r.experiment == e && r.system == sys)
        .map(|r| 100.0 * r.difference_rate)
        .collect()
}

/// The idiotypic difference rate, when far from the paper's ≈ 20 %.
fn difference_rate(ds: &Dataset, e: Experiment, items: &mut Vec<String>) {
    let sie = difference_rates(ds, e, SystemId::Sie);
    let uie = difference_rates(ds, e, SystemId::Uie);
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
}

/// Cells whose physical contacts far outnumber the IR collisions.
fn contacts(ds: &Dataset, e: Experiment, items: &mut Vec<String>) {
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
}

/// Worlds where our HDC is much faster than the paper's.
fn fast_hdc(ds: &Dataset, e: Experiment, items: &mut Vec<String>) {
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
}

/// The likely reasons for the differences, in order of weight.
fn likely_reasons(out: &mut String, ds: &Dataset) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::fixture::fixed;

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
}
