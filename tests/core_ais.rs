//! The idiotypic network against hand-computed numbers (docs/algorithm.md §6.3), eq 6,
//! invariants (proptest), seeded vs unseeded initialisation, the §5.3 adjustments and the
//! snapshot.

#![allow(clippy::needless_range_loop)] // matrix indices read best as indices

use epuckd::ais::{AisConfig, Feedback, IdiotypicNetwork, NetworkSnapshot, System};
use epuckd::antibody::{Antibody, AntibodyLimits, AntibodyType, Direction, LimitsKind};
use epuckd::antigen::AntigenScheme;
use epuckd::seeds::{FORMAT, SeedAntibody, SeedSet, SeedsFile};
use nalgebra::DMatrix;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[rustfmt::skip]
const EXAMPLE_P: [f64; 40] = [
    0.40, 0.90, 0.20, 0.55, 0.30, 0.60, 0.10, 0.45,
    0.70, 0.35, 0.50, 0.25, 0.65, 0.20, 0.40, 0.30,
    0.10, 0.60, 0.75, 0.40, 0.20, 0.35, 0.55, 0.80,
    0.55, 0.20, 0.30, 0.70, 0.45, 0.50, 0.25, 0.15,
    0.65, 0.50, 0.45, 0.10, 0.80, 0.40, 0.70, 0.35,
];

fn random_sets(v: usize, y: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<Antibody>> {
    let l = AntibodyLimits::table2();
    (0..v)
        .map(|_| (0..y).map(|_| Antibody::random(&l, rng)).collect())
        .collect()
}

fn example(p30: f64) -> IdiotypicNetwork {
    let mut p = EXAMPLE_P;
    p[24] = p30;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let abs = random_sets(5, 8, &mut rng);
    // the example uses the paper's literal eq 7 constants (b = 100, k3 = 0)
    let mut net = IdiotypicNetwork::from_parts(
        AisConfig {
            k3: 0.0,
            ..AisConfig::default()
        },
        System::Sie,
        AntigenScheme::Eight,
        LimitsKind::Table2,
        abs,
        DMatrix::from_row_slice(5, 8, &p),
        &mut rng,
    )
    .unwrap();
    // the random pick of the example, fixed for the test
    net.set_idiotope(&[Some(2), Some(1), Some(4), Some(1), Some(7)]);
    net
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Paper §5.2: "This involves comparing the idiotope of α with the paratopes of the *other*
/// antibodies to determine how much each is stimulated, and comparing the paratope of α with
/// the idiotopes of *the others* to calculate how much each should be suppressed." So α's own
/// row of the worked example (docs/algorithm.md §6.3) has ε = δ = 0 and S₂ = P.
#[test]
fn worked_example_reproduced_to_four_decimals() {
    let mut net = example(0.55);
    assert!(
        !net.config().self_interaction,
        "the default excludes α's own set"
    );
    // α = set 1 (P = 0.70), j_n = 1
    assert_eq!(net.first_stage(0), 1);
    // (ε, δ) before the selection changes C; α's row (set 1) is zero
    let want_eps_del = [
        (0.0332, 0.2148),
        (0.0, 0.0),
        (0.1328, 0.2793),
        (0.2656, 0.1504),
        (0.1660, 0.1289),
    ];
    for (i, (e, d)) in want_eps_del.iter().enumerate() {
        let (eps, del) = net.stimulation_suppression(i, 1);
        assert!(close(eps, *e, 1e-4), "ε_{i}0 = {eps}");
        assert!(close(del, *d, 1e-4), "δ_{i}0 = {del}");
    }
    let sel = net.select(0);
    let s2 = [0.2184, 0.7000, -0.0465, 0.6652, 0.6871];
    let n_after = [1021.8, 1070.0, 995.4, 1066.5, 1068.7];
    let c_after = [0.63512, 0.66505, 0.61865, 0.66289, 0.66425];
    let lambda = [0.13868, 0.46554, -0.02876, 0.44098, 0.45641];
    for i in 0..5 {
        let s = net.last_strengths()[i];
        let c = net.concentrations()[(i, 0)];
        assert!(close(s, s2[i], 1e-4), "S2_{i} = {s}");
        assert!(close(net.clones()[(i, 0)], n_after[i], 0.05), "N_{i}0");
        assert!(close(c, c_after[i], 1e-4), "C_{i}0 = {c}");
        assert!(close(c * s, lambda[i], 1e-4), "λ_{i} = {}", c * s);
    }
    // α's S₂ is exactly its P
    assert_eq!(net.last_strengths()[1], 0.70);
    // untouched antibodies keep N = 1000; every C is renormalised (eq 8)
    assert_eq!(net.clones()[(0, 1)], 1000.0);
    let total: f64 = net.concentrations().sum();
    assert!(close(total, 25.0, 1e-9));
    assert_eq!((sel.alpha, sel.beta), (1, 1));
    assert!(!sel.is_difference());
    assert_eq!(net.counters().differences, 0);
}

#[test]
fn worked_example_beta_differs_from_alpha() {
    let mut net = example(0.68);
    let sel = net.select(0);
    assert_eq!(sel.alpha, 1);
    assert_eq!(sel.beta, 3);
    assert!(sel.is_difference());
    let s3 = net.last_strengths()[3];
    assert!(close(s3, 0.7952, 1e-4), "S2_3 = {s3}");
    assert_eq!(net.last_strengths()[1], 0.70, "α's S₂ = P");
    let l3 = net.concentrations()[(3, 0)] * s3;
    let l1 = net.concentrations()[(1, 0)] * net.last_strengths()[1];
    assert!(close(l3, 0.53341, 1e-4), "λ_3 = {l3}");
    assert!(close(l1, 0.46539, 1e-4), "λ_1 = {l1}");
    assert_eq!(net.counters().differences, 1);
    assert_eq!(net.counters().difference_rate(), Some(1.0));
}

/// The literal reading the project used before (`self_interaction = true`, not the text):
/// α stimulates itself (ε_10 = k1 (1 − P_11) C² = 0.2158), raising its S₂ from 0.70 to 0.7654.
#[test]
fn self_interaction_knob_lets_alpha_stimulate_itself() {
    let mut p = EXAMPLE_P;
    p[24] = 0.55;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let abs = random_sets(5, 8, &mut rng);
    let cfg = AisConfig {
        self_interaction: true,
        k3: 0.0,
        ..AisConfig::default()
    };
    let mut net = IdiotypicNetwork::from_parts(
        cfg,
        System::Sie,
        AntigenScheme::Eight,
        LimitsKind::Table2,
        abs,
        DMatrix::from_row_slice(5, 8, &p),
        &mut rng,
    )
    .unwrap();
    net.set_idiotope(&[Some(2), Some(1), Some(4), Some(1), Some(7)]);
    let (eps, del) = net.stimulation_suppression(1, 1);
    assert!(
        close(eps, 0.2158, 1e-4) && close(del, 0.1504, 1e-4),
        "{eps} {del}"
    );
    let sel = net.select(0);
    assert_eq!((sel.alpha, sel.beta), (1, 1));
    let s1 = net.last_strengths()[1];
    assert!(close(s1, 0.7654, 1e-4), "S2_1 = {s1}");
    let l1 = net.concentrations()[(1, 0)] * s1;
    assert!(close(l1, 0.51208, 1e-4), "λ_1 = {l1}");
}

#[test]
fn rl_only_systems_pick_alpha_and_keep_clones() {
    let mut p = EXAMPLE_P;
    p[24] = 0.68;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let abs = random_sets(5, 8, &mut rng);
    let mut net = IdiotypicNetwork::from_parts(
        AisConfig::default(),
        System::Srl,
        AntigenScheme::Eight,
        LimitsKind::Table2,
        abs,
        DMatrix::from_row_slice(5, 8, &p),
        &mut rng,
    )
    .unwrap();
    let sel = net.select(0);
    assert_eq!((sel.alpha, sel.beta), (1, 1));
    assert!(net.clones().iter().all(|&n| n == 1000.0));
}

#[test]
fn eq6_restores_each_column_mean() {
    let mut net = example(0.55);
    let sigma0: Vec<f64> = net.initial_means().iter().copied().collect();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    // scores small enough that no value is clamped
    for (set, antigen, score) in [(1, 0, 0.05), (3, 0, -0.1), (0, 3, 0.2), (4, 7, -0.04)] {
        net.reinforce(set, antigen, score, &mut rng);
    }
    for j in 0..8 {
        let mean = net.paratope().column(j).mean();
        assert!(
            close(mean, sigma0[j], 1e-12),
            "column {j}: {mean} vs {}",
            sigma0[j]
        );
    }
    // the rescaling is proportional: column 0 after +0.05 on set 1 and −0.1 on set 3
    let p = net.paratope();
    let ratio = p[(0, 0)] / 0.40;
    assert!(close(p[(2, 0)] / 0.10, ratio, 1e-12));
}

#[test]
fn seeded_initialisation_eqs_3_4() {
    let ab = |j: u8, e: f64| {
        Some(SeedAntibody {
            antigen: j,
            antibody: Antibody {
                u: AntibodyType::ForwardTurn,
                s: 200,
                f: None,
                a: Some(60),
                d: Some(Direction::L),
                rf: None,
                ra: None,
            },
            e,
        })
    };
    // f = T + 8 C: 100, 200, 400, 400, 800 → Σ 1/f = 0.0275
    let tc = [
        (100.0, 0),
        (120.0, 10),
        (320.0, 10),
        (400.0, 0),
        (720.0, 10),
    ];
    let sets: Vec<SeedSet> = tc
        .iter()
        .enumerate()
        .map(|(i, &(t, c))| SeedSet {
            t,
            c,
            antibodies: (0..8u8)
                .map(|j| {
                    if i == 2 && j == 5 {
                        None
                    } else {
                        ab(j, 10.0 * f64::from(j) - 10.0)
                    }
                })
                .collect(),
        })
        .collect();
    let seeds = SeedsFile {
        format: FORMAT.into(),
        antigens: AntigenScheme::Eight,
        world: "world1".into(),
        limits: LimitsKind::Stl,
        rng_seed: 1,
        generations: 3,
        knobs: serde_json::json!({}),
        attempts: Vec::new(),
        sets,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    // the paper's text of eqs 3, 4 (fixed φ, no floor); ties are separated by at most a few
    // TIE_STEPs (1e-6), never left to the set index
    let paper = AisConfig {
        seeding: epuckd::seeds::SeedingConfig::paper(),
        ..AisConfig::default()
    };
    let net =
        IdiotypicNetwork::seeded(paper, System::Sie, &seeds, LimitsKind::Stl, &mut rng).unwrap();
    let f = [100.0, 200.0, 400.0, 400.0, 800.0];
    let inv: f64 = f.iter().map(|x| 1.0 / x).sum();
    for i in 0..5 {
        let mu = 1.0 / (f[i] * inv);
        for j in 0..8 {
            if i == 2 && j == 5 {
                // null antibody → random behaviour within the STL limits, P in [0.25, 0.75]
                let p = net.paratope()[(i, j)];
                assert!((0.25..0.75).contains(&p), "{p}");
                net.antibody(i, j).validate(&AntibodyLimits::stl()).unwrap();
                continue;
            }
            let e = 10.0 * j as f64 - 10.0;
            let want = (e * mu / 20.0).clamp(0.0, 1.0);
            assert!(close(net.paratope()[(i, j)], want, 1e-5), "P_{i}{j}");
            assert_eq!(net.antibody(i, j).s, 200);
        }
    }
    // μ_0 = 1 / (100 · 0.0275) = 0.3636…; P_07 = 60 · μ_0 / 20 = 1.0909 → clamped to 1
    assert_eq!(net.paratope()[(0, 7)], 1.0);
    assert!(close(
        net.paratope()[(4, 3)],
        20.0 * (1.0 / (800.0 * inv)) / 20.0,
        1e-12
    ));
    assert!(net.paratope()[(1, 0)] < 1e-5); // E < 0 → 0
    // idiotope: at most one per set, each a below-mean candidate
    let sigma = net.initial_means();
    for (i, j) in net.idiotope_antigens().iter().enumerate() {
        if let Some(j) = *j {
            assert!(net.paratope()[(i, j)] < sigma[j]);
        }
        let row_sum: f64 = net.idiotope().row(i).sum();
        assert!(row_sum <= 1.0);
    }
    // all concentrations start at 25 / 40
    assert!(net.concentrations().iter().all(|&c| close(c, 0.625, 1e-12)));
    // a seeds file that does not fit: zero fitness
    let mut bad = seeds.clone();
    bad.sets[0].t = 0.0;
    bad.sets[0].c = 0;
    let e = IdiotypicNetwork::seeded(
        AisConfig::default(),
        System::Sie,
        &bad,
        LimitsKind::Stl,
        &mut rng,
    )
    .unwrap_err();
    assert!(e.to_string().contains("sets[0]"), "{e}");
}

#[test]
fn unseeded_initialisation() {
    let mk = |seed| {
        IdiotypicNetwork::unseeded(
            AisConfig::default(),
            System::Uie,
            AntigenScheme::Nine,
            LimitsKind::Table2,
            &mut ChaCha8Rng::seed_from_u64(seed),
        )
        .unwrap()
    };
    let a = mk(3);
    assert_eq!((a.sets(), a.antigens()), (5, 9));
    assert!(a.paratope().iter().all(|p| (0.25..0.75).contains(p)));
    for i in 0..5 {
        for j in 0..9 {
            a.antibody(i, j)
                .validate(&AntibodyLimits::table2())
                .unwrap();
        }
    }
    assert_eq!(a, mk(3), "same seed, same network");
    assert_ne!(a.paratope(), mk(4).paratope());
}

#[test]
fn wander_and_obstacle_penalties() {
    for (system, pen) in [(System::Sie, 0.5), (System::Srl, 1.0)] {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let abs = random_sets(5, 8, &mut rng);
        let p = DMatrix::from_element(5, 8, 0.8);
        let cfg = AisConfig {
            rescale: false,
            ..Default::default()
        };
        let mut net = IdiotypicNetwork::from_parts(
            cfg,
            system,
            AntigenScheme::Eight,
            LimitsKind::Table2,
            abs,
            p,
            &mut rng,
        )
        .unwrap();
        let fb = |set| {
            Some(Feedback {
                set,
                antigen: 0,
                score: 0.0,
            })
        };
        // 250 readings of antigen 0: no penalty yet; the 251st triggers it
        let mut set = net.cycle(None, 0, &mut rng).selection.acting();
        for _ in 1..250 {
            let out = net.cycle(fb(set), 0, &mut rng);
            assert!(!out.penalised);
            set = out.selection.acting();
        }
        let before = net.paratope()[(set, 0)];
        let out = net.cycle(fb(set), 0, &mut rng);
        assert!(out.penalised, "{system:?}");
        assert!(close(
            net.paratope()[(set, 0)],
            (before - pen).max(0.0),
            1e-12
        ));
        assert_eq!(net.counters().penalties, 1);
        assert_eq!(net.counters().unseen_run, 0);
        // 16 consecutive obstacle readings
        let mut fbk = None;
        for k in 0..16 {
            let out = net.cycle(fbk, 5, &mut rng);
            assert_eq!(out.penalised, k == 15, "obstacle reading {k}");
            fbk = Some(Feedback {
                set: out.selection.acting(),
                antigen: 5,
                score: 0.0,
            });
        }
        assert_eq!(net.counters().penalties, 2);
    }
}

#[test]
fn unseeded_replacement_below_threshold() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut net = IdiotypicNetwork::unseeded(
        AisConfig::default(),
        System::Url,
        AntigenScheme::Eight,
        LimitsKind::Table2,
        &mut rng,
    )
    .unwrap();
    let before = *net.antibody(2, 4);
    let n = net.reinforce(2, 4, -1.0, &mut rng);
    assert!(n >= 1);
    assert_ne!(*net.antibody(2, 4), before);
    assert!(
        net.paratope()
            .column(4)
            .iter()
            .all(|&p| p >= 0.1 || p == 0.0)
    );
    assert_eq!(net.counters().replacements, u64::from(n));
    // seeded systems never replace
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut seeded_like = IdiotypicNetwork::unseeded(
        AisConfig::default(),
        System::Srl,
        AntigenScheme::Eight,
        LimitsKind::Table2,
        &mut rng,
    )
    .unwrap();
    assert_eq!(seeded_like.reinforce(2, 4, -1.0, &mut rng), 0);
}

#[test]
fn idiotope_refreshes_every_120_readings() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut net = IdiotypicNetwork::unseeded(
        AisConfig::default(),
        System::Uie,
        AntigenScheme::Eight,
        LimitsKind::Table2,
        &mut rng,
    )
    .unwrap();
    let mut refreshed = vec![];
    for k in 1..=360u32 {
        if net
            .cycle(None, (k % 8) as usize, &mut rng)
            .idiotope_refreshed
        {
            refreshed.push(k);
        }
    }
    assert_eq!(refreshed, vec![120, 240, 360]);
}

#[test]
fn snapshot_round_trip_continues_identically() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut net = IdiotypicNetwork::unseeded(
        AisConfig::default(),
        System::Uie,
        AntigenScheme::Eight,
        LimitsKind::Table2,
        &mut rng,
    )
    .unwrap();
    let drive = |net: &mut IdiotypicNetwork, rng: &mut ChaCha8Rng, steps: u32| {
        let mut fb = None;
        let mut out = vec![];
        for k in 0..steps {
            let m = ((k * 7 + 3) % 8) as usize;
            let sel = net.cycle(fb, m, rng).selection;
            out.push(sel);
            fb = Some(Feedback {
                set: sel.acting(),
                antigen: m,
                score: if k % 3 == 0 { -0.1 } else { 0.05 },
            });
        }
        out
    };
    drive(&mut net, &mut rng, 300);
    let json = serde_json::to_string(&net.snapshot()).unwrap();
    let snap: NetworkSnapshot = serde_json::from_str(&json).unwrap();
    let mut restored = IdiotypicNetwork::restore(AisConfig::default(), &snap).unwrap();
    assert_eq!(restored.snapshot(), net.snapshot());
    let mut rng2 = rng.clone();
    assert_eq!(
        drive(&mut net, &mut rng, 200),
        drive(&mut restored, &mut rng2, 200)
    );
    assert_eq!(restored.paratope(), net.paratope());
    // a corrupted snapshot is rejected with the field named
    let mut bad = snap.clone();
    bad.paratope[1].pop();
    let e = IdiotypicNetwork::restore(AisConfig::default(), &bad).unwrap_err();
    assert!(e.to_string().contains("paratope"), "{e}");
}

fn system_strategy() -> impl Strategy<Value = System> {
    prop_oneof![
        Just(System::Sie),
        Just(System::Srl),
        Just(System::Uie),
        Just(System::Url)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// P never leaves [0, 1] and concentrations always sum to Φ, whatever the scores.
    #[test]
    fn paratope_bounded_and_concentrations_sum_to_phi(
        system in system_strategy(),
        seed in any::<u64>(),
        steps in prop::collection::vec((0usize..8, -1.5f64..1.5), 1..400),
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut net = IdiotypicNetwork::unseeded(
            AisConfig::default(), system, AntigenScheme::Eight, LimitsKind::Table2, &mut rng,
        ).unwrap();
        let mut fb = None;
        for (m, score) in steps {
            let out = net.cycle(fb, m, &mut rng);
            prop_assert!(net.paratope().iter().all(|p| (0.0..=1.0).contains(p)));
            let total: f64 = net.concentrations().sum();
            prop_assert!((total - 25.0).abs() < 1e-9, "ΣC = {}", total);
            prop_assert!(net.clones().iter().all(|&n| n >= 0.0));
            if !system.idiotypic() {
                prop_assert_eq!(out.selection.alpha, out.selection.beta);
            }
            fb = Some(Feedback { set: out.selection.acting(), antigen: m, score });
        }
    }

    /// Eq 6 restores the column mean whenever no value needs clamping.
    #[test]
    fn eq6_preserves_mean_without_clamping(
        seed in any::<u64>(),
        set in 0usize..5,
        antigen in 0usize..8,
        score in -0.2f64..0.2,
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut net = IdiotypicNetwork::unseeded(
            AisConfig::default(), System::Sie, AntigenScheme::Eight, LimitsKind::Table2, &mut rng,
        ).unwrap();
        let sigma0 = net.initial_means()[antigen];
        net.reinforce(set, antigen, score, &mut rng);
        let mean = net.paratope().column(antigen).mean();
        // with P in [0.25, 0.75] and |score| < 0.2 the rescaled values stay inside [0, 1]
        prop_assert!((mean - sigma0).abs() < 1e-12);
    }
}

/// §5.3 says P is adjusted "when the antigen code has remained at 0 for more than 250
/// iterations". `penalty_resets_counter = true` (default, docs/algorithm.md [PROPOSED]) penalises
/// once per 251 wandering readings; `false` (the literal reading) at every reading after the
/// 250th until the antigen changes, and the counter restarts only when it does.
#[test]
fn wander_penalty_repeats_without_counter_reset() {
    for (reset, want) in [
        (true, vec![251, 502]),
        (false, (251..=510).collect::<Vec<_>>()),
    ] {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let abs = random_sets(5, 8, &mut rng);
        let cfg = AisConfig {
            rescale: false,
            penalty_resets_counter: reset,
            ..Default::default()
        };
        let mut net = IdiotypicNetwork::from_parts(
            cfg,
            System::Srl,
            AntigenScheme::Eight,
            LimitsKind::Table2,
            abs,
            DMatrix::from_element(5, 8, 0.8),
            &mut rng,
        )
        .unwrap();
        let mut fb: Option<Feedback> = None;
        let mut penalised_at = Vec::new();
        for reading in 1..=510 {
            let out = net.cycle(fb, 0, &mut rng);
            if out.penalised {
                penalised_at.push(reading);
            }
            fb = Some(Feedback {
                set: out.selection.acting(),
                antigen: 0,
                score: 0.0,
            });
        }
        assert_eq!(penalised_at, want, "reset = {reset}");
        // a target reading ends the wander either way
        net.cycle(fb, 1, &mut rng);
        assert_eq!(net.counters().unseen_run, 0);
        assert!(!net.cycle(None, 0, &mut rng).penalised);
    }
}
