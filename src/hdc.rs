//! The hand-designed controller (HDC) the paper compares against (§3, §6.4, §6.5): a simple
//! random wander to search for the target, a backward turn to escape collisions, and
//! steering away from any detected obstacle, at slow speeds.
//!
//! Its rules are docs/algorithm.md §7 \[PROPOSED\], expressed with the antibody behaviours of
//! Table 2 so both controllers share one wheel-speed model (same antigen front end, same
//! 192 ms cycle):
//!
//! | antigen | behaviour |
//! |---|---|
//! | 0 target unseen | wander both, S = 300, F = Rf = 20, A = Ra = 40 |
//! | 1 target seen | the same wander (the paper's HDC); with `track_target`: track markers, S = 300, A = 20 |
//! | near right / left | forward turn away from the obstacle, S = 200, A = 150 (obstacle right → slow the left wheel) |
//! | near rear | straight on at 300 |
//! | near left and right (9 antigens) | straight on at the near speed |
//! | collision right / left | reverse turn swinging the front away, S = 300, A = 50, held 3 steps |
//! | collision rear | forward at the collision speed, held 3 steps |
//!
//! While an escape is held the controller keeps reversing unless a new collision restarts
//! the hold. The run ends when the stop test (§6.4) fires, as for every controller.
//!
//! §3 describes the HDC's search as "a simple random wander to search for the target": it
//! never steers towards the target and reaches it by chance, which fits its long mean times
//! and 17–25 % time-outs in Tables 8 and 10. That is the default; `track_target = true` gives
//! the stronger controller that steers towards a seen target (an extension, not the paper's).

use serde::{Deserialize, Serialize};

use crate::antibody::{Antibody, AntibodyType, Direction, StaticTurnMode};
use crate::antigen::{AntigenKind, Percept, Side};

/// `[hdc]` configuration (docs/algorithm.md §7 defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HdcConfig {
    /// Wander speed S (300).
    pub wander_speed: u16,
    /// Wander left-turn frequency F, % (20).
    pub wander_left_frequency: u16,
    /// Wander left-turn angle A, % (40).
    pub wander_left_angle: u16,
    /// Wander right-turn frequency Rf, % (20).
    pub wander_right_frequency: u16,
    /// Wander right-turn angle Ra, % (40).
    pub wander_right_angle: u16,
    /// Steer towards a seen target (antigen 1) with track markers (default false: the paper's
    /// HDC wanders on antigen 1 too, §3).
    pub track_target: bool,
    /// Target tracking speed S (300; only with `track_target`).
    pub track_speed: u16,
    /// Target tracking angle A, % (20).
    pub track_angle: u16,
    /// Near obstacle: forward-turn speed S (200).
    pub near_speed: u16,
    /// Near obstacle: forward-turn angle A, % (150).
    pub near_angle: u16,
    /// Near rear: straight-on speed (300).
    pub rear_speed: u16,
    /// Collision: reverse-turn speed S (300).
    pub collision_speed: u16,
    /// Collision: reverse-turn angle A, % (50).
    pub collision_angle: u16,
    /// Collision: steps the escape is held (3).
    pub collision_hold_steps: u32,
}

impl Default for HdcConfig {
    fn default() -> Self {
        HdcConfig {
            wander_speed: 300,
            wander_left_frequency: 20,
            wander_left_angle: 40,
            wander_right_frequency: 20,
            wander_right_angle: 40,
            track_target: false,
            track_speed: 300,
            track_angle: 20,
            near_speed: 200,
            near_angle: 150,
            rear_speed: 300,
            collision_speed: 300,
            collision_angle: 50,
            collision_hold_steps: 3,
        }
    }
}

impl HdcConfig {
    /// Check values; the error names the key as `hdc.key = value` and the allowed interval:
    /// speeds in [0, [`HdcConfig::MAX_SPEED`]] (the e-puck1's ±1000 steps/s at
    /// `antibody.speed_scale = 1`), turn frequencies in [0, 100] %, turn angles in
    /// [0, [`HdcConfig::MAX_ANGLE`]] % and `collision_hold_steps` ≥ 1 (the escape step
    /// itself is always taken, so 0 would mean 1).
    pub fn validate(&self) -> Result<(), String> {
        use crate::validate::integer;
        for (k, v) in [
            ("wander_speed", self.wander_speed),
            ("track_speed", self.track_speed),
            ("near_speed", self.near_speed),
            ("rear_speed", self.rear_speed),
            ("collision_speed", self.collision_speed),
        ] {
            integer(
                &format!("hdc.{k}"),
                v.into(),
                0,
                Some(Self::MAX_SPEED.into()),
            )?;
        }
        for (k, v) in [
            ("wander_left_frequency", self.wander_left_frequency),
            ("wander_right_frequency", self.wander_right_frequency),
        ] {
            integer(&format!("hdc.{k}"), v.into(), 0, Some(100))?;
        }
        for (k, v) in [
            ("wander_left_angle", self.wander_left_angle),
            ("wander_right_angle", self.wander_right_angle),
            ("track_angle", self.track_angle),
            ("near_angle", self.near_angle),
            ("collision_angle", self.collision_angle),
        ] {
            integer(
                &format!("hdc.{k}"),
                v.into(),
                0,
                Some(Self::MAX_ANGLE.into()),
            )?;
        }
        integer(
            "hdc.collision_hold_steps",
            self.collision_hold_steps.into(),
            1,
            None,
        )
    }

    /// Largest speed S: the e-puck1's firmware limit in steps/s (frame.rs).
    pub const MAX_SPEED: u16 = 1000;

    /// Largest turn angle A, %: a cut of 200 % runs the slowed wheel at −S, the most Table 2
    /// allows (forward and reverse turns).
    pub const MAX_ANGLE: u16 = 200;
}

/// The HDC's decision logic (no RNG, no I/O): which behaviour to run for a percept.
#[derive(Debug, Clone, PartialEq)]
pub struct HdcPolicy {
    cfg: HdcConfig,
    escape: Option<(Antibody, u32)>,
}

impl HdcPolicy {
    /// A policy with these parameters.
    pub fn new(cfg: HdcConfig) -> HdcPolicy {
        HdcPolicy { cfg, escape: None }
    }

    /// The parameters.
    pub fn config(&self) -> &HdcConfig {
        &self.cfg
    }

    /// Forget a held escape (new run).
    pub fn reset(&mut self) {
        self.escape = None;
    }

    /// The behaviour for this step.
    pub fn behaviour(&mut self, percept: &Percept) -> Antibody {
        let c = &self.cfg;
        let ab = |u, s, f, a, d, rf, ra| Antibody {
            u,
            s,
            f,
            a,
            d,
            rf,
            ra,
        };
        let straight = |s| {
            ab(
                AntibodyType::TrackMarkers,
                s,
                None,
                Some(0),
                None,
                None,
                None,
            )
        };
        if let AntigenKind::Collision(side) = percept.kind {
            let escape = match side {
                // obstacle on the right: back off with the right wheel slowed, which swings
                // the front to the left, away from it (and vice versa)
                Side::Right => ab(
                    AntibodyType::ReverseTurn,
                    c.collision_speed,
                    None,
                    Some(c.collision_angle),
                    Some(Direction::R),
                    None,
                    None,
                ),
                Side::Left => ab(
                    AntibodyType::ReverseTurn,
                    c.collision_speed,
                    None,
                    Some(c.collision_angle),
                    Some(Direction::L),
                    None,
                    None,
                ),
                Side::Rear => straight(c.collision_speed),
            };
            self.escape = Some((escape, c.collision_hold_steps.saturating_sub(1)));
            return escape;
        }
        if let Some((escape, left)) = self.escape {
            self.escape = (left > 1).then(|| (escape, left - 1));
            if left > 0 {
                return escape;
            }
        }
        let wander = ab(
            AntibodyType::WanderBoth,
            c.wander_speed,
            Some(c.wander_left_frequency),
            Some(c.wander_left_angle),
            None,
            Some(c.wander_right_frequency),
            Some(c.wander_right_angle),
        );
        match percept.kind {
            AntigenKind::TargetUnseen => wander,
            AntigenKind::TargetSeen if !c.track_target => wander,
            AntigenKind::TargetSeen => ab(
                AntibodyType::TrackMarkers,
                c.track_speed,
                None,
                Some(c.track_angle),
                None,
                None,
                None,
            ),
            AntigenKind::Near(Side::Right) => ab(
                AntibodyType::ForwardTurn,
                c.near_speed,
                None,
                Some(c.near_angle),
                Some(Direction::L),
                None,
                None,
            ),
            AntigenKind::Near(Side::Left) => ab(
                AntibodyType::ForwardTurn,
                c.near_speed,
                None,
                Some(c.near_angle),
                Some(Direction::R),
                None,
                None,
            ),
            AntigenKind::Near(Side::Rear) => straight(c.rear_speed),
            AntigenKind::NearLeftRight => straight(c.near_speed),
            AntigenKind::Collision(_) => straight(0),
        }
    }

    /// Static-turn mode used to evaluate the behaviours (the HDC uses no static turns).
    pub const STATIC_TURN: StaticTurnMode = StaticTurnMode::Spin;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::antigen::{AntigenScheme, TargetView, Zone};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn p(kind: AntigenKind) -> Percept {
        Percept {
            antigen: kind.code(AntigenScheme::Eight),
            kind,
            imax: 0,
            vmax: 0,
            target: None,
        }
    }

    fn seen(zone: Zone, column: u16) -> Percept {
        let kind = AntigenKind::TargetSeen;
        Percept {
            antigen: kind.code(AntigenScheme::Eight),
            kind,
            imax: 0,
            vmax: 0,
            target: Some(TargetView {
                seen: true,
                blob_px: 6,
                centroid: Some(f32::from(column)),
                column: Some(column),
                zone: Some(zone),
                blue_px: 6,
                width: 15,
            }),
        }
    }

    /// With `track_target` off (the default, §3's "simple random wander") the wheel speeds
    /// on antigen 1 do not depend on where the target is: the same RNG stream gives the same
    /// speeds for a target on the left, in the centre, on the right and for no target at all,
    /// so the HDC never steers towards it.
    #[test]
    fn never_steers_towards_the_target_unless_tracking() {
        let cfg = HdcConfig::default();
        assert!(!cfg.track_target);
        let run = |cfg: &HdcConfig, p: &Percept| {
            let mut h = HdcPolicy::new(cfg.clone());
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            (0..2000)
                .map(|_| {
                    h.behaviour(p)
                        .wheel_speeds(p, HdcPolicy::STATIC_TURN, &mut rng)
                })
                .collect::<Vec<_>>()
        };
        let unseen = run(&cfg, &p(AntigenKind::TargetUnseen));
        let left = run(&cfg, &seen(Zone::Left, 1));
        let centre = run(&cfg, &seen(Zone::Centre, 7));
        let right = run(&cfg, &seen(Zone::Right, 13));
        assert_eq!(left, unseen);
        assert_eq!(centre, unseen);
        assert_eq!(right, unseen);
        // and the wander turns both ways
        assert!(left.iter().any(|w| w.left < w.right));
        assert!(left.iter().any(|w| w.left > w.right));
        // the knob: tracking turns towards a target on the left (left wheel slower) on average
        let track = HdcConfig {
            track_target: true,
            ..HdcConfig::default()
        };
        let tl = run(&track, &seen(Zone::Left, 1));
        let turn: f64 = tl.iter().map(|w| w.right - w.left).sum();
        assert!(turn > 0.0, "tracking should turn left: {turn}");
        assert_ne!(tl, left);
    }

    #[test]
    fn config_ranges_name_key_and_interval() {
        HdcConfig::default().validate().unwrap();
        let d = HdcConfig::default;
        let cases = [
            (
                HdcConfig {
                    wander_speed: 1001,
                    ..d()
                },
                "hdc.wander_speed = 1001 is outside its allowed interval [0, 1000]",
            ),
            (
                HdcConfig {
                    collision_speed: 5000,
                    ..d()
                },
                "hdc.collision_speed = 5000 is outside its allowed interval [0, 1000]",
            ),
            (
                HdcConfig {
                    wander_right_frequency: 101,
                    ..d()
                },
                "hdc.wander_right_frequency = 101 is outside its allowed interval [0, 100]",
            ),
            (
                HdcConfig {
                    near_angle: 201,
                    ..d()
                },
                "hdc.near_angle = 201 is outside its allowed interval [0, 200]",
            ),
            (
                HdcConfig {
                    collision_hold_steps: 0,
                    ..d()
                },
                "hdc.collision_hold_steps = 0 is outside its allowed interval [1, ∞)",
            ),
        ];
        for (cfg, want) in cases {
            assert_eq!(cfg.validate().unwrap_err(), want);
        }
        HdcConfig {
            wander_speed: 1000,
            near_angle: 200,
            wander_left_frequency: 100,
            collision_hold_steps: 1,
            ..d()
        }
        .validate()
        .unwrap();
    }

    #[test]
    fn steers_away_and_backs_out() {
        let mut h = HdcPolicy::new(HdcConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut speeds = |h: &mut HdcPolicy, k| {
            h.behaviour(&p(k))
                .wheel_speeds(&p(k), HdcPolicy::STATIC_TURN, &mut rng)
        };
        // obstacle near right → turn left (left wheel slower, here backwards)
        let w = speeds(&mut h, AntigenKind::Near(Side::Right));
        assert!(w.left < w.right);
        let w = speeds(&mut h, AntigenKind::Near(Side::Left));
        assert!(w.left > w.right);
        // collision right → reverse, front swings left: both negative, right wheel slower
        let w = speeds(&mut h, AntigenKind::Collision(Side::Right));
        assert!(w.left < 0.0 && w.right < 0.0 && w.right > w.left);
        // held for 3 steps in total, even though the antigen cleared
        let w2 = speeds(&mut h, AntigenKind::TargetUnseen);
        let w3 = speeds(&mut h, AntigenKind::TargetUnseen);
        assert_eq!(w2, w);
        assert_eq!(w3, w);
        let w4 = speeds(&mut h, AntigenKind::TargetUnseen);
        assert!(w4.left > 0.0 && w4.right > 0.0);
        // rear collision escapes forwards
        let w = speeds(&mut h, AntigenKind::Collision(Side::Rear));
        assert!(w.left > 0.0 && w.right > 0.0);
    }
}
