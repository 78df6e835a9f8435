//! Seeds that carry information (§5.1, eqs 3, 4): no antigen of the shipped seeds file, or of
//! the seeds of ten GA runs, starts the AIS with a tie at the top P (which the first stage
//! would break by set index); every attempt the §6.4 re-runs made is recorded.

use std::path::Path;

use epuckd::ais::{IdiotypicNetwork, System};
use epuckd::antibody::LimitsKind;
use epuckd::config::Config;
use epuckd::ga::evaluation::{EvalConfig, LtlProblem};
use epuckd::ga::seeding::{self, STL_TARGET_C, STL_TARGET_T};
use epuckd::ga::{Ga, GaKnobs, GaParams, StoppingRule};
use epuckd::seeds::SeedsFile;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Every antigen's largest initial P is strictly above the others, in the network the AIS
/// builds (so its argmax never falls back on the lowest set index).
fn assert_no_top_tie(seeds: &SeedsFile, what: &str) {
    let mut cfg = Config::default();
    cfg.antibody.limits = seeds.limits;
    for trial in 0..5 {
        let mut rng = ChaCha8Rng::seed_from_u64(trial);
        let net =
            IdiotypicNetwork::seeded(cfg.ais.clone(), System::Sie, seeds, seeds.limits, &mut rng)
                .unwrap();
        let p = net.paratope();
        for j in 0..p.ncols() {
            let mut col: Vec<f64> = p.column(j).iter().copied().collect();
            col.sort_by(|a, b| b.total_cmp(a));
            assert!(
                col.len() < 2 || col[0] > col[1],
                "{what}: antigen {j} starts with a tie at the top P: {col:?}"
            );
        }
    }
}

#[test]
fn shipped_seeds_have_no_top_tie_and_meet_the_stl_target() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/seeds.json");
    let seeds = SeedsFile::load(&path).unwrap();
    assert_no_top_tie(&seeds, "config/seeds.json");
    let last = seeds
        .attempts
        .last()
        .expect("the shipped file records its attempts");
    assert!(
        last.met && last.t < STL_TARGET_T && last.c < STL_TARGET_C,
        "{last:?}"
    );
    assert_eq!(last.seed, seeds.rng_seed);
    assert_eq!(seeds.knobs["assessed"]["T"].as_f64(), Some(last.t));
}

#[test]
fn ten_ga_runs_give_seeds_without_top_ties() {
    let knobs = GaKnobs {
        time_limit_s: 150.0,
        ..GaKnobs::default()
    };
    let world = epuck_sim::World::builtin("world1").unwrap();
    let problem = LtlProblem::new(
        "world1",
        world,
        EvalConfig::default(),
        LimitsKind::Stl,
        knobs.clone(),
    );
    for seed in 0..10 {
        let params = GaParams {
            populations: 5,
            size: 2,
            seed,
            rule: StoppingRule::Stl,
            knobs: knobs.clone(),
            max_generations: Some(1),
        };
        let ga = Ga::new(&problem, params).unwrap();
        let result = ga.run(ga.start(), |_, _| Ok(())).unwrap();
        let attempt = seeding::attempt_of(&result);
        assert!(!attempt.met, "one generation cannot meet g > 0");
        let file = seeding::seeds_file(&result, &problem, vec![attempt]);
        file.validate().unwrap();
        assert_no_top_tie(&file, &format!("GA seed {seed}"));
    }
}
