//! Eight against nine antigens (§6.6; the paper gives no table, only findings): the means
//! 8 → 9 with the confidence of each difference, and each of the paper's findings beside what
//! our data says.

use std::fmt::Write as _;

use crate::paper;
use crate::plan::{Experiment, STL_WORLDS, SetId, SystemId, stl_rows};
use crate::record::dataset::{Dataset, Metric, cell_values};
use crate::stats::{TTestKind, mean, t_test};

use super::common::{fmt_conf, fmt_num};
use super::verdicts::{Comparison, Tally, compare};

/// The eight-vs-nine section.
pub(super) fn nine_vs_eight(out: &mut String, ds: &Dataset) {
    means_table(out, ds);
    findings(out, ds);
}

/// The means 8 → 9 of every system, set, world and metric, with the confidence of the
/// difference.
fn means_table(out: &mut String, ds: &Dataset) {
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
}

/// The comparisons of cell `a` against cell `b` (experiment, system, set) in every one of
/// `worlds` and `metrics`, world by world.
fn comparisons(
    ds: &Dataset,
    (ea, sys_a, set_a): (Experiment, SystemId, SetId),
    (eb, sys_b, set_b): (Experiment, SystemId, SetId),
    worlds: &[&str],
    metrics: &[Metric],
) -> Vec<Comparison> {
    let mut v = Vec::new();
    for w in worlds {
        for m in metrics {
            let a = cell_values(&ds.stl, ea, sys_a, set_a, w, *m);
            let b = cell_values(&ds.stl, eb, sys_b, set_b, w, *m);
            if let Some(c) = compare(String::new(), &a, &b) {
                v.push(c);
            }
        }
    }
    v
}

/// The paper's qualitative findings for nine antigens, each with what our data says.
fn findings(out: &mut String, ds: &Dataset) {
    let _ = writeln!(
        out,
        "\nThe paper's qualitative findings for nine antigens (it gives no table), each with \
         what our data says (comparisons significant at 99 %):\n"
    );
    let ours = [eight_vs_nine_findings(ds), nine_pair_findings(ds)].concat();
    for (f, o) in paper::NINE_ANTIGEN_FINDINGS.iter().zip(ours.iter()) {
        let _ = writeln!(out, "* Paper: {f} — Ours: {o}");
    }
    let _ = writeln!(out);
}

/// How many of `cs` are significant in favour and against.
fn sig(cs: &[Comparison]) -> String {
    let t = Tally::of(cs);
    format!(
        "{} of {} significant in favour, {} against",
        t.sig_for, t.n, t.sig_against
    )
}

/// Nine against eight antigens for one system and set.
fn eight_nine(
    ds: &Dataset,
    sys: SystemId,
    set: SetId,
    worlds: &[&str],
    metrics: &[Metric],
) -> Vec<Comparison> {
    let nine = Experiment::Nine;
    comparisons(
        ds,
        (nine, sys, set),
        (Experiment::Stl, sys, set),
        worlds,
        metrics,
    )
}

/// One system against another, both with nine antigens.
fn nine_pair(
    ds: &Dataset,
    a: SystemId,
    sa: SetId,
    b: SystemId,
    sb: SetId,
    worlds: &[&str],
    metrics: &[Metric],
) -> Vec<Comparison> {
    let nine = Experiment::Nine;
    comparisons(ds, (nine, a, sa), (nine, b, sb), worlds, metrics)
}

/// Our side of the paper's first three findings: systems with nine antigens against eight.
fn eight_vs_nine_findings(ds: &Dataset) -> Vec<String> {
    let all = Metric::ALL;
    let tq = [Metric::T, Metric::Q];
    let (n, r1) = (SetId::None, SetId::R1);
    vec![
        format!(
            "SIE nine vs eight: {}; UIE R1 nine vs eight: {}.",
            sig(&eight_nine(ds, SystemId::Sie, n, &STL_WORLDS, &all)),
            sig(&eight_nine(ds, SystemId::Uie, r1, &STL_WORLDS, &all))
        ),
        format!(
            "SRL nine vs eight in world3: {}.",
            sig(&eight_nine(ds, SystemId::Srl, n, &["world3"], &all))
        ),
        format!(
            "URL nine vs eight, world3 ˢC: {}; pen ˢT and ˢq: {}.",
            sig(&eight_nine(
                ds,
                SystemId::Url,
                r1,
                &["world3"],
                &[Metric::C]
            )),
            sig(&eight_nine(ds, SystemId::Url, r1, &["pen"], &tq))
        ),
    ]
}

/// Our side of the paper's last three findings: the systems against each other with nine
/// antigens.
fn nine_pair_findings(ds: &Dataset) -> Vec<String> {
    let all = Metric::ALL;
    let tq = [Metric::T, Metric::Q];
    let (n, r1) = (SetId::None, SetId::R1);
    vec![
        format!(
            "SIE vs UIE R1 and URL R1 (nine), ˢT and ˢq: {}; ˢC in world3 and world4: {}.",
            sig(&[
                nine_pair(ds, SystemId::Sie, n, SystemId::Uie, r1, &STL_WORLDS, &tq),
                nine_pair(ds, SystemId::Sie, n, SystemId::Url, r1, &STL_WORLDS, &tq)
            ]
            .concat()),
            sig(&[
                nine_pair(
                    ds,
                    SystemId::Sie,
                    n,
                    SystemId::Uie,
                    r1,
                    &["world3", "world4"],
                    &[Metric::C]
                ),
                nine_pair(
                    ds,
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
            sig(&nine_pair(
                ds,
                SystemId::Sie,
                n,
                SystemId::Srl,
                n,
                &["world4"],
                &tq
            )),
            sig(&nine_pair(
                ds,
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
            sig(&nine_pair(
                ds,
                SystemId::Uie,
                r1,
                SystemId::Url,
                r1,
                &STL_WORLDS,
                &all
            ))
        ),
    ]
}
