//! The one typed configuration, loaded from TOML (`config/epuckd.toml` documents every knob
//! with its default and the paper section it comes from).
//!
//! One section per area — `[perception]`, `[antibody]`, `[rl]`, `[ais]`, `[hdc]` — each a
//! struct with `#[serde(deny_unknown_fields, default)]`, so a missing key takes its default
//! and an unknown key is an error naming it. To add a section, add a field with a
//! `Default` type here (and its `validate` call in [`Config::validate`]).

use std::path::Path;

use serde::{Deserialize, Serialize};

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
    pub daemon: crate::daemon::DaemonConfig,
    /// The simulator (`--transport sim`, `experiments`): physics backend (`physics =
    /// "kinematic" | "rapier"`, docs/physics.md), IR and camera models. Every key defaulted.
    pub sim: epuck_sim::SimConfig,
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
    /// Not valid TOML, an unknown key or a wrongly typed value.
    #[error("config {origin}: line {line}: {msg}")]
    Parse {
        /// File path.
        origin: String,
        /// 1-based line (0 when unknown).
        line: usize,
        /// What is wrong, naming the key.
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
pub const SHIPPED_TOML: &str = include_str!("../config/epuckd.toml");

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
        let cfg: Config = toml::from_str(text).map_err(|e| {
            let (line, table) = match e.span() {
                Some(span) => {
                    let before = text.get(..span.start).unwrap_or(text);
                    (before.matches('\n').count() + 1, enclosing_table(before))
                }
                None => (0, None),
            };
            let mut msg = e.message().trim().replace('\n', " ");
            if let Some(t) = table {
                msg = format!("in [{t}]: {msg}");
            }
            ConfigError::Parse {
                origin: origin.to_string(),
                line,
                msg,
            }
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
        Ok(())
    }

    /// The configuration as TOML.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }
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
            s.contains("my.toml") && s.contains("kk2") && s.contains("[ais]"),
            "{s}"
        );
        assert!(s.contains("line 3"), "{s}");
        assert!(!s.contains('\n'));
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
    fn round_trip() {
        let c = Config::default();
        assert_eq!(Config::from_toml_str(&c.to_toml_string(), "rt").unwrap(), c);
    }
}
