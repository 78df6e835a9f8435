//! The idiotypic artificial immune system of the STL phase (paper §5.1–5.3, eqs 3–12).
//!
//! `v` antibody sets × `y` antigens of antibodies `A_ij` (5 × 8 in the paper), with
//!
//! * the **paratope** matrix `P` (RL scores, eq 4 when seeded: `P_ij = E_ij · μ_i / φ` with the
//!   relative fitness `μ_i` of eq 3 using `f_i = T_i + ρ C_i`, ρ = 8, φ = 20; unseeded:
//!   `U[0.25, 0.75]`), clamped to `[0, 1]`;
//! * the **idiotope** matrix `I` (eq 5): `I_ij = 1` when `P_ij < σ_j` (the column mean), at
//!   most one 1 per set, chosen at random; recomputed every 120 readings;
//! * **clones** `N` (1000 each at start) and **concentrations** `C_ij = Φ N_ij / Σ N` (eq 8,
//!   Φ = 25).
//!
//! One selection (§5.2): α = argmax_i `P_im` (set `n`); for an idiotypic system the
//! stimulation `ε_im = k1 Σ_j (1 − P_ij) I_nj C_ij C_nj` (eq 9), suppression
//! `δ_im = k2 Σ_j P_nj I_ij C_ij C_nj` (eq 10), `(S_im)_2 = P_im + ε_im − δ_im` (eq 11), clones
//! `N_im ← b (S_im)_2 + N_im (1 − k3)` (eq 7, floored at 0), all `C` recomputed (eq 8), and
//! β = argmax_i `λ_im = C_im (S_im)_2` (eq 12). b = 100, k1 = 0.85, k2 = 1.10, k3 = 0 as in
//! §6.4 (see [`AisConfig::k3`]). α's own set is left out of eqs 9–10 (§5.2, "the other
//! antibodies"). Ties go to the lowest set index. Without idiotypic effects β = α.
//!
//! Learning (§5.3): the antibody that acted is scored, `P ← clamp(P + score)`, then eq 6
//! rescales its antigen's column back to its initial mean `σ_j0` and clamps again (skipped
//! when the column mean is 0). After more than 250 consecutive readings of antigen 0, or more
//! than 15 consecutive obstacle readings, the antibody that acted is penalised (−0.5 with
//! idiotypic effects, −1.0 without), then eq 6; the counter restarts
//! ([`AisConfig::penalty_resets_counter`]). Unseeded systems
//! replace any antibody of the updated column whose P fell below 0.1 by a random behaviour
//! with P ~ U[0.25, 0.75] and the initial clone count, followed by eq 6.
//!
//! The network holds no RNG: every random choice takes one passed in. All learned state is
//! available as a serde [`NetworkSnapshot`] and can be restored.

use nalgebra::{DMatrix, DVector};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::antibody::{Antibody, AntibodyLimits, LimitsKind};
use crate::antigen::AntigenScheme;
use crate::seeds::{Eq4Params, SeedingConfig, SeedsFile};

/// The four STL systems of §6.4.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum System {
    /// Seeded, idiotypic effects.
    Sie,
    /// Seeded, RL only.
    Srl,
    /// Unseeded, idiotypic effects.
    Uie,
    /// Unseeded, RL only.
    Url,
}

impl System {
    /// Uses idiotypic selection (eqs 9–12).
    pub const fn idiotypic(self) -> bool {
        matches!(self, System::Sie | System::Uie)
    }

    /// Starts from a seeds file.
    pub const fn seeded(self) -> bool {
        matches!(self, System::Sie | System::Srl)
    }

    /// Replaces antibodies whose P falls below the threshold (unseeded systems only, §5.3).
    pub const fn replaces(self) -> bool {
        !self.seeded()
    }

    /// Lower-case name (`sie`, `srl`, `uie`, `url`).
    pub const fn name(self) -> &'static str {
        match self {
            System::Sie => "sie",
            System::Srl => "srl",
            System::Uie => "uie",
            System::Url => "url",
        }
    }
}

/// `[ais]` configuration: every constant of §5 (defaults: the paper's values and the
/// docs/algorithm.md §6 proposals).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AisConfig {
    /// Number of antibody sets `v` of an unseeded network (§5.1: 5). Seeded networks take
    /// the number of sets in the seeds file.
    pub sets: usize,
    /// φ of eq 4 (20).
    pub phi: f64,
    /// ρ of eq 2 used in eq 3 (8).
    pub rho: f64,
    /// Lower bound of random initial P (§5.1: 0.25).
    pub random_p_min: f64,
    /// Upper bound of random initial P (§5.1: 0.75).
    pub random_p_max: f64,
    /// Idiotope recomputed every this many readings (§5.1: 120).
    pub idiotope_period: u32,
    /// Initial clones per antibody (§5.2: 1000).
    pub initial_clones: f64,
    /// Φ of eq 8 (25).
    pub concentration_scale: f64,
    /// b of eq 7 (100).
    pub b: f64,
    /// k1 of eq 9, stimulation (0.85).
    pub k1: f64,
    /// k2 of eq 10, suppression (1.10).
    pub k2: f64,
    /// k3 of eq 7, the clone death rate (§6.4: 0, the default). §6.4 chose b, k1, k2, k3 "to
    /// yield a mean idiotypic difference rate of approximately 20 %"; read as the mean of
    /// the per-trial rates, as the paper reports its other figures, the paper's k3 = 0 gives
    /// SIE 20.5 / 16.1 / 26.1 % in world3 / world4 / pen (docs/stl.md). A k3 > 0 makes the
    /// clone counts relax towards `b S₂ / k3` and raises the rate.
    pub k3: f64,
    /// Floor clone counts at `clone_floor` (docs/algorithm.md §6.2: floor at 0).
    pub clone_floor_enabled: bool,
    /// The clone floor (0).
    pub clone_floor: f64,
    /// Include the first-stage winner's own set `i = n` in eqs 9, 10. The paper (§5.2)
    /// compares α's idiotope "with the paratopes of the other antibodies" and its paratope
    /// "with the idiotopes of the others", so the default is `false`: for α, ε = δ = 0 and
    /// `(S_nm)_2 = P_nm`. `true` lets α stimulate itself by up to `k1·C²` (β = α almost always).
    pub self_interaction: bool,
    /// Lowest P (§5.3: 0).
    pub p_min: f64,
    /// Highest P (§5.3: 1).
    pub p_max: f64,
    /// Rescale the scored column back to its initial mean, eq 6.
    pub rescale: bool,
    /// Penalty after more than this many consecutive antigen-0 readings (§5.3: 250).
    pub wander_limit: u32,
    /// Penalty after more than this many consecutive obstacle readings (§5.3: 15).
    pub obstacle_limit: u32,
    /// Restart the antigen-0 and obstacle counters after a §5.3 penalty (docs/algorithm.md §2
    /// [PROPOSED], the default: one penalty per 251 wandering readings). The paper's text says
    /// only that P is adjusted "when the antigen code has remained at 0 for more than 250
    /// iterations" (and after "more than 15 consecutive obstacle encounters"); read literally
    /// (`false`) the condition holds, and the penalty falls, at every further reading until
    /// the antigen changes.
    pub penalty_resets_counter: bool,
    /// The penalty with idiotypic effects (§5.3: 0.5).
    pub penalty_idiotypic: f64,
    /// The penalty with RL only (§5.3: 1.0).
    pub penalty_rl: f64,
    /// Unseeded systems replace antibodies with P below this (§5.3: 0.1).
    pub replace_below: f64,
    /// How a seeds file becomes the initial P (eqs 3, 4; `[ais.seeding]`).
    pub seeding: SeedingConfig,
}

impl Default for AisConfig {
    fn default() -> Self {
        AisConfig {
            sets: 5,
            phi: 20.0,
            rho: 8.0,
            random_p_min: 0.25,
            random_p_max: 0.75,
            idiotope_period: 120,
            initial_clones: 1000.0,
            concentration_scale: 25.0,
            b: 100.0,
            k1: 0.85,
            k2: 1.10,
            k3: 0.0,
            clone_floor_enabled: true,
            clone_floor: 0.0,
            self_interaction: false,
            p_min: 0.0,
            p_max: 1.0,
            rescale: true,
            wander_limit: 250,
            obstacle_limit: 15,
            penalty_resets_counter: true,
            penalty_idiotypic: 0.5,
            penalty_rl: 1.0,
            replace_below: 0.1,
            seeding: SeedingConfig::default(),
        }
    }
}

impl AisConfig {
    /// Check values; the error names the key.
    pub fn validate(&self) -> Result<(), String> {
        if self.sets == 0 {
            return Err("ais.sets must be ≥ 1".into());
        }
        let finite = [
            ("phi", self.phi),
            ("rho", self.rho),
            ("random_p_min", self.random_p_min),
            ("random_p_max", self.random_p_max),
            ("initial_clones", self.initial_clones),
            ("concentration_scale", self.concentration_scale),
            ("b", self.b),
            ("k1", self.k1),
            ("k2", self.k2),
            ("k3", self.k3),
            ("clone_floor", self.clone_floor),
            ("p_min", self.p_min),
            ("p_max", self.p_max),
            ("penalty_idiotypic", self.penalty_idiotypic),
            ("penalty_rl", self.penalty_rl),
            ("replace_below", self.replace_below),
        ];
        if let Some((k, v)) = finite.iter().find(|(_, v)| !v.is_finite()) {
            return Err(format!("ais.{k} = {v} must be a finite number"));
        }
        if self.phi == 0.0 {
            return Err("ais.phi must not be 0".into());
        }
        if self.p_min > self.p_max {
            return Err(format!(
                "ais.p_min = {} must not exceed ais.p_max = {}",
                self.p_min, self.p_max
            ));
        }
        if self.random_p_min > self.random_p_max {
            return Err(format!(
                "ais.random_p_min = {} must not exceed ais.random_p_max = {}",
                self.random_p_min, self.random_p_max
            ));
        }
        if self.initial_clones <= 0.0 {
            return Err(format!(
                "ais.initial_clones = {} must be > 0",
                self.initial_clones
            ));
        }
        if self.idiotope_period == 0 {
            return Err("ais.idiotope_period must be ≥ 1".into());
        }
        // Allowed intervals of every constant (the error names the key and the interval).
        let inf = f64::INFINITY;
        let ranges = [
            ("phi", self.phi, 0.0, inf, false),
            ("rho", self.rho, 0.0, inf, true),
            (
                "concentration_scale",
                self.concentration_scale,
                0.0,
                inf,
                false,
            ),
            ("b", self.b, 0.0, inf, true),
            ("k1", self.k1, 0.0, inf, true),
            ("k2", self.k2, 0.0, inf, true),
            ("k3", self.k3, 0.0, 1.0, true),
            ("clone_floor", self.clone_floor, 0.0, inf, true),
            ("p_min", self.p_min, 0.0, 1.0, true),
            ("p_max", self.p_max, 0.0, 1.0, true),
            (
                "random_p_min",
                self.random_p_min,
                self.p_min,
                self.p_max,
                true,
            ),
            (
                "random_p_max",
                self.random_p_max,
                self.p_min,
                self.p_max,
                true,
            ),
            ("penalty_idiotypic", self.penalty_idiotypic, 0.0, inf, true),
            ("penalty_rl", self.penalty_rl, 0.0, inf, true),
            (
                "replace_below",
                self.replace_below,
                self.p_min,
                self.p_max,
                true,
            ),
        ];
        for (k, v, lo, hi, closed) in ranges {
            let ok = (if closed { v >= lo } else { v > lo }) && v <= hi;
            if !ok {
                let open = if closed { '[' } else { '(' };
                let close = if hi.is_infinite() { ')' } else { ']' };
                let hi = if hi.is_infinite() {
                    "∞".to_string()
                } else {
                    hi.to_string()
                };
                return Err(format!(
                    "ais.{k} = {v} is outside its allowed interval {open}{lo}, {hi}{close}"
                ));
            }
        }
        if !(self.seeding.p_floor.is_finite() && self.seeding.p_floor >= 0.0) {
            return Err(format!(
                "ais.seeding.p_floor = {} must be a finite number ≥ 0",
                self.seeding.p_floor
            ));
        }
        Ok(())
    }

    /// The constants of eqs 3 and 4 for [`SeedsFile::initial_paratope`].
    pub fn eq4(&self) -> Eq4Params {
        Eq4Params {
            rho: self.rho,
            phi: self.phi,
            p_min: self.p_min,
            p_max: self.p_max,
            random_p: (self.random_p_min, self.random_p_max),
        }
    }

    /// The penalty of §5.3 for `system`.
    pub fn penalty(&self, system: System) -> f64 {
        if system.idiotypic() {
            self.penalty_idiotypic
        } else {
            self.penalty_rl
        }
    }
}

/// A network that cannot be built or restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AisError {
    /// The seeds file does not suit the system / antigen scheme.
    #[error("seeds: {0}")]
    Seeds(String),
    /// A snapshot is inconsistent.
    #[error("network state: {0}")]
    State(String),
    /// The configuration is inconsistent.
    #[error("{0}")]
    Config(String),
}

/// Counters of one network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Counters {
    /// Sensor readings processed.
    pub readings: u64,
    /// Readings since the idiotope was last computed.
    pub since_idiotope: u32,
    /// Consecutive antigen-0 readings.
    pub unseen_run: u32,
    /// Consecutive obstacle readings.
    pub obstacle_run: u32,
    /// Selections made.
    pub selections: u64,
    /// Selections where α ≠ β.
    pub differences: u64,
    /// §5.3 penalties applied.
    pub penalties: u64,
    /// Unseeded replacements made.
    pub replacements: u64,
}

impl Counters {
    /// The idiotypic difference rate: share of selections with α ≠ β (§6.4).
    pub fn difference_rate(&self) -> Option<f64> {
        (self.selections > 0).then(|| self.differences as f64 / self.selections as f64)
    }
}

/// The result of one selection (§5.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// The antigen `m`.
    pub antigen: usize,
    /// First-stage winner α (set index `n`).
    pub alpha: usize,
    /// Third-stage winner β (set index `p`); equal to α without idiotypic effects.
    pub beta: usize,
}

impl Selection {
    /// The set whose antibody acts (β).
    pub const fn acting(&self) -> usize {
        self.beta
    }

    /// α ≠ β.
    pub const fn is_difference(&self) -> bool {
        self.alpha != self.beta
    }
}

/// RL feedback for the antibody that acted in the previous step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Feedback {
    /// Set of the antibody.
    pub set: usize,
    /// Antigen of the antibody.
    pub antigen: usize,
    /// The RL score (Table 4 STL column).
    pub score: f64,
}

/// What one [`IdiotypicNetwork::cycle`] did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CycleOutcome {
    /// The selection for the current antigen.
    pub selection: Selection,
    /// A §5.3 penalty was applied this cycle.
    pub penalised: bool,
    /// Antibodies replaced this cycle (unseeded systems).
    pub replaced: u32,
    /// The idiotope was recomputed this cycle.
    pub idiotope_refreshed: bool,
}

/// The learned state, serializable (the daemon's `--state` file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkSnapshot {
    /// Always [`NetworkSnapshot::FORMAT`].
    pub format: String,
    /// The system.
    pub system: System,
    /// Antigen scheme.
    pub antigens: AntigenScheme,
    /// Limits for new random antibodies.
    pub limits: LimitsKind,
    /// Antibodies `[set][antigen]`.
    pub antibodies: Vec<Vec<Antibody>>,
    /// Paratope `P[set][antigen]`.
    pub paratope: Vec<Vec<f64>>,
    /// Initial column means σ_j0.
    pub initial_means: Vec<f64>,
    /// Idiotope: the antigen of each set's non-zero entry, if any.
    pub idiotope: Vec<Option<usize>>,
    /// Clones `N[set][antigen]`.
    pub clones: Vec<Vec<f64>>,
    /// Counters.
    pub counters: Counters,
}

impl NetworkSnapshot {
    /// Format tag of this version.
    pub const FORMAT: &'static str = "epuckd-ais-state/1";
}

/// The idiotypic network.
#[derive(Debug, Clone, PartialEq)]
pub struct IdiotypicNetwork {
    cfg: AisConfig,
    system: System,
    scheme: AntigenScheme,
    limits_kind: LimitsKind,
    limits: AntibodyLimits,
    antibodies: Vec<Vec<Antibody>>,
    p: DMatrix<f64>,
    sigma0: DVector<f64>,
    idiotope: DMatrix<f64>,
    idiotope_of: Vec<Option<usize>>,
    n: DMatrix<f64>,
    c: DMatrix<f64>,
    s2: Vec<f64>,
    counters: Counters,
}

/// Relative fitness of eq 3 (= eq 1): `μ_i = 1 / (f_i Σ_k 1/f_k)`.
pub fn relative_fitness(f: &[f64]) -> Vec<f64> {
    let inv: f64 = f.iter().map(|x| 1.0 / x).sum();
    f.iter().map(|x| 1.0 / (x * inv)).collect()
}

impl IdiotypicNetwork {
    /// Build from explicit parts (the antibodies `[set][antigen]` and `P`); `P` is clamped to
    /// `[p_min, p_max]`, σ_j0 taken from it, the idiotope drawn with `rng`, and every antibody
    /// gets the initial clones.
    pub fn from_parts<R: Rng + ?Sized>(
        cfg: AisConfig,
        system: System,
        scheme: AntigenScheme,
        limits_kind: LimitsKind,
        antibodies: Vec<Vec<Antibody>>,
        p: DMatrix<f64>,
        rng: &mut R,
    ) -> Result<IdiotypicNetwork, AisError> {
        cfg.validate().map_err(AisError::Config)?;
        let (v, y) = (antibodies.len(), scheme.count());
        if v == 0 {
            return Err(AisError::State("no antibody sets".into()));
        }
        if antibodies.iter().any(|row| row.len() != y) || p.shape() != (v, y) {
            return Err(AisError::State(format!(
                "expected {v} × {y} antibodies and paratope, got paratope {:?}",
                p.shape()
            )));
        }
        if let Some(x) = p.iter().find(|x| !x.is_finite()) {
            return Err(AisError::State(format!("paratope value {x} is not finite")));
        }
        let (lo, hi) = (cfg.p_min, cfg.p_max);
        let mut p = p;
        p.apply(|x| *x = x.clamp(lo, hi));
        let sigma0 = column_means(&p);
        let mut net = IdiotypicNetwork {
            n: DMatrix::from_element(v, y, cfg.initial_clones),
            c: DMatrix::zeros(v, y),
            cfg,
            system,
            scheme,
            limits_kind,
            limits: limits_kind.limits(),
            antibodies,
            p,
            sigma0,
            idiotope: DMatrix::zeros(v, y),
            idiotope_of: vec![None; v],
            s2: vec![0.0; v],
            counters: Counters::default(),
        };
        net.update_concentrations();
        net.refresh_idiotope(rng);
        Ok(net)
    }

    /// An unseeded network (§5.1): `cfg.sets` random sets, P ~ U[random_p_min, random_p_max].
    pub fn unseeded<R: Rng + ?Sized>(
        cfg: AisConfig,
        system: System,
        scheme: AntigenScheme,
        limits_kind: LimitsKind,
        rng: &mut R,
    ) -> Result<IdiotypicNetwork, AisError> {
        cfg.validate().map_err(AisError::Config)?;
        let (v, y) = (cfg.sets, scheme.count());
        let limits = limits_kind.limits();
        let mut antibodies = Vec::with_capacity(v);
        let mut p = DMatrix::zeros(v, y);
        for i in 0..v {
            let mut row = Vec::with_capacity(y);
            for j in 0..y {
                row.push(Antibody::random(&limits, rng));
                p[(i, j)] = random_p(&cfg, rng);
            }
            antibodies.push(row);
        }
        Self::from_parts(cfg, system, scheme, limits_kind, antibodies, p, rng)
    }

    /// A seeded network (§5.1): the sets of `seeds`, P from eqs 3, 4 as `cfg.seeding` says
    /// ([`SeedsFile::initial_paratope`]: ties broken by `E μ`, E or at random, never by set
    /// index); a null antibody becomes a random one (within `limits_kind`) with
    /// P ~ U[random_p_min, random_p_max] (docs/algorithm.md §5.4 item 6).
    pub fn seeded<R: Rng + ?Sized>(
        cfg: AisConfig,
        system: System,
        seeds: &SeedsFile,
        limits_kind: LimitsKind,
        rng: &mut R,
    ) -> Result<IdiotypicNetwork, AisError> {
        cfg.validate().map_err(AisError::Config)?;
        seeds
            .validate()
            .map_err(|e| AisError::Seeds(e.to_string()))?;
        let scheme = seeds.antigens;
        let (v, y) = (seeds.sets.len(), scheme.count());
        let seeded_p = seeds
            .initial_paratope(&cfg.eq4(), &cfg.seeding, rng)
            .map_err(|e| AisError::Seeds(e.to_string()))?;
        let limits = limits_kind.limits();
        let mut antibodies = Vec::with_capacity(v);
        let mut p = DMatrix::zeros(v, y);
        for (i, set) in seeds.sets.iter().enumerate() {
            let mut row = Vec::with_capacity(y);
            for (j, a) in set.antibodies.iter().enumerate() {
                match (a, seeded_p[i][j]) {
                    (Some(a), Some(sp)) => {
                        row.push(a.antibody);
                        p[(i, j)] = sp.p;
                    }
                    _ => {
                        row.push(Antibody::random(&limits, rng));
                        p[(i, j)] = random_p(&cfg, rng);
                    }
                }
            }
            antibodies.push(row);
        }
        Self::from_parts(cfg, system, scheme, limits_kind, antibodies, p, rng)
    }

    /// Restore a snapshot (checked for shape and finiteness).
    pub fn restore(cfg: AisConfig, snap: &NetworkSnapshot) -> Result<IdiotypicNetwork, AisError> {
        cfg.validate().map_err(AisError::Config)?;
        let bad = |m: String| Err(AisError::State(m));
        if snap.format != NetworkSnapshot::FORMAT {
            return bad(format!(
                "format {:?} is not {:?}",
                snap.format,
                NetworkSnapshot::FORMAT
            ));
        }
        let (v, y) = (snap.antibodies.len(), snap.antigens.count());
        if v == 0 {
            return bad("antibodies: no sets".into());
        }
        let rows_ok = |name: &str, m: &Vec<Vec<f64>>| -> Result<DMatrix<f64>, AisError> {
            if m.len() != v || m.iter().any(|r| r.len() != y) {
                return Err(AisError::State(format!(
                    "{name}: expected {v} × {y} values"
                )));
            }
            if let Some(x) = m.iter().flatten().find(|x| !x.is_finite()) {
                return Err(AisError::State(format!("{name}: value {x} is not finite")));
            }
            Ok(DMatrix::from_fn(v, y, |i, j| m[i][j]))
        };
        if snap.antibodies.iter().any(|r| r.len() != y) {
            return bad(format!("antibodies: expected {v} × {y} antibodies"));
        }
        // Seeded antibodies obey their seeds file's limits (Table 2, or the §6.4 STL limits,
        // whose reverse-turn speeds 300..400 lie below Table 2's 500), new random ones
        // `snap.limits`: an antibody is valid when it fits either set.
        let (table2, stl) = (AntibodyLimits::table2(), AntibodyLimits::stl());
        for (i, row) in snap.antibodies.iter().enumerate() {
            for (j, a) in row.iter().enumerate() {
                a.validate(&table2)
                    .or_else(|_| a.validate(&stl))
                    .map_err(|e| {
                        AisError::State(format!("antibodies[{i}][{j}].{}: {e}", e.attr()))
                    })?;
            }
        }
        let p = rows_ok("paratope", &snap.paratope)?;
        let n = rows_ok("clones", &snap.clones)?;
        if snap.initial_means.len() != y || snap.initial_means.iter().any(|x| !x.is_finite()) {
            return bad(format!("initial_means: expected {y} finite values"));
        }
        if snap.idiotope.len() != v || snap.idiotope.iter().flatten().any(|&j| j >= y) {
            return bad(format!(
                "idiotope: expected {v} entries, each null or < {y}"
            ));
        }
        let mut net = IdiotypicNetwork {
            cfg,
            system: snap.system,
            scheme: snap.antigens,
            limits_kind: snap.limits,
            limits: snap.limits.limits(),
            antibodies: snap.antibodies.clone(),
            p,
            sigma0: DVector::from_vec(snap.initial_means.clone()),
            idiotope: DMatrix::zeros(v, y),
            idiotope_of: vec![None; v],
            n,
            c: DMatrix::zeros(v, y),
            s2: vec![0.0; v],
            counters: snap.counters,
        };
        net.set_idiotope(&snap.idiotope);
        net.update_concentrations();
        Ok(net)
    }

    /// The learned state.
    pub fn snapshot(&self) -> NetworkSnapshot {
        let rows = |m: &DMatrix<f64>| -> Vec<Vec<f64>> {
            (0..m.nrows())
                .map(|i| m.row(i).iter().copied().collect())
                .collect()
        };
        NetworkSnapshot {
            format: NetworkSnapshot::FORMAT.into(),
            system: self.system,
            antigens: self.scheme,
            limits: self.limits_kind,
            antibodies: self.antibodies.clone(),
            paratope: rows(&self.p),
            initial_means: self.sigma0.iter().copied().collect(),
            idiotope: self.idiotope_of.clone(),
            clones: rows(&self.n),
            counters: self.counters,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &AisConfig {
        &self.cfg
    }

    /// The system.
    pub fn system(&self) -> System {
        self.system
    }

    /// The antigen scheme.
    pub fn scheme(&self) -> AntigenScheme {
        self.scheme
    }

    /// Number of sets `v`.
    pub fn sets(&self) -> usize {
        self.antibodies.len()
    }

    /// Number of antigens `y`.
    pub fn antigens(&self) -> usize {
        self.scheme.count()
    }

    /// Antibody `A_ij`.
    pub fn antibody(&self, set: usize, antigen: usize) -> &Antibody {
        &self.antibodies[set][antigen]
    }

    /// All antibodies `[set][antigen]`.
    pub fn antibodies(&self) -> &[Vec<Antibody>] {
        &self.antibodies
    }

    /// The paratope matrix `P` (sets × antigens).
    pub fn paratope(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// `P_im` for every set `i` (the antigen's column).
    pub fn paratope_of(&self, antigen: usize) -> Vec<f64> {
        self.p.column(antigen).iter().copied().collect()
    }

    /// The idiotope matrix `I` (eq 5).
    pub fn idiotope(&self) -> &DMatrix<f64> {
        &self.idiotope
    }

    /// The idiotope antigen of each set.
    pub fn idiotope_antigens(&self) -> &[Option<usize>] {
        &self.idiotope_of
    }

    /// Clone counts `N`.
    pub fn clones(&self) -> &DMatrix<f64> {
        &self.n
    }

    /// Concentrations `C` (eq 8).
    pub fn concentrations(&self) -> &DMatrix<f64> {
        &self.c
    }

    /// `C_im` for every set `i`.
    pub fn concentrations_of(&self, antigen: usize) -> Vec<f64> {
        self.c.column(antigen).iter().copied().collect()
    }

    /// The initial column means σ_j0.
    pub fn initial_means(&self) -> &DVector<f64> {
        &self.sigma0
    }

    /// `(S_im)_2` of the last idiotypic selection, per set.
    pub fn last_strengths(&self) -> &[f64] {
        &self.s2
    }

    /// Counters (readings, selections, differences, …).
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Overwrite the idiotope (each set's non-zero antigen, if any).
    pub fn set_idiotope(&mut self, of: &[Option<usize>]) {
        self.idiotope.fill(0.0);
        for (i, slot) in self.idiotope_of.iter_mut().enumerate() {
            *slot = of.get(i).copied().flatten().filter(|&j| j < self.p.ncols());
            if let Some(j) = *slot {
                self.idiotope[(i, j)] = 1.0;
            }
        }
    }

    /// Recompute the idiotope from the current P (eq 5): candidates `P_ij < σ_j`, one chosen
    /// uniformly at random per set.
    pub fn refresh_idiotope<R: Rng + ?Sized>(&mut self, rng: &mut R) {
        let sigma = column_means(&self.p);
        let (v, y) = self.p.shape();
        let mut of = vec![None; v];
        let mut cands = Vec::with_capacity(y);
        for (i, slot) in of.iter_mut().enumerate() {
            cands.clear();
            cands.extend((0..y).filter(|&j| self.p[(i, j)] < sigma[j]));
            if !cands.is_empty() {
                *slot = Some(cands[rng.random_range(0..cands.len())]);
            }
        }
        self.set_idiotope(&of);
        self.counters.since_idiotope = 0;
    }

    /// Eq 8 over the whole network.
    fn update_concentrations(&mut self) {
        let total: f64 = self.n.sum();
        if total > 0.0 {
            let k = self.cfg.concentration_scale / total;
            if k.is_finite() {
                self.c.zip_apply(&self.n, |c, n| *c = k * n);
            } else {
                // A subnormal total makes Φ / ΣN overflow, and 0 · ∞ is NaN: divide first
                // (each N / ΣN is at most 1 when the counts are not negative).
                let phi = self.cfg.concentration_scale;
                self.c.zip_apply(&self.n, |c, n| *c = n / total * phi);
            }
        } else {
            self.c.fill(0.0);
        }
    }

    fn clamp_column(&mut self, j: usize) {
        let (lo, hi) = (self.cfg.p_min, self.cfg.p_max);
        self.p.column_mut(j).apply(|x| *x = x.clamp(lo, hi));
    }

    /// Eq 6 on column `j` (then clamp): skipped when disabled or the column mean is 0.
    ///
    /// `P ← P σ_j0 / σ_jt` as the factor `σ_j0 / σ_jt` times P. When the mean is so small
    /// (subnormal) that the factor overflows, `0 · ∞` would be NaN: P is then divided by the
    /// mean first, which is bounded by the column's length, so the result stays finite.
    pub fn rescale_column(&mut self, j: usize) {
        if !self.cfg.rescale {
            return;
        }
        let mean = self.p.column(j).mean();
        if mean > 0.0 {
            let sigma0 = self.sigma0[j];
            let k = sigma0 / mean;
            if k.is_finite() {
                self.p.column_mut(j).apply(|x| *x *= k);
            } else {
                self.p.column_mut(j).apply(|x| *x = *x / mean * sigma0);
            }
        }
        self.clamp_column(j);
    }

    /// First stage: α = argmax_i P_im (lowest index on ties).
    pub fn first_stage(&self, m: usize) -> usize {
        argmax(self.p.column(m).iter().copied())
    }

    /// Select an antibody for antigen `m` (§5.2): α, and with idiotypic effects eqs 9–12
    /// (updating N and C) for β. Counts the selection and any α ≠ β.
    pub fn select(&mut self, m: usize) -> Selection {
        let alpha = self.first_stage(m);
        let beta = if self.system.idiotypic() {
            self.idiotypic_stage(m, alpha)
        } else {
            alpha
        };
        self.counters.selections += 1;
        if alpha != beta {
            self.counters.differences += 1;
        }
        Selection {
            antigen: m,
            alpha,
            beta,
        }
    }

    /// `(ε_im, δ_im)` of set `i` when set `n` is the first-stage winner: stimulation
    /// `k1 Σ_j (1 − P_ij) I_nj C_ij C_nj` (eq 9) and suppression `k2 Σ_j P_nj I_ij C_ij C_nj`
    /// (eq 10) with the current P, I and C. Zero for `i = n` when `self_interaction` is off.
    /// (Neither depends on the antigen `m`.)
    pub fn stimulation_suppression(&self, i: usize, n: usize) -> (f64, f64) {
        if i == n && !self.cfg.self_interaction {
            return (0.0, 0.0);
        }
        let (mut eps, mut del) = (0.0, 0.0);
        for j in 0..self.p.ncols() {
            let cc = self.c[(i, j)] * self.c[(n, j)];
            eps += (1.0 - self.p[(i, j)]) * self.idiotope[(n, j)] * cc; // eq 9
            del += self.p[(n, j)] * self.idiotope[(i, j)] * cc; // eq 10
        }
        (self.cfg.k1 * eps, self.cfg.k2 * del)
    }

    /// Stages two and three (eqs 9–12) for antigen `m` with first-stage winner set `n`;
    /// returns β's set.
    fn idiotypic_stage(&mut self, m: usize, n: usize) -> usize {
        let v = self.p.nrows();
        for i in 0..v {
            let (eps, del) = self.stimulation_suppression(i, n);
            self.s2[i] = self.p[(i, m)] + eps - del; // eq 11
        }
        for i in 0..v {
            let cfg = &self.cfg;
            let mut nn = cfg.b * self.s2[i] + self.n[(i, m)] * (1.0 - cfg.k3); // eq 7
            if cfg.clone_floor_enabled {
                nn = nn.max(cfg.clone_floor);
            }
            self.n[(i, m)] = nn;
        }
        self.update_concentrations(); // eq 8
        argmax((0..v).map(|i| self.c[(i, m)] * self.s2[i])) // eq 12
    }

    /// RL update of the antibody that acted (§5.3): `P ← clamp(P + score)`, eq 6 on its
    /// column; unseeded systems then replace weak antibodies of that column. Returns the
    /// number replaced.
    pub fn reinforce<R: Rng + ?Sized>(
        &mut self,
        set: usize,
        antigen: usize,
        score: f64,
        rng: &mut R,
    ) -> u32 {
        if set >= self.sets() || antigen >= self.antigens() || !score.is_finite() {
            return 0;
        }
        let (lo, hi) = (self.cfg.p_min, self.cfg.p_max);
        self.p[(set, antigen)] = (self.p[(set, antigen)] + score).clamp(lo, hi);
        self.rescale_column(antigen);
        self.replace_weak(antigen, rng)
    }

    fn replace_weak<R: Rng + ?Sized>(&mut self, j: usize, rng: &mut R) -> u32 {
        if !self.system.replaces() {
            return 0;
        }
        let mut replaced = 0;
        for i in 0..self.sets() {
            if self.p[(i, j)] < self.cfg.replace_below {
                self.antibodies[i][j] = Antibody::random(&self.limits, rng);
                self.p[(i, j)] = random_p(&self.cfg, rng);
                self.n[(i, j)] = self.cfg.initial_clones;
                replaced += 1;
            }
        }
        if replaced > 0 {
            self.rescale_column(j);
            self.update_concentrations();
            self.counters.replacements += u64::from(replaced);
        }
        replaced
    }

    /// One full STL step for the current antigen: RL feedback for the previous action,
    /// the §5.3 counters and penalty, the idiotope refresh every `idiotope_period` readings,
    /// then the selection.
    pub fn cycle<R: Rng + ?Sized>(
        &mut self,
        feedback: Option<Feedback>,
        antigen: usize,
        rng: &mut R,
    ) -> CycleOutcome {
        let antigen = antigen.min(self.antigens() - 1);
        let mut replaced = 0;
        if let Some(fb) = feedback {
            replaced += self.reinforce(fb.set, fb.antigen, fb.score, rng);
        }
        // §5.3 adjustments
        let ct = &mut self.counters;
        if antigen == 0 {
            ct.unseen_run = ct.unseen_run.saturating_add(1);
        } else {
            ct.unseen_run = 0;
        }
        if antigen >= 2 {
            ct.obstacle_run = ct.obstacle_run.saturating_add(1);
        } else {
            ct.obstacle_run = 0;
        }
        let mut due = false;
        let reset = self.cfg.penalty_resets_counter;
        if ct.unseen_run > self.cfg.wander_limit {
            if reset {
                ct.unseen_run = 0;
            }
            due = true;
        }
        if ct.obstacle_run > self.cfg.obstacle_limit {
            if reset {
                ct.obstacle_run = 0;
            }
            due = true;
        }
        let mut penalised = false;
        if due {
            let (set, a) = match feedback {
                Some(fb) if fb.set < self.sets() && fb.antigen < self.antigens() => {
                    (fb.set, fb.antigen)
                }
                _ => (self.first_stage(antigen), antigen),
            };
            let pen = self.cfg.penalty(self.system);
            replaced += self.reinforce(set, a, -pen, rng);
            self.counters.penalties += 1;
            penalised = true;
        }
        self.counters.readings += 1;
        self.counters.since_idiotope += 1;
        let mut idiotope_refreshed = false;
        if self.counters.since_idiotope >= self.cfg.idiotope_period {
            self.refresh_idiotope(rng);
            idiotope_refreshed = true;
        }
        let selection = self.select(antigen);
        CycleOutcome {
            selection,
            penalised,
            replaced,
            idiotope_refreshed,
        }
    }
}

fn random_p<R: Rng + ?Sized>(cfg: &AisConfig, rng: &mut R) -> f64 {
    if cfg.random_p_max > cfg.random_p_min {
        rng.random_range(cfg.random_p_min..cfg.random_p_max)
    } else {
        cfg.random_p_min
    }
}

fn column_means(p: &DMatrix<f64>) -> DVector<f64> {
    DVector::from_iterator(p.ncols(), p.column_iter().map(|c| c.mean()))
}

/// Index of the largest value, the lowest index on ties (docs/algorithm.md §6.2 item 8).
fn argmax(it: impl Iterator<Item = f64>) -> usize {
    let mut best = 0;
    let mut best_v = f64::NEG_INFINITY;
    for (i, v) in it.enumerate() {
        if v > best_v {
            best = i;
            best_v = v;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The worked example of docs/algorithm.md §6.3.
    pub(crate) fn example(p30: f64) -> IdiotypicNetwork {
        #[rustfmt::skip]
        let mut rows = [
            0.40, 0.90, 0.20, 0.55, 0.30, 0.60, 0.10, 0.45,
            0.70, 0.35, 0.50, 0.25, 0.65, 0.20, 0.40, 0.30,
            0.10, 0.60, 0.75, 0.40, 0.20, 0.35, 0.55, 0.80,
            0.55, 0.20, 0.30, 0.70, 0.45, 0.50, 0.25, 0.15,
            0.65, 0.50, 0.45, 0.10, 0.80, 0.40, 0.70, 0.35,
        ];
        rows[3 * 8] = p30;
        let p = DMatrix::from_row_slice(5, 8, &rows);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let limits = AntibodyLimits::table2();
        let abs = (0..5)
            .map(|_| {
                (0..8)
                    .map(|_| Antibody::random(&limits, &mut rng))
                    .collect()
            })
            .collect();
        let mut net = IdiotypicNetwork::from_parts(
            AisConfig {
                k3: 0.0,
                ..AisConfig::default()
            },
            System::Sie,
            AntigenScheme::Eight,
            LimitsKind::Table2,
            abs,
            p,
            &mut rng,
        )
        .unwrap();
        net.set_idiotope(&[Some(2), Some(1), Some(4), Some(1), Some(7)]);
        net
    }

    /// Eq 6 with a subnormal column mean: the factor σ_j0 / σ_jt overflows, and the old
    /// `P · factor` made the zero entries `0 · ∞ = NaN`. Column 0's σ_00 is 0.48: the one
    /// entry 1e-310 over the mean 2e-311 is 5, times 0.48 = 2.4, clamped to 1; zeros stay 0.
    #[test]
    fn eq6_with_a_subnormal_mean_stays_finite() {
        let mut net = example(0.55);
        for (i, x) in [1e-310, 0.0, 0.0, 0.0, 0.0].into_iter().enumerate() {
            net.p[(i, 0)] = x;
        }
        net.rescale_column(0);
        let col: Vec<f64> = net.paratope_of(0);
        assert_eq!(col, [1.0, 0.0, 0.0, 0.0, 0.0]);
        // eq 8 with a subnormal total: C = Φ N / ΣN = 25 for the one count, 0 elsewhere.
        net.n.fill(0.0);
        net.n[(0, 0)] = 1e-310;
        net.update_concentrations();
        assert_eq!(net.concentrations()[(0, 0)], 25.0);
        assert!(net.concentrations().iter().skip(1).all(|&c| c == 0.0));
    }

    #[test]
    fn worked_example_idiotope_candidates() {
        let net = example(0.55);
        let sigma = column_means(net.paratope());
        let want = [0.48, 0.51, 0.44, 0.40, 0.48, 0.41, 0.40, 0.41];
        for j in 0..8 {
            assert!((sigma[j] - want[j]).abs() < 1e-12, "σ_{j}");
        }
        let cands: Vec<Vec<usize>> = (0..5)
            .map(|i| {
                (0..8)
                    .filter(|&j| net.paratope()[(i, j)] < sigma[j])
                    .collect()
            })
            .collect();
        assert_eq!(cands[0], vec![0, 2, 4, 6]);
        assert_eq!(cands[1], vec![1, 3, 5, 7]);
        assert_eq!(cands[2], vec![0, 4, 5]);
        assert_eq!(cands[3], vec![1, 2, 4, 6, 7]);
        assert_eq!(cands[4], vec![1, 3, 5, 7]);
        for c in net.concentrations().iter() {
            assert!((c - 0.625).abs() < 1e-12);
        }
    }

    #[test]
    fn argmax_lowest_index_on_ties() {
        assert_eq!(argmax([1.0, 3.0, 3.0].into_iter()), 1);
        assert_eq!(argmax([f64::NAN, 0.0].into_iter()), 1);
    }

    #[test]
    fn relative_fitness_sums_to_one() {
        let mu = relative_fitness(&[100.0, 200.0, 400.0]);
        assert!((mu.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((mu[0] - 4.0 / 7.0).abs() < 1e-12);
    }
}
