//! Long-term learning, Tables 6 and 7 (§6.1–6.3): the GA's means per population scheme and
//! world beside the paper's, the confidence of single against five populations, and why the
//! tables come out as they do (stop reasons, ᴸq of the chosen robots on fresh runs).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::paper;
use crate::plan::{LTL_WORLDS, Scheme};
use crate::record::dataset::Dataset;
use crate::record::{LtlRow, RERUNS};
use crate::stats::{TTestKind, mean, t_test};

use super::common::{fmt_conf, fmt_num, paper_conf};

/// One LTL quantity of every run of `scheme` in `world`.
pub(super) fn ltl_values(
    ds: &Dataset,
    world: &str,
    scheme: Scheme,
    f: fn(&LtlRow) -> f64,
) -> Vec<f64> {
    ds.ltl
        .iter()
        .filter(|r| r.world == world && r.scheme == scheme)
        .map(f)
        .collect()
}

/// A Table 7 column: its name, our value of a run, the paper's Table 6 mean.
pub(super) type LtlMetric = (
    &'static str,
    fn(&LtlRow) -> f64,
    fn(&paper::LtlMeans) -> f64,
);

/// The Table 7 columns (τ, ᴸq, Z_U, Z_S).
pub(super) const LTL_METRICS: [LtlMetric; 4] = [
    ("τ (sim s)", |r| r.tau_sim_s, |p| p.tau_s),
    ("ᴸq", |r| r.lq, |p| p.lq),
    ("Z_U (%)", |r| 100.0 * r.z_u, |p| p.z_u_pct),
    ("Z_S (%)", |r| 100.0 * r.z_s, |p| p.z_s_pct),
];

/// The Tables 6 and 7 section.
pub(super) fn ltl_section(out: &mut String, ds: &Dataset) {
    let _ = writeln!(out, "## Long-term learning (Tables 6 and 7)\n");
    let _ = writeln!(
        out,
        "τ is the GA's convergence time. Ours is given as simulated time (the sum of all \
         evaluation runs, as Webots ran them one after another) and as our wall time; the \
         paper's τ is Webots wall time at about 200× (World 1) and 100× (World 2) real time, so \
         paper τ × 200 (× 100) is its simulated time. ᴸq = half of eq 2 with ρ = 8 (lower is \
         better); Z_U, Z_S = eq 13 diversity (100 % = random).\n"
    );
    for (wi, world) in LTL_WORLDS.iter().enumerate() {
        table6(out, ds, wi, world);
        table7(out, ds, wi, world);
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

/// Table 6 in `world` (index `wi` of [`LTL_WORLDS`]): our means per scheme beside the
/// paper's.
fn table6(out: &mut String, ds: &Dataset, wi: usize, world: &str) {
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
}

/// Table 7 in `world` (index `wi` of [`LTL_WORLDS`]): the confidence of single against five
/// populations, ours and the paper's.
fn table7(out: &mut String, ds: &Dataset, wi: usize, world: &str) {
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
}

/// (ᴸq assessed, ᴸq re-run, generations) of every run of a group of schemes.
type Columns = (Vec<f64>, Vec<f64>, Vec<f64>);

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
        RERUNS
    );
    // single population? → (ᴸq assessed, ᴸq re-run, generations) of every run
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
    why_paragraphs(out, &rows, world, single, five);
}

/// The paragraphs under the "Why" table: generations, ᴸq and τ of single against five
/// populations, from the (ᴸq assessed, ᴸq re-run, generations) columns of each.
fn why_paragraphs(
    out: &mut String,
    rows: &[&LtlRow],
    world: &str,
    single: &Columns,
    five: &Columns,
) {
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
        reason_counts(rows, true),
        mean(&five.2),
        reason_counts(rows, false)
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
