//! Perception: one [`SensorFrame`] → one antigen (paper §4.1, Table 1; the nine-antigen
//! scheme of §6.6, Table 11), the blue-blob target finder on the 15 × 3 camera image and the
//! stop test of §6.4.
//!
//! * **Obstacle** antigens come from the IR ring: `Imax` is the index of the sensor with the
//!   highest reading and `Vmax` that reading. `Vmax ≥ 250` is an obstacle, `Vmax ≥ 2400` a
//!   collision, otherwise it is *near*. `Imax ∈ {0,1,2}` is right, `{3,4}` rear, `{5,6,7}`
//!   left. Obstacles take priority over the target (§4.1).
//! * In the **nine-antigen** scheme (Table 11) a new antigen 5, *near left and right*, fires
//!   when IR5 and IR2 both read in `140..2400`; collisions (`Vmax ≥ 2400`) still win and are
//!   recoded 6, 7, 8.
//! * **Target** antigens (0 unseen, 1 seen) need the camera, which is consulted only when no
//!   obstacle is present (§4.2). The blue test, blob rule and zones are docs/algorithm.md §4.2
//!   \[PROPOSED\]: a pixel is blue when `B ≥ 100 && B ≥ R + 40 && B ≥ G + 40`; blobs are
//!   4-connected components; the target is seen when the largest blob has at least
//!   `min_blob_px` pixels; its centroid column gives the zone (left / centre / right thirds of
//!   the image, columns 0–4 / 5–9 / 10–14 for 15 columns).
//! * The **stop test** (§6.4): a run ends after three consecutive readings with more than 40
//!   blue pixels in the whole frame ([`StopTest`]).
//!
//! Every threshold is a knob in [`PerceptionConfig`].

use serde::{Deserialize, Serialize};
use std::fmt;

use crate::frame::{CameraImage, SensorFrame};

/// Which antigen coding is in use: the paper's eight antigens (Table 1) or nine (Table 11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum AntigenScheme {
    /// Table 1: 0 unseen, 1 seen, 2–4 near right/rear/left, 5–7 collision right/rear/left.
    #[default]
    Eight,
    /// Table 11: as Table 1, plus 5 = near left and right; collisions become 6–8.
    Nine,
}

impl AntigenScheme {
    /// Number of antigens `y` (8 or 9).
    pub const fn count(self) -> usize {
        match self {
            AntigenScheme::Eight => 8,
            AntigenScheme::Nine => 9,
        }
    }

    /// The scheme with `n` antigens, if `n` is 8 or 9.
    pub const fn from_count(n: usize) -> Option<AntigenScheme> {
        match n {
            8 => Some(AntigenScheme::Eight),
            9 => Some(AntigenScheme::Nine),
            _ => None,
        }
    }
}

impl TryFrom<u8> for AntigenScheme {
    type Error = String;
    fn try_from(v: u8) -> Result<Self, Self::Error> {
        AntigenScheme::from_count(usize::from(v))
            .ok_or_else(|| format!("antigen scheme must be 8 or 9, got {v}"))
    }
}

impl From<AntigenScheme> for u8 {
    fn from(s: AntigenScheme) -> u8 {
        s.count() as u8
    }
}

/// Orientation of an obstacle relative to the robot (§4.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// `Imax ∈ {0, 1, 2}`.
    Right,
    /// `Imax ∈ {3, 4}`.
    Rear,
    /// `Imax ∈ {5, 6, 7}`.
    Left,
}

impl Side {
    /// The side the sensor with index `imax` (0..8) belongs to.
    pub const fn of_sensor(imax: usize) -> Side {
        match imax {
            0..=2 => Side::Right,
            3 | 4 => Side::Rear,
            _ => Side::Left,
        }
    }

    const fn offset(self) -> u8 {
        match self {
            Side::Right => 0,
            Side::Rear => 1,
            Side::Left => 2,
        }
    }
}

/// Horizontal position of the target blob in the image (docs/algorithm.md §4.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Zone {
    /// Left third of the image (columns 0–4 of 15).
    Left,
    /// Centre third (columns 5–9 of 15).
    Centre,
    /// Right third (columns 10–14 of 15).
    Right,
}

impl Zone {
    /// The zone of column `col` in an image `width` columns wide (thirds; 0–4 / 5–9 / 10–14
    /// for 15 columns).
    pub fn of_column(col: u16, width: u16) -> Zone {
        let w = u32::from(width.max(1));
        match (u32::from(col) * 3) / w {
            0 => Zone::Left,
            1 => Zone::Centre,
            _ => Zone::Right,
        }
    }
}

/// What an antigen means, independent of its numeric code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AntigenKind {
    /// 0: no obstacle, no target.
    TargetUnseen,
    /// 1: no obstacle, target in view.
    TargetSeen,
    /// Obstacle near (250 ≤ Vmax < 2400) on the given side.
    Near(Side),
    /// Nine-antigen scheme only: IR5 and IR2 both in 140..2400.
    NearLeftRight,
    /// Vmax ≥ 2400 on the given side.
    Collision(Side),
}

impl AntigenKind {
    /// True for the obstacle family (codes 2..).
    pub const fn is_obstacle(self) -> bool {
        !matches!(self, AntigenKind::TargetUnseen | AntigenKind::TargetSeen)
    }

    /// True for a collision antigen.
    pub const fn is_collision(self) -> bool {
        matches!(self, AntigenKind::Collision(_))
    }

    /// Antigen code under `scheme` (Table 1 / Table 11). `NearLeftRight` under the
    /// eight-antigen scheme has no code of its own and maps to the plain near code of its
    /// caller's `Imax` side; [`Perception`] never produces it there.
    pub const fn code(self, scheme: AntigenScheme) -> u8 {
        let collision_base = match scheme {
            AntigenScheme::Eight => 5,
            AntigenScheme::Nine => 6,
        };
        match self {
            AntigenKind::TargetUnseen => 0,
            AntigenKind::TargetSeen => 1,
            AntigenKind::Near(s) => 2 + s.offset(),
            AntigenKind::NearLeftRight => 5,
            AntigenKind::Collision(s) => collision_base + s.offset(),
        }
    }

    /// Decode an antigen code under `scheme`.
    pub const fn from_code(code: u8, scheme: AntigenScheme) -> Option<AntigenKind> {
        const SIDES: [Side; 3] = [Side::Right, Side::Rear, Side::Left];
        match (scheme, code) {
            (_, 0) => Some(AntigenKind::TargetUnseen),
            (_, 1) => Some(AntigenKind::TargetSeen),
            (_, 2..=4) => Some(AntigenKind::Near(SIDES[(code - 2) as usize])),
            (AntigenScheme::Eight, 5..=7) => {
                Some(AntigenKind::Collision(SIDES[(code - 5) as usize]))
            }
            (AntigenScheme::Nine, 5) => Some(AntigenKind::NearLeftRight),
            (AntigenScheme::Nine, 6..=8) => {
                Some(AntigenKind::Collision(SIDES[(code - 6) as usize]))
            }
            _ => None,
        }
    }
}

/// The target as the camera saw it (largest blue blob), docs/algorithm.md §4.2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TargetView {
    /// Largest blob has at least `min_blob_px` pixels.
    pub seen: bool,
    /// Pixels in the largest blue blob.
    pub blob_px: u32,
    /// Centroid column of the largest blob (0..width), when there is a blob.
    pub centroid: Option<f32>,
    /// The centroid rounded to the nearest column.
    pub column: Option<u16>,
    /// Zone of that column, when the target is seen.
    pub zone: Option<Zone>,
    /// All blue pixels in the frame (the stop test counts these).
    pub blue_px: u32,
    /// Image width the column refers to.
    pub width: u16,
}

/// One perceived antigen plus the raw facts the RL scorer and the behaviours need.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Percept {
    /// Antigen code (Table 1 or Table 11).
    pub antigen: u8,
    /// What the code means.
    pub kind: AntigenKind,
    /// Index of the IR sensor with the highest reading (§4.1).
    pub imax: u8,
    /// That reading.
    pub vmax: u16,
    /// The camera view; `None` when the camera was not consulted (obstacle present or no
    /// image in the frame).
    pub target: Option<TargetView>,
}

impl Percept {
    /// True for obstacle antigens.
    pub const fn is_obstacle(&self) -> bool {
        self.kind.is_obstacle()
    }

    /// Zone of the target, when seen.
    pub fn zone(&self) -> Option<Zone> {
        self.target.and_then(|t| t.zone)
    }

    /// Blue pixels counted in the frame (0 when the camera was not read).
    pub fn blue_px(&self) -> u32 {
        self.target.map_or(0, |t| t.blue_px)
    }
}

/// Perception thresholds (§4.1, §6.6; docs/algorithm.md §4.2). Defaults are the paper's values
/// and the choices of docs/algorithm.md.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionConfig {
    /// Antigen scheme: 8 (Table 1) or 9 (Table 11).
    pub antigens: AntigenScheme,
    /// Vmax at or above this is an obstacle (§4.1: 250, ≈ 0.03 m).
    pub obstacle_threshold: u16,
    /// Vmax at or above this is a collision (§4.1: 2400, ≈ 0.01 m).
    pub collision_threshold: u16,
    /// Nine-antigen scheme: lower bound (inclusive) for IR5 and IR2 (§6.6: 140).
    pub near_left_right_min: u16,
    /// Nine-antigen scheme: upper bound (exclusive) for IR5 and IR2 (§6.6: 2400).
    pub near_left_right_max: u16,
    /// Nine-antigen scheme: the left sensor index (§6.6: IR5).
    pub near_left_right_left_sensor: u8,
    /// Nine-antigen scheme: the right sensor index (§6.6: IR2).
    pub near_left_right_right_sensor: u8,
    /// Nine-antigen scheme: also require Vmax ≥ `obstacle_threshold` for antigen 5
    /// (default false: the 140 threshold alone fires it, as §6.6 reads).
    pub near_left_right_needs_obstacle: bool,
    /// Blue test: minimum blue channel (docs/algorithm.md §4.2: 100).
    pub blue_min: u8,
    /// Blue test: B must exceed R and G by at least this (docs/algorithm.md §4.2: 40).
    pub blue_dominance: u8,
    /// Target seen when the largest blob has at least this many pixels (1 in simulation).
    pub min_blob_px: u32,
    /// Stop test: more than this many blue pixels in a frame (§6.4: 40).
    pub stop_blue_px: u32,
    /// Stop test: this many consecutive frames (§6.4: 3).
    pub stop_frames: u32,
    /// Stop test: reset the count on readings where the camera was not read
    /// (docs/algorithm.md §4.2: reset, the conservative choice).
    pub stop_reset_without_camera: bool,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        PerceptionConfig {
            antigens: AntigenScheme::Eight,
            obstacle_threshold: 250,
            collision_threshold: 2400,
            near_left_right_min: 140,
            near_left_right_max: 2400,
            near_left_right_left_sensor: 5,
            near_left_right_right_sensor: 2,
            near_left_right_needs_obstacle: false,
            blue_min: 100,
            blue_dominance: 40,
            min_blob_px: 1,
            stop_blue_px: 40,
            stop_frames: 3,
            stop_reset_without_camera: true,
        }
    }
}

/// The largest IR proximity reading (12-bit, [`SensorFrame::proximity`](crate::frame::SensorFrame::proximity)).
const IR_MAX: u64 = 4095;

impl PerceptionConfig {
    /// Check every threshold's range and cross-field consistency; the error names the key as
    /// `perception.key = value` and the allowed interval. `blue_min` and `blue_dominance` are
    /// `u8` (0..=255), so a larger value is a parse error naming the line.
    pub fn validate(&self) -> Result<(), String> {
        use crate::validate::integer;
        // IR readings are 0..=4095 (frame.rs): a threshold above 4095 never fires.
        integer(
            "perception.obstacle_threshold",
            self.obstacle_threshold.into(),
            1,
            Some(IR_MAX),
        )?;
        integer(
            "perception.collision_threshold",
            self.collision_threshold.into(),
            1,
            Some(IR_MAX),
        )?;
        if self.collision_threshold <= self.obstacle_threshold {
            return Err(format!(
                "perception.collision_threshold = {} must be above perception.obstacle_threshold = {}",
                self.collision_threshold, self.obstacle_threshold
            ));
        }
        integer(
            "perception.near_left_right_min",
            self.near_left_right_min.into(),
            0,
            Some(IR_MAX),
        )?;
        // Exclusive upper bound: 4096 admits a reading of 4095.
        integer(
            "perception.near_left_right_max",
            self.near_left_right_max.into(),
            1,
            Some(IR_MAX + 1),
        )?;
        if self.near_left_right_max <= self.near_left_right_min {
            return Err(format!(
                "perception.near_left_right_max = {} must be above perception.near_left_right_min = {}",
                self.near_left_right_max, self.near_left_right_min
            ));
        }
        for (key, v) in [
            (
                "near_left_right_left_sensor",
                self.near_left_right_left_sensor,
            ),
            (
                "near_left_right_right_sensor",
                self.near_left_right_right_sensor,
            ),
        ] {
            if v > 7 {
                return Err(format!("perception.{key} = {v} must be an IR index 0..=7"));
            }
        }
        // A blob of 0 pixels is no blob (perceive treats 0 as 1).
        integer("perception.min_blob_px", self.min_blob_px.into(), 1, None)?;
        if self.stop_frames == 0 {
            return Err("perception.stop_frames must be ≥ 1".into());
        }
        Ok(())
    }
}

/// The perception front end: IR → obstacle antigen, camera → target antigen.
#[derive(Debug, Clone, PartialEq)]
pub struct Perception {
    cfg: PerceptionConfig,
}

impl Perception {
    /// Perception with these thresholds.
    pub fn new(cfg: PerceptionConfig) -> Perception {
        Perception { cfg }
    }

    /// The thresholds.
    pub fn config(&self) -> &PerceptionConfig {
        &self.cfg
    }

    /// The antigen scheme.
    pub fn scheme(&self) -> AntigenScheme {
        self.cfg.antigens
    }

    /// `(Imax, Vmax)`: the index of the highest IR reading (lowest index on ties) and its
    /// value (§4.1).
    pub fn imax_vmax(proximity: &[u16; 8]) -> (u8, u16) {
        let mut best = 0usize;
        for (i, &v) in proximity.iter().enumerate() {
            if v > proximity[best] {
                best = i;
            }
        }
        (best as u8, proximity[best])
    }

    /// The obstacle antigen of an IR reading, or `None` when there is no obstacle (then the
    /// camera decides between 0 and 1).
    pub fn obstacle(&self, proximity: &[u16; 8]) -> Option<AntigenKind> {
        let (imax, vmax) = Self::imax_vmax(proximity);
        let side = Side::of_sensor(usize::from(imax));
        if vmax >= self.cfg.collision_threshold {
            return Some(AntigenKind::Collision(side));
        }
        if self.cfg.antigens == AntigenScheme::Nine {
            let in_band = |i: u8| {
                let v = proximity[usize::from(i)];
                v >= self.cfg.near_left_right_min && v < self.cfg.near_left_right_max
            };
            let gate =
                !self.cfg.near_left_right_needs_obstacle || vmax >= self.cfg.obstacle_threshold;
            if gate
                && in_band(self.cfg.near_left_right_left_sensor)
                && in_band(self.cfg.near_left_right_right_sensor)
            {
                return Some(AntigenKind::NearLeftRight);
            }
        }
        if vmax >= self.cfg.obstacle_threshold {
            return Some(AntigenKind::Near(side));
        }
        None
    }

    /// True when the IR shows no obstacle, so the camera must be read (§4.2).
    pub fn needs_camera(&self, proximity: &[u16; 8]) -> bool {
        self.obstacle(proximity).is_none()
    }

    /// The blue test on one RGB888 pixel.
    pub fn is_blue(&self, [r, g, b]: [u8; 3]) -> bool {
        let d = u16::from(self.cfg.blue_dominance);
        // `&`, not `&&`: no jump per test, the blob finder asks this of every pixel.
        (b >= self.cfg.blue_min)
            & (u16::from(b) >= u16::from(r) + d)
            & (u16::from(b) >= u16::from(g) + d)
    }

    /// [`Self::find_target`]'s blob search for an image of at most 64 pixels (`n`, rows of
    /// `w`), on bit masks: the blue pixel count and `(pixels, sum of columns)` of the
    /// largest 4-connected blob, the first in pixel order among equals.
    fn blobs_in_bits(&self, image: &CameraImage, w: usize, n: usize) -> (u32, Option<(u32, u64)>) {
        // The test into flags first (a loop without a carried dependency), bits only for an
        // image with blue (most have none).
        let mut flags = [false; 64];
        for (f, &p) in flags.iter_mut().zip(&image.rgb[..n]) {
            *f = self.is_blue(p);
        }
        let blue_px = flags.iter().map(|&b| u32::from(b)).sum::<u32>();
        if blue_px == 0 {
            return (0, None);
        }
        let mut blue = 0u64;
        for (i, &f) in flags[..n].iter().enumerate() {
            blue |= u64::from(f) << i;
        }
        // Pixel masks: the first and the last column, and each column.
        let (mut first, mut last) = (0u64, 0u64);
        let mut cols = [0u64; 64];
        for (i, x) in (0..n).zip((0..w).cycle()) {
            cols[x] |= 1 << i;
            first |= u64::from(x == 0) << i;
            last |= u64::from(x + 1 == w) << i;
        }
        let shift = u32::try_from(w).unwrap_or(u32::MAX);
        let mut best: Option<(u32, u64)> = None;
        let mut rest = blue;
        while rest != 0 {
            // The blob of the lowest pixel not yet in one, grown until it stops.
            let mut blob = rest & rest.wrapping_neg();
            loop {
                let grown = blob
                    | ((blob << 1) & !first)
                    | ((blob >> 1) & !last)
                    | blob.checked_shl(shift).unwrap_or(0)
                    | blob.checked_shr(shift).unwrap_or(0);
                let grown = grown & blue;
                if grown == blob {
                    break;
                }
                blob = grown;
            }
            rest &= !blob;
            let count = blob.count_ones();
            let col_sum = (cols[..w.min(64)].iter().enumerate())
                .map(|(x, &c)| x as u64 * u64::from((blob & c).count_ones()))
                .sum();
            if best.is_none_or(|(c, _)| count > c) {
                best = Some((count, col_sum));
            }
        }
        (blue_px, best)
    }

    /// [`Self::blobs_in_bits`] for any size (`n` pixels, rows of `w`, `h` rows): a flood fill.
    fn blobs_in_vecs(
        &self,
        image: &CameraImage,
        w: usize,
        h: usize,
        n: usize,
    ) -> (u32, Option<(u32, u64)>) {
        let blue: Vec<bool> = image.rgb[..n].iter().map(|&p| self.is_blue(p)).collect();
        let blue_px = blue.iter().filter(|&&b| b).count() as u32;
        let mut label = vec![false; n];
        let mut stack = Vec::new();
        let mut best: Option<(u32, u64)> = None; // (pixels, sum of columns)
        for start in 0..n {
            if !blue[start] || label[start] {
                continue;
            }
            label[start] = true;
            stack.push(start);
            let (mut count, mut col_sum) = (0u32, 0u64);
            while let Some(p) = stack.pop() {
                count += 1;
                let (x, y) = (p % w, p / w);
                col_sum += x as u64;
                let mut visit = |q: usize| {
                    if q < n && blue[q] && !label[q] {
                        label[q] = true;
                        stack.push(q);
                    }
                };
                if x > 0 {
                    visit(p - 1);
                }
                if x + 1 < w {
                    visit(p + 1);
                }
                if y > 0 {
                    visit(p - w);
                }
                if y + 1 < h {
                    visit(p + w);
                }
            }
            if best.is_none_or(|(c, _)| count > c) {
                best = Some((count, col_sum));
            }
        }
        (blue_px, best)
    }

    /// Blue-blob finding on one image: 4-connected components of blue pixels; the largest
    /// (lowest first pixel on ties) is the target candidate.
    pub fn find_target(&self, image: &CameraImage) -> TargetView {
        let (w, h) = (usize::from(image.width), usize::from(image.height));
        let n = (w * h).min(image.rgb.len());
        // (pixels, sum of columns) of the largest blob.
        let (blue_px, best) = if n <= 64 {
            self.blobs_in_bits(image, w, n)
        } else {
            self.blobs_in_vecs(image, w, h, n)
        };
        let (blob_px, centroid) = match best {
            Some((c, s)) => (c, Some(s as f32 / c as f32)),
            None => (0, None),
        };
        let seen = blob_px >= self.cfg.min_blob_px.max(1);
        let column = centroid.map(|c| (c.round() as u16).min(image.width.saturating_sub(1)));
        let zone = if seen {
            column.map(|c| Zone::of_column(c, image.width))
        } else {
            None
        };
        TargetView {
            seen,
            blob_px,
            centroid,
            column,
            zone,
            blue_px,
            width: image.width,
        }
    }

    /// Classify one frame (§4.1): obstacle from the IR first; otherwise the camera decides
    /// between target unseen and seen. Without an image (camera not read) and no obstacle,
    /// the antigen is target unseen.
    pub fn classify(&self, frame: &SensorFrame) -> Percept {
        let (imax, vmax) = Self::imax_vmax(&frame.proximity);
        let scheme = self.cfg.antigens;
        match self.obstacle(&frame.proximity) {
            Some(kind) => Percept {
                antigen: kind.code(scheme),
                kind,
                imax,
                vmax,
                target: None,
            },
            None => {
                let target = frame.image.as_ref().map(|im| self.find_target(im));
                let kind = if target.is_some_and(|t| t.seen) {
                    AntigenKind::TargetSeen
                } else {
                    AntigenKind::TargetUnseen
                };
                Percept {
                    antigen: kind.code(scheme),
                    kind,
                    imax,
                    vmax,
                    target,
                }
            }
        }
    }
}

/// The stop test of §6.4: the target is found after `stop_frames` (3) consecutive readings
/// with more than `stop_blue_px` (40) blue pixels in the frame.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct StopTest {
    threshold: u32,
    frames: u32,
    reset_without_camera: bool,
    count: u32,
}

impl StopTest {
    /// A stop test with the thresholds of `cfg`.
    pub fn new(cfg: &PerceptionConfig) -> StopTest {
        StopTest {
            threshold: cfg.stop_blue_px,
            frames: cfg.stop_frames.max(1),
            reset_without_camera: cfg.stop_reset_without_camera,
            count: 0,
        }
    }

    /// Feed one reading's blue-pixel count (`None` when the camera was not read); returns
    /// true once the target counts as found.
    pub fn update(&mut self, blue_px: Option<u32>) -> bool {
        match blue_px {
            Some(n) if n > self.threshold => self.count = self.count.saturating_add(1),
            Some(_) => self.count = 0,
            None if self.reset_without_camera => self.count = 0,
            None => {}
        }
        self.found()
    }

    /// Feed one percept.
    pub fn update_percept(&mut self, p: &Percept) -> bool {
        self.update(p.target.map(|t| t.blue_px))
    }

    /// True when the last `frames` readings all had enough blue.
    pub fn found(&self) -> bool {
        self.count >= self.frames
    }

    /// Consecutive qualifying readings so far.
    pub fn count(&self) -> u32 {
        self.count
    }

    /// Start over (new run).
    pub fn reset(&mut self) {
        self.count = 0;
    }
}

impl fmt::Display for AntigenKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AntigenKind::TargetUnseen => write!(f, "target unseen"),
            AntigenKind::TargetSeen => write!(f, "target seen"),
            AntigenKind::Near(s) => write!(f, "obstacle near {s:?}"),
            AntigenKind::NearLeftRight => write!(f, "obstacle near left and right"),
            AntigenKind::Collision(s) => write!(f, "collision {s:?}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prox(i: usize, v: u16) -> [u16; 8] {
        let mut p = [10u16; 8];
        p[i] = v;
        p
    }

    fn frame(p: [u16; 8]) -> SensorFrame {
        SensorFrame {
            proximity: p,
            ..Default::default()
        }
    }

    /// A 15 × 3 image with blue in the given columns (all rows).
    pub(crate) fn image_with_blue(cols: &[u16]) -> CameraImage {
        let mut rgb = vec![[120, 120, 120]; 45];
        for y in 0..3u16 {
            for &x in cols {
                rgb[usize::from(y * 15 + x)] = [0, 0, 248];
            }
        }
        CameraImage {
            width: 15,
            height: 3,
            rgb,
        }
    }

    /// The blob finder agrees with a plain breadth-first labelling on random images, small
    /// (the stack path) and large (the heap path), with the tie rule (the first blob found
    /// in pixel order wins among equals).
    #[test]
    fn find_target_matches_a_plain_labelling() {
        use rand::{RngExt, SeedableRng};
        let p = Perception::new(PerceptionConfig::default());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for case in 0..3000 {
            let (w, h) = match case % 4 {
                0 => (15u16, 3u16),
                1 => (8, 8),
                2 => (rng.random_range(1..12), rng.random_range(1..6)),
                _ => (rng.random_range(9..20), rng.random_range(5..9)),
            };
            let n = usize::from(w) * usize::from(h);
            let share = rng.random_range(0.0..1.0);
            let rgb: Vec<[u8; 3]> = (0..n)
                .map(|_| {
                    if rng.random_bool(share) {
                        [0, 0, 248]
                    } else {
                        [120, 120, 120]
                    }
                })
                .collect();
            let img = CameraImage {
                width: w,
                height: h,
                rgb,
            };
            let (wu, hu) = (usize::from(w), usize::from(h));
            let blue: Vec<bool> = img.rgb.iter().map(|&q| p.is_blue(q)).collect();
            let mut comp = vec![usize::MAX; n];
            let mut best: Option<(u32, u64)> = None;
            for start in 0..n {
                if !blue[start] || comp[start] != usize::MAX {
                    continue;
                }
                let mut queue = std::collections::VecDeque::from([start]);
                comp[start] = start;
                let (mut count, mut sum) = (0u32, 0u64);
                while let Some(q) = queue.pop_front() {
                    count += 1;
                    sum += (q % wu) as u64;
                    let (x, y) = (q % wu, q / wu);
                    let mut next = Vec::new();
                    if x > 0 {
                        next.push(q - 1);
                    }
                    if x + 1 < wu {
                        next.push(q + 1);
                    }
                    if y > 0 {
                        next.push(q - wu);
                    }
                    if y + 1 < hu {
                        next.push(q + wu);
                    }
                    for r in next {
                        if blue[r] && comp[r] == usize::MAX {
                            comp[r] = start;
                            queue.push_back(r);
                        }
                    }
                }
                if best.is_none_or(|(c, _)| count > c) {
                    best = Some((count, sum));
                }
            }
            let view = p.find_target(&img);
            let blue_px = blue.iter().filter(|&&b| b).count() as u32;
            assert_eq!(view.blue_px, blue_px, "case {case}");
            assert_eq!(view.blob_px, best.map_or(0, |b| b.0), "case {case}");
            assert_eq!(
                view.centroid,
                best.map(|(c, s)| s as f32 / c as f32),
                "case {case}"
            );
        }
    }

    #[test]
    fn obstacle_threshold_edge_249_250() {
        let p = Perception::new(PerceptionConfig::default());
        assert_eq!(p.classify(&frame(prox(0, 249))).antigen, 0);
        assert_eq!(p.classify(&frame(prox(0, 250))).antigen, 2);
        assert!(p.needs_camera(&prox(0, 249)));
        assert!(!p.needs_camera(&prox(0, 250)));
    }

    #[test]
    fn collision_threshold_edge_2399_2400() {
        let p = Perception::new(PerceptionConfig::default());
        assert_eq!(p.classify(&frame(prox(7, 2399))).antigen, 4);
        assert_eq!(p.classify(&frame(prox(7, 2400))).antigen, 7);
        assert_eq!(p.classify(&frame(prox(3, 2399))).antigen, 3);
        assert_eq!(p.classify(&frame(prox(3, 2400))).antigen, 6);
    }

    #[test]
    fn sides_of_every_sensor() {
        let p = Perception::new(PerceptionConfig::default());
        let near = [2, 2, 2, 3, 3, 4, 4, 4];
        let coll = [5, 5, 5, 6, 6, 7, 7, 7];
        for i in 0..8 {
            assert_eq!(
                p.classify(&frame(prox(i, 1000))).antigen,
                near[i],
                "near {i}"
            );
            assert_eq!(
                p.classify(&frame(prox(i, 4000))).antigen,
                coll[i],
                "coll {i}"
            );
        }
    }

    #[test]
    fn nine_antigen_near_left_right_edges_139_140() {
        let cfg = PerceptionConfig {
            antigens: AntigenScheme::Nine,
            ..Default::default()
        };
        let p = Perception::new(cfg);
        let mut ir = [0u16; 8];
        ir[5] = 140;
        ir[2] = 140;
        assert_eq!(p.classify(&frame(ir)).antigen, 5);
        ir[2] = 139;
        assert_eq!(p.classify(&frame(ir)).antigen, 0);
        ir[2] = 2399;
        assert_eq!(p.classify(&frame(ir)).antigen, 5);
        ir[2] = 2400; // collision wins, right side
        assert_eq!(p.classify(&frame(ir)).antigen, 6);
        ir[2] = 300;
        ir[5] = 2400; // collision left
        assert_eq!(p.classify(&frame(ir)).antigen, 8);
        // plain near under the nine scheme keeps codes 2..4
        assert_eq!(p.classify(&frame(prox(6, 500))).antigen, 4);
        // codes round-trip
        for code in 0..9u8 {
            let k = AntigenKind::from_code(code, AntigenScheme::Nine).unwrap();
            assert_eq!(k.code(AntigenScheme::Nine), code);
        }
        for code in 0..8u8 {
            let k = AntigenKind::from_code(code, AntigenScheme::Eight).unwrap();
            assert_eq!(k.code(AntigenScheme::Eight), code);
        }
        assert_eq!(AntigenKind::from_code(8, AntigenScheme::Eight), None);
    }

    #[test]
    fn near_left_right_gate_knob() {
        let cfg = PerceptionConfig {
            antigens: AntigenScheme::Nine,
            near_left_right_needs_obstacle: true,
            ..Default::default()
        };
        let p = Perception::new(cfg);
        let mut ir = [0u16; 8];
        ir[5] = 200;
        ir[2] = 200;
        assert_eq!(p.classify(&frame(ir)).antigen, 0);
        ir[2] = 250;
        assert_eq!(p.classify(&frame(ir)).antigen, 5);
    }

    #[test]
    fn blobs_zones_and_centroid() {
        let p = Perception::new(PerceptionConfig::default());
        let mut f = frame([0; 8]);
        f.image = Some(image_with_blue(&[]));
        let pc = p.classify(&f);
        assert_eq!(pc.antigen, 0);
        assert_eq!(pc.target.unwrap().blue_px, 0);
        for (cols, zone, col) in [
            (&[0u16, 1, 2][..], Zone::Left, 1u16),
            (&[4][..], Zone::Left, 4),
            (&[5][..], Zone::Centre, 5),
            (&[6, 7, 8][..], Zone::Centre, 7),
            (&[9][..], Zone::Centre, 9),
            (&[10][..], Zone::Right, 10),
            (&[13, 14][..], Zone::Right, 14),
        ] {
            f.image = Some(image_with_blue(cols));
            let pc = p.classify(&f);
            assert_eq!(pc.antigen, 1, "{cols:?}");
            let t = pc.target.unwrap();
            assert_eq!(t.zone, Some(zone), "{cols:?}");
            assert_eq!(t.column, Some(col), "{cols:?}");
            assert_eq!(t.blue_px, 3 * cols.len() as u32);
        }
        // two blobs: the larger wins; total blue counts both
        f.image = Some(image_with_blue(&[0, 10, 11]));
        let t = p.classify(&f).target.unwrap();
        assert_eq!(t.blob_px, 6);
        assert_eq!(t.blue_px, 9);
        assert_eq!(t.zone, Some(Zone::Right));
        // obstacle present: the camera is ignored
        f.proximity = prox(0, 300);
        assert_eq!(p.classify(&f).target, None);
    }

    #[test]
    fn blue_test_edges() {
        let p = Perception::new(PerceptionConfig::default());
        assert!(p.is_blue([60, 60, 100]));
        assert!(!p.is_blue([60, 60, 99]));
        assert!(!p.is_blue([61, 0, 100]));
        assert!(!p.is_blue([0, 61, 100]));
    }

    #[test]
    fn min_blob_px_knob() {
        let p = Perception::new(PerceptionConfig {
            min_blob_px: 4,
            ..Default::default()
        });
        let mut f = frame([0; 8]);
        f.image = Some(image_with_blue(&[3]));
        assert_eq!(p.classify(&f).antigen, 0);
        f.image = Some(image_with_blue(&[3, 4]));
        assert_eq!(p.classify(&f).antigen, 1);
    }

    #[test]
    fn stop_test_three_frames_over_40() {
        let cfg = PerceptionConfig::default();
        let mut s = StopTest::new(&cfg);
        assert!(!s.update(Some(41)));
        assert!(!s.update(Some(41)));
        assert!(!s.update(Some(40))); // 40 is not "more than 40"
        assert!(!s.update(Some(41)));
        assert!(!s.update(Some(45)));
        assert!(s.update(Some(42)));
        s.reset();
        assert!(!s.update(Some(41)));
        assert!(!s.update(Some(41)));
        assert!(!s.update(None)); // camera skipped → reset (default)
        assert!(!s.update(Some(41)));
        let mut keep = StopTest::new(&PerceptionConfig {
            stop_reset_without_camera: false,
            ..cfg
        });
        keep.update(Some(41));
        keep.update(Some(41));
        keep.update(None);
        assert!(keep.update(Some(41)));
    }

    #[test]
    fn stop_test_on_full_frames() {
        let p = Perception::new(PerceptionConfig::default());
        let mut s = StopTest::new(p.config());
        let mut f = frame([0; 8]);
        let all: Vec<u16> = (0..15).collect();
        f.image = Some(image_with_blue(&all[..14])); // 42 px
        let pc = p.classify(&f);
        assert!(!s.update_percept(&pc));
        assert!(!s.update_percept(&pc));
        assert!(s.update_percept(&pc));
    }

    #[test]
    fn config_validation_names_key() {
        let bad = PerceptionConfig {
            collision_threshold: 200,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().contains("collision_threshold"));
        assert!(PerceptionConfig::default().validate().is_ok());
    }

    #[test]
    fn config_ranges_name_key_and_interval() {
        let d = PerceptionConfig::default;
        let cases = [
            (
                PerceptionConfig {
                    obstacle_threshold: 0,
                    ..d()
                },
                "perception.obstacle_threshold = 0 is outside its allowed interval [1, 4095]",
            ),
            (
                PerceptionConfig {
                    collision_threshold: 5000,
                    ..d()
                },
                "perception.collision_threshold = 5000 is outside its allowed interval [1, 4095]",
            ),
            (
                PerceptionConfig {
                    near_left_right_min: 4096,
                    near_left_right_max: 5000,
                    ..d()
                },
                "perception.near_left_right_min = 4096",
            ),
            (
                PerceptionConfig {
                    near_left_right_max: 4097,
                    ..d()
                },
                "perception.near_left_right_max = 4097 is outside its allowed interval [1, 4096]",
            ),
            (
                PerceptionConfig {
                    min_blob_px: 0,
                    ..d()
                },
                "perception.min_blob_px = 0 is outside its allowed interval [1, ∞)",
            ),
            (
                PerceptionConfig {
                    stop_frames: 0,
                    ..d()
                },
                "perception.stop_frames must be ≥ 1",
            ),
            (
                PerceptionConfig {
                    near_left_right_right_sensor: 8,
                    ..d()
                },
                "perception.near_left_right_right_sensor = 8",
            ),
        ];
        for (cfg, want) in cases {
            let e = cfg.validate().unwrap_err();
            assert!(e.starts_with(want), "{e}");
        }
        // the edges are allowed
        PerceptionConfig {
            obstacle_threshold: 1,
            collision_threshold: 4095,
            near_left_right_min: 0,
            near_left_right_max: 4096,
            ..d()
        }
        .validate()
        .unwrap();
    }
}
