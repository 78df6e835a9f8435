//! Where epuckd's constants can differ from the paper's text, in one list.
//!
//! Every knob whose value the paper states (§3, §5.1–5.3, §6.4, Table 4), or on which it is
//! silent but has a closest reading, is a [`PaperKnob`]: its config key and the paper's value.
//! [`deviations`] compares a configuration with the list (the daemon's start-up log, the
//! experiments' `meta.json` and the report's "Constants that deviate" line are computed with
//! it), and `config/paper-literal.toml` / `config/paper-literal-evolve.toml` set every entry
//! to the paper's value (a test keeps the files and the list in step).

use std::fmt;

use serde::Serialize;

/// How the paper fixes a knob.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Basis {
    /// The text gives the value.
    Stated,
    /// The text is silent; the value is its closest reading.
    Silent,
}

/// Which configuration file holds the key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// The daemon's and the experiments' `Config` (`epuckd --config`, `experiments run
    /// --config`); the experiments' seeds GA reads its `[perception]`, `[rl]`, `[antibody]`
    /// and `[sim]` too.
    Config,
    /// `epuckd evolve --config` (`[ga]`, `[eval]`).
    Evolve,
}

/// One constant of the paper and its config key.
#[derive(Debug, Clone, Copy)]
pub struct PaperKnob {
    /// Dotted key from the file's root (`ais.k3`).
    pub key: &'static str,
    /// The paper's value, as a TOML literal (`0.0`, `false`, `"fixed"`).
    pub paper: &'static str,
    /// Stated or the closest reading of a silence.
    pub basis: Basis,
    /// The file it belongs to.
    pub scope: Scope,
    /// Where the paper says it (or what it leaves open), in a few words.
    pub source: &'static str,
}

const fn knob(
    scope: Scope,
    key: &'static str,
    paper: &'static str,
    basis: Basis,
    source: &'static str,
) -> PaperKnob {
    PaperKnob {
        key,
        paper,
        basis,
        scope,
        source,
    }
}

/// Every knob with a paper value. A deviation from the text is one of these set away from
/// `paper`; the defaults that do so are marked in `config/epuckd.toml`.
pub const PAPER_KNOBS: &[PaperKnob] = {
    use Basis::{Silent, Stated};
    use Scope::{Config, Evolve};
    &[
        knob(Config, "ais.b", "100.0", Stated, "§6.4: b = 100"),
        knob(Config, "ais.k1", "0.85", Stated, "§6.4: k1 = 0.85"),
        knob(Config, "ais.k2", "1.1", Stated, "§6.4: k2 = 1.10"),
        knob(Config, "ais.k3", "0.0", Stated, "§6.4: k3 = 0"),
        knob(
            Config,
            "ais.self_interaction",
            "false",
            Stated,
            "§5.2: α against the other antibodies",
        ),
        knob(
            Config,
            "ais.penalty_resets_counter",
            "false",
            Stated,
            "§5.3: a penalty while the count stays above 250 or 15",
        ),
        knob(
            Config,
            "ais.seeding.scaling",
            "\"fixed\"",
            Stated,
            "§5.1: P = E·μ / 20 for every antibody",
        ),
        knob(
            Config,
            "ais.seeding.p_floor",
            "0.0",
            Stated,
            "§5.1, §5.3: eq 4 clamped to [0, 1]",
        ),
        knob(
            Config,
            "ais.seeding.untested_random",
            "false",
            Stated,
            "§5.1: eq 4 for every evolved antibody",
        ),
        knob(
            Config,
            "ais.seeding.separate_ties",
            "false",
            Silent,
            "§5.2 says nothing of tied P: the first stage's argmax",
        ),
        knob(
            Config,
            "hdc.track_target",
            "false",
            Stated,
            "§3: the HDC wanders to find the target",
        ),
        knob(
            Config,
            "rl.ltl.obstacle_scale",
            "10.0",
            Stated,
            "Table 4 as printed: obstacle → obstacle −4…5 in the LTL",
        ),
        knob(
            Config,
            "perception.min_blob_px",
            "1",
            Silent,
            "§4.1 gives no minimum blob: any blue pixel",
        ),
        knob(
            Config,
            "sim.camera_range",
            "10.0",
            Silent,
            "Webots' camera has no range: the whole arena",
        ),
        knob(
            Evolve,
            "ga.stored_e",
            "\"uncapped\"",
            Stated,
            "§4.2: E is the final run's score, no cap",
        ),
        knob(
            Evolve,
            "eval.ltl.rl.ltl.obstacle_scale",
            "10.0",
            Stated,
            "Table 4 as printed: obstacle → obstacle −4…5 in the LTL",
        ),
        knob(
            Evolve,
            "eval.ltl.perception.min_blob_px",
            "1",
            Silent,
            "§4.1 gives no minimum blob: any blue pixel",
        ),
        knob(
            Evolve,
            "eval.sim.camera_range",
            "10.0",
            Silent,
            "Webots' camera has no range: the whole arena",
        ),
    ]
};

/// A knob of a configuration set away from the paper's value.
#[derive(Debug, Clone, PartialEq)]
pub struct Deviation {
    /// The knob.
    pub knob: PaperKnob,
    /// The configuration's value, as TOML (`0.03`).
    pub value: String,
}

impl fmt::Display for Deviation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let how = match self.knob.basis {
            Basis::Stated => "paper",
            Basis::Silent => "closest reading",
        };
        write!(
            f,
            "{} = {} ({how}: {}; {})",
            self.knob.key, self.value, self.knob.paper, self.knob.source
        )
    }
}

impl PartialEq for PaperKnob {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key && self.scope == other.scope
    }
}

/// The paper's value of `k` as a TOML value (`None`: not a TOML literal).
pub fn paper_value(k: &PaperKnob) -> Option<toml::Value> {
    let t: toml::Table = toml::from_str(&format!("v = {}", k.paper)).ok()?;
    t.get("v").cloned()
}

/// The value at dotted `key` under `root`.
pub fn lookup<'a>(root: &'a toml::Value, key: &str) -> Option<&'a toml::Value> {
    key.split('.').try_fold(root, |v, part| v.get(part))
}

/// Equal as configuration values: numbers by value (`10` = `10.0`), the rest exactly.
pub fn same_value(a: &toml::Value, b: &toml::Value) -> bool {
    let num = |v: &toml::Value| match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(x) => Some(*x),
        _ => None,
    };
    match (num(a), num(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// The knobs of `scope` that `cfg` (a whole `Config`, or `epuckd evolve`'s file) sets away
/// from the paper, in the list's order. A configuration that cannot be seen as TOML, or a
/// key it lacks, counts as a deviation with the value `?`, so nothing passes as literal
/// unseen.
pub fn deviations_in<T: Serialize>(cfg: &T, scope: Scope) -> Vec<Deviation> {
    let root = toml::Value::try_from(cfg).ok();
    PAPER_KNOBS
        .iter()
        .filter(|k| k.scope == scope)
        .filter_map(|k| {
            let v = root.as_ref().and_then(|r| lookup(r, k.key));
            let p = paper_value(k);
            match (v, p) {
                (Some(v), Some(p)) if same_value(v, &p) => None,
                (v, _) => Some(Deviation {
                    knob: *k,
                    value: v.map_or("?".into(), ToString::to_string),
                }),
            }
        })
        .collect()
}

/// The one log line for `deviations`: `constants that deviate from the paper's text: a; b`
/// (`None` when there are none).
pub fn log_line(deviations: &[Deviation]) -> Option<String> {
    (!deviations.is_empty()).then(|| {
        let list: Vec<String> = deviations.iter().map(ToString::to_string).collect();
        format!(
            "constants that deviate from the paper's text: {}",
            list.join("; ")
        )
    })
}

/// The knobs of the daemon's / experiments' configuration set away from the paper.
pub fn deviations(cfg: &crate::config::Config) -> Vec<Deviation> {
    deviations_in(cfg, Scope::Config)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn every_paper_value_is_toml_of_the_defaults_type() {
        let root = toml::Value::try_from(Config::default()).unwrap();
        for k in PAPER_KNOBS.iter().filter(|k| k.scope == Scope::Config) {
            let p = paper_value(k).unwrap_or_else(|| panic!("{}: paper value", k.key));
            let d = lookup(&root, k.key).unwrap_or_else(|| panic!("{}: not a key", k.key));
            assert_eq!(
                std::mem::discriminant(&p),
                std::mem::discriminant(d),
                "{}",
                k.key
            );
        }
    }

    /// The defaults deviate in exactly these knobs (docs/stl.md names them); k3 is the
    /// paper's.
    #[test]
    fn the_defaults_deviations() {
        let d: Vec<&str> = deviations(&Config::default())
            .iter()
            .map(|d| d.knob.key)
            .collect();
        assert_eq!(
            d,
            [
                "ais.penalty_resets_counter",
                "ais.seeding.p_floor",
                "ais.seeding.untested_random",
                "ais.seeding.separate_ties",
                "rl.ltl.obstacle_scale",
            ]
        );
    }

    #[test]
    fn one_changed_constant_is_named_with_the_papers_value() {
        let mut c = Config::default();
        c.ais.k3 = 0.03;
        let d = deviations(&c);
        let k3 = d.iter().find(|d| d.knob.key == "ais.k3").unwrap();
        assert_eq!(k3.to_string(), "ais.k3 = 0.03 (paper: 0.0; §6.4: k3 = 0)");
    }

    /// Each literal file sets every knob of its scope, to the paper's value: a knob added to
    /// the list without the file (or with a value the file does not carry) fails here.
    fn file_sets_every_knob(text: &str, name: &str, scope: Scope) {
        let raw: toml::Value = toml::from_str(text).unwrap();
        for k in PAPER_KNOBS.iter().filter(|k| k.scope == scope) {
            let p = paper_value(k).unwrap_or_else(|| panic!("{}: no paper value", k.key));
            let v = lookup(&raw, k.key).unwrap_or_else(|| panic!("{name} does not set {}", k.key));
            assert!(same_value(v, &p), "{name}: {} = {v}, paper {p}", k.key);
        }
    }

    #[test]
    fn paper_literal_files_agree_with_the_list() {
        let text = include_str!("../config/paper-literal.toml");
        file_sets_every_knob(text, "paper-literal.toml", Scope::Config);
        let cfg = Config::from_toml_str(text, "paper-literal.toml").unwrap();
        assert_eq!(deviations(&cfg), vec![]);
        file_sets_every_knob(
            include_str!("../config/paper-literal-evolve.toml"),
            "paper-literal-evolve.toml",
            Scope::Evolve,
        );
    }

    #[test]
    fn numbers_compare_by_value() {
        assert!(same_value(
            &toml::Value::Integer(10),
            &toml::Value::Float(10.0)
        ));
        assert!(!same_value(
            &toml::Value::Boolean(false),
            &toml::Value::Integer(0)
        ));
    }
}
