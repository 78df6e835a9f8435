//! Reinforcement-learning scores for a change of antigen (paper §4.4 Table 4, §5.3, §6.6
//! Table 12), in the LTL (GA) and STL (AIS) scales.
//!
//! The fixed rows of Table 4 are knobs in [`TransitionScores`] (one table per phase). The
//! rules the paper leaves open are defaults chosen in docs/algorithm.md:
//!
//! * **1 → 1** (target kept, §2.3): [`TargetKeptRule::ZoneTrend`] gives 5 when the blob is in
//!   the centre zone, 0 when it drifted out of the centre, 3 when it moves towards the centre,
//!   1 when its distance from the centre is unchanged and 0 when it moves away (points; × 1 in
//!   the LTL, × 0.01 in the STL). [`TargetKeptRule::Position`] is `round(5 (1 − d/7))`.
//! * **obstacle → obstacle** (§2.4), in STL units: orientation `0.06 · ΔO` with sensor classes
//!   front {0,7} = 0, front-diagonal {1,6} = 1, side {2,5} = 2, rear {3,4} = 3; Vmax change
//!   ±0.10 beyond a 5 % tolerance; distance type collision → near +0.20, near → collision
//!   −0.20, collision → collision −0.05, near → near 0; tallies −0.02 · max(0, n_near − 10)
//!   and −0.05 · max(0, n_col − 2); the sum clamped to [−0.40, +0.50].
//! * **Nine antigens** (Table 12): previous antigen 5 (near left and right) and any obstacle
//!   now → `3 · |0.06 · ΔO|` (0 … 0.54), Vmax, distances and tallies ignored.
//! * **LTL scale of obstacle → obstacle** (§2.2): the STL-unit result is multiplied by
//!   `ltl_obstacle_scale` = 100 (reading A: the LTL range is −40 … +50) or 10 (reading B:
//!   −4 … +5, the literal Table 4).
//!
//! Tallies: `n_near` and `n_col` count the near and collision readings of the current
//! obstacle episode (consecutive obstacle antigens, the current reading included); both reset
//! when the antigen leaves the obstacle family.

use serde::{Deserialize, Serialize};

use crate::antigen::{AntigenKind, Percept, Zone};

/// Which timescale the score is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// Long-term learning (GA), Table 4 column 3.
    Ltl,
    /// Short-term learning (AIS), Table 4 column 4 / Table 12.
    Stl,
}

/// The fixed rows of Table 4 for one phase.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransitionScores {
    /// 0 → 0 (LTL 0, STL +0.05).
    pub unseen_to_unseen: f64,
    /// 1 → 0, lost sight of the target (LTL −10, STL −0.10).
    pub seen_to_unseen: f64,
    /// obstacle → 0, avoided the obstacle (LTL +10, STL +0.10).
    pub obstacle_to_unseen: f64,
    /// 0 → 1, found the target (LTL +10, STL +0.10).
    pub unseen_to_seen: f64,
    /// obstacle → 1 (LTL +20, STL +0.20).
    pub obstacle_to_seen: f64,
    /// 0 → obstacle (LTL 0, STL −0.05).
    pub unseen_to_obstacle: f64,
    /// 1 → obstacle (LTL 0, STL −0.05).
    pub seen_to_obstacle: f64,
    /// Multiplier of the 1 → 1 points (0 … 5): LTL 1, STL 0.01.
    pub target_kept_scale: f64,
    /// Multiplier of the obstacle → obstacle rule (which is in STL units): LTL 100 (reading
    /// A, docs/algorithm.md §2.2) or 10 (reading B); STL 1.
    pub obstacle_scale: f64,
}

/// A `[rl.ltl]` / `[rl.stl]` table as written: every key optional, laid over its column.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialTransitionScores {
    unseen_to_unseen: Option<f64>,
    seen_to_unseen: Option<f64>,
    obstacle_to_unseen: Option<f64>,
    unseen_to_seen: Option<f64>,
    obstacle_to_seen: Option<f64>,
    unseen_to_obstacle: Option<f64>,
    seen_to_obstacle: Option<f64>,
    target_kept_scale: Option<f64>,
    obstacle_scale: Option<f64>,
}

impl PartialTransitionScores {
    fn over(self, base: TransitionScores) -> TransitionScores {
        TransitionScores {
            unseen_to_unseen: self.unseen_to_unseen.unwrap_or(base.unseen_to_unseen),
            seen_to_unseen: self.seen_to_unseen.unwrap_or(base.seen_to_unseen),
            obstacle_to_unseen: self.obstacle_to_unseen.unwrap_or(base.obstacle_to_unseen),
            unseen_to_seen: self.unseen_to_seen.unwrap_or(base.unseen_to_seen),
            obstacle_to_seen: self.obstacle_to_seen.unwrap_or(base.obstacle_to_seen),
            unseen_to_obstacle: self.unseen_to_obstacle.unwrap_or(base.unseen_to_obstacle),
            seen_to_obstacle: self.seen_to_obstacle.unwrap_or(base.seen_to_obstacle),
            target_kept_scale: self.target_kept_scale.unwrap_or(base.target_kept_scale),
            obstacle_scale: self.obstacle_scale.unwrap_or(base.obstacle_scale),
        }
    }
}

impl TransitionScores {
    fn deserialize_over_ltl<'de, D: serde::Deserializer<'de>>(
        d: D,
    ) -> Result<TransitionScores, D::Error> {
        Ok(PartialTransitionScores::deserialize(d)?.over(TransitionScores::ltl()))
    }

    fn deserialize_over_stl<'de, D: serde::Deserializer<'de>>(
        d: D,
    ) -> Result<TransitionScores, D::Error> {
        Ok(PartialTransitionScores::deserialize(d)?.over(TransitionScores::stl()))
    }

    /// Table 4, LTL column (obstacle scale: reading A).
    pub fn ltl() -> TransitionScores {
        TransitionScores {
            unseen_to_unseen: 0.0,
            seen_to_unseen: -10.0,
            obstacle_to_unseen: 10.0,
            unseen_to_seen: 10.0,
            obstacle_to_seen: 20.0,
            unseen_to_obstacle: 0.0,
            seen_to_obstacle: 0.0,
            target_kept_scale: 1.0,
            obstacle_scale: 100.0,
        }
    }

    /// Table 4, STL column (= Table 12).
    pub fn stl() -> TransitionScores {
        TransitionScores {
            unseen_to_unseen: 0.05,
            seen_to_unseen: -0.10,
            obstacle_to_unseen: 0.10,
            unseen_to_seen: 0.10,
            obstacle_to_seen: 0.20,
            unseen_to_obstacle: -0.05,
            seen_to_obstacle: -0.05,
            target_kept_scale: 0.01,
            obstacle_scale: 1.0,
        }
    }
}

/// The 1 → 1 rule (docs/algorithm.md §2.3, §10 #2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetKeptRule {
    /// Zone + trend (default).
    #[default]
    ZoneTrend,
    /// Position only: `round(5 (1 − d/half_width))`.
    Position,
}

/// Points of the zone + trend 1 → 1 rule (docs/algorithm.md §2.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetKeptPoints {
    /// Blob in the centre zone now (5).
    pub centre: f64,
    /// Was in the centre, drifted out (0).
    pub left_centre: f64,
    /// Moving towards the centre (3).
    pub towards: f64,
    /// Distance from the centre unchanged (1).
    pub steady: f64,
    /// Moving away from the centre (0).
    pub away: f64,
    /// Top of the position-only rule (5).
    pub position_max: f64,
}

impl Default for TargetKeptPoints {
    fn default() -> Self {
        TargetKeptPoints {
            centre: 5.0,
            left_centre: 0.0,
            towards: 3.0,
            steady: 1.0,
            away: 0.0,
            position_max: 5.0,
        }
    }
}

/// The obstacle → obstacle rule (docs/algorithm.md §2.4), in STL units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObstacleRule {
    /// Score per class of ΔO (0.06).
    pub orientation_step: f64,
    /// Vmax fell / rose beyond the tolerance: ± this (0.10).
    pub vmax_step: f64,
    /// Vmax tolerance as a fraction of the previous Vmax (0.05).
    pub vmax_tolerance: f64,
    /// Collision → near (+0.20).
    pub collision_to_near: f64,
    /// Near → collision (−0.20).
    pub near_to_collision: f64,
    /// Collision → collision (−0.05).
    pub collision_to_collision: f64,
    /// Near → near (0).
    pub near_to_near: f64,
    /// Near tally free allowance (10).
    pub near_tally_free: u32,
    /// Score per near reading beyond the allowance (−0.02).
    pub near_tally_step: f64,
    /// Collision tally free allowance (2).
    pub collision_tally_free: u32,
    /// Score per collision reading beyond the allowance (−0.05).
    pub collision_tally_step: f64,
    /// Lower clamp of the sum (−0.40, Table 4).
    pub min: f64,
    /// Upper clamp of the sum (+0.50, Table 4).
    pub max: f64,
    /// Nine antigens: multiplier of `|orientation_step · ΔO|` after antigen 5 (3, Table 12).
    pub near_left_right_factor: f64,
}

impl Default for ObstacleRule {
    fn default() -> Self {
        ObstacleRule {
            orientation_step: 0.06,
            vmax_step: 0.10,
            vmax_tolerance: 0.05,
            collision_to_near: 0.20,
            near_to_collision: -0.20,
            collision_to_collision: -0.05,
            near_to_near: 0.0,
            near_tally_free: 10,
            near_tally_step: -0.02,
            collision_tally_free: 2,
            collision_tally_step: -0.05,
            min: -0.40,
            max: 0.50,
            near_left_right_factor: 3.0,
        }
    }
}

/// `[rl]` configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RlConfig {
    /// Table 4 LTL column (a key left out keeps the column's value).
    #[serde(deserialize_with = "TransitionScores::deserialize_over_ltl")]
    pub ltl: TransitionScores,
    /// Table 4 STL column (a key left out keeps the column's value).
    #[serde(deserialize_with = "TransitionScores::deserialize_over_stl")]
    pub stl: TransitionScores,
    /// 1 → 1 rule.
    pub target_kept: TargetKeptRule,
    /// Points of the 1 → 1 rules.
    pub target_kept_points: TargetKeptPoints,
    /// obstacle → obstacle rule.
    pub obstacle: ObstacleRule,
}

impl Default for RlConfig {
    fn default() -> Self {
        RlConfig {
            ltl: TransitionScores::ltl(),
            stl: TransitionScores::stl(),
            target_kept: TargetKeptRule::ZoneTrend,
            target_kept_points: TargetKeptPoints::default(),
            obstacle: ObstacleRule::default(),
        }
    }
}

impl RlConfig {
    /// Check values; the error names the key as `rl.table.key = value` and, for the ranged
    /// ones, the allowed interval. Every score, step and point must be finite (their signs are
    /// free: they are the experiment); the multipliers `target_kept_scale`, `obstacle_scale`
    /// and `near_left_right_factor` and the fraction `vmax_tolerance` must be ≥ 0 (a negative
    /// one would turn the rule's direction around), and `obstacle.min ≤ obstacle.max`.
    pub fn validate(&self) -> Result<(), String> {
        use crate::validate::{finite, interval};
        let inf = f64::INFINITY;
        for (name, t) in [("ltl", &self.ltl), ("stl", &self.stl)] {
            for (k, v) in [
                ("unseen_to_unseen", t.unseen_to_unseen),
                ("seen_to_unseen", t.seen_to_unseen),
                ("obstacle_to_unseen", t.obstacle_to_unseen),
                ("unseen_to_seen", t.unseen_to_seen),
                ("obstacle_to_seen", t.obstacle_to_seen),
                ("unseen_to_obstacle", t.unseen_to_obstacle),
                ("seen_to_obstacle", t.seen_to_obstacle),
            ] {
                finite(&format!("rl.{name}.{k}"), v)?;
            }
            for (k, v) in [
                ("target_kept_scale", t.target_kept_scale),
                ("obstacle_scale", t.obstacle_scale),
            ] {
                interval(&format!("rl.{name}.{k}"), v, 0.0, inf, true)?;
            }
        }
        let p = &self.target_kept_points;
        for (k, v) in [
            ("centre", p.centre),
            ("left_centre", p.left_centre),
            ("towards", p.towards),
            ("steady", p.steady),
            ("away", p.away),
            ("position_max", p.position_max),
        ] {
            finite(&format!("rl.target_kept_points.{k}"), v)?;
        }
        let o = &self.obstacle;
        for (k, v) in [
            ("orientation_step", o.orientation_step),
            ("vmax_step", o.vmax_step),
            ("collision_to_near", o.collision_to_near),
            ("near_to_collision", o.near_to_collision),
            ("collision_to_collision", o.collision_to_collision),
            ("near_to_near", o.near_to_near),
            ("near_tally_step", o.near_tally_step),
            ("collision_tally_step", o.collision_tally_step),
            // f64::clamp panics on a NaN bound
            ("min", o.min),
            ("max", o.max),
        ] {
            finite(&format!("rl.obstacle.{k}"), v)?;
        }
        interval(
            "rl.obstacle.near_left_right_factor",
            o.near_left_right_factor,
            0.0,
            inf,
            true,
        )?;
        if self.obstacle.min > self.obstacle.max {
            return Err(format!(
                "rl.obstacle.min = {} must not exceed rl.obstacle.max = {}",
                self.obstacle.min, self.obstacle.max
            ));
        }
        interval(
            "rl.obstacle.vmax_tolerance",
            o.vmax_tolerance,
            0.0,
            inf,
            true,
        )
    }

    /// The table of `phase`.
    pub fn table(&self, phase: Phase) -> &TransitionScores {
        match phase {
            Phase::Ltl => &self.ltl,
            Phase::Stl => &self.stl,
        }
    }
}

/// Orientation class of an IR sensor by angle from straight ahead (docs/algorithm.md §2.4):
/// {0,7} → 0, {1,6} → 1, {2,5} → 2, {3,4} → 3.
pub const fn orientation_class(imax: u8) -> i32 {
    match imax {
        0 | 7 => 0,
        1 | 6 => 1,
        2 | 5 => 2,
        _ => 3,
    }
}

/// The stateful RL scorer for one phase (keeps the obstacle tallies).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RlScorer {
    cfg: RlConfig,
    phase: Phase,
    n_near: u32,
    n_col: u32,
}

impl RlScorer {
    /// A scorer for `phase`.
    pub fn new(cfg: RlConfig, phase: Phase) -> RlScorer {
        RlScorer {
            cfg,
            phase,
            n_near: 0,
            n_col: 0,
        }
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Consecutive (near, collision) readings of the current obstacle episode.
    pub fn tallies(&self) -> (u32, u32) {
        (self.n_near, self.n_col)
    }

    /// Forget the tallies (new run).
    pub fn reset(&mut self) {
        self.n_near = 0;
        self.n_col = 0;
    }

    /// The score of the change `prev → cur` (Table 4 / Table 12), updating the tallies with
    /// `cur`.
    pub fn score(&mut self, prev: &Percept, cur: &Percept) -> f64 {
        if cur.is_obstacle() {
            if cur.kind.is_collision() {
                self.n_col = self.n_col.saturating_add(1);
            } else {
                self.n_near = self.n_near.saturating_add(1);
            }
        } else {
            self.reset();
        }
        let t = self.cfg.table(self.phase);
        use AntigenKind::*;
        match (prev.kind, cur.kind) {
            (TargetUnseen, TargetUnseen) => t.unseen_to_unseen,
            (TargetSeen, TargetUnseen) => t.seen_to_unseen,
            (_, TargetUnseen) => t.obstacle_to_unseen,
            (TargetUnseen, TargetSeen) => t.unseen_to_seen,
            (TargetSeen, TargetSeen) => t.target_kept_scale * self.target_kept_points(prev, cur),
            (_, TargetSeen) => t.obstacle_to_seen,
            (TargetUnseen, _) => t.unseen_to_obstacle,
            (TargetSeen, _) => t.seen_to_obstacle,
            (_, _) => t.obstacle_scale * self.obstacle_to_obstacle(prev, cur),
        }
    }

    /// The 1 → 1 points (0 … 5) of the configured rule.
    pub fn target_kept_points(&self, prev: &Percept, cur: &Percept) -> f64 {
        let pts = &self.cfg.target_kept_points;
        let (Some(tc), Some(tp)) = (cur.target, prev.target) else {
            return 0.0;
        };
        let (Some(ct), Some(cp)) = (tc.column, tp.column) else {
            return 0.0;
        };
        let half = f64::from(tc.width.saturating_sub(1)) / 2.0;
        let dt = (f64::from(ct) - half).abs();
        match self.cfg.target_kept {
            TargetKeptRule::Position => {
                if half <= 0.0 {
                    return pts.position_max;
                }
                (pts.position_max * (1.0 - dt / half)).round()
            }
            TargetKeptRule::ZoneTrend => {
                let dp = (f64::from(cp) - half).abs();
                if Zone::of_column(ct, tc.width) == Zone::Centre {
                    pts.centre
                } else if Zone::of_column(cp, tp.width) == Zone::Centre {
                    pts.left_centre
                } else if dt < dp {
                    pts.towards
                } else if dt == dp {
                    pts.steady
                } else {
                    pts.away
                }
            }
        }
    }

    /// The obstacle → obstacle score in STL units (before the phase's `obstacle_scale`),
    /// using the current tallies.
    pub fn obstacle_to_obstacle(&self, prev: &Percept, cur: &Percept) -> f64 {
        let r = &self.cfg.obstacle;
        let d_o = orientation_class(cur.imax) - orientation_class(prev.imax);
        let orientation = r.orientation_step * f64::from(d_o);
        if prev.kind == AntigenKind::NearLeftRight {
            return r.near_left_right_factor * orientation.abs();
        }
        let (vp, vc) = (f64::from(prev.vmax), f64::from(cur.vmax));
        let tol = r.vmax_tolerance * vp;
        let vmax = if vc < vp - tol {
            r.vmax_step
        } else if vc > vp + tol {
            -r.vmax_step
        } else {
            0.0
        };
        let distance = match (prev.kind.is_collision(), cur.kind.is_collision()) {
            (true, false) => r.collision_to_near,
            (false, true) => r.near_to_collision,
            (true, true) => r.collision_to_collision,
            (false, false) => r.near_to_near,
        };
        let tallies = r.near_tally_step * f64::from(self.n_near.saturating_sub(r.near_tally_free))
            + r.collision_tally_step * f64::from(self.n_col.saturating_sub(r.collision_tally_free));
        (orientation + vmax + distance + tallies).clamp(r.min, r.max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::antigen::{AntigenScheme, Side, TargetView};

    fn obstacle(kind: AntigenKind, imax: u8, vmax: u16) -> Percept {
        Percept {
            antigen: kind.code(AntigenScheme::Nine),
            kind,
            imax,
            vmax,
            target: None,
        }
    }

    fn target(col: Option<u16>) -> Percept {
        let kind = if col.is_some() {
            AntigenKind::TargetSeen
        } else {
            AntigenKind::TargetUnseen
        };
        Percept {
            antigen: kind.code(AntigenScheme::Eight),
            kind,
            imax: 0,
            vmax: 10,
            target: Some(TargetView {
                seen: col.is_some(),
                blob_px: u32::from(col.is_some()),
                centroid: col.map(f32::from),
                column: col,
                zone: col.map(|c| Zone::of_column(c, 15)),
                blue_px: u32::from(col.is_some()),
                width: 15,
            }),
        }
    }

    fn near(side: Side, imax: u8, vmax: u16) -> Percept {
        obstacle(AntigenKind::Near(side), imax, vmax)
    }

    const U: Option<u16> = None;

    #[test]
    fn table4_fixed_rows_ltl_and_stl() {
        let cases: [(Percept, Percept, f64, f64); 7] = [
            (target(U), target(U), 0.0, 0.05),
            (target(Some(7)), target(U), -10.0, -0.10),
            (near(Side::Left, 6, 500), target(U), 10.0, 0.10),
            (target(U), target(Some(7)), 10.0, 0.10),
            (near(Side::Rear, 3, 500), target(Some(2)), 20.0, 0.20),
            (target(U), near(Side::Right, 0, 500), 0.0, -0.05),
            (
                target(Some(7)),
                obstacle(AntigenKind::Collision(Side::Left), 6, 3000),
                0.0,
                -0.05,
            ),
        ];
        for (i, (p, c, ltl, stl)) in cases.iter().enumerate() {
            let mut l = RlScorer::new(RlConfig::default(), Phase::Ltl);
            let mut s = RlScorer::new(RlConfig::default(), Phase::Stl);
            assert!((l.score(p, c) - ltl).abs() < 1e-12, "case {i} ltl");
            assert!((s.score(p, c) - stl).abs() < 1e-12, "case {i} stl");
        }
    }

    #[test]
    fn target_kept_zone_trend() {
        let mut s = RlScorer::new(RlConfig::default(), Phase::Ltl);
        let mut sc = |a: u16, b: u16| s.score(&target(Some(a)), &target(Some(b)));
        assert_eq!(sc(0, 7), 5.0); // now centre
        assert_eq!(sc(14, 5), 5.0);
        assert_eq!(sc(7, 4), 0.0); // drifted out of the centre
        assert_eq!(sc(2, 3), 3.0); // towards
        assert_eq!(sc(3, 3), 1.0); // steady
        assert_eq!(sc(11, 3), 1.0); // same distance, other side
        assert_eq!(sc(3, 2), 0.0); // away
        let mut stl = RlScorer::new(RlConfig::default(), Phase::Stl);
        assert!((stl.score(&target(Some(0)), &target(Some(8))) - 0.05).abs() < 1e-12);
        assert!((stl.score(&target(Some(1)), &target(Some(2))) - 0.03).abs() < 1e-12);
    }

    #[test]
    fn target_kept_position_rule() {
        let cfg = RlConfig {
            target_kept: TargetKeptRule::Position,
            ..Default::default()
        };
        let mut s = RlScorer::new(cfg, Phase::Ltl);
        let mut sc = |b: u16| s.score(&target(Some(7)), &target(Some(b)));
        assert_eq!(sc(7), 5.0);
        assert_eq!(sc(0), 0.0);
        assert_eq!(sc(14), 0.0);
        assert_eq!(sc(4), 3.0); // 5 (1 − 3/7) = 2.857
    }

    #[test]
    fn obstacle_to_obstacle_components() {
        let mut s = RlScorer::new(RlConfig::default(), Phase::Stl);
        // orientation: front (0) → rear (3): +0.18; Vmax 1000 → 900 (< 950): +0.10;
        // near → near 0; tallies 2 near: 0 → 0.28
        s.score(&target(U), &near(Side::Right, 0, 1000));
        let v = s.score(&near(Side::Right, 0, 1000), &near(Side::Rear, 3, 900));
        assert!((v - 0.28).abs() < 1e-12, "{v}");
        // within tolerance: 1000 → 1040 gives 0; side (2) → front (7): −0.12
        s.reset();
        let v = s.score(&near(Side::Right, 2, 1000), &near(Side::Left, 7, 1040));
        assert!((v + 0.12).abs() < 1e-12, "{v}");
        // near → collision, Vmax up, orientation same: −0.20 −0.10 = −0.30
        s.reset();
        let v = s.score(
            &near(Side::Right, 1, 1000),
            &obstacle(AntigenKind::Collision(Side::Right), 1, 3000),
        );
        assert!((v + 0.30).abs() < 1e-12, "{v}");
        // collision → near with everything good: 0.18 + 0.10 + 0.20 = 0.48 (inside the clamp)
        s.reset();
        let v = s.score(
            &obstacle(AntigenKind::Collision(Side::Right), 0, 3000),
            &near(Side::Rear, 4, 1000),
        );
        assert!((v - 0.48).abs() < 1e-12, "{v}");
        // clamp at −0.40: rear → front, Vmax up, near → collision = −0.18 −0.10 −0.20 = −0.48
        s.reset();
        let v = s.score(
            &near(Side::Rear, 3, 1000),
            &obstacle(AntigenKind::Collision(Side::Left), 7, 3000),
        );
        assert!((v + 0.40).abs() < 1e-12, "{v}");
        // LTL reading A multiplies by 100
        let mut l = RlScorer::new(RlConfig::default(), Phase::Ltl);
        let v = l.score(&near(Side::Right, 0, 1000), &near(Side::Rear, 3, 900));
        assert!((v - 28.0).abs() < 1e-9, "{v}");
    }

    #[test]
    fn tallies_penalise_hovering() {
        let mut s = RlScorer::new(RlConfig::default(), Phase::Stl);
        let p = near(Side::Right, 0, 1000);
        let mut last = 0.0;
        for _ in 0..12 {
            last = s.score(&p, &p);
        }
        // 12 near readings: −0.02 · (12 − 10) = −0.04
        assert_eq!(s.tallies(), (12, 0));
        assert!((last + 0.04).abs() < 1e-12, "{last}");
        let c = obstacle(AntigenKind::Collision(Side::Right), 0, 3000);
        s.reset();
        for _ in 0..4 {
            last = s.score(&c, &c);
        }
        // −0.05 (collision → collision) − 0.05 · (4 − 2) = −0.15
        assert!((last + 0.15).abs() < 1e-12, "{last}");
        // leaving the obstacle family resets
        s.score(&c, &target(U));
        assert_eq!(s.tallies(), (0, 0));
    }

    #[test]
    fn table12_near_left_right_rows() {
        let mut s = RlScorer::new(RlConfig::default(), Phase::Stl);
        let lr = obstacle(AntigenKind::NearLeftRight, 5, 800);
        // 5 → 5 with the same class: 0
        assert_eq!(s.score(&lr, &lr), 0.0);
        // 5 (side, class 2) → front collision (class 0): 3 · |0.06 · −2| = 0.36, distances
        // ignored
        let v = s.score(&lr, &obstacle(AntigenKind::Collision(Side::Right), 0, 4000));
        assert!((v - 0.36).abs() < 1e-12, "{v}");
        // front (class 0) … largest |ΔO| = 3 gives the top of Table 12's range, 0.54
        let lr_front = obstacle(AntigenKind::NearLeftRight, 0, 800);
        let v = s.score(&lr_front, &near(Side::Rear, 3, 3000));
        assert!((v - 0.54).abs() < 1e-12, "{v}");
        // 5 → 0 / 1 use the ordinary obstacle rows
        assert!((s.score(&lr, &target(U)) - 0.10).abs() < 1e-12);
        assert!((s.score(&lr, &target(Some(7))) - 0.20).abs() < 1e-12);
    }

    #[test]
    fn config_validation_names_key_and_interval() {
        RlConfig::default().validate().unwrap();
        type Edit = fn(&mut RlConfig);
        let bad = |f: Edit| {
            let mut c = RlConfig::default();
            f(&mut c);
            c.validate().unwrap_err()
        };
        let cases: [(Edit, &str); 9] = [
            (
                |c| c.ltl.seen_to_unseen = f64::NAN,
                "rl.ltl.seen_to_unseen = NaN must be a finite number",
            ),
            (
                |c| c.stl.obstacle_to_seen = f64::INFINITY,
                "rl.stl.obstacle_to_seen = inf must be a finite number",
            ),
            (
                |c| c.ltl.obstacle_scale = -100.0,
                "rl.ltl.obstacle_scale = -100 is outside its allowed interval [0, ∞)",
            ),
            (
                |c| c.stl.target_kept_scale = f64::NAN,
                "rl.stl.target_kept_scale = NaN must be a finite number",
            ),
            (
                |c| c.target_kept_points.towards = f64::NEG_INFINITY,
                "rl.target_kept_points.towards = -inf must be a finite number",
            ),
            (
                |c| c.obstacle.min = f64::NAN,
                "rl.obstacle.min = NaN must be a finite number",
            ),
            (
                |c| c.obstacle.min = 0.6,
                "rl.obstacle.min = 0.6 must not exceed rl.obstacle.max = 0.5",
            ),
            (
                |c| c.obstacle.vmax_tolerance = -0.05,
                "rl.obstacle.vmax_tolerance = -0.05 is outside its allowed interval [0, ∞)",
            ),
            (
                |c| c.obstacle.near_left_right_factor = -3.0,
                "rl.obstacle.near_left_right_factor = -3 is outside its allowed interval [0, ∞)",
            ),
        ];
        for (f, want) in cases {
            assert_eq!(bad(f), want);
        }
    }

    #[test]
    fn ltl_scale_reading_b() {
        let mut cfg = RlConfig::default();
        cfg.ltl.obstacle_scale = 10.0;
        let mut l = RlScorer::new(cfg, Phase::Ltl);
        let v = l.score(&near(Side::Right, 0, 1000), &near(Side::Rear, 3, 900));
        assert!((v - 2.8).abs() < 1e-9, "{v}");
    }
}
