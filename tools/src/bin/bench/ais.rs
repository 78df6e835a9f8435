//! `bench ais`: the cost of one full idiotypic step of a 5 × 8 network, and of one full AIS
//! controller step (perception + RL score + network + wheel speeds).
//!
//! The network is the unseeded idiotypic system (UIE): its step is SIE's plus the
//! replacement check, so no seeds file is needed and the figure bounds both.
//!
//! `ais_step_ns` = one [`IdiotypicNetwork::cycle`]: the RL update of the antibody that acted
//! with eq 6, the §5.3 counters, the idiotope refresh every 120 readings (eq 5), and the
//! three-stage selection (eqs 9–12, clones and concentrations, eqs 7, 8). The antigen stream
//! and scores are precomputed; each figure is the median of 7 rounds of 200,000 steps with
//! `black_box` around inputs and outputs.

use std::hint::black_box;
use std::time::Instant;

use epuckd::ais::{AisConfig, Feedback, IdiotypicNetwork, System};
use epuckd::antibody::LimitsKind;
use epuckd::antigen::AntigenScheme;
use epuckd::config::Config;
use epuckd::controller::{AisController, Controller};
use epuckd::frame::{CameraImage, SensorFrame};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const ROUNDS: usize = 7;
const STEPS: usize = 200_000;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn network_step_ns() -> anyhow::Result<(f64, f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut net = IdiotypicNetwork::unseeded(
        AisConfig::default(),
        System::Uie,
        AntigenScheme::Eight,
        LimitsKind::Table2,
        &mut rng,
    )?;
    // a Markov-ish antigen stream with STL-sized scores
    let stream: Vec<(usize, f64)> = (0..4096)
        .map(|_| {
            let m = if rng.random::<f64>() < 0.5 {
                0
            } else {
                rng.random_range(0..8)
            };
            (m, rng.random_range(-0.2..0.2))
        })
        .collect();
    let mut rounds = Vec::with_capacity(ROUNDS);
    let mut fb: Option<Feedback> = None;
    for _ in 0..ROUNDS {
        let t0 = Instant::now();
        for k in 0..STEPS {
            let (m, score) = stream[k & 4095];
            let out = net.cycle(black_box(fb), black_box(m), &mut rng);
            let sel = black_box(out.selection);
            fb = Some(Feedback {
                set: sel.acting(),
                antigen: m,
                score,
            });
        }
        rounds.push(t0.elapsed().as_nanos() as f64 / STEPS as f64);
    }
    let rate = net.counters().difference_rate().unwrap_or(0.0);
    Ok((median(rounds), rate))
}

fn controller_step_ns() -> anyhow::Result<f64> {
    let cfg = Config::default();
    let mut c = AisController::for_system(&cfg, System::Uie, None, 2)?;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let frames: Vec<SensorFrame> = (0..1024)
        .map(|_| {
            let mut prox = [0u16; 8];
            if rng.random::<f64>() < 0.4 {
                prox[rng.random_range(0..8)] = rng.random_range(250..4000);
            }
            let blue = rng.random_range(0..15u16);
            let rgb = (0..45u16)
                .map(|i| {
                    if i % 15 < blue {
                        [0, 0, 240]
                    } else {
                        [80, 80, 80]
                    }
                })
                .collect();
            SensorFrame {
                proximity: prox,
                image: Some(CameraImage {
                    width: 15,
                    height: 3,
                    rgb,
                }),
                ..Default::default()
            }
        })
        .collect();
    let mut rounds = Vec::with_capacity(ROUNDS);
    for _ in 0..ROUNDS {
        let t0 = Instant::now();
        for k in 0..STEPS {
            let s = c.step(black_box(&frames[k & 1023]));
            black_box(&s);
        }
        rounds.push(t0.elapsed().as_nanos() as f64 / STEPS as f64);
    }
    Ok(median(rounds))
}

/// Print `ais_step_ns`, `ais_controller_step_ns` and the difference rate of the bench stream.
pub fn run() -> anyhow::Result<()> {
    let (ns, rate) = network_step_ns()?;
    println!("ais_step_ns={ns:.0}");
    println!("ais_controller_step_ns={:.0}", controller_step_ns()?);
    println!("ais_bench_difference_rate={rate:.3}");
    Ok(())
}
