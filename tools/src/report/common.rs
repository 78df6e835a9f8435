//! Helpers every section of the report (and the physics cross-check) shares: the trials of
//! one Table 8 cell and the number formats of the tables (means, our confidence levels, the
//! paper's).

use crate::plan::{Experiment, SetId, SystemId};
use crate::record::StlRow;
use crate::stats::{SIGNIFICANCE_PCT, TTest};

/// The trials of one (experiment, system, set, world) cell.
pub(super) fn cell_rows<'a>(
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

/// A mean for a table: no decimals from 100 up, `decimals` below, `–` for no data (NaN).
pub fn fmt_mean(x: f64, decimals: usize) -> String {
    if x.is_nan() {
        "–".into()
    } else if x.abs() >= 100.0 {
        format!("{x:.0}")
    } else {
        format!("{x:.decimals$}")
    }
}

/// A mean for the report's tables: [`fmt_mean`] with one decimal.
pub(super) fn fmt_num(x: f64) -> String {
    fmt_mean(x, 1)
}

/// Our confidence (1 − p)·100 of a t-test, bold when significant at 99 %.
pub(super) fn fmt_conf(t: Option<TTest>) -> String {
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

/// The paper's confidence level as printed, bold when at least 99 %.
pub(super) fn paper_conf(c: Option<f64>) -> String {
    match c {
        None => "–".into(),
        Some(c) if c >= SIGNIFICANCE_PCT => format!("**{c}**"),
        Some(c) => format!("{c}"),
    }
}
