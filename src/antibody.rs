//! Antibodies = behaviours (paper §4.1, Table 2): a type `U` (0..5) and the attributes `S`
//! (speed), `F` (frequency of turn, % of time), `A` (angle of turn, % cut in one wheel's
//! speed), `D` (direction: which wheel is slowed), `Rf` (frequency of right turn) and `Ra`
//! (angle of right turn), each within the limits of Table 2 — or the reduced limits the paper
//! used to seed the STL (§6.4: static turn S ≤ 100, every other S ≤ 400, reverse turn
//! S ≥ 300).
//!
//! The wheel speeds each type produces every 192 ms are docs/algorithm.md §3.2 \[PROPOSED\], with
//! `cut(x) = x · (1 − A/100)` (a cut above 100 % runs the wheel backwards):
//!
//! | U | per step |
//! |---|---|
//! | 0 wander single | with probability F/100 slow the D wheel: D = L → (cut S, S), D = R → (S, cut S); else (S, S) |
//! | 1 wander both | left turn with p = F/100 → (S·(1−A/100), S); right turn with p = Rf/100 → (S, S·(1−Ra/100)); both fire → pick one at random; neither → (S, S) |
//! | 2 forward turn | every step: D = L → (cut S, S), D = R → (S, cut S) |
//! | 3 static turn | spin (default): D = L → (−S, S), D = R → (S, −S); or pivot: (0, S) / (S, 0) |
//! | 4 reverse turn | D = L → (−cut S, −S), D = R → (−S, −cut S). Backwards with the D wheel slowed: D = L swings the front to the right (clockwise), D = R to the left |
//! | 5 track markers | blob zone L → (S·(1−A/100), S), R → (S, S·(1−A/100)), C or no blob → (S, S) |
//!
//! Attribute values are integers (§6.2: 751 speed values in 50–800). Attributes a type does
//! not use are `None` (`null` in JSON). Speeds are in the paper's speed units; the
//! controller multiplies them by [`AntibodyConfig::speed_scale`] to get e-puck steps/s.

use std::fmt;

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::antigen::{Percept, Zone};
use crate::frame::WheelCommand;

/// The six behaviour types of Table 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum AntibodyType {
    /// 0: wander with either a left or a right turn.
    WanderSingle = 0,
    /// 1: wander with both left and right turns.
    WanderBoth = 1,
    /// 2: turn forwards.
    ForwardTurn = 2,
    /// 3: turn on the spot.
    StaticTurn = 3,
    /// 4: turn backwards.
    ReverseTurn = 4,
    /// 5: track the (blue) markers.
    TrackMarkers = 5,
}

impl AntibodyType {
    /// All six types in order of `U`.
    pub const ALL: [AntibodyType; 6] = [
        AntibodyType::WanderSingle,
        AntibodyType::WanderBoth,
        AntibodyType::ForwardTurn,
        AntibodyType::StaticTurn,
        AntibodyType::ReverseTurn,
        AntibodyType::TrackMarkers,
    ];

    /// The type with code `u`.
    pub fn from_u(u: u8) -> Option<AntibodyType> {
        Self::ALL.get(usize::from(u)).copied()
    }

    /// The code `U`.
    pub const fn u(self) -> u8 {
        self as u8
    }

    /// Which attributes this type uses: (F, A, D, Rf, Ra); S is always used.
    pub const fn uses(self) -> Uses {
        use AntibodyType::*;
        match self {
            WanderSingle => Uses::new(true, true, true, false, false),
            WanderBoth => Uses::new(true, true, false, true, true),
            ForwardTurn | ReverseTurn => Uses::new(false, true, true, false, false),
            StaticTurn => Uses::new(false, true, true, false, false),
            TrackMarkers => Uses::new(false, true, false, false, false),
        }
    }
}

impl TryFrom<u8> for AntibodyType {
    type Error = String;
    fn try_from(u: u8) -> Result<Self, Self::Error> {
        AntibodyType::from_u(u).ok_or_else(|| format!("antibody type U must be 0..=5, got {u}"))
    }
}

impl From<AntibodyType> for u8 {
    fn from(t: AntibodyType) -> u8 {
        t.u()
    }
}

/// The attributes a type uses besides S (Table 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Uses {
    /// F, frequency of (left) turn.
    pub f: bool,
    /// A, angle of (left) turn.
    pub a: bool,
    /// D, direction.
    pub d: bool,
    /// Rf, frequency of right turn.
    pub rf: bool,
    /// Ra, angle of right turn.
    pub ra: bool,
}

impl Uses {
    const fn new(f: bool, a: bool, d: bool, rf: bool, ra: bool) -> Uses {
        Uses { f, a, d, rf, ra }
    }
}

/// Direction of turn `D`: the wheel that is slowed (§4.2 example).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Direction {
    /// Slow the left wheel (turn left going forwards).
    L,
    /// Slow the right wheel.
    R,
}

/// An inclusive integer range of one attribute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// Lowest allowed value.
    pub min: u16,
    /// Highest allowed value.
    pub max: u16,
}

impl Range {
    /// `min..=max`.
    pub const fn new(min: u16, max: u16) -> Range {
        Range { min, max }
    }

    /// True when `v` lies inside.
    pub const fn contains(&self, v: u16) -> bool {
        v >= self.min && v <= self.max
    }

    /// `v` clamped into the range.
    pub fn clamp(&self, v: i64) -> u16 {
        v.clamp(i64::from(self.min), i64::from(self.max)) as u16
    }

    /// A uniform integer in the range.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> u16 {
        rng.random_range(self.min..=self.max)
    }
}

/// Limits of one antibody type (one row of Table 2); `None` = attribute unused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TypeLimits {
    /// Speed S, speed units/s.
    pub s: Range,
    /// Frequency of turn F, % of time.
    pub f: Option<Range>,
    /// Angle of turn A, % cut in one wheel's speed.
    pub a: Option<Range>,
    /// Direction D used.
    pub d: bool,
    /// Frequency of right turn Rf, % of time.
    pub rf: Option<Range>,
    /// Angle of right turn Ra, % cut in the right wheel's speed.
    pub ra: Option<Range>,
}

/// Which limit set (a config/seeds-file tag).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LimitsKind {
    /// Table 2 (the LTL limits).
    #[default]
    Table2,
    /// §6.4: the reduced limits used to seed the STL.
    Stl,
}

impl LimitsKind {
    /// The limits this tag names.
    pub fn limits(self) -> AntibodyLimits {
        match self {
            LimitsKind::Table2 => AntibodyLimits::table2(),
            LimitsKind::Stl => AntibodyLimits::stl(),
        }
    }
}

/// Attribute limits for all six types, indexed by `U`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct AntibodyLimits {
    /// Row `U` of the limit table.
    pub types: [TypeLimits; 6],
}

impl AntibodyLimits {
    /// Table 2.
    pub const fn table2() -> AntibodyLimits {
        const S: Range = Range::new(50, 800);
        const P: Range = Range::new(10, 90);
        AntibodyLimits {
            types: [
                TypeLimits {
                    s: S,
                    f: Some(P),
                    a: Some(Range::new(10, 110)),
                    d: true,
                    rf: None,
                    ra: None,
                },
                TypeLimits {
                    s: S,
                    f: Some(P),
                    a: Some(Range::new(10, 110)),
                    d: false,
                    rf: Some(P),
                    ra: Some(Range::new(10, 110)),
                },
                TypeLimits {
                    s: S,
                    f: None,
                    a: Some(Range::new(20, 200)),
                    d: true,
                    rf: None,
                    ra: None,
                },
                TypeLimits {
                    s: S,
                    f: None,
                    a: Some(Range::new(100, 100)),
                    d: true,
                    rf: None,
                    ra: None,
                },
                TypeLimits {
                    s: Range::new(500, 800),
                    f: None,
                    a: Some(Range::new(20, 200)),
                    d: true,
                    rf: None,
                    ra: None,
                },
                TypeLimits {
                    s: S,
                    f: None,
                    a: Some(Range::new(0, 30)),
                    d: false,
                    rf: None,
                    ra: None,
                },
            ],
        }
    }

    /// The §6.4 reduced limits for STL seeding: static turn S 50–100, reverse turn S
    /// 300–400, every other S 50–400; other attributes as Table 2.
    pub const fn stl() -> AntibodyLimits {
        let mut l = Self::table2();
        let mut u = 0;
        while u < 6 {
            l.types[u].s = Range::new(50, 400);
            u += 1;
        }
        l.types[3].s = Range::new(50, 100);
        l.types[4].s = Range::new(300, 400);
        l
    }

    /// The limits of type `t`.
    pub const fn of(&self, t: AntibodyType) -> &TypeLimits {
        &self.types[t as usize]
    }
}

impl Default for AntibodyLimits {
    fn default() -> Self {
        Self::table2()
    }
}

/// An attribute outside its limits, or present / missing against the type's use.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AntibodyError {
    /// A value is outside the limit range.
    #[error("attribute {attr} = {value} is outside {min}..={max} for type U = {u}")]
    OutOfLimits {
        /// Attribute name as in Table 2 (`S`, `F`, `A`, `Rf`, `Ra`).
        attr: &'static str,
        /// The value.
        value: u16,
        /// Lowest allowed.
        min: u16,
        /// Highest allowed.
        max: u16,
        /// The type.
        u: u8,
    },
    /// An attribute the type needs is `null`.
    #[error("attribute {attr} is missing (null) but type U = {u} uses it")]
    Missing {
        /// Attribute name.
        attr: &'static str,
        /// The type.
        u: u8,
    },
    /// An attribute the type does not use is set.
    #[error("attribute {attr} must be null for type U = {u}")]
    Unused {
        /// Attribute name.
        attr: &'static str,
        /// The type.
        u: u8,
    },
}

impl AntibodyError {
    /// Attribute name the error is about.
    pub fn attr(&self) -> &'static str {
        match self {
            AntibodyError::OutOfLimits { attr, .. }
            | AntibodyError::Missing { attr, .. }
            | AntibodyError::Unused { attr, .. } => attr,
        }
    }
}

/// One behaviour (Table 2). Serialized with the paper's attribute names `U, S, F, A, D, Rf,
/// Ra`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Antibody {
    /// Type U.
    #[serde(rename = "U")]
    pub u: AntibodyType,
    /// Speed S, speed units/s.
    #[serde(rename = "S")]
    pub s: u16,
    /// Frequency of (left) turn F, %.
    #[serde(rename = "F")]
    pub f: Option<u16>,
    /// Angle of (left) turn A, % cut.
    #[serde(rename = "A")]
    pub a: Option<u16>,
    /// Direction D.
    #[serde(rename = "D")]
    pub d: Option<Direction>,
    /// Frequency of right turn Rf, %.
    #[serde(rename = "Rf")]
    pub rf: Option<u16>,
    /// Angle of right turn Ra, % cut.
    #[serde(rename = "Ra")]
    pub ra: Option<u16>,
}

/// Behaviour options the paper leaves open (docs/algorithm.md §3.2, §10 #5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StaticTurnMode {
    /// Turn on the spot: (−S, +S) / (+S, −S) (recommended).
    #[default]
    Spin,
    /// Pivot about the stopped wheel: (0, S) / (S, 0) (formula-literal).
    Pivot,
}

/// `[antibody]` configuration: limits and wheel-speed semantics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AntibodyConfig {
    /// Limits for randomly created antibodies in the STL (unseeded sets, replacements,
    /// null seeds): `table2` (Table 2) or `stl` (§6.4 reduced limits).
    pub limits: LimitsKind,
    /// Static-turn semantics (docs/algorithm.md §3.2): `spin` or `pivot`.
    pub static_turn: StaticTurnMode,
    /// e-puck steps/s per paper speed unit (1.0: speed units are sent as steps/s; the
    /// simulator may model the paper's 0.00683 rad/s unit).
    pub speed_scale: f64,
}

impl Default for AntibodyConfig {
    fn default() -> Self {
        AntibodyConfig {
            limits: LimitsKind::Table2,
            static_turn: StaticTurnMode::Spin,
            speed_scale: 1.0,
        }
    }
}

impl AntibodyConfig {
    /// Check values; the error names the key as `antibody.key = value` and the allowed
    /// interval. `speed_scale` has no upper bound: commands saturate at the robot's limit.
    pub fn validate(&self) -> Result<(), String> {
        crate::validate::interval(
            "antibody.speed_scale",
            self.speed_scale,
            0.0,
            f64::INFINITY,
            false,
        )
    }
}

/// Left and right wheel speeds in speed units (before scaling and clamping).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WheelSpeeds {
    /// Left wheel.
    pub left: f64,
    /// Right wheel.
    pub right: f64,
}

impl WheelSpeeds {
    /// `(left, right)`.
    pub const fn new(left: f64, right: f64) -> WheelSpeeds {
        WheelSpeeds { left, right }
    }

    /// As a wheel command: multiplied by `scale`, rounded, saturated to `i16`.
    pub fn command(self, scale: f64) -> WheelCommand {
        let q = |v: f64| {
            (v * scale)
                .round()
                .clamp(f64::from(i16::MIN), f64::from(i16::MAX))
        };
        WheelCommand::speeds(q(self.left) as i16, q(self.right) as i16)
    }
}

fn cut(s: f64, a: u16) -> f64 {
    s * (1.0 - f64::from(a) / 100.0)
}

impl Antibody {
    /// A random antibody: a uniform type, then uniform integer attributes within `limits`
    /// and a uniform direction (§4.2: "randomly choosing a behaviour type and its attribute
    /// values").
    pub fn random<R: Rng + ?Sized>(limits: &AntibodyLimits, rng: &mut R) -> Antibody {
        let u = AntibodyType::ALL[rng.random_range(0..6usize)];
        Self::random_of_type(u, limits, rng)
    }

    /// A random antibody of type `u`.
    pub fn random_of_type<R: Rng + ?Sized>(
        u: AntibodyType,
        limits: &AntibodyLimits,
        rng: &mut R,
    ) -> Antibody {
        let l = limits.of(u);
        let s = l.s.sample(rng);
        let f = l.f.map(|r| r.sample(rng));
        let a = l.a.map(|r| r.sample(rng));
        let d = l.d.then(|| {
            if rng.random::<bool>() {
                Direction::L
            } else {
                Direction::R
            }
        });
        let rf = l.rf.map(|r| r.sample(rng));
        let ra = l.ra.map(|r| r.sample(rng));
        Antibody {
            u,
            s,
            f,
            a,
            d,
            rf,
            ra,
        }
    }

    /// Check every attribute against the type's limits and use.
    pub fn validate(&self, limits: &AntibodyLimits) -> Result<(), AntibodyError> {
        let u = self.u.u();
        let l = limits.of(self.u);
        let check = |attr: &'static str, v: Option<u16>, r: Option<Range>| match (v, r) {
            (Some(v), Some(r)) if !r.contains(v) => Err(AntibodyError::OutOfLimits {
                attr,
                value: v,
                min: r.min,
                max: r.max,
                u,
            }),
            (None, Some(_)) => Err(AntibodyError::Missing { attr, u }),
            (Some(_), None) => Err(AntibodyError::Unused { attr, u }),
            _ => Ok(()),
        };
        check("S", Some(self.s), Some(l.s))?;
        check("F", self.f, l.f)?;
        check("A", self.a, l.a)?;
        match (self.d.is_some(), l.d) {
            (false, true) => return Err(AntibodyError::Missing { attr: "D", u }),
            (true, false) => return Err(AntibodyError::Unused { attr: "D", u }),
            _ => {}
        }
        check("Rf", self.rf, l.rf)?;
        check("Ra", self.ra, l.ra)?;
        Ok(())
    }

    /// The wheel speeds this behaviour produces for one 192 ms step (docs/algorithm.md §3.2;
    /// see the module table). `percept` gives the blob zone for track-markers; `rng` draws
    /// the turn events of the wander types (types 0 and 1 consume one resp. two draws, plus
    /// one when both turns of type 1 fire; the other types draw nothing).
    pub fn wheel_speeds<R: Rng + ?Sized>(
        &self,
        percept: &Percept,
        static_turn: StaticTurnMode,
        rng: &mut R,
    ) -> WheelSpeeds {
        let s = f64::from(self.s);
        let a = self.a.unwrap_or(0);
        let d = self.d.unwrap_or(Direction::L);
        let slow = |d: Direction, a: u16| match d {
            Direction::L => WheelSpeeds::new(cut(s, a), s),
            Direction::R => WheelSpeeds::new(s, cut(s, a)),
        };
        match self.u {
            AntibodyType::WanderSingle => {
                let p = f64::from(self.f.unwrap_or(0)) / 100.0;
                if rng.random::<f64>() < p {
                    slow(d, a)
                } else {
                    WheelSpeeds::new(s, s)
                }
            }
            AntibodyType::WanderBoth => {
                let pl = f64::from(self.f.unwrap_or(0)) / 100.0;
                let pr = f64::from(self.rf.unwrap_or(0)) / 100.0;
                let left = rng.random::<f64>() < pl;
                let right = rng.random::<f64>() < pr;
                let turn_left = match (left, right) {
                    (true, true) => Some(rng.random::<bool>()),
                    (true, false) => Some(true),
                    (false, true) => Some(false),
                    (false, false) => None,
                };
                match turn_left {
                    Some(true) => WheelSpeeds::new(cut(s, a), s),
                    Some(false) => WheelSpeeds::new(s, cut(s, self.ra.unwrap_or(0))),
                    None => WheelSpeeds::new(s, s),
                }
            }
            AntibodyType::ForwardTurn => slow(d, a),
            AntibodyType::StaticTurn => match (static_turn, d) {
                (StaticTurnMode::Spin, Direction::L) => WheelSpeeds::new(-s, s),
                (StaticTurnMode::Spin, Direction::R) => WheelSpeeds::new(s, -s),
                (StaticTurnMode::Pivot, Direction::L) => WheelSpeeds::new(0.0, s),
                (StaticTurnMode::Pivot, Direction::R) => WheelSpeeds::new(s, 0.0),
            },
            AntibodyType::ReverseTurn => match d {
                Direction::L => WheelSpeeds::new(-cut(s, a), -s),
                Direction::R => WheelSpeeds::new(-s, -cut(s, a)),
            },
            AntibodyType::TrackMarkers => match percept.zone() {
                Some(Zone::Left) => WheelSpeeds::new(cut(s, a), s),
                Some(Zone::Right) => WheelSpeeds::new(s, cut(s, a)),
                Some(Zone::Centre) | None => WheelSpeeds::new(s, s),
            },
        }
    }
}

impl fmt::Display for Antibody {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self.u {
            AntibodyType::WanderSingle => "WANDER_SINGLE",
            AntibodyType::WanderBoth => "WANDER_BOTH",
            AntibodyType::ForwardTurn => "FORWARD_TURN",
            AntibodyType::StaticTurn => "STATIC_TURN",
            AntibodyType::ReverseTurn => "REVERSE_TURN",
            AntibodyType::TrackMarkers => "TRACK_MARKERS",
        };
        let o = |v: Option<u16>| v.map_or("NULL".to_string(), |v| v.to_string());
        let d = match self.d {
            Some(Direction::L) => "LEFT",
            Some(Direction::R) => "RIGHT",
            None => "NULL",
        };
        write!(
            f,
            "{name}({}, {}, {}, {d}, {}, {})",
            self.s,
            o(self.f),
            o(self.a),
            o(self.rf),
            o(self.ra)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::antigen::{AntigenKind, TargetView};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn percept(zone: Option<Zone>) -> Percept {
        Percept {
            antigen: if zone.is_some() { 1 } else { 0 },
            kind: if zone.is_some() {
                AntigenKind::TargetSeen
            } else {
                AntigenKind::TargetUnseen
            },
            imax: 0,
            vmax: 0,
            target: zone.map(|z| TargetView {
                seen: true,
                blob_px: 3,
                centroid: Some(7.0),
                column: Some(7),
                zone: Some(z),
                blue_px: 3,
                width: 15,
            }),
        }
    }

    fn ab(
        u: AntibodyType,
        s: u16,
        f: Option<u16>,
        a: Option<u16>,
        d: Option<Direction>,
    ) -> Antibody {
        Antibody {
            u,
            s,
            f,
            a,
            d,
            rf: None,
            ra: None,
        }
    }

    #[test]
    fn random_antibodies_respect_table2_and_stl_limits() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for limits in [AntibodyLimits::table2(), AntibodyLimits::stl()] {
            let mut seen = [false; 6];
            for _ in 0..5000 {
                let a = Antibody::random(&limits, &mut rng);
                a.validate(&limits).unwrap();
                seen[a.u as usize] = true;
                if a.u == AntibodyType::StaticTurn {
                    assert_eq!(a.a, Some(100));
                }
            }
            assert!(seen.iter().all(|&s| s));
        }
        let stl = AntibodyLimits::stl();
        assert_eq!(stl.of(AntibodyType::StaticTurn).s, Range::new(50, 100));
        assert_eq!(stl.of(AntibodyType::ReverseTurn).s, Range::new(300, 400));
        assert_eq!(stl.of(AntibodyType::WanderBoth).s, Range::new(50, 400));
        let t2 = AntibodyLimits::table2();
        assert_eq!(t2.of(AntibodyType::ReverseTurn).s, Range::new(500, 800));
        assert_eq!(t2.of(AntibodyType::TrackMarkers).a, Some(Range::new(0, 30)));
    }

    #[test]
    fn validation_names_attribute() {
        let l = AntibodyLimits::table2();
        let mut a = ab(
            AntibodyType::ReverseTurn,
            400,
            None,
            Some(50),
            Some(Direction::L),
        );
        let e = a.validate(&l).unwrap_err();
        assert_eq!(e.attr(), "S");
        assert!(e.to_string().contains("400"), "{e}");
        a.s = 600;
        a.validate(&l).unwrap();
        a.f = Some(20);
        assert_eq!(a.validate(&l).unwrap_err().attr(), "F");
        a.f = None;
        a.d = None;
        assert_eq!(a.validate(&l).unwrap_err().attr(), "D");
    }

    #[test]
    fn wheel_speeds_of_each_type() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let none = percept(None);
        let spin = StaticTurnMode::Spin;
        // the paper's example WANDER_SINGLE(605, 50, 90, LEFT)
        let ws = ab(
            AntibodyType::WanderSingle,
            605,
            Some(50),
            Some(90),
            Some(Direction::L),
        );
        let (mut turns, n) = (0, 4000);
        for _ in 0..n {
            let w = ws.wheel_speeds(&none, spin, &mut rng);
            if w.left < 605.0 {
                assert!((w.left - 60.5).abs() < 1e-9);
                assert_eq!(w.right, 605.0);
                turns += 1;
            } else {
                assert_eq!(w, WheelSpeeds::new(605.0, 605.0));
            }
        }
        assert!((1800..2200).contains(&turns), "{turns}");
        // A > 100 runs the wheel backwards
        let back = ab(
            AntibodyType::ForwardTurn,
            400,
            None,
            Some(150),
            Some(Direction::R),
        );
        assert_eq!(
            back.wheel_speeds(&none, spin, &mut rng),
            WheelSpeeds::new(400.0, -200.0)
        );
        let fl = ab(
            AntibodyType::ForwardTurn,
            400,
            None,
            Some(200),
            Some(Direction::L),
        );
        assert_eq!(
            fl.wheel_speeds(&none, spin, &mut rng),
            WheelSpeeds::new(-400.0, 400.0)
        );
        // static turn: spin and pivot
        let st = ab(
            AntibodyType::StaticTurn,
            80,
            None,
            Some(100),
            Some(Direction::L),
        );
        assert_eq!(
            st.wheel_speeds(&none, spin, &mut rng),
            WheelSpeeds::new(-80.0, 80.0)
        );
        assert_eq!(
            st.wheel_speeds(&none, StaticTurnMode::Pivot, &mut rng),
            WheelSpeeds::new(0.0, 80.0)
        );
        let st_r = Antibody {
            d: Some(Direction::R),
            ..st
        };
        assert_eq!(
            st_r.wheel_speeds(&none, spin, &mut rng),
            WheelSpeeds::new(80.0, -80.0)
        );
        // reverse turn
        let rv = ab(
            AntibodyType::ReverseTurn,
            600,
            None,
            Some(50),
            Some(Direction::L),
        );
        assert_eq!(
            rv.wheel_speeds(&none, spin, &mut rng),
            WheelSpeeds::new(-300.0, -600.0)
        );
        let rv_r = Antibody {
            d: Some(Direction::R),
            ..rv
        };
        assert_eq!(
            rv_r.wheel_speeds(&none, spin, &mut rng),
            WheelSpeeds::new(-600.0, -300.0)
        );
        // track markers by zone
        let tm = ab(AntibodyType::TrackMarkers, 300, None, Some(20), None);
        assert_eq!(
            tm.wheel_speeds(&percept(Some(Zone::Left)), spin, &mut rng),
            WheelSpeeds::new(240.0, 300.0)
        );
        assert_eq!(
            tm.wheel_speeds(&percept(Some(Zone::Right)), spin, &mut rng),
            WheelSpeeds::new(300.0, 240.0)
        );
        assert_eq!(
            tm.wheel_speeds(&percept(Some(Zone::Centre)), spin, &mut rng),
            WheelSpeeds::new(300.0, 300.0)
        );
        assert_eq!(
            tm.wheel_speeds(&none, spin, &mut rng),
            WheelSpeeds::new(300.0, 300.0)
        );
    }

    #[test]
    fn wander_both_frequencies() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let none = percept(None);
        let wb = Antibody {
            u: AntibodyType::WanderBoth,
            s: 300,
            f: Some(20),
            a: Some(40),
            d: None,
            rf: Some(50),
            ra: Some(110),
        };
        let (mut l, mut r, mut straight) = (0, 0, 0);
        let n = 20000;
        for _ in 0..n {
            let w = wb.wheel_speeds(&none, StaticTurnMode::Spin, &mut rng);
            if w == WheelSpeeds::new(180.0, 300.0) {
                l += 1;
            } else if (w.right + 30.0).abs() < 1e-9 && w.left == 300.0 {
                r += 1;
            } else {
                assert_eq!(w, WheelSpeeds::new(300.0, 300.0));
                straight += 1;
            }
        }
        // P(straight) = 0.8 · 0.5 = 0.4; P(left) = 0.2·0.5 + 0.1·0.5 = 0.15; P(right) = 0.45
        let f = |c: i32| c as f64 / n as f64;
        assert!((f(straight) - 0.40).abs() < 0.02);
        assert!((f(l) - 0.15).abs() < 0.02);
        assert!((f(r) - 0.45).abs() < 0.02);
    }

    #[test]
    fn config_speed_scale_range_named() {
        AntibodyConfig::default().validate().unwrap();
        for (v, want) in [
            (
                0.0,
                "antibody.speed_scale = 0 is outside its allowed interval (0, ∞)",
            ),
            (
                -1.0,
                "antibody.speed_scale = -1 is outside its allowed interval (0, ∞)",
            ),
            (
                f64::NAN,
                "antibody.speed_scale = NaN must be a finite number",
            ),
            (
                f64::INFINITY,
                "antibody.speed_scale = inf must be a finite number",
            ),
        ] {
            let c = AntibodyConfig {
                speed_scale: v,
                ..AntibodyConfig::default()
            };
            assert_eq!(c.validate().unwrap_err(), want);
        }
    }

    #[test]
    fn command_scaling_and_saturation() {
        let w = WheelSpeeds::new(100.4, -100.6);
        assert_eq!(w.command(1.0), WheelCommand::speeds(100, -101));
        assert_eq!(w.command(2.0), WheelCommand::speeds(201, -201));
        assert_eq!(
            WheelSpeeds::new(1e9, -1e9).command(1.0),
            WheelCommand::speeds(i16::MAX, i16::MIN)
        );
    }

    #[test]
    fn serde_uses_paper_names() {
        let a = Antibody {
            u: AntibodyType::WanderSingle,
            s: 605,
            f: Some(50),
            a: Some(90),
            d: Some(Direction::L),
            rf: None,
            ra: None,
        };
        let j = serde_json::to_string(&a).unwrap();
        assert_eq!(
            j,
            r#"{"U":0,"S":605,"F":50,"A":90,"D":"L","Rf":null,"Ra":null}"#
        );
        let back: Antibody = serde_json::from_str(&j).unwrap();
        assert_eq!(back, a);
        assert!(serde_json::from_str::<Antibody>(&j.replace("\"U\":0", "\"U\":6")).is_err());
        assert_eq!(
            a.to_string(),
            "WANDER_SINGLE(605, 50, 90, LEFT, NULL, NULL)"
        );
    }
}
