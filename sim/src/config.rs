//! The simulated robot's knobs ([`SimConfig`]): speed limit and unit, the IR table, noise and
//! aperture (docs/algorithm.md Appendix A), the camera's mount and range, and the physics
//! backend. Read from the `[sim]` table of a configuration file and range-checked there.

use serde::{Deserialize, Serialize};

use crate::epuck::{BODY_RADIUS, SpeedUnit};
use crate::ir::IrTable;
use crate::physics::Physics;

fn d_limit() -> i16 {
    1000
}
fn d_rays() -> u8 {
    1
}
fn d_aperture() -> f64 {
    0.1
}
fn d_true() -> bool {
    true
}
fn d_cam_x() -> f64 {
    0.03
}
fn d_cam_h() -> f64 {
    0.028
}
fn d_cam_range() -> f64 {
    10.0
}

/// Knobs of the simulated robot (serde, every field defaulted).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// Wheel-speed clamp in units: 1000 (e-puck1) or 1100 (e-puck2).
    #[serde(default = "d_limit")]
    pub speed_limit: i16,
    /// The unit of wheel speeds.
    #[serde(default)]
    pub speed_unit: SpeedUnit,
    /// IR lookup table (default: the older calibration, docs/algorithm.md Appendix A).
    #[serde(default)]
    pub ir_table: IrTable,
    /// Add the table's Gaussian noise.
    #[serde(default = "d_true")]
    pub ir_noise: bool,
    /// Rays per IR sensor; more than one spreads them over `ir_aperture_rad` and averages.
    #[serde(default = "d_rays")]
    pub ir_rays: u8,
    /// IR aperture (rad), Webots: 0.1.
    #[serde(default = "d_aperture")]
    pub ir_aperture_rad: f64,
    /// Camera position ahead of the centre (m).
    #[serde(default = "d_cam_x")]
    pub camera_x: f64,
    /// Camera height (m).
    #[serde(default = "d_cam_h")]
    pub camera_height: f64,
    /// Camera range (m).
    #[serde(default = "d_cam_range")]
    pub camera_range: f64,
    /// Record the trajectory (one pose per 192 ms) for rendering.
    #[serde(default = "d_true")]
    pub record_trajectory: bool,
    /// The physics backend (`"kinematic"` or `"rapier"`; see [`crate::physics`]).
    #[serde(default, skip_serializing_if = "Physics::is_kinematic")]
    pub physics: Physics,
    /// rapier backend: skip the solver in substeps where nothing can touch (exact; `false`
    /// steps rapier every substep, the reference for `bench sim`).
    #[serde(default = "d_true", skip_serializing_if = "is_true")]
    pub rapier_free_flight: bool,
}

fn is_true(b: &bool) -> bool {
    *b
}

/// The largest `speed_limit` accepted: the e-puck2's 1100 steps/s (the e-puck1's is 1000).
/// The exact push-out is tested up to this speed (3.4 mm per substep).
pub const MAX_SPEED_LIMIT: i16 = 1100;

impl SimConfig {
    /// The e-puck2 setup: speed limit 1100 steps/s.
    pub fn epuck2() -> SimConfig {
        SimConfig {
            speed_limit: 1100,
            ..SimConfig::default()
        }
    }

    /// Range checks of the numeric knobs, for a configuration read from a file: one line
    /// naming the key as `sim.key = value` and its allowed interval, in the words of the
    /// daemon's core checks (`sim.camera_range = -1 is outside its allowed interval (0, ∞)`,
    /// `sim.camera_height = NaN must be a finite number`). A caller that reads the table
    /// under another name prefixes the message (`eval.sim.…`). The allowed values:
    ///
    /// * `speed_limit` in [1, [`MAX_SPEED_LIMIT`]] (1000 e-puck1, 1100 e-puck2);
    /// * `ir_rays` in [1, 255];
    /// * `ir_aperture_rad` in [0, π] (a spread of the rays, unused with one ray);
    /// * `camera_x` in [0, [`BODY_RADIUS`]] (ahead of the centre, inside the body);
    /// * `camera_height` and `camera_range` in (0, ∞).
    ///
    /// Every float must be finite. The enums and booleans need no check.
    pub fn validate(&self) -> Result<(), String> {
        let limit = self.speed_limit;
        if !(1..=MAX_SPEED_LIMIT).contains(&limit) {
            return Err(format!(
                "sim.speed_limit = {limit} is outside its allowed interval [1, {MAX_SPEED_LIMIT}]"
            ));
        }
        if self.ir_rays == 0 {
            return Err(format!(
                "sim.ir_rays = {} is outside its allowed interval [1, 255]",
                self.ir_rays
            ));
        }
        let pi = std::f64::consts::PI;
        let body = BODY_RADIUS.to_string();
        let floats: [(&str, f64, f64, bool, f64, &str); 4] = [
            ("ir_aperture_rad", self.ir_aperture_rad, 0.0, true, pi, "π]"),
            (
                "camera_x",
                self.camera_x,
                0.0,
                true,
                BODY_RADIUS,
                &format!("{body}]"),
            ),
            (
                "camera_height",
                self.camera_height,
                0.0,
                false,
                f64::INFINITY,
                "∞)",
            ),
            (
                "camera_range",
                self.camera_range,
                0.0,
                false,
                f64::INFINITY,
                "∞)",
            ),
        ];
        for (key, v, lo, lo_closed, hi, hi_text) in floats {
            if !v.is_finite() {
                return Err(format!("sim.{key} = {v} must be a finite number"));
            }
            let above_lo = if lo_closed { v >= lo } else { v > lo };
            if !(above_lo && v <= hi) {
                let open = if lo_closed { '[' } else { '(' };
                return Err(format!(
                    "sim.{key} = {v} is outside its allowed interval {open}{lo}, {hi_text}"
                ));
            }
        }
        Ok(())
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            speed_limit: d_limit(),
            speed_unit: SpeedUnit::Steps,
            ir_table: IrTable::Old,
            ir_noise: true,
            ir_rays: 1,
            ir_aperture_rad: d_aperture(),
            camera_x: d_cam_x(),
            camera_height: d_cam_h(),
            camera_range: d_cam_range(),
            record_trajectory: true,
            physics: Physics::Kinematic,
            rapier_free_flight: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::epuck::{CONTROL_PERIOD, RAD_PER_WEBOTS_UNIT};
    use crate::{Sim, World};

    #[test]
    fn sim_config_from_toml() {
        let c: SimConfig = toml::from_str("").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c, SimConfig::default());
        let c: SimConfig =
            toml::from_str("speed_limit = 1100\nir_table = \"new\"\nspeed_unit = \"webots\"")
                .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.speed_limit, 1100);
        assert_eq!(c.ir_table, IrTable::New);
        assert_eq!(c.speed_unit.rad_per_unit(), RAD_PER_WEBOTS_UNIT);
        let e = toml::from_str::<SimConfig>("ir_tabel = \"new\"").err();
        assert!(e.is_some_and(|e| e.to_string().contains("ir_tabel")));
        assert_eq!(SimConfig::epuck2().speed_limit, 1100);
    }

    /// The defaults, the e-puck2 setup and the configurations the tools build pass, and
    /// each passes in every built-in world (a validated configuration runs without a panic).
    #[test]
    fn sim_config_defaults_validate() {
        let mut ok = vec![SimConfig::default(), SimConfig::epuck2()];
        for physics in [
            Physics::Kinematic,
            #[cfg(feature = "rapier")]
            Physics::Rapier,
        ] {
            ok.push(SimConfig {
                physics,
                record_trajectory: false,
                speed_unit: SpeedUnit::Webots,
                ir_table: IrTable::New,
                ..SimConfig::epuck2()
            });
        }
        // the edges of each interval are allowed
        ok.push(SimConfig {
            speed_limit: 1,
            ir_rays: 255,
            ir_aperture_rad: std::f64::consts::PI,
            camera_x: BODY_RADIUS,
            ..SimConfig::default()
        });
        ok.push(SimConfig {
            ir_rays: 5,
            ir_aperture_rad: 0.0,
            camera_x: 0.0,
            camera_height: 1e-6,
            camera_range: 1e-6,
            ..SimConfig::default()
        });
        for c in &ok {
            c.validate().unwrap_or_else(|e| panic!("{c:?}: {e}"));
        }
        let parsed: SimConfig = toml::from_str("").unwrap_or_else(|e| panic!("{e}"));
        parsed.validate().unwrap();
        for name in crate::BUILTIN_NAMES {
            let w = World::builtin(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            for c in &ok[..4] {
                let mut sim = Sim::with_config(&w, 1, *c);
                use crate::Body;
                sim.set_wheel_speeds(1100, 900);
                sim.advance(CONTROL_PERIOD);
                assert_eq!(sim.camera(15, 3, 0.3).len(), 45);
                let _ = sim.proximity();
            }
        }
    }

    /// One bad value per key: one line naming `sim.key = value` and the allowed interval.
    #[test]
    fn sim_config_validation_names_key_and_interval() {
        type Edit = fn(&mut SimConfig);
        let cases: [(Edit, &str); 14] = [
            (
                |c| c.speed_limit = 0,
                "sim.speed_limit = 0 is outside its allowed interval [1, 1100]",
            ),
            (
                |c| c.speed_limit = -1000,
                "sim.speed_limit = -1000 is outside its allowed interval [1, 1100]",
            ),
            (
                |c| c.speed_limit = i16::MIN,
                "sim.speed_limit = -32768 is outside its allowed interval [1, 1100]",
            ),
            (
                |c| c.speed_limit = 1101,
                "sim.speed_limit = 1101 is outside its allowed interval [1, 1100]",
            ),
            (
                |c| c.ir_rays = 0,
                "sim.ir_rays = 0 is outside its allowed interval [1, 255]",
            ),
            (
                |c| c.ir_aperture_rad = -0.1,
                "sim.ir_aperture_rad = -0.1 is outside its allowed interval [0, π]",
            ),
            (
                |c| c.ir_aperture_rad = 4.0,
                "sim.ir_aperture_rad = 4 is outside its allowed interval [0, π]",
            ),
            (
                |c| c.ir_aperture_rad = f64::NAN,
                "sim.ir_aperture_rad = NaN must be a finite number",
            ),
            (
                |c| c.camera_x = -0.01,
                "sim.camera_x = -0.01 is outside its allowed interval [0, 0.037]",
            ),
            (
                |c| c.camera_x = 0.5,
                "sim.camera_x = 0.5 is outside its allowed interval [0, 0.037]",
            ),
            (
                |c| c.camera_height = 0.0,
                "sim.camera_height = 0 is outside its allowed interval (0, ∞)",
            ),
            (
                |c| c.camera_height = f64::INFINITY,
                "sim.camera_height = inf must be a finite number",
            ),
            (
                |c| c.camera_range = -1.0,
                "sim.camera_range = -1 is outside its allowed interval (0, ∞)",
            ),
            (
                |c| c.camera_range = f64::NEG_INFINITY,
                "sim.camera_range = -inf must be a finite number",
            ),
        ];
        for (edit, want) in cases {
            let mut c = SimConfig::default();
            edit(&mut c);
            assert_eq!(c.validate().unwrap_err(), want);
        }
        // and from TOML, as the daemon reads it
        let c: SimConfig = toml::from_str("camera_range = -1.0").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            c.validate().unwrap_err(),
            "sim.camera_range = -1 is outside its allowed interval (0, ∞)"
        );
    }
}
