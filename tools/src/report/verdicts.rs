//! The verdicts on the paper's hypotheses H1–H4 (§6.5, §6.6) and the rule that reaches them:
//! comparisons "A is better than B" ([`Comparison`]), their counts ([`Tally`]) and the verdict
//! ([`Verdict`]).

use crate::plan::{Experiment, STL_WORLDS, SetId, SystemId, stl_rows};
use crate::record::Caps;
use crate::record::dataset::{Dataset, Metric, cell_values};
use crate::stats::{SIGNIFICANCE_PCT, TTest, TTestKind, mean, t_test};

use super::common::{cell_rows, fmt_conf, fmt_num};
use super::stl::failure_rates;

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

    /// The counts in words.
    pub(super) fn describe(&self) -> String {
        format!(
            "{} comparisons: mean better in {}, significantly better (99 %) in {}, significantly worse in {}",
            self.n, self.favour, self.sig_for, self.sig_against
        )
    }
}

/// The comparison of two samples' means with Student's t-test; `None` when one is empty.
pub(super) fn compare(what: String, a: &[f64], b: &[f64]) -> Option<Comparison> {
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

/// The verdicts on H1–H4: (hypothesis, its statement, verdict, the numbers that decide it).
pub(super) fn verdicts(ds: &Dataset) -> Vec<Line> {
    let e = Experiment::Stl;
    vec![h1(ds, e), h2(ds, e), h3(ds, e), h4(ds)]
}

/// One verdict: (hypothesis, its statement, verdict, the numbers that decide it).
pub(super) type Line = (&'static str, &'static str, Verdict, String);

/// H1: the seeded systems against the unseeded ones.
fn h1(ds: &Dataset, e: Experiment) -> Line {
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
    (
        "H1",
        "seeded STL systems outperform unseeded ones",
        t1.verdict(),
        format!(
            "SIE and SRL vs UIE and URL (R1, R2), ˢC/ˢT/ˢq in each world: {}. SIE alone: {}.",
            t1.describe(),
            ts.describe()
        ),
    )
}

/// H2: SIE against SRL.
fn h2(ds: &Dataset, e: Experiment) -> Line {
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
    (
        "H2",
        "seeded systems with idiotypic effects outperform seeded RL-only systems",
        t2.verdict(),
        format!("SIE vs SRL: {}. {}.", t2.describe(), detail2.join("; ")),
    )
}

/// H3: SIE, which never replaces an antibody, fails no run.
fn h3(ds: &Dataset, e: Experiment) -> Line {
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
    (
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
    )
}

/// H4: nine antigens against eight.
fn h4(ds: &Dataset) -> Line {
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
    (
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
    )
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
