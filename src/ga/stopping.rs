//! The GA's stopping criteria: Table 3 (World 1, World 2) and the simplified criterion of
//! §6.4 used for STL seeding.
//!
//! Each generation is summarised by the mean `T`, `C` and `f` (eq 2) of the robots assessed
//! for convergence: the five fittest of a single population, or the single fittest of each
//! of the five autonomous populations (§4.2). See [`assess`].

use serde::{Deserialize, Serialize};

/// Which set of stopping criteria applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StoppingRule {
    /// Table 3, left column (World 1).
    World1,
    /// Table 3, right column (World 2): relaxed for the more cluttered world.
    World2,
    /// §6.4: `(g > 0 AND T < 500 AND C < 25) OR g > 30`, used with the reduced STL limits.
    Stl,
}

/// How `|f_g − f_{g−1}| < tol` is read (docs/algorithm.md §5.6, decision 8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Tolerance {
    /// `|f_g − f_{g−1}| / f_{g−1} < tol` (the default: f is in the hundreds).
    #[default]
    Relative,
    /// `|f_g − f_{g−1}| < tol`, the paper literally.
    Absolute,
}

/// Mean task time, collisions and absolute fitness of the robots assessed in one generation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Assessed {
    /// Mean `^L T` (s).
    pub t: f64,
    /// Mean `^L C`.
    pub c: f64,
    /// Mean absolute fitness `^L f` (eq 2 applied to the means).
    pub f: f64,
}

/// Which criterion stopped the GA (numbered as the rows of Table 3; §6.4 has its own two).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Table 3 row 1: `g > 0 AND T < 400 (600) AND C < 60 (90) AND |Δf| < 0.1 (0.2)`.
    Converged,
    /// Table 3 row 2 / §6.4: `g > 30`.
    GenerationLimit,
    /// Table 3 row 3: `T < 225 (400) AND C < 35 (45)`.
    GoodEnough,
    /// Table 3 row 4: `g > 15 AND |Δf| < 0.1 (0.2)`.
    Stalled,
    /// §6.4: `g > 0 AND T < 500 AND C < 25`.
    StlTarget,
}

/// Summarise one generation for the convergence test: the mean `T`, `C` and `f = T + ρC` of
/// the given `(T, C)` pairs (the five fittest, or the fittest of each population).
pub fn assess(robots: &[(f64, f64)], rho: f64) -> Assessed {
    let n = robots.len().max(1) as f64;
    let t = robots.iter().map(|r| r.0).sum::<f64>() / n;
    let c = robots.iter().map(|r| r.1).sum::<f64>() / n;
    Assessed {
        t,
        c,
        f: t + rho * c,
    }
}

fn change_below(now: f64, before: f64, tol: f64, mode: Tolerance) -> bool {
    let d = (now - before).abs();
    match mode {
        Tolerance::Absolute => d < tol,
        Tolerance::Relative => before != 0.0 && d / before.abs() < tol,
    }
}

/// Test the stopping criteria after generation `g = history.len() − 1` has been assessed
/// (generations are numbered from 0). Returns the first criterion met, if any.
pub fn check(rule: StoppingRule, history: &[Assessed], mode: Tolerance) -> Option<StopReason> {
    let now = history.last()?;
    let g = history.len() - 1;
    let prev = g.checked_sub(1).map(|p| history[p]);
    let (t1, c1, tol, t3, c3) = match rule {
        StoppingRule::World1 => (400.0, 60.0, 0.1, 225.0, 35.0),
        StoppingRule::World2 => (600.0, 90.0, 0.2, 400.0, 45.0),
        StoppingRule::Stl => {
            if g > 0 && now.t < 500.0 && now.c < 25.0 {
                return Some(StopReason::StlTarget);
            }
            return (g > 30).then_some(StopReason::GenerationLimit);
        }
    };
    let small_change = prev.is_some_and(|p| change_below(now.f, p.f, tol, mode));
    if g > 0 && now.t < t1 && now.c < c1 && small_change {
        Some(StopReason::Converged)
    } else if g > 30 {
        Some(StopReason::GenerationLimit)
    } else if now.t < t3 && now.c < c3 {
        Some(StopReason::GoodEnough)
    } else if g > 15 && small_change {
        Some(StopReason::Stalled)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn a(t: f64, c: f64) -> Assessed {
        Assessed { t, c, f: t + c }
    }

    /// A history of `n` generations whose fitness keeps jumping by more than 30 % (never
    /// stalling, never good enough).
    fn jumpy(n: usize) -> Vec<Assessed> {
        (0..n)
            .map(|g| a(if g % 2 == 0 { 1500.0 } else { 1000.0 }, 70.0))
            .collect()
    }

    #[test]
    fn assess_means() {
        let s = assess(&[(300.0, 10.0), (500.0, 30.0)], 1.0);
        assert_eq!((s.t, s.c, s.f), (400.0, 20.0, 420.0));
        let s = assess(&[(300.0, 10.0), (500.0, 30.0)], 8.0);
        assert_eq!(s.f, 560.0);
    }

    #[test]
    fn empty_history_never_stops() {
        for r in [
            StoppingRule::World1,
            StoppingRule::World2,
            StoppingRule::Stl,
        ] {
            assert_eq!(check(r, &[], Tolerance::Relative), None);
        }
    }

    #[test]
    fn world1_row1_converged() {
        // g = 1, T < 400, C < 60, f changed by 0.05 (absolute) / 0.01 % (relative).
        let h = [a(390.0, 50.0), a(389.95, 50.0)];
        assert_eq!(
            check(StoppingRule::World1, &h, Tolerance::Absolute),
            Some(StopReason::Converged)
        );
        assert_eq!(
            check(StoppingRule::World1, &h, Tolerance::Relative),
            Some(StopReason::Converged)
        );
        // Δf = 0.1 exactly is not < 0.1 (absolute); relative 0.1/440 is.
        let h = [a(390.0, 50.0), a(389.9, 50.0)];
        assert_eq!(check(StoppingRule::World1, &h, Tolerance::Absolute), None);
        assert_eq!(
            check(StoppingRule::World1, &h, Tolerance::Relative),
            Some(StopReason::Converged)
        );
        // Relative: a 20 % change is too big, 9 % is small enough.
        let h = [a(350.0, 50.0), a(270.0, 50.0)];
        assert_eq!(check(StoppingRule::World1, &h, Tolerance::Relative), None);
        let h = [a(350.0, 50.0), a(314.0, 50.0)];
        assert_eq!(
            check(StoppingRule::World1, &h, Tolerance::Relative),
            Some(StopReason::Converged)
        );
        // g = 0 never converges by row 1; T or C at the bound neither.
        assert_eq!(
            check(StoppingRule::World1, &[a(300.0, 30.0)], Tolerance::Relative),
            None
        );
        let h = [a(400.0, 50.0), a(400.0, 50.0)];
        assert_eq!(check(StoppingRule::World1, &h, Tolerance::Relative), None);
        let h = [a(390.0, 60.0), a(390.0, 60.0)];
        assert_eq!(check(StoppingRule::World1, &h, Tolerance::Relative), None);
    }

    #[test]
    fn row2_generation_limit() {
        for rule in [
            StoppingRule::World1,
            StoppingRule::World2,
            StoppingRule::Stl,
        ] {
            let h = jumpy(31); // g = 30
            assert_eq!(check(rule, &h, Tolerance::Relative), None, "{rule:?}");
            let h = jumpy(32); // g = 31
            assert_eq!(
                check(rule, &h, Tolerance::Relative),
                Some(StopReason::GenerationLimit),
                "{rule:?}"
            );
        }
    }

    #[test]
    fn row3_good_enough_even_at_g0() {
        assert_eq!(
            check(StoppingRule::World1, &[a(224.0, 34.0)], Tolerance::Relative),
            Some(StopReason::GoodEnough)
        );
        assert_eq!(
            check(StoppingRule::World1, &[a(225.0, 34.0)], Tolerance::Relative),
            None
        );
        assert_eq!(
            check(StoppingRule::World1, &[a(224.0, 35.0)], Tolerance::Relative),
            None
        );
        assert_eq!(
            check(StoppingRule::World2, &[a(399.0, 44.0)], Tolerance::Relative),
            Some(StopReason::GoodEnough)
        );
        assert_eq!(
            check(StoppingRule::World2, &[a(401.0, 44.0)], Tolerance::Relative),
            None
        );
    }

    #[test]
    fn row4_stalled_after_15() {
        // T too high for rows 1 and 3; f flat from g = 10 on.
        let mut h: Vec<Assessed> = (0..16).map(|_| a(1500.0, 80.0)).collect();
        assert_eq!(check(StoppingRule::World1, &h, Tolerance::Absolute), None); // g = 15
        h.push(a(1500.05, 80.0)); // g = 16, Δf = 0.05
        assert_eq!(
            check(StoppingRule::World1, &h, Tolerance::Absolute),
            Some(StopReason::Stalled)
        );
        // World 2 tolerates 0.2.
        h.pop();
        h.push(a(1500.15, 80.0));
        assert_eq!(check(StoppingRule::World1, &h, Tolerance::Absolute), None);
        assert_eq!(
            check(StoppingRule::World2, &h, Tolerance::Absolute),
            Some(StopReason::Stalled)
        );
    }

    #[test]
    fn world2_row1() {
        let h = [a(590.0, 80.0), a(590.1, 80.0)];
        assert_eq!(
            check(StoppingRule::World2, &h, Tolerance::Absolute),
            Some(StopReason::Converged)
        );
        assert_eq!(check(StoppingRule::World1, &h, Tolerance::Absolute), None);
    }

    #[test]
    fn stl_criterion() {
        assert_eq!(
            check(StoppingRule::Stl, &[a(100.0, 5.0)], Tolerance::Relative),
            None,
            "g > 0 is required"
        );
        let h = [a(2000.0, 50.0), a(499.0, 24.0)];
        assert_eq!(
            check(StoppingRule::Stl, &h, Tolerance::Relative),
            Some(StopReason::StlTarget)
        );
        let h = [a(2000.0, 50.0), a(500.0, 24.0)];
        assert_eq!(check(StoppingRule::Stl, &h, Tolerance::Relative), None);
        let h = [a(2000.0, 50.0), a(499.0, 25.0)];
        assert_eq!(check(StoppingRule::Stl, &h, Tolerance::Relative), None);
        // Table 3's rows do not apply: a flat history at g = 20 keeps going.
        let h: Vec<Assessed> = (0..21).map(|_| a(1500.0, 80.0)).collect();
        assert_eq!(check(StoppingRule::Stl, &h, Tolerance::Relative), None);
    }
}
