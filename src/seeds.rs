//! The seeds file: the LTL antibody database that seeds the AIS (paper §5.1;
//! docs/algorithm.md §5.5).
//!
//! # Schema (`epuckd-seeds/1`)
//!
//! A JSON object with exactly these keys:
//!
//! | key | type | meaning |
//! |---|---|---|
//! | `format` | string | must be `"epuckd-seeds/1"` |
//! | `antigens` | integer | 8 (Table 1) or 9 (Table 11) |
//! | `world` | string | the LTL world the sets were evolved in (e.g. `"world1"`) |
//! | `limits` | string | `"table2"` or `"stl"` (§6.4 reduced limits): every antibody is checked against them |
//! | `rng_seed` | integer | the GA's RNG seed |
//! | `generations` | integer | generations the GA ran |
//! | `knobs` | object | the GA's configuration, free-form (kept for provenance, not interpreted) |
//! | `attempts` | array (optional, default `[]`) | every GA run made to get this file (§6.4: the GA is re-run with the next derived seed until the target is met), in order; the last one produced the sets. Each `{ "seed", "generations", "stop_reason", "T", "C", "met" }`: RNG seed, generations run, the criterion that stopped it (`stl_target`, `generation_limit`, …, or `max_generations`), the assessed mean ᴸT and ᴸC of its final generation, and whether it met the target |
//! | `sets` | array | the antibody sets (the paper's five), each an object: |
//! | `sets[i].T` | number ≥ 0 | LTL task time `ᴸTᵢ` of the robot the set came from, s |
//! | `sets[i].C` | integer ≥ 0 | LTL collisions `ᴸCᵢ` |
//! | `sets[i].antibodies` | array of `antigens` entries | entry `j` is the antibody for antigen `j`, or `null` when the robot never met antigen `j` in its final run |
//! | `…antibodies[j].antigen` | integer | must equal `j` |
//! | `…antibodies[j].U` | integer 0–5 | antibody type (Table 2) |
//! | `…antibodies[j].S` | integer | speed |
//! | `…antibodies[j].F`, `A`, `Rf`, `Ra` | integer or `null` | attributes; `null` exactly when the type does not use them |
//! | `…antibodies[j].D` | `"L"`, `"R"` or `null` | direction |
//! | `…antibodies[j].E` | number | the antibody's final LTL RL score `E_ij` (raw; P is derived at STL start by eqs 3, 4) |
//!
//! Example (one set shown, 8 entries per set):
//!
//! ```json
//! { "format": "epuckd-seeds/1", "antigens": 8, "world": "world1", "limits": "stl",
//!   "rng_seed": 42, "generations": 17, "knobs": { "populations": 5, "size": 10 },
//!   "sets": [ { "T": 312.4, "C": 21,
//!               "antibodies": [ { "antigen": 0, "U": 1, "S": 305, "F": 50, "A": 90,
//!                                 "D": null, "Rf": 30, "Ra": 40, "E": 57.0 }, null, … ] } ] }
//! ```
//!
//! Loading validates everything; each error is one line naming the file, the field path
//! (`sets[2].antibodies[5].S`) and the offending value. Saving writes a temporary file in the
//! same directory and renames it over the target.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::antibody::{Antibody, AntibodyType, Direction, LimitsKind};
use crate::antigen::AntigenScheme;

/// The format tag of this version.
pub const FORMAT: &str = "epuckd-seeds/1";

/// The seeds path that names the shipped seeds built into the binary (`seeds = "builtin"`,
/// the default): the `config/seeds.json` of the source tree the binary was built from.
pub const BUILTIN: &str = "builtin";

/// The shipped seeds file, embedded at build time.
pub const SHIPPED_JSON: &str = include_str!("../config/seeds.json");

/// One antibody of a set with its final LTL RL score.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(into = "SeedAntibodyRepr")]
#[serde(try_from = "SeedAntibodyRepr")]
pub struct SeedAntibody {
    /// The antigen it answers (its index in the set).
    pub antigen: u8,
    /// The behaviour.
    pub antibody: Antibody,
    /// Final LTL RL score `E_ij` (§5.1).
    pub e: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct SeedAntibodyRepr {
    antigen: u8,
    U: AntibodyType,
    S: u16,
    F: Option<u16>,
    A: Option<u16>,
    D: Option<Direction>,
    Rf: Option<u16>,
    Ra: Option<u16>,
    E: f64,
}

impl From<SeedAntibody> for SeedAntibodyRepr {
    fn from(s: SeedAntibody) -> Self {
        let a = s.antibody;
        SeedAntibodyRepr {
            antigen: s.antigen,
            U: a.u,
            S: a.s,
            F: a.f,
            A: a.a,
            D: a.d,
            Rf: a.rf,
            Ra: a.ra,
            E: s.e,
        }
    }
}

impl TryFrom<SeedAntibodyRepr> for SeedAntibody {
    type Error = String;
    fn try_from(r: SeedAntibodyRepr) -> Result<Self, String> {
        Ok(SeedAntibody {
            antigen: r.antigen,
            antibody: Antibody {
                u: r.U,
                s: r.S,
                f: r.F,
                a: r.A,
                d: r.D,
                rf: r.Rf,
                ra: r.Ra,
            },
            e: r.E,
        })
    }
}

/// One antibody set: the behaviours of one evolved robot, with its LTL time and collisions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeedSet {
    /// LTL task time `ᴸTᵢ`, s.
    #[serde(rename = "T")]
    pub t: f64,
    /// LTL collisions `ᴸCᵢ`.
    #[serde(rename = "C")]
    pub c: u32,
    /// One entry per antigen, `None` when never met.
    pub antibodies: Vec<Option<SeedAntibody>>,
}

/// The whole seeds file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeedsFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// Antigen scheme of every set.
    pub antigens: AntigenScheme,
    /// LTL world name.
    pub world: String,
    /// Limits the antibodies obey.
    pub limits: LimitsKind,
    /// The GA's RNG seed.
    pub rng_seed: u64,
    /// Generations the GA ran.
    pub generations: u32,
    /// The GA's knobs (free-form object).
    pub knobs: Value,
    /// Every GA run made to get this file, in order; the last one is the run the sets come
    /// from (§6.4 re-runs). Empty in files written before attempts were recorded.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub attempts: Vec<GaAttempt>,
    /// The sets.
    pub sets: Vec<SeedSet>,
}

/// One GA run made while evolving a seeds file (§6.4: the GA is re-run until its final
/// generation meets the target).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaAttempt {
    /// The run's RNG seed.
    pub seed: u64,
    /// Generations it ran.
    pub generations: u32,
    /// The criterion that stopped it (`stl_target`, `generation_limit`, …), or
    /// `max_generations` when a generation cap ended it.
    pub stop_reason: String,
    /// Assessed mean ᴸT of its final generation, s.
    #[serde(rename = "T")]
    pub t: f64,
    /// Assessed mean ᴸC of its final generation.
    #[serde(rename = "C")]
    pub c: f64,
    /// Whether it met the target it was run for.
    pub met: bool,
}

/// A seeds file that cannot be read, parsed, validated or written.
#[derive(Debug, thiserror::Error)]
pub enum SeedsError {
    /// The file could not be read.
    #[error("seeds file {origin}: cannot read: {source}")]
    Read {
        /// File path.
        origin: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not JSON (truncated, bad syntax).
    #[error("seeds file {origin}: invalid JSON at line {line}, column {column}: {msg}")]
    Syntax {
        /// File path.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What serde_json said.
        msg: String,
    },
    /// A field has the wrong type or an invalid value.
    #[error("seeds file {origin}: {field}: {msg}")]
    Field {
        /// File path.
        origin: String,
        /// Field path, e.g. `sets[2].antibodies[5].S`.
        field: String,
        /// What is wrong, including the value.
        msg: String,
    },
    /// The file could not be written.
    #[error("seeds file {origin}: cannot write: {source}")]
    Write {
        /// File path.
        origin: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

impl SeedsError {
    /// The field path, for [`SeedsError::Field`].
    pub fn field(&self) -> Option<&str> {
        match self {
            SeedsError::Field { field, .. } => Some(field),
            _ => None,
        }
    }
}

struct Ctx<'a> {
    origin: &'a str,
}

impl Ctx<'_> {
    fn err(&self, field: impl Into<String>, msg: impl Into<String>) -> SeedsError {
        SeedsError::Field {
            origin: self.origin.to_string(),
            field: field.into(),
            msg: msg.into(),
        }
    }

    fn object<'v>(&self, v: &'v Value, path: &str) -> Result<&'v Map<String, Value>, SeedsError> {
        v.as_object().ok_or_else(|| {
            self.err(
                path_or_root(path),
                format!("expected an object, got {}", brief(v)),
            )
        })
    }

    /// Deserialize `obj[key]`; the error names `path.key` and the value.
    fn take<T: serde::de::DeserializeOwned>(
        &self,
        obj: &Map<String, Value>,
        path: &str,
        key: &str,
    ) -> Result<T, SeedsError> {
        let p = join(path, key);
        let v = obj.get(key).ok_or_else(|| self.err(&p, "missing field"))?;
        T::deserialize(v).map_err(|e| self.err(&p, format!("{e} (value: {})", brief(v))))
    }

    fn only(&self, obj: &Map<String, Value>, path: &str, keys: &[&str]) -> Result<(), SeedsError> {
        match obj.keys().find(|k| !keys.contains(&k.as_str())) {
            Some(k) => Err(self.err(
                join(path, k),
                format!("unknown field, expected one of {}", keys.join(", ")),
            )),
            None => Ok(()),
        }
    }
}

fn path_or_root(p: &str) -> String {
    if p.is_empty() {
        "(top level)".into()
    } else {
        p.into()
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn brief(v: &Value) -> String {
    let s = v.to_string();
    if s.len() > 40 {
        format!(
            "{}…",
            &s[..s.char_indices().nth(40).map_or(s.len(), |(i, _)| i)]
        )
    } else {
        s
    }
}

impl SeedsFile {
    /// Read and validate a seeds file.
    /// The path [`BUILTIN`] reads the shipped seeds built into the binary.
    pub fn load(path: &Path) -> Result<SeedsFile, SeedsError> {
        if path == Path::new(BUILTIN) {
            return Self::shipped();
        }
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SeedsError::Read {
            origin: origin.clone(),
            source,
        })?;
        Self::from_json_str(&text, &origin)
    }

    /// The shipped seeds built into the binary ([`SHIPPED_JSON`]).
    pub fn shipped() -> Result<SeedsFile, SeedsError> {
        Self::from_json_str(SHIPPED_JSON, "built-in seeds (config/seeds.json)")
    }

    /// Parse and validate seeds JSON; `origin` names the source in errors.
    pub fn from_json_str(text: &str, origin: &str) -> Result<SeedsFile, SeedsError> {
        let v: Value = serde_json::from_str(text).map_err(|e| SeedsError::Syntax {
            origin: origin.to_string(),
            line: e.line(),
            column: e.column(),
            msg: strip_position(&e.to_string()),
        })?;
        let cx = Ctx { origin };
        let top = cx.object(&v, "")?;
        cx.only(
            top,
            "",
            &[
                "format",
                "antigens",
                "world",
                "limits",
                "rng_seed",
                "generations",
                "knobs",
                "attempts",
                "sets",
            ],
        )?;
        let format: String = cx.take(top, "", "format")?;
        if format != FORMAT {
            return Err(cx.err("format", format!("{format:?} is not {FORMAT:?}")));
        }
        let antigens: AntigenScheme = cx.take(top, "", "antigens")?;
        let world: String = cx.take(top, "", "world")?;
        let limits: LimitsKind = cx.take(top, "", "limits")?;
        let rng_seed: u64 = cx.take(top, "", "rng_seed")?;
        let generations: u32 = cx.take(top, "", "generations")?;
        let knobs: Value = cx.take(top, "", "knobs")?;
        cx.object(&knobs, "knobs")?;
        let attempts: Vec<GaAttempt> = match top.get("attempts") {
            None => Vec::new(),
            Some(_) => cx.take(top, "", "attempts")?,
        };
        let sets_v: Vec<Value> = cx.take(top, "", "sets")?;
        if sets_v.is_empty() {
            return Err(cx.err("sets", "must hold at least one antibody set, got []"));
        }
        let mut sets = Vec::with_capacity(sets_v.len());
        for (i, sv) in sets_v.iter().enumerate() {
            let sp = format!("sets[{i}]");
            let so = cx.object(sv, &sp)?;
            cx.only(so, &sp, &["T", "C", "antibodies"])?;
            let t: f64 = cx.take(so, &sp, "T")?;
            let c: u32 = cx.take(so, &sp, "C")?;
            let abs_v: Vec<Value> = cx.take(so, &sp, "antibodies")?;
            let mut antibodies = Vec::with_capacity(abs_v.len());
            for (j, av) in abs_v.iter().enumerate() {
                let ap = format!("{sp}.antibodies[{j}]");
                if av.is_null() {
                    antibodies.push(None);
                    continue;
                }
                let ao = cx.object(av, &ap)?;
                cx.only(
                    ao,
                    &ap,
                    &["antigen", "U", "S", "F", "A", "D", "Rf", "Ra", "E"],
                )?;
                let antigen: u8 = cx.take(ao, &ap, "antigen")?;
                let antibody = Antibody {
                    u: cx.take(ao, &ap, "U")?,
                    s: cx.take(ao, &ap, "S")?,
                    f: cx.take_opt(ao, &ap, "F")?,
                    a: cx.take_opt(ao, &ap, "A")?,
                    d: cx.take_opt(ao, &ap, "D")?,
                    rf: cx.take_opt(ao, &ap, "Rf")?,
                    ra: cx.take_opt(ao, &ap, "Ra")?,
                };
                let e: f64 = cx.take(ao, &ap, "E")?;
                antibodies.push(Some(SeedAntibody {
                    antigen,
                    antibody,
                    e,
                }));
            }
            sets.push(SeedSet { t, c, antibodies });
        }
        let file = SeedsFile {
            format,
            antigens,
            world,
            limits,
            rng_seed,
            generations,
            knobs,
            attempts,
            sets,
        };
        file.validate_in(origin)?;
        Ok(file)
    }

    /// Check values and limits (also run by [`Self::load`] and [`Self::save`]).
    pub fn validate(&self) -> Result<(), SeedsError> {
        self.validate_in("(in memory)")
    }

    fn validate_in(&self, origin: &str) -> Result<(), SeedsError> {
        let cx = Ctx { origin };
        if self.format != FORMAT {
            return Err(cx.err("format", format!("{:?} is not {FORMAT:?}", self.format)));
        }
        if self.sets.is_empty() {
            return Err(cx.err("sets", "must hold at least one antibody set, got []"));
        }
        let y = self.antigens.count();
        let limits = self.limits.limits();
        for (i, s) in self.sets.iter().enumerate() {
            let sp = format!("sets[{i}]");
            if !(s.t.is_finite() && s.t >= 0.0) {
                return Err(cx.err(
                    format!("{sp}.T"),
                    format!("{} must be a finite time ≥ 0", s.t),
                ));
            }
            if s.antibodies.len() != y {
                return Err(cx.err(
                    format!("{sp}.antibodies"),
                    format!(
                        "has {} entries, expected {y} (antigens = {y})",
                        s.antibodies.len()
                    ),
                ));
            }
            for (j, a) in s.antibodies.iter().enumerate() {
                let Some(a) = a else { continue };
                let ap = format!("{sp}.antibodies[{j}]");
                if usize::from(a.antigen) != j {
                    return Err(cx.err(
                        format!("{ap}.antigen"),
                        format!("{} does not match its position {j}", a.antigen),
                    ));
                }
                if !a.e.is_finite() {
                    return Err(
                        cx.err(format!("{ap}.E"), format!("{} is not a finite number", a.e))
                    );
                }
                a.antibody.validate(&limits).map_err(|e| {
                    let attr = e.attr();
                    cx.err(
                        format!("{ap}.{attr}"),
                        format!("{e} ({:?} limits)", self.limits),
                    )
                })?;
            }
        }
        Ok(())
    }

    /// Validate, then write atomically (temporary file in the same directory, then rename).
    pub fn save(&self, path: &Path) -> Result<(), SeedsError> {
        let origin = path.display().to_string();
        self.validate_in(&origin)?;
        let werr = |source| SeedsError::Write {
            origin: origin.clone(),
            source,
        };
        let mut text =
            serde_json::to_string_pretty(self).map_err(|e| werr(std::io::Error::other(e)))?;
        text.push('\n');
        crate::atomic::write(path, text.as_bytes()).map_err(werr)
    }

    /// Serialize to pretty JSON.
    pub fn to_json_string(&self) -> String {
        // Serialization of these plain types cannot fail (no maps with non-string keys).
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

/// How φ of eq 4 scales `E_ij μ_i` into a paratope value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Eq4Scaling {
    /// `P_ij = E_ij μ_i / φ` with the one constant φ = `ais.phi` (20), clamped to
    /// `[p_min, p_max]`: the paper's text and the default. Every product above φ becomes
    /// P = 1; the tie is then broken by the unclamped product (see
    /// [`SeedsFile::initial_paratope`]), so the antigen starts with its largest `E μ` while
    /// the others stay close behind.
    #[default]
    Fixed,
    /// `P_ij = E_ij μ_i / φ_j` with `φ_j = max_i E_ij μ_i` of antigen `j`'s column: the
    /// column's best antibody starts at `p_max`, the others in proportion, so no product is
    /// clamped. Measured worse (the best antibody dominates its column and the idiotypic
    /// network rarely changes it; docs/ltl.md).
    PerAntigen,
    /// `P_ij = E_ij μ_i / φ_F` with `φ_F = max_ij E_ij μ_i` over the whole file: the paper's
    /// own reason for φ = 20 (§5.1: "the maximum value E_ij μ_i can take is approximately
    /// 20") applied to this file's products, so the file's best antibody starts at `p_max`,
    /// nothing is clamped, and columns keep their relative scale.
    FileMax,
}

/// `[ais.seeding]`: how a seeds file becomes the initial paratope matrix (eqs 3, 4; where the
/// paper is silent or its text loses the ranking, each deviation is a knob whose paper value
/// is named).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SeedingConfig {
    /// φ of eq 4: one constant (`fixed`, the paper and the default), each antigen's largest
    /// `E μ` (`per_antigen`) or the file's largest `E μ` (`file_max`).
    pub scaling: Eq4Scaling,
    /// Lowest seeded P (paper: 0, the clamp of §5.3). Eq 6 rescales a column
    /// multiplicatively, so a P of exactly 0 stays 0 until that antibody is itself scored,
    /// and the first stage never picks it while any other P of its antigen is above 0: an
    /// evolved antibody with `E ≤ 0` (replaced, or never used in the robot's final run)
    /// would be dead from the start. With a floor it starts last but alive. Default 0.05.
    pub p_floor: f64,
    /// When no antibody of an antigen carries information (every entry null or `E = 0`: none
    /// acted in its robot's final run), give the column random P in
    /// `[random_p_min, random_p_max)`, as for null antibodies and unseeded systems, instead
    /// of eq 4's all-equal values (default true; false is the paper's text).
    pub untested_random: bool,
    /// Tell tied P apart within an antigen (clamped at 1, or floored): by the unclamped
    /// `E μ`, then E, then at random, separated by [`TIE_STEP`] per rank (default true). The
    /// paper is silent on ties; its closest reading is `false`: tied P stay equal and the
    /// first stage's argmax takes the lowest set index (docs/algorithm.md §6.2 item 8).
    pub separate_ties: bool,
}

impl Default for SeedingConfig {
    fn default() -> Self {
        SeedingConfig {
            scaling: Eq4Scaling::Fixed,
            p_floor: 0.05,
            untested_random: true,
            separate_ties: true,
        }
    }
}

impl SeedingConfig {
    /// The paper's text: fixed φ, no floor, untested columns as eq 4 gives them, ties left
    /// to the first stage's argmax.
    pub fn paper() -> SeedingConfig {
        SeedingConfig {
            scaling: Eq4Scaling::Fixed,
            p_floor: 0.0,
            untested_random: false,
            separate_ties: false,
        }
    }
}

/// The constants of eqs 3 and 4 the seeding needs (from `[ais]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eq4Params {
    /// ρ of eq 2 inside eq 3 (8).
    pub rho: f64,
    /// φ of eq 4 (20), used by [`Eq4Scaling::Fixed`].
    pub phi: f64,
    /// Lowest P (0).
    pub p_min: f64,
    /// Highest P (1).
    pub p_max: f64,
    /// Random P range for untested columns (0.25, 0.75).
    pub random_p: (f64, f64),
}

/// Where an initial P came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PSource {
    /// Eq 4.
    Eq4,
    /// Eq 4 gave less than the floor.
    Floor,
    /// The antigen's column carried no information: random.
    Untested,
}

/// One seeded paratope value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeededP {
    /// The initial `P_ij`.
    pub p: f64,
    /// How it was obtained.
    pub source: PSource,
    /// Its value before ties were separated.
    pub untied: f64,
}

/// What decided which antibody an antigen starts with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Decided {
    /// The highest P, alone (or the antigen has one antibody).
    P,
    /// Tied P (clamped or floored), the larger unclamped `E μ`.
    Product,
    /// Tied P and `E μ`, the larger E.
    E,
    /// Tied on all of them: the random draw (differs from trial to trial).
    Random,
    /// No antibody of the antigen acted in the final LTL run: random P.
    Untested,
    /// Tied P left tied (`separate_ties = false`): the lowest set index, as the first
    /// stage's argmax breaks ties.
    Index,
}

/// The antibody one antigen starts with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StartingAntibody {
    /// The set it comes from.
    pub set: usize,
    /// The antibody.
    pub antibody: Antibody,
    /// Its final LTL E.
    pub e: f64,
    /// Its initial P.
    pub p: f64,
    /// The runner-up's initial P, if any.
    pub runner_up: Option<f64>,
    /// What made it the first choice.
    pub decided: Decided,
}

/// The step by which tied P values are separated (far below any RL score of Table 4).
pub const TIE_STEP: f64 = 1e-6;

impl SeedsFile {
    /// Eq 3: the relative fitness `μ_i = 1 / (f_i Σ_k 1/f_k)` of each set, `f_i = T_i + ρ C_i`.
    pub fn relative_fitness(&self, rho: f64) -> Result<Vec<f64>, SeedsError> {
        let cx = Ctx {
            origin: "(in memory)",
        };
        let f: Vec<f64> = self
            .sets
            .iter()
            .map(|s| s.t + rho * f64::from(s.c))
            .collect();
        if let Some((i, x)) = f
            .iter()
            .enumerate()
            .find(|(_, x)| !(x.is_finite() && **x > 0.0))
        {
            return Err(cx.err(
                format!("sets[{i}]"),
                format!("absolute fitness T + ρC = {x} must be > 0 for eq 3"),
            ));
        }
        let inv: f64 = f.iter().map(|x| 1.0 / x).sum();
        Ok(f.iter().map(|x| 1.0 / (x * inv)).collect())
    }

    /// The largest product `E_ij μ_i` of the file (eqs 3, 4): what φ must be for no seeded P
    /// to start clamped at 1. The paper's files give "approximately 20" (§5.1), hence its
    /// φ = 20. `-∞` for a file without antibodies.
    pub fn largest_e_mu(&self, rho: f64) -> Result<f64, SeedsError> {
        Ok(self.largest_e_mu_with(&self.relative_fitness(rho)?))
    }

    fn largest_e_mu_with(&self, mu: &[f64]) -> f64 {
        self.sets
            .iter()
            .zip(mu)
            .flat_map(|(s, &mu_i)| s.antibodies.iter().flatten().map(move |a| a.e * mu_i))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The initial paratope `P[set][antigen]` of a seeded network (eqs 3, 4 with
    /// `knobs`); `None` for null antibodies, which the network replaces by random ones.
    ///
    /// Within each antigen, antibodies with equal P are told apart — by the unclamped
    /// `E μ`, then by `E`, then at random with `rng`, never by their set index — and
    /// separated by [`TIE_STEP`] per rank, so the first stage's argmax never falls back on
    /// the index at the start. `rng` is drawn from the same number of times whatever the
    /// values (one draw per antibody, then one per antibody of an untested column).
    pub fn initial_paratope<R: rand::Rng + ?Sized>(
        &self,
        eq: &Eq4Params,
        knobs: &SeedingConfig,
        rng: &mut R,
    ) -> Result<Vec<Vec<Option<SeededP>>>, SeedsError> {
        use rand::RngExt;
        let mu = self.relative_fitness(eq.rho)?;
        let (v, y) = (self.sets.len(), self.antigens.count());
        let floor = knobs.p_floor.clamp(eq.p_min, eq.p_max);
        let mut out: Vec<Vec<Option<SeededP>>> = vec![vec![None; y]; v];
        let file_max = {
            let m = self.largest_e_mu_with(&mu);
            if m > 0.0 {
                m / eq.p_max.max(f64::MIN_POSITIVE)
            } else {
                eq.phi
            }
        };
        let keys: Vec<Vec<u64>> = (0..v)
            .map(|_| (0..y).map(|_| rng.random::<u64>()).collect())
            .collect();
        for j in 0..y {
            let members: Vec<(usize, f64, f64)> = (0..v)
                .filter_map(|i| {
                    self.sets[i]
                        .antibodies
                        .get(j)
                        .copied()
                        .flatten()
                        .map(|a| (i, a.e, a.e * mu[i]))
                })
                .collect();
            if members.is_empty() {
                continue;
            }
            if knobs.untested_random && members.iter().all(|m| m.1 == 0.0) {
                let (lo, hi) = eq.random_p;
                for &(i, _, _) in &members {
                    let p = if hi > lo {
                        rng.random_range(lo..hi)
                    } else {
                        lo
                    };
                    out[i][j] = Some(SeededP {
                        p,
                        source: PSource::Untested,
                        untied: p,
                    });
                }
                continue;
            }
            let phi = match knobs.scaling {
                Eq4Scaling::Fixed => eq.phi,
                Eq4Scaling::FileMax => file_max,
                Eq4Scaling::PerAntigen => {
                    let m = members
                        .iter()
                        .map(|m| m.2)
                        .fold(f64::NEG_INFINITY, f64::max);
                    if m > 0.0 {
                        m / eq.p_max.max(f64::MIN_POSITIVE)
                    } else {
                        eq.phi
                    }
                }
            };
            let mut vals: Vec<(usize, f64, f64, f64, PSource)> = members
                .iter()
                .map(|&(i, e, prod)| {
                    let p = (prod / phi).clamp(eq.p_min, eq.p_max);
                    if p < floor {
                        (i, floor, prod, e, PSource::Floor)
                    } else {
                        (i, p, prod, e, PSource::Eq4)
                    }
                })
                .collect();
            // Best first: P, then the unclamped product, then E, then the random key.
            vals.sort_by(|a, b| {
                b.1.total_cmp(&a.1)
                    .then(b.2.total_cmp(&a.2))
                    .then(b.3.total_cmp(&a.3))
                    .then(keys[b.0][j].cmp(&keys[a.0][j]))
            });
            let untied: Vec<f64> = vals.iter().map(|x| x.1).collect();
            let mut k = 0;
            while knobs.separate_ties && k < vals.len() {
                let mut n = 1;
                while k + n < vals.len() && vals[k + n].1 == vals[k].1 {
                    n += 1;
                }
                let base = vals[k].1;
                let up = base + (n as f64 - 1.0) * TIE_STEP <= eq.p_max;
                for r in 0..n {
                    let x = &mut vals[k + r];
                    x.1 = if up {
                        base + (n - 1 - r) as f64 * TIE_STEP
                    } else {
                        base - r as f64 * TIE_STEP
                    };
                }
                k += n;
            }
            for ((i, p, _, _, source), untied) in vals.into_iter().zip(untied) {
                out[i][j] = Some(SeededP { p, source, untied });
            }
        }
        Ok(out)
    }

    /// For each antigen, the antibody the first stage picks at the start (the highest
    /// initial P, [`Self::initial_paratope`]) and what decided it. `None` for an antigen whose
    /// antibodies are all null (the network draws random ones).
    pub fn starting_antibodies<R: rand::Rng + ?Sized>(
        &self,
        eq: &Eq4Params,
        knobs: &SeedingConfig,
        rng: &mut R,
    ) -> Result<Vec<Option<StartingAntibody>>, SeedsError> {
        let p = self.initial_paratope(eq, knobs, rng)?;
        let mu = self.relative_fitness(eq.rho)?;
        Ok((0..self.antigens.count())
            .map(|j| {
                let mut col: Vec<(usize, SeededP, SeedAntibody)> = (0..p.len())
                    .filter_map(|i| {
                        let a = self.sets[i].antibodies.get(j).copied().flatten()?;
                        p[i][j].map(|x| (i, x, a))
                    })
                    .collect();
                col.sort_by(|a, b| b.1.p.total_cmp(&a.1.p));
                let (i, top, a) = *col.first()?;
                let second = col.get(1);
                let decided = match second {
                    _ if top.source == PSource::Untested => Decided::Untested,
                    None => Decided::P,
                    Some(&(_, s, _)) if s.untied != top.untied => Decided::P,
                    Some(_) if !knobs.separate_ties => Decided::Index,
                    Some(&(k, _, b)) if b.e * mu[k] != a.e * mu[i] => Decided::Product,
                    Some(&(_, _, b)) if b.e != a.e => Decided::E,
                    Some(_) => Decided::Random,
                };
                Some(StartingAntibody {
                    set: i,
                    antibody: a.antibody,
                    e: a.e,
                    p: top.p,
                    runner_up: second.map(|x| x.1.p),
                    decided,
                })
            })
            .collect())
    }

    /// A Markdown table of [`Self::starting_antibodies`]: antigen, set, antibody, E, P, the
    /// runner-up's P and what decided.
    pub fn starting_table<R: rand::Rng + ?Sized>(
        &self,
        eq: &Eq4Params,
        knobs: &SeedingConfig,
        rng: &mut R,
    ) -> Result<String, SeedsError> {
        use std::fmt::Write as _;
        let rows = self.starting_antibodies(eq, knobs, rng)?;
        let mut out = String::from(
            "| antigen | set | antibody | E | P | runner-up P | decided by |\n|---|---|---|---|---|---|---|\n",
        );
        for (j, r) in rows.iter().enumerate() {
            match r {
                None => {
                    let _ = writeln!(out, "| {j} | - | (all null: random) | - | - | - | - |");
                }
                Some(r) => {
                    let _ = writeln!(
                        out,
                        "| {j} | {} | {} | {:.0} | {:.3} | {} | {} |",
                        r.set,
                        r.antibody,
                        r.e,
                        r.p,
                        r.runner_up.map_or("-".into(), |x| format!("{x:.3}")),
                        match r.decided {
                            Decided::P => "P",
                            Decided::Product => "E·μ (tied P)",
                            Decided::E => "E (tied P, E·μ)",
                            Decided::Random => "random (full tie)",
                            Decided::Untested => "random (untested antigen)",
                            Decided::Index => "set index (ties kept)",
                        }
                    );
                }
            }
        }
        Ok(out)
    }
}

impl Ctx<'_> {
    fn take_opt<T: serde::de::DeserializeOwned>(
        &self,
        obj: &Map<String, Value>,
        path: &str,
        key: &str,
    ) -> Result<Option<T>, SeedsError> {
        match obj.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(_) => self.take(obj, path, key).map(Some),
        }
    }
}

fn strip_position(msg: &str) -> String {
    match msg.rfind(" at line ") {
        Some(i) => msg[..i].to_string(),
        None => msg.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn sample() -> SeedsFile {
        let ab = |j: u8| SeedAntibody {
            antigen: j,
            antibody: Antibody {
                u: AntibodyType::ForwardTurn,
                s: 100 + u16::from(j),
                f: None,
                a: Some(50),
                d: Some(Direction::R),
                rf: None,
                ra: None,
            },
            e: f64::from(j) * 3.0 - 4.0,
        };
        SeedsFile {
            format: FORMAT.into(),
            antigens: AntigenScheme::Eight,
            world: "world1".into(),
            limits: LimitsKind::Stl,
            rng_seed: 42,
            generations: 7,
            knobs: serde_json::json!({"populations": 5}),
            attempts: vec![GaAttempt {
                seed: 42,
                generations: 7,
                stop_reason: "stl_target".into(),
                t: 301.0,
                c: 11.5,
                met: true,
            }],
            sets: (0..5)
                .map(|i| SeedSet {
                    t: 300.0 + f64::from(i),
                    c: 10 + i,
                    antibodies: (0..8u8)
                        .map(|j| if i == 4 && j == 6 { None } else { Some(ab(j)) })
                        .collect(),
                })
                .collect(),
        }
    }

    #[test]
    fn json_round_trip_and_serde_agree() {
        let f = sample();
        let text = f.to_json_string();
        let back = SeedsFile::from_json_str(&text, "mem").unwrap();
        assert_eq!(back, f);
        let via_serde: SeedsFile = serde_json::from_str(&text).unwrap();
        assert_eq!(via_serde, f);
        assert!(text.contains("\"Rf\": null"));
    }

    #[test]
    fn unknown_field_is_named() {
        let text = sample()
            .to_json_string()
            .replace("\"generations\"", "\"generatons\"");
        let e = SeedsFile::from_json_str(&text, "x.json").unwrap_err();
        assert_eq!(e.field(), Some("generatons"), "{e}");
    }

    fn two_sets(t: [f64; 2], e: [[f64; 8]; 2]) -> SeedsFile {
        let mut f = sample();
        f.sets.truncate(2);
        for (i, s) in f.sets.iter_mut().enumerate() {
            s.t = t[i];
            s.c = 0;
            for (j, a) in s.antibodies.iter_mut().enumerate() {
                let mut x = sample().sets[0].antibodies[j].unwrap();
                x.e = e[i][j];
                *a = Some(x);
            }
        }
        f
    }

    const EQ: Eq4Params = Eq4Params {
        rho: 8.0,
        phi: 20.0,
        p_min: 0.0,
        p_max: 1.0,
        random_p: (0.25, 0.75),
    };

    fn p_of(f: &SeedsFile, knobs: &SeedingConfig, seed: u64) -> Vec<Vec<f64>> {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        f.initial_paratope(&EQ, knobs, &mut rng)
            .unwrap()
            .iter()
            .map(|r| r.iter().map(|x| x.unwrap().p).collect())
            .collect()
    }

    #[test]
    fn eq3_eq4_by_hand_and_ties_never_by_index() {
        // f = 100, 300 → μ = 0.75, 0.25 (eq 3).
        let f = two_sets(
            [100.0, 300.0],
            [
                [40.0, 100.0, 0.0, -5.0, 8.0, 0.0, 0.0, 0.0],
                [40.0, 100.0, 0.0, 0.0, 40.0, 0.0, 0.0, 0.0],
            ],
        );
        let mu = f.relative_fitness(8.0).unwrap();
        assert!((mu[0] - 0.75).abs() < 1e-12 && (mu[1] - 0.25).abs() < 1e-12);
        // The largest E μ: antigen 1 of set 0, 100 × 0.75.
        assert!((f.largest_e_mu(8.0).unwrap() - 75.0).abs() < 1e-12);
        // The paper's text, ties left to the first stage's argmax: antigen 1's E μ = 75, 25
        // both clamp to 1 and stay tied; antigen 3's 0 and 0 too.
        let literal = p_of(&f, &SeedingConfig::paper(), 1);
        assert_eq!((literal[0][1], literal[1][1]), (1.0, 1.0));
        assert_eq!((literal[0][3], literal[1][3]), (0.0, 0.0));
        assert!((literal[1][0] - 0.5).abs() < 1e-12);
        let paper = p_of(
            &f,
            &SeedingConfig {
                separate_ties: true,
                ..SeedingConfig::paper()
            },
            1,
        );
        // antigen 0: E μ = 30, 10 → P = clamp(1.5) = 1, 0.5.
        assert_eq!(paper[0][0], 1.0);
        assert!((paper[1][0] - 0.5).abs() < 1e-12);
        // antigen 1: E μ = 75, 25 both clamp to 1: the tie goes to the larger E μ (set 0),
        // the other one step below.
        assert_eq!(paper[0][1], 1.0);
        assert_eq!(paper[1][1], 1.0 - TIE_STEP);
        // antigen 4: E μ = 6 vs 10 → 0.3 < 0.5: set 1 first although set 0 is fitter.
        assert!((paper[0][4] - 0.3).abs() < 1e-12 && (paper[1][4] - 0.5).abs() < 1e-12);
        // antigen 3 (paper): 0 vs 0 (E = −5 clamps): the tie goes to the larger E μ, set 1.
        assert!(paper[1][3] > paper[0][3]);
        // antigen 2 (paper): untested column stays 0, tie separated at random.
        assert!(paper[0][2] != paper[1][2] && paper[0][2].max(paper[1][2]) <= TIE_STEP);

        let ours = p_of(
            &f,
            &SeedingConfig {
                scaling: Eq4Scaling::PerAntigen,
                ..SeedingConfig::default()
            },
            1,
        );
        // per antigen: φ_0 = 30 → 1, 1/3.
        assert_eq!(ours[0][0], 1.0);
        assert!((ours[1][0] - 1.0 / 3.0).abs() < 1e-12);
        // φ_1 = 75 → 1, 1/3: no clamp, no tie.
        assert!((ours[1][1] - 1.0 / 3.0).abs() < 1e-12);
        // antigen 3: floor 0.05 for both, set 1 (E μ = 0 > −3.75) one step above.
        assert_eq!(ours[0][3], 0.05);
        assert_eq!(ours[1][3], 0.05 + TIE_STEP);
        // antigen 2: untested → random in [0.25, 0.75).
        for row in &ours {
            assert!((0.25..0.75).contains(&row[2]), "{}", row[2]);
        }

        let file = p_of(
            &f,
            &SeedingConfig {
                scaling: Eq4Scaling::FileMax,
                ..SeedingConfig::default()
            },
            1,
        );
        // φ_F = 75, the file's largest E μ (antigen 1, set 0): 1 and 1/3 there; antigen 0
        // keeps its smaller scale (30 / 75 = 0.4, 10 / 75); antigen 4: 6 / 75 = 0.08 and
        // 10 / 75, set 1 first; nothing clamps.
        assert_eq!(file[0][1], 1.0);
        assert!((file[1][1] - 1.0 / 3.0).abs() < 1e-12);
        assert!((file[0][0] - 0.4).abs() < 1e-12 && (file[1][0] - 10.0 / 75.0).abs() < 1e-12);
        assert!((file[0][4] - 0.08).abs() < 1e-12 && (file[1][4] - 10.0 / 75.0).abs() < 1e-12);
    }

    #[test]
    fn full_ties_go_either_way_with_the_rng() {
        let f = two_sets([200.0, 200.0], [[50.0; 8], [50.0; 8]]);
        let mut wins = [0; 2];
        for seed in 0..40 {
            let p = p_of(&f, &SeedingConfig::default(), seed);
            for j in 0..8 {
                assert_ne!(p[0][j], p[1][j]);
                wins[usize::from(p[1][j] > p[0][j])] += 1;
            }
        }
        assert!(wins[0] > 60 && wins[1] > 60, "{wins:?}");
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let start = f
            .starting_antibodies(&EQ, &SeedingConfig::default(), &mut rng)
            .unwrap();
        assert!(start.iter().flatten().all(|s| s.decided == Decided::Random));
    }
}
