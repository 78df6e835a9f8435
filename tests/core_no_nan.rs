//! No NaN anywhere in the learning core: the five controllers (SIE, SRL, UIE, URL, HDC) and
//! the idiotypic network itself, driven by random and adversarial sensor streams and score
//! streams. After every step, every P, C, N, score and wheel command is finite and P stays in
//! [p_min, p_max] (§5.3's clamp).

use std::path::Path;

use epuckd::ais::{AisConfig, Feedback, IdiotypicNetwork, System};
use epuckd::antibody::LimitsKind;
use epuckd::antigen::AntigenScheme;
use epuckd::config::Config;
use epuckd::controller::{AnyController, Controller, ControllerKind, Step};
use epuckd::frame::{CameraImage, SensorFrame};
use epuckd::seeds::SeedsFile;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const KINDS: [ControllerKind; 5] = [
    ControllerKind::Sie,
    ControllerKind::Srl,
    ControllerKind::Uie,
    ControllerKind::Url,
    ControllerKind::Hdc,
];

/// The shipped seeds and the five checked-in seeds files of the reproduction (one of the
/// earlier ones had an all-zero antigen column; these have clamped leaders).
fn seeds_files() -> Vec<SeedsFile> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut paths = vec![root.join("config/seeds.json")];
    paths.push(root.join("docs/experiments/seeds-stl.json"));
    for k in 2..=5 {
        paths.push(root.join(format!("docs/experiments/seeds-stl-{k}.json")));
    }
    paths
        .iter()
        .map(|p| SeedsFile::load(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .collect()
}

/// One reading: eight IR values and, when present, a 15 × 3 frame.
#[derive(Debug, Clone)]
struct Reading {
    proximity: [u16; 8],
    /// Columns 0..15 that are blue (bit c), or `None` for no image.
    blue: Option<u16>,
}

impl Reading {
    fn frame(&self) -> SensorFrame {
        let image = self.blue.map(|mask| {
            let mut rgb = vec![[90, 90, 90]; 45];
            for (i, px) in rgb.iter_mut().enumerate() {
                if mask & (1 << (i % 15)) != 0 {
                    *px = [0, 0, 248];
                }
            }
            CameraImage {
                width: 15,
                height: 3,
                rgb,
            }
        });
        SensorFrame {
            proximity: self.proximity,
            image,
            ..Default::default()
        }
    }
}

/// A segment of a stream, expanded to readings.
#[derive(Debug, Clone)]
enum Segment {
    /// Independent random readings.
    Random(Vec<Reading>),
    /// Every sensor at 4095 (pressed against a wall).
    Saturated(usize),
    /// Every sensor at 0, nothing in view.
    Zero(usize),
    /// One reading repeated.
    Constant(Reading, usize),
    /// Two readings alternating (the antigen flips every step).
    Alternating(Reading, Reading, usize),
    /// The target fills fewer and fewer columns until none is blue.
    Fading(usize),
}

impl Segment {
    fn readings(&self) -> Vec<Reading> {
        let r = |p: [u16; 8], blue: Option<u16>| Reading { proximity: p, blue };
        match self {
            Segment::Random(v) => v.clone(),
            Segment::Saturated(n) => vec![r([4095; 8], None); *n],
            Segment::Zero(n) => vec![r([0; 8], Some(0)); *n],
            Segment::Constant(x, n) => vec![x.clone(); *n],
            Segment::Alternating(a, b, n) => (0..*n)
                .map(|i| if i % 2 == 0 { a.clone() } else { b.clone() })
                .collect(),
            Segment::Fading(n) => (0..*n)
                .map(|i| {
                    let cols = 15usize.saturating_sub(i * 15 / (*n).max(1));
                    r([0; 8], Some(((1u32 << cols) - 1) as u16))
                })
                .collect(),
        }
    }
}

fn reading() -> impl Strategy<Value = Reading> {
    let ir = prop_oneof![
        Just(0u16),
        Just(4095u16),
        0u16..4096,
        240u16..260,
        2390u16..2410
    ];
    (
        proptest::array::uniform8(ir),
        proptest::option::of(any::<u16>()),
    )
        .prop_map(|(proximity, blue)| Reading { proximity, blue })
}

fn segment() -> impl Strategy<Value = Segment> {
    prop_oneof![
        proptest::collection::vec(reading(), 1..200).prop_map(Segment::Random),
        (1usize..400).prop_map(Segment::Saturated),
        (1usize..400).prop_map(Segment::Zero),
        (reading(), 1usize..600).prop_map(|(r, n)| Segment::Constant(r, n)),
        (reading(), reading(), 1usize..400).prop_map(|(a, b, n)| Segment::Alternating(a, b, n)),
        (1usize..100).prop_map(Segment::Fading),
    ]
}

/// Everything a step and the controller's state hold is finite, and P is in range.
fn check(c: &AnyController, s: &Step, cfg: &AisConfig) -> Result<(), String> {
    let limit = 1100;
    if i32::from(s.command.left).abs() > limit || i32::from(s.command.right).abs() > limit {
        return Err(format!("wheel command {:?} beyond ±{limit}", s.command));
    }
    let r = &s.record;
    if let Some(x) = r.score.filter(|x| !x.is_finite()) {
        return Err(format!("score {x}"));
    }
    if let Some(x) = r
        .paratope
        .iter()
        .chain(&r.concentrations)
        .find(|x| !x.is_finite())
    {
        return Err(format!("record P/C {x}"));
    }
    if let Some(ais) = c.ais() {
        network_ok(ais.network(), cfg)?;
    }
    Ok(())
}

fn network_ok(net: &IdiotypicNetwork, cfg: &AisConfig) -> Result<(), String> {
    for (name, m) in [
        ("P", net.paratope()),
        ("C", net.concentrations()),
        ("N", net.clones()),
    ] {
        if let Some(x) = m.iter().find(|x| !x.is_finite()) {
            return Err(format!("{name} holds {x}"));
        }
    }
    if let Some(x) = net
        .paratope()
        .iter()
        .find(|x| !(cfg.p_min..=cfg.p_max).contains(*x))
    {
        return Err(format!("P = {x} outside [{}, {}]", cfg.p_min, cfg.p_max));
    }
    if let Some(x) = net.last_strengths().iter().find(|x| !x.is_finite()) {
        return Err(format!("strength {x}"));
    }
    Ok(())
}

fn drive(cfg: &Config, seeds: &SeedsFile, seed: u64, readings: &[Reading]) -> Result<(), String> {
    for kind in KINDS {
        let mut c = AnyController::new(cfg, kind, Some(seeds), seed).map_err(|e| e.to_string())?;
        for (i, r) in readings.iter().enumerate() {
            let s = c.step(&r.frame());
            check(&c, &s, &cfg.ais).map_err(|e| format!("{kind} step {i}: {e}"))?;
            if s.record.target_found {
                c.begin_run();
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Random and adversarial sensor streams, every controller, a random seeds file and the
    /// defaults or the paper-literal constants.
    #[test]
    fn controllers_stay_finite(
        segments in proptest::collection::vec(segment(), 1..8),
        file in 0usize..6,
        literal in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let cfg = if literal {
            let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper-literal.toml");
            Config::load(&p).unwrap()
        } else {
            Config::default()
        };
        let files = seeds_files();
        let readings: Vec<Reading> = segments.iter().flat_map(Segment::readings).collect();
        if let Err(e) = drive(&cfg, &files[file], seed, &readings) {
            prop_assert!(false, "{}", e);
        }
    }

    /// The network alone under any finite score stream, subnormal and huge scores included
    /// (eq 6's rescale divides by the column mean, which such scores can make tiny).
    #[test]
    fn network_stays_finite_under_any_finite_score(
        steps in proptest::collection::vec(
            (0usize..8, 0usize..5, prop_oneof![
                -1.0f64..1.0,
                Just(f64::MIN_POSITIVE),
                Just(5e-324),
                Just(-5e-324),
                Just(1e300),
                Just(-1e300),
                Just(0.0),
            ]),
            1..3000,
        ),
        system in prop_oneof![Just(System::Sie), Just(System::Uie), Just(System::Srl), Just(System::Url)],
        file in 0usize..6,
        seed in any::<u64>(),
    ) {
        let cfg = AisConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let files = seeds_files();
        let mut net = if system.seeded() {
            IdiotypicNetwork::seeded(cfg.clone(), system, &files[file], LimitsKind::Stl, &mut rng)
        } else {
            IdiotypicNetwork::unseeded(cfg.clone(), system, AntigenScheme::Eight, LimitsKind::Stl, &mut rng)
        }
        .unwrap();
        for (i, &(antigen, set, score)) in steps.iter().enumerate() {
            let fb = Feedback { set, antigen: (antigen + 1) % 8, score };
            net.cycle(Some(fb), antigen, &mut rng);
            if let Err(e) = network_ok(&net, &cfg) {
                prop_assert!(false, "step {}: {}", i, e);
            }
        }
    }
}

/// 10,000 cycles of one constant reading, for every controller and seeds file: nothing
/// runs away when the antigen never changes (N grows without bound under k3 = 0).
#[test]
fn ten_thousand_constant_cycles() {
    let cfg = Config::default();
    let files = seeds_files();
    let constant = [
        Reading {
            proximity: [0; 8],
            blue: Some(0),
        },
        Reading {
            proximity: [4095; 8],
            blue: None,
        },
        Reading {
            proximity: [300, 0, 0, 0, 0, 0, 0, 300],
            blue: None,
        },
        Reading {
            proximity: [0; 8],
            blue: Some(0b1_1100),
        },
    ];
    for (k, f) in files.iter().enumerate() {
        let r = &constant[k % constant.len()];
        let readings = vec![r.clone(); 10_000];
        drive(&cfg, f, k as u64, &readings).unwrap();
    }
}
