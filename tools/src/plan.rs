//! The full list of trials of the reproduction, in one canonical order, its deterministic
//! shards, and the per-trial RNG seeds.
//!
//! Every trial's seeds are derived from its identity — (base seed, experiment, system, set,
//! world, trial index) — by SplitMix64 mixing, never from the order of execution or the
//! thread, so a shard `K/N` of the list produces exactly the rows the unsharded run produces
//! for those trials.

use std::fmt;
use std::str::FromStr;

/// The three experiments of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Experiment {
    /// Long-term learning, Tables 6 and 7 (§6.1–6.3).
    Ltl,
    /// Short-term learning, eight antigens, Tables 8–10 (§6.4, §6.5).
    Stl,
    /// Short-term learning with nine antigens (§6.6, Tables 11 and 12; H4).
    Nine,
}

impl Experiment {
    /// All experiments in canonical order.
    pub const ALL: [Experiment; 3] = [Experiment::Ltl, Experiment::Stl, Experiment::Nine];

    /// Lower-case name as used on the command line and in the CSVs.
    pub const fn name(self) -> &'static str {
        match self {
            Experiment::Ltl => "ltl",
            Experiment::Stl => "stl",
            Experiment::Nine => "nine",
        }
    }

    const fn id(self) -> u64 {
        match self {
            Experiment::Ltl => 1,
            Experiment::Stl => 2,
            Experiment::Nine => 3,
        }
    }
}

impl FromStr for Experiment {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Experiment::ALL
            .into_iter()
            .find(|e| e.name() == s)
            .ok_or_else(|| format!("unknown experiment {s:?}: expected ltl, stl or nine"))
    }
}

impl fmt::Display for Experiment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A controller of the STL comparison (§6.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SystemId {
    /// Seeded, idiotypic effects.
    Sie,
    /// Seeded, RL only.
    Srl,
    /// Unseeded, idiotypic effects.
    Uie,
    /// Unseeded, RL only.
    Url,
    /// The hand-designed controller as the paper describes it (§3: wander, no steering
    /// towards the target).
    Hdc,
    /// The stronger HDC that steers towards a seen target (`hdc.track_target = true`; not
    /// the paper's, an extra row of Table 8).
    HdcTrack,
}

impl SystemId {
    /// All systems in the paper's order.
    pub const ALL: [SystemId; 6] = [
        SystemId::Sie,
        SystemId::Srl,
        SystemId::Uie,
        SystemId::Url,
        SystemId::Hdc,
        SystemId::HdcTrack,
    ];

    /// Upper-case label as in Tables 8–10 (`SIE`, …, `HDC`).
    pub const fn label(self) -> &'static str {
        match self {
            SystemId::Sie => "SIE",
            SystemId::Srl => "SRL",
            SystemId::Uie => "UIE",
            SystemId::Url => "URL",
            SystemId::Hdc => "HDC",
            SystemId::HdcTrack => "HDC-T",
        }
    }

    /// True for the two unseeded systems (which use a random behaviour set R1 or R2).
    pub const fn unseeded(self) -> bool {
        matches!(self, SystemId::Uie | SystemId::Url)
    }

    const fn id(self) -> u64 {
        self as u64 + 1
    }
}

/// The AIS system of a system id: `None` for the hand-designed controllers (HDC, HDC-T).
pub fn ais_system(s: SystemId) -> Option<epuckd::ais::System> {
    use epuckd::ais::System;
    match s {
        SystemId::Sie => Some(System::Sie),
        SystemId::Srl => Some(System::Srl),
        SystemId::Uie => Some(System::Uie),
        SystemId::Url => Some(System::Url),
        SystemId::Hdc | SystemId::HdcTrack => None,
    }
}

impl FromStr for SystemId {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        SystemId::ALL
            .into_iter()
            .find(|x| x.label().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown system {s:?}: expected SIE, SRL, UIE, URL or HDC"))
    }
}

/// The behaviour set a system starts from: the GA seeds / nothing (`-`), or one of the two
/// random sets R1, R2 of the unseeded systems (§6.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SetId {
    /// Seeded systems and HDC.
    None,
    /// Random behaviour set R1.
    R1,
    /// Random behaviour set R2.
    R2,
}

impl SetId {
    /// Label as in Tables 8–10 (`-`, `R1`, `R2`).
    pub const fn label(self) -> &'static str {
        match self {
            SetId::None => "-",
            SetId::R1 => "R1",
            SetId::R2 => "R2",
        }
    }

    /// Stream id of the random set (used to derive its seed).
    pub const fn id(self) -> u64 {
        self as u64
    }
}

impl FromStr for SetId {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "-" => Ok(SetId::None),
            "R1" => Ok(SetId::R1),
            "R2" => Ok(SetId::R2),
            _ => Err(format!("unknown behaviour set {s:?}: expected -, R1 or R2")),
        }
    }
}

/// The worlds of the STL comparison; `pen` stands in for the paper's real world.
pub const STL_WORLDS: [&str; 3] = ["world3", "world4", "pen"];
/// The worlds of the LTL experiments.
pub const LTL_WORLDS: [&str; 2] = ["world1", "world2"];

/// A GA population scheme of Table 6: `populations` autonomous populations of `size`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Scheme {
    /// Number of autonomous populations (1 or 5).
    pub populations: usize,
    /// Robots per population.
    pub size: usize,
}

impl Scheme {
    /// The six schemes of Table 6 in the paper's order.
    pub const TABLE6: [Scheme; 6] = [
        Scheme::new(1, 25),
        Scheme::new(1, 40),
        Scheme::new(1, 50),
        Scheme::new(5, 5),
        Scheme::new(5, 8),
        Scheme::new(5, 10),
    ];

    /// A scheme.
    pub const fn new(populations: usize, size: usize) -> Scheme {
        Scheme { populations, size }
    }

    /// Label as in Table 6 (`25`, `5x8`, …).
    pub fn label(&self) -> String {
        if self.populations == 1 {
            self.size.to_string()
        } else {
            format!("{}x{}", self.populations, self.size)
        }
    }
}

impl FromStr for Scheme {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("bad population scheme {s:?}: expected N or PxN");
        match s.split_once('x') {
            Some((p, n)) => Ok(Scheme::new(
                p.parse().map_err(|_| bad())?,
                n.parse().map_err(|_| bad())?,
            )),
            None => Ok(Scheme::new(1, s.parse().map_err(|_| bad())?)),
        }
    }
}

/// One trial of the reproduction.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TrialSpec {
    /// One GA run (one repeat of a Table 6 cell).
    Ltl {
        /// `world1` or `world2`.
        world: &'static str,
        /// Population scheme.
        scheme: Scheme,
        /// Repeat index (0-based).
        repeat: u32,
    },
    /// One STL run (one of the 30 trials of a Table 8 cell), eight or nine antigens.
    Stl {
        /// [`Experiment::Stl`] or [`Experiment::Nine`].
        experiment: Experiment,
        /// The controller.
        system: SystemId,
        /// Its starting behaviour set.
        set: SetId,
        /// `world3`, `world4` or `pen`.
        world: &'static str,
        /// Trial index (0-based).
        trial: u32,
        /// Which of the experiment's seeds files the seeded systems use (0-based; 0 for the
        /// unseeded systems and HDC).
        file: u8,
    },
}

/// What to run: which experiments and how many trials / repeats.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlanParams {
    /// Base seed of every derived seed.
    pub base_seed: u64,
    /// Experiments to include.
    pub experiments: Vec<Experiment>,
    /// STL trials per system and world (paper: 30).
    pub trials: u32,
    /// LTL repeats per scheme and world (paper: 10).
    pub repeats: u32,
    /// Independent seeds files per STL experiment; the seeded systems run the full trial
    /// count on each (so no verdict rests on one GA run).
    pub seed_files: u8,
}

/// The (system, set) rows of an STL experiment: Table 8's seven for eight antigens and the
/// tracking HDC as an eighth (not in the paper); for nine
/// antigens R1 only and no HDC (§6.6: "only R1 is used for the unseeded systems"; the HDC
/// does not use antigens).
pub fn stl_rows(experiment: Experiment) -> Vec<(SystemId, SetId)> {
    use SetId::*;
    use SystemId::*;
    match experiment {
        Experiment::Stl => vec![
            (Sie, None),
            (Srl, None),
            (Uie, R1),
            (Url, R1),
            (Uie, R2),
            (Url, R2),
            (Hdc, None),
            (HdcTrack, None),
        ],
        Experiment::Nine => vec![(Sie, None), (Srl, None), (Uie, R1), (Url, R1)],
        Experiment::Ltl => vec![],
    }
}

/// The full trial list in canonical order.
pub fn full_plan(p: &PlanParams) -> Vec<TrialSpec> {
    let mut out = Vec::new();
    for &e in &Experiment::ALL {
        if !p.experiments.contains(&e) {
            continue;
        }
        match e {
            Experiment::Ltl => {
                for world in LTL_WORLDS {
                    for scheme in Scheme::TABLE6 {
                        for repeat in 0..p.repeats {
                            out.push(TrialSpec::Ltl {
                                world,
                                scheme,
                                repeat,
                            });
                        }
                    }
                }
            }
            Experiment::Stl | Experiment::Nine => {
                for (system, set) in stl_rows(e) {
                    let files = if matches!(system, SystemId::Sie | SystemId::Srl) {
                        p.seed_files.max(1)
                    } else {
                        1
                    };
                    for file in 0..files {
                        for world in STL_WORLDS {
                            for trial in 0..p.trials {
                                out.push(TrialSpec::Stl {
                                    experiment: e,
                                    system,
                                    set,
                                    world,
                                    trial,
                                    file,
                                });
                            }
                        }
                    }
                }
            }
        }
    }
    out
}

/// A deterministic slice `K/N` of a trial list (K is 1-based): the trials whose canonical
/// index `i` has `i mod N = K − 1` (round robin, so every shard gets a mix of cheap and
/// expensive trials).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based shard number.
    pub k: u32,
    /// Number of shards.
    pub n: u32,
}

impl Shard {
    /// The whole list.
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// The trials of this shard, keeping canonical order.
    pub fn select<T: Clone>(&self, plan: &[T]) -> Vec<T> {
        plan.iter()
            .enumerate()
            .filter(|(i, _)| *i as u64 % u64::from(self.n) == u64::from(self.k - 1))
            .map(|(_, t)| t.clone())
            .collect()
    }
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("bad shard {s:?}: expected K/N with 1 ≤ K ≤ N, e.g. 3/8");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (u32, u32) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if n == 0 || k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// SplitMix64 finaliser.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Derive an independent seed from `base` and a path of identifiers.
pub fn derive_seed(base: u64, path: &[u64]) -> u64 {
    let mut h = mix(base);
    for &x in path {
        h = mix(h ^ mix(x));
    }
    h
}

/// A stable 64-bit id of a name (FNV-1a), for seeding by world name.
pub fn name_id(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Stream tags of the derived seeds.
mod stream {
    pub const CONTROLLER: u64 = 1;
    pub const LAYOUT: u64 = 2;
    pub const RANDOM_SET: u64 = 3;
    pub const GA: u64 = 4;
    pub const SEEDS: u64 = 5;
}

impl TrialSpec {
    /// The experiment this trial belongs to.
    pub fn experiment(&self) -> Experiment {
        match self {
            TrialSpec::Ltl { .. } => Experiment::Ltl,
            TrialSpec::Stl { experiment, .. } => *experiment,
        }
    }

    /// The RNG seed of the trial's controller (STL) or GA run (LTL): derived from (base,
    /// experiment, system, set, world, index).
    pub fn seed(&self, base: u64) -> u64 {
        match self {
            TrialSpec::Ltl {
                world,
                scheme,
                repeat,
            } => derive_seed(
                base,
                &[
                    stream::GA,
                    name_id(world),
                    scheme.populations as u64,
                    scheme.size as u64,
                    u64::from(*repeat),
                ],
            ),
            TrialSpec::Stl {
                experiment,
                system,
                set,
                world,
                trial,
                file,
            } => {
                let mut path = vec![
                    stream::CONTROLLER,
                    experiment.id(),
                    system.id(),
                    set.id(),
                    name_id(world),
                    u64::from(*trial),
                ];
                // File 0 keeps the seeds of the single-file plan.
                if *file > 0 {
                    path.push(u64::from(*file));
                }
                derive_seed(base, &path)
            }
        }
    }

    /// The seed of the world's layout (start, target, obstacles, wanderer) for an STL trial:
    /// derived from (base, world, index) only, so every system meets the same 30 layouts in a
    /// world (common random numbers: the comparison is between controllers, not layouts).
    pub fn layout_seed(&self, base: u64) -> u64 {
        match self {
            TrialSpec::Ltl { .. } => self.seed(base),
            TrialSpec::Stl { world, trial, .. } => {
                derive_seed(base, &[stream::LAYOUT, name_id(world), u64::from(*trial)])
            }
        }
    }
}

/// Seed of the random behaviour set `set` (R1, R2) of the unseeded systems: shared by UIE and
/// URL and by every trial (§6.4: "two different initially-random behaviour sets").
pub fn random_set_seed(base: u64, experiment: Experiment, set: SetId) -> u64 {
    derive_seed(base, &[stream::RANDOM_SET, experiment.id(), set.id()])
}

/// Seed of the (first attempt of the) GA run that evolves seeds file `file` (0-based) of
/// `experiment` (§6.4); file 0 keeps the seed of the single-file plan.
pub fn seeds_ga_seed(base: u64, experiment: Experiment, file: u8) -> u64 {
    if file == 0 {
        derive_seed(base, &[stream::SEEDS, experiment.id()])
    } else {
        derive_seed(base, &[stream::SEEDS, experiment.id(), u64::from(file)])
    }
}

/// The key of seeds file `file` of `experiment` in `meta.json` and the data set: `stl`,
/// `stl-2`, …, `nine`, `nine-2`, … (its file is `seeds-<key>.json`).
pub fn seeds_key(experiment: Experiment, file: u8) -> String {
    if file == 0 {
        experiment.name().to_string()
    } else {
        format!("{}-{}", experiment.name(), u32::from(file) + 1)
    }
}

/// The inverse of [`seeds_key`].
pub fn parse_seeds_key(key: &str) -> Option<(Experiment, u8)> {
    let (name, file) = match key.split_once('-') {
        Some((n, k)) => (n, k.parse::<u8>().ok()?.checked_sub(1)?),
        None => (key, 0),
    };
    let e: Experiment = name.parse().ok()?;
    (e != Experiment::Ltl && (file > 0 || !key.contains('-'))).then_some((e, file))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> PlanParams {
        PlanParams {
            base_seed: 7,
            experiments: Experiment::ALL.to_vec(),
            trials: 30,
            repeats: 10,
            seed_files: 5,
        }
    }

    #[test]
    fn full_plan_sizes() {
        let plan = full_plan(&params());
        let count = |e| plan.iter().filter(|t| t.experiment() == e).count();
        assert_eq!(count(Experiment::Ltl), 2 * 6 * 10);
        // SIE and SRL on each of the 5 seeds files, Table 8's other five rows and the
        // tracking HDC.
        assert_eq!(count(Experiment::Stl), (2 * 5 + 6) * 3 * 30);
        assert_eq!(count(Experiment::Nine), (2 * 5 + 2) * 3 * 30);
    }

    #[test]
    fn shards_partition_the_plan() {
        let plan = full_plan(&params());
        let n = 7;
        let mut all: Vec<TrialSpec> = (1..=n).flat_map(|k| Shard { k, n }.select(&plan)).collect();
        assert_eq!(all.len(), plan.len());
        all.sort();
        let mut sorted = plan.clone();
        sorted.sort();
        assert_eq!(all, sorted);
    }

    #[test]
    fn seeds_are_identity_based_and_distinct() {
        let plan = full_plan(&params());
        let mut seeds: Vec<u64> = plan.iter().map(|t| t.seed(7)).collect();
        seeds.sort();
        seeds.dedup();
        assert_eq!(seeds.len(), plan.len());
        // Same identity, same seed, wherever it sits in a list.
        let t = &plan[100];
        assert_eq!(t.seed(7), t.clone().seed(7));
        assert_ne!(t.seed(7), t.seed(8));
        // Layouts are shared by systems in the same world and trial.
        let a = TrialSpec::Stl {
            experiment: Experiment::Stl,
            system: SystemId::Sie,
            set: SetId::None,
            world: "pen",
            trial: 3,
            file: 0,
        };
        let b = TrialSpec::Stl {
            experiment: Experiment::Nine,
            system: SystemId::Url,
            set: SetId::R1,
            world: "pen",
            trial: 3,
            file: 0,
        };
        assert_eq!(a.layout_seed(7), b.layout_seed(7));
        assert_ne!(a.seed(7), b.seed(7));
        // Other seeds files: same layouts, other controller seeds.
        let c = TrialSpec::Stl {
            experiment: Experiment::Stl,
            system: SystemId::Sie,
            set: SetId::None,
            world: "pen",
            trial: 3,
            file: 2,
        };
        assert_eq!(a.layout_seed(7), c.layout_seed(7));
        assert_ne!(a.seed(7), c.seed(7));
        assert_ne!(
            seeds_ga_seed(7, Experiment::Stl, 0),
            seeds_ga_seed(7, Experiment::Stl, 1)
        );
        for (e, k) in [
            (Experiment::Stl, 0),
            (Experiment::Nine, 4),
            (Experiment::Stl, 1),
        ] {
            assert_eq!(parse_seeds_key(&seeds_key(e, k)), Some((e, k)));
        }
        assert_eq!(seeds_key(Experiment::Nine, 1), "nine-2");
        assert_eq!(parse_seeds_key("stl-1"), None);
        assert_eq!(parse_seeds_key("ltl"), None);
    }

    #[test]
    fn parse_shards_and_names() {
        assert_eq!("2/5".parse::<Shard>().unwrap(), Shard { k: 2, n: 5 });
        for bad in ["0/5", "6/5", "1/0", "x", "1/"] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.contains(bad), "{e}");
        }
        assert_eq!("5x8".parse::<Scheme>().unwrap(), Scheme::new(5, 8));
        assert_eq!(Scheme::new(1, 25).label(), "25");
        assert_eq!("url".parse::<SystemId>().unwrap(), SystemId::Url);
        assert!("nine".parse::<Experiment>().is_ok());
        assert!("R3".parse::<SetId>().is_err());
    }
}
