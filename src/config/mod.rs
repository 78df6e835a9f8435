//! The one typed configuration, loaded from TOML (`config/epuckd.toml` documents every knob
//! with its default and the paper section it comes from).
//!
//! One section per area — `[perception]`, `[antibody]`, `[rl]`, `[ais]`, `[hdc]` — each a
//! struct with `#[serde(deny_unknown_fields, default)]`, so a missing key takes its default
//! and an unknown key is an error naming it. To add a section, add a field with a
//! `Default` type here (and its `validate` call in [`Config::validate`]).
//!
//! Layering: this module sits above the modules whose sections it holds (antigen, antibody,
//! rl, ais, hdc); they validate their own sections with the shared range checks of
//! `crate::validate` and never import this module. The daemon's own sections (`[daemon]`,
//! `[ros2]`) live in [`daemon`], here rather than in `crate::daemon`, so the daemon and the
//! sinks read them from below.

use std::path::Path;

use serde::{Deserialize, Serialize};

pub mod daemon;

use crate::ais::AisConfig;
use crate::antibody::AntibodyConfig;
use crate::antigen::PerceptionConfig;
use crate::hdc::HdcConfig;
use crate::rl::RlConfig;

/// Every knob of the learning core.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Antigens, blobs, stop test (§4.1, §6.4, §6.6).
    pub perception: PerceptionConfig,
    /// Antibody limits and wheel-speed semantics (Table 2, §6.4).
    pub antibody: AntibodyConfig,
    /// RL scores (Table 4, Table 12).
    pub rl: RlConfig,
    /// The idiotypic network (§5, eqs 3–12).
    pub ais: AisConfig,
    /// The hand-designed controller (§3, §6.5).
    pub hdc: HdcConfig,
    /// The daemon: robot endpoint, files, run caps, loop timing (§6.4; validated by the
    /// daemon after the command line is applied).
    pub daemon: daemon::DaemonConfig,
    /// The simulator (`--transport sim`, `experiments`): physics backend (`physics =
    /// "kinematic" | "rapier"`, docs/physics.md), IR and camera models. Every key defaulted.
    pub sim: epuck_sim::SimConfig,
    /// The ROS 2 node (`--ros2`, docs/ros2.md): off by default.
    pub ros2: daemon::Ros2Config,
}

/// A configuration that cannot be read, parsed or validated. One line, naming the file and
/// the key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("config {origin}: cannot read: {source}")]
    Read {
        /// File path.
        origin: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown key or a wrongly typed value, at `FILE:LINE:COL` (as a
    /// compiler writes it, so editors jump there).
    #[error("config {origin}:{line}:{column}: {msg}")]
    Parse {
        /// File path.
        origin: String,
        /// 1-based line (0 when unknown).
        line: usize,
        /// 1-based column in characters (0 when unknown).
        column: usize,
        /// What is wrong, naming the key as `table.key` when the error is on a key's line.
        msg: String,
    },
    /// A value out of range.
    #[error("config {origin}: {msg}")]
    Invalid {
        /// File path.
        origin: String,
        /// What is wrong, naming the key.
        msg: String,
    },
}

/// The shipped `config/epuckd.toml`, embedded at build time: the built-in configuration
/// when no config file is found (its values are [`Config::default`], tested).
pub const SHIPPED_TOML: &str = include_str!("../../config/epuckd.toml");

impl Config {
    /// The built-in configuration: [`SHIPPED_TOML`] parsed.
    pub fn builtin() -> Result<Config, ConfigError> {
        Self::from_toml_str(SHIPPED_TOML, "built-in config (config/epuckd.toml)")
    }

    /// Read, parse and validate a TOML file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            origin: origin.clone(),
            source,
        })?;
        Self::from_toml_str(&text, &origin)
    }

    /// Parse and validate TOML text; `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Config, ConfigError> {
        let cfg: Config = parse_toml(text, origin).map_err(|e| match e {
            // The GA's sections (config/capped-e.toml) given to the daemon or the experiments.
            ConfigError::Parse {
                origin,
                line,
                column,
                msg,
            } if msg.starts_with("unknown field `ga`")
                || msg.starts_with("unknown field `eval`") =>
            {
                ConfigError::Parse {
                    origin,
                    line,
                    column,
                    msg: format!("{msg} ([ga] and [eval] are read by `epuckd evolve --config`)"),
                }
            }
            e => e,
        })?;
        cfg.validate().map_err(|msg| ConfigError::Invalid {
            origin: origin.to_string(),
            msg,
        })?;
        Ok(cfg)
    }

    /// Cross-field checks of every section; the message names the key (`ais.k1 = …`).
    pub fn validate(&self) -> Result<(), String> {
        self.perception.validate()?;
        self.antibody.validate()?;
        self.rl.validate()?;
        self.ais.validate()?;
        self.hdc.validate()?;
        self.sim.validate()?;
        self.ros2.validate()?;
        Ok(())
    }

    /// The configuration as TOML.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }
}

/// Parse TOML `text` (from `origin`, a file path) into any configuration type, without
/// range checks. A syntax error, an unknown key or a wrongly typed value is
/// [`ConfigError::Parse`]: one line with the position and, when the error is on a `key =
/// value` line, the key with its table (`config FILE:2:12: perception.blue_min: invalid
/// value: …`). Every config loader (`Config::load`, the daemon's `--config`, `epuckd evolve
/// --config`) parses with this.
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    origin: &str,
) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| {
        let (line, column, msg) = toml_error(text, &e);
        ConfigError::Parse {
            origin: origin.to_string(),
            line,
            column,
            msg,
        }
    })
}

/// Line, column and one-line message of a TOML parse error of `text` (see [`parse_toml`]).
fn toml_error(text: &str, e: &toml::de::Error) -> (usize, usize, String) {
    let msg = e.message().trim().replace('\n', " ");
    let Some(span) = e.span() else {
        return (0, 0, msg);
    };
    // The byte offset, moved back to a character boundary if it is not on one.
    let mut start = span.start.min(text.len());
    while !text.is_char_boundary(start) {
        start -= 1;
    }
    let before = &text[..start];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    // The key of that line, if it is `key = value` (an unknown key, or a value of the wrong
    // type), qualified by the table it is in.
    let line_text = text[line_start..].lines().next().unwrap_or("");
    let key = line_text
        .split_once('=')
        .map(|(k, _)| k.trim().trim_matches('"').to_owned())
        .filter(|k| !k.is_empty() && !k.starts_with('['));
    let field = match (key, enclosing_table(&text[..line_start])) {
        (Some(k), Some(t)) => format!("{t}.{k}: "),
        (Some(k), None) => format!("{k}: "),
        (None, _) => String::new(),
    };
    (line, column, format!("{field}{msg}"))
}

/// The last `[table]` header before the error position.
fn enclosing_table(before: &str) -> Option<String> {
    before.lines().rev().find_map(|l| {
        let l = l.trim();
        (l.starts_with('[') && !l.starts_with("[[")).then(|| {
            l.trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim()
                .to_string()
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_is_default() {
        assert_eq!(Config::from_toml_str("", "x").unwrap(), Config::default());
    }

    #[test]
    fn unknown_key_named_with_table() {
        let e = Config::from_toml_str("[ais]\nk1 = 0.9\nkk2 = 1.0\n", "my.toml").unwrap_err();
        let s = e.to_string();
        assert!(
            s.starts_with("config my.toml:3:1: ais.kk2: unknown field"),
            "{s}"
        );
        assert!(!s.contains('\n'));
    }

    /// The GA's `[ga]` (config/capped-e.toml) given to the daemon says where it belongs.
    #[test]
    fn ga_section_points_at_evolve() {
        let shipped = include_str!("../../config/capped-e.toml");
        let e = Config::from_toml_str(shipped, "capped-e.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("config capped-e.toml:"), "{e}");
        assert!(e.contains("unknown field `ga`"), "{e}");
        assert!(e.ends_with("read by `epuckd evolve --config`)"), "{e}");
        assert!(!e.contains('\n'));
    }

    #[test]
    fn wrong_type_named() {
        let e = Config::from_toml_str("[perception]\nobstacle_threshold = \"high\"\n", "c")
            .unwrap_err()
            .to_string();
        assert!(e.contains("perception"), "{e}");
    }

    #[test]
    fn invalid_value_named() {
        let e = Config::from_toml_str("[ais]\np_min = 2.0\n", "c")
            .unwrap_err()
            .to_string();
        assert!(e.contains("ais.p_min"), "{e}");
    }

    #[test]
    fn defaults_and_shipped_files_validate() {
        Config::default().validate().unwrap();
        Config::builtin().unwrap();
        let literal = include_str!("../../config/paper-literal.toml");
        Config::from_toml_str(literal, "config/paper-literal.toml").unwrap();
    }

    /// One out-of-range knob per section: one line naming the file, `section.key = value`
    /// and the allowed interval.
    #[test]
    fn out_of_range_knob_of_every_section_named() {
        for (text, want) in [
            (
                "[perception]\nstop_frames = 0\n",
                "perception.stop_frames must be ≥ 1",
            ),
            (
                "[perception]\ncollision_threshold = 9000\n",
                "perception.collision_threshold = 9000 is outside its allowed interval [1, 4095]",
            ),
            (
                "[antibody]\nspeed_scale = -1.0\n",
                "antibody.speed_scale = -1 is outside its allowed interval (0, ∞)",
            ),
            (
                "[rl.target_kept_points]\ncentre = -inf\n",
                "rl.target_kept_points.centre = -inf must be a finite number",
            ),
            (
                "[rl.obstacle]\nmin = 0.6\n",
                "rl.obstacle.min = 0.6 must not exceed rl.obstacle.max = 0.5",
            ),
            (
                "[rl.obstacle]\nvmax_tolerance = -0.1\n",
                "rl.obstacle.vmax_tolerance = -0.1 is outside its allowed interval [0, ∞)",
            ),
            (
                "[ais]\nk3 = 2.0\n",
                "ais.k3 = 2 is outside its allowed interval [0, 1]",
            ),
            (
                "[hdc]\nwander_speed = 1200\n",
                "hdc.wander_speed = 1200 is outside its allowed interval [0, 1000]",
            ),
            (
                "[hdc]\nnear_angle = 250\n",
                "hdc.near_angle = 250 is outside its allowed interval [0, 200]",
            ),
            (
                "[sim]\ncamera_range = -1.0\n",
                "sim.camera_range = -1 is outside its allowed interval (0, ∞)",
            ),
        ] {
            let e = Config::from_toml_str(text, "t.toml")
                .unwrap_err()
                .to_string();
            assert_eq!(e, format!("config t.toml: {want}"), "{text:?}");
        }
        // [rl.ltl] and [rl.stl] must be given whole (their fields have no serde default), so
        // these go through a complete file
        type Edit = fn(&mut Config);
        let cases: [(Edit, &str); 2] = [
            (
                |c| c.rl.ltl.obstacle_scale = f64::NAN,
                "rl.ltl.obstacle_scale = NaN must be a finite number",
            ),
            (
                |c| c.rl.stl.seen_to_unseen = f64::INFINITY,
                "rl.stl.seen_to_unseen = inf must be a finite number",
            ),
        ];
        for (f, want) in cases {
            let mut c = Config::default();
            f(&mut c);
            let e = Config::from_toml_str(&c.to_toml_string(), "t.toml")
                .unwrap_err()
                .to_string();
            assert_eq!(e, format!("config t.toml: {want}"));
        }
    }

    /// `u8` knobs above 255 (and negative unsigned ones) fail to parse, naming the line, the
    /// table and the key.
    #[test]
    fn u8_knob_above_255_is_a_parse_error_naming_line_and_key() {
        let e = Config::from_toml_str("[perception]\nblue_min = 300\n", "t.toml")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "config t.toml:2:12: perception.blue_min: invalid value: integer `300`, expected u8"
        );
        let e = Config::from_toml_str("[hdc]\nnear_angle = -5\n", "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(":2:14: hdc.near_angle: "), "{e}");
        // never panics on text that is not a key, or on offsets inside a character (found
        // by tests/core_config.rs's proptest)
        for text in [
            "={®0=",
            "®=",
            "x = { ®b =",
            "[t]\n  k-1_a =",
            "k = 1, m",
            "ä = ü\n",
        ] {
            let _ = Config::from_toml_str(text, "p.toml");
        }
        let e = Config::from_toml_str("[ais]\nk1 = 0.9\n[eval\n", "h.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("config h.toml:3:"), "{e}");
        assert!(!e.contains("ais."), "a header error names no key: {e}");
    }

    #[test]
    fn round_trip() {
        let c = Config::default();
        assert_eq!(Config::from_toml_str(&c.to_toml_string(), "rt").unwrap(), c);
    }
}
