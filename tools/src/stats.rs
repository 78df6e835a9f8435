//! Descriptive statistics and the two-tailed two-sample t-tests of paper §6.1 and §6.4.
//!
//! The paper applies "two-tailed standard *t*-tests" and accepts differences "as significant
//! at the 99 % level only"; its Tables 7 and 9 print the *confidence* of a difference, which we
//! read as `(1 − p)·100` with `p` the two-tailed p-value. "Standard" is read as Student's
//! test with pooled variance (equal variances assumed, `df = n₁ + n₂ − 2`); Welch's test
//! (Welch–Satterthwaite `df`) is computed beside it. With the paper's equal group sizes
//! (10 vs 10, 30 vs 30) both give the same `t`; only `df`, hence `p`, differs slightly.

use statrs::distribution::{ContinuousCDF, StudentsT};

/// The paper's significance level, in percent confidence (§6.1, §6.4: 99 %).
pub const SIGNIFICANCE_PCT: f64 = 99.0;

/// Which two-sample t-test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TTestKind {
    /// Student's test, pooled variance, `df = n₁ + n₂ − 2` (the paper's "standard" test).
    Student,
    /// Welch's unequal-variance test, Welch–Satterthwaite degrees of freedom.
    Welch,
}

/// Result of a two-tailed two-sample t-test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TTest {
    /// The t statistic, `(mean(a) − mean(b)) / se`.
    pub t: f64,
    /// Degrees of freedom.
    pub df: f64,
    /// Two-tailed p-value.
    pub p: f64,
}

impl TTest {
    /// Confidence of a difference in percent, `(1 − p)·100`, as in Tables 7 and 9.
    pub fn confidence_pct(&self) -> f64 {
        (1.0 - self.p) * 100.0
    }

    /// Significant at `level_pct` percent confidence (the paper uses 99).
    pub fn significant_at(&self, level_pct: f64) -> bool {
        self.confidence_pct() >= level_pct
    }
}

/// Sample mean; `NaN` for an empty slice.
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

/// Unbiased sample variance (divisor `n − 1`); `NaN` for fewer than two values.
pub fn variance(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return f64::NAN;
    }
    let m = mean(x);
    x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (x.len() - 1) as f64
}

/// Sample standard deviation (divisor `n − 1`).
pub fn std_dev(x: &[f64]) -> f64 {
    variance(x).sqrt()
}

/// Two-tailed two-sample t-test of `a` against `b`; `None` when either sample has fewer than
/// two values.
///
/// Degenerate case: when both samples have zero variance the statistic is undefined; we
/// return `p = 1` (t = 0) for equal means and `p = 0` (t = ±∞) for different means, which is
/// what the limit of any vanishing common variance gives.
pub fn t_test(a: &[f64], b: &[f64], kind: TTestKind) -> Option<TTest> {
    let (na, nb) = (a.len() as f64, b.len() as f64);
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    let (ma, mb) = (mean(a), mean(b));
    let (va, vb) = (variance(a), variance(b));
    let (se, df) = match kind {
        TTestKind::Student => {
            let df = na + nb - 2.0;
            let pooled = ((na - 1.0) * va + (nb - 1.0) * vb) / df;
            ((pooled * (1.0 / na + 1.0 / nb)).sqrt(), df)
        }
        TTestKind::Welch => {
            let (sa, sb) = (va / na, vb / nb);
            let s = sa + sb;
            let denom = sa * sa / (na - 1.0) + sb * sb / (nb - 1.0);
            let df = if denom > 0.0 {
                s * s / denom
            } else {
                na + nb - 2.0
            };
            (s.sqrt(), df)
        }
    };
    let diff = ma - mb;
    if se == 0.0 || !se.is_finite() {
        let (t, p) = if diff == 0.0 {
            (0.0, 1.0)
        } else {
            (diff.signum() * f64::INFINITY, 0.0)
        };
        return Some(TTest { t, df, p });
    }
    let t = diff / se;
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    let p = (2.0 * dist.sf(t.abs())).clamp(0.0, 1.0);
    Some(TTest { t, df, p })
}

/// Five-number summary for box plots (Tukey hinges by linear interpolation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FiveNumber {
    /// Minimum.
    pub min: f64,
    /// First quartile.
    pub q1: f64,
    /// Median.
    pub median: f64,
    /// Third quartile.
    pub q3: f64,
    /// Maximum.
    pub max: f64,
}

/// Quantile `p ∈ [0, 1]` of sorted data by linear interpolation (type 7).
fn quantile_sorted(s: &[f64], p: f64) -> f64 {
    let h = (s.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    s[lo] + (h - lo as f64) * (s[hi] - s[lo])
}

/// Five-number summary of `x`; `None` when empty or when a value is not finite.
pub fn five_number(x: &[f64]) -> Option<FiveNumber> {
    if x.is_empty() || x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    Some(FiveNumber {
        min: s[0],
        q1: quantile_sorted(&s, 0.25),
        median: quantile_sorted(&s, 0.5),
        q3: quantile_sorted(&s, 0.75),
        max: s[s.len() - 1],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Student's sleep data (Cushny & Peebles 1905), the textbook example of R's `t.test`:
    /// Welch t = −1.8608, df = 17.776, p = 0.07939; Student (var.equal) t = −1.8608, df = 18,
    /// p = 0.07919.
    const SLEEP_1: [f64; 10] = [0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0];
    const SLEEP_2: [f64; 10] = [1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4];

    #[test]
    fn sleep_data_welch() {
        let r = t_test(&SLEEP_1, &SLEEP_2, TTestKind::Welch).unwrap();
        assert!((r.t - -1.8608).abs() < 5e-5, "{r:?}");
        assert!((r.df - 17.776).abs() < 5e-4, "{r:?}");
        assert!((r.p - 0.07939).abs() < 5e-6, "{r:?}");
    }

    #[test]
    fn sleep_data_student() {
        let r = t_test(&SLEEP_1, &SLEEP_2, TTestKind::Student).unwrap();
        assert!((r.t - -1.8608).abs() < 5e-5, "{r:?}");
        assert_eq!(r.df, 18.0);
        assert!((r.p - 0.07919).abs() < 5e-6, "{r:?}");
        assert!((r.confidence_pct() - 92.081).abs() < 1e-3);
        assert!(!r.significant_at(SIGNIFICANCE_PCT));
    }

    #[test]
    fn hand_computed_student() {
        // means 3 and 5, variances 2.5 and 2.5: pooled 2.5, se = sqrt(2.5·0.4) = 1, t = −2,
        // df = 8; the two-tailed p of |t| = 2 at 8 df is 0.08052.
        let r = t_test(
            &[1.0, 2.0, 3.0, 4.0, 5.0],
            &[3.0, 4.0, 5.0, 6.0, 7.0],
            TTestKind::Student,
        )
        .unwrap();
        assert!((r.t + 2.0).abs() < 1e-12);
        assert_eq!(r.df, 8.0);
        assert!((r.p - 0.08052).abs() < 5e-5, "{r:?}");
    }

    /// Textbook critical values of the t distribution (two-tailed): t = 2.228 at 10 df is
    /// the 5 % point, 2.845 at 20 df and 2.663 at 58 df (the paper's 30 vs 30) the 1 % points.
    #[test]
    fn critical_values() {
        for (t, df, p) in [
            (2.228, 10.0, 0.05),
            (2.845, 20.0, 0.01),
            (2.663, 58.0, 0.01),
        ] {
            let dist = StudentsT::new(0.0, 1.0, df).unwrap();
            let got = 2.0 * dist.sf(t);
            assert!((got - p).abs() < 2e-4, "t={t} df={df}: p={got}");
        }
    }

    #[test]
    fn degenerate_samples() {
        assert!(t_test(&[1.0], &[1.0, 2.0], TTestKind::Student).is_none());
        let same = t_test(&[0.0, 0.0, 0.0], &[0.0, 0.0], TTestKind::Student).unwrap();
        assert_eq!(same.p, 1.0);
        let diff = t_test(&[0.0, 0.0], &[1.0, 1.0], TTestKind::Welch).unwrap();
        assert_eq!(diff.p, 0.0);
        assert_eq!(diff.confidence_pct(), 100.0);
        assert!(diff.t.is_infinite() && diff.t < 0.0);
    }

    #[test]
    fn five_number_summary() {
        let f = five_number(&[5.0, 1.0, 3.0, 2.0, 4.0]).unwrap();
        assert_eq!(
            (f.min, f.q1, f.median, f.q3, f.max),
            (1.0, 2.0, 3.0, 4.0, 5.0)
        );
        let g = five_number(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!((g.q1, g.median, g.q3), (1.75, 2.5, 3.25));
        assert!(five_number(&[]).is_none());
        assert!((std_dev(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]) - 2.13809).abs() < 1e-5);
    }
}
