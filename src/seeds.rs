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
    /// The sets.
    pub sets: Vec<SeedSet>,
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
}
