//! `--shard K/N` + `merge` gives the identical CSVs, report and plots as one unsharded run.

use std::path::Path;
use std::time::Duration;

use epuck_tools::plan::{Experiment, PlanParams, Shard};
use epuck_tools::run::{self, RunConfig, SeedsSource, files};
use epuckd::antibody::{Antibody, LimitsKind};
use epuckd::antigen::AntigenScheme;
use epuckd::config::Config;
use epuckd::runs::RunLimits;
use epuckd::seeds::{FORMAT, SeedAntibody, SeedSet, SeedsFile};
use epuckd::trial::TrialSettings;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A stand-in seeds file: five random sets within the §6.4 limits.
fn random_seeds(scheme: AntigenScheme) -> SeedsFile {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let limits = LimitsKind::Stl.limits();
    SeedsFile {
        format: FORMAT.into(),
        antigens: scheme,
        world: "world1".into(),
        limits: LimitsKind::Stl,
        rng_seed: 99,
        generations: 0,
        knobs: serde_json::json!({}),
        attempts: Vec::new(),
        sets: (0..5)
            .map(|i| SeedSet {
                t: 300.0 + 10.0 * f64::from(i),
                c: i,
                antibodies: (0..scheme.count())
                    .map(|j| {
                        Some(SeedAntibody {
                            antigen: j as u8,
                            antibody: Antibody::random(&limits, &mut rng),
                            e: 5.0,
                        })
                    })
                    .collect(),
            })
            .collect(),
    }
}

fn config(shard: Shard) -> RunConfig {
    RunConfig {
        params: PlanParams {
            base_seed: 5,
            experiments: vec![Experiment::Stl, Experiment::Nine],
            trials: 1,
            repeats: 0,
            seed_files: 2,
        },
        shard,
        seeds_stl: (0..2)
            .map(|_| SeedsSource {
                file: random_seeds(AntigenScheme::Eight),
                origin: "test".into(),
            })
            .collect(),
        seeds_nine: (0..2)
            .map(|_| SeedsSource {
                file: random_seeds(AntigenScheme::Nine),
                origin: "test".into(),
            })
            .collect(),
        config: Config::default(),
        settings: TrialSettings {
            limits: RunLimits {
                max_time: Duration::from_secs(30),
                ..RunLimits::default()
            },
            ..TrialSettings::default()
        },
        progress: false,
        options: vec![],
        camera_range_m: None,
    }
}

fn read(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{}/{name}: {e}", dir.display()))
}

#[test]
fn shards_merged_equal_one_unsharded_run() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let stats = run::run(&config(Shard::ALL), &whole, None).unwrap();
    // SIE and SRL on each of the two seeds files: eight antigens 2·2 + 6 rows (with the
    // tracking HDC), nine 2·2 + 2.
    assert_eq!(stats.trials, (10 + 6) * 3);
    let mut dirs = Vec::new();
    for k in 1..=3 {
        let d = tmp.path().join(format!("shard{k}"));
        run::run(&config(Shard { k, n: 3 }), &d, None).unwrap();
        dirs.push(d);
    }
    let merged = tmp.path().join("merged");
    let (n, expected) = run::merge(&dirs, &merged).unwrap();
    assert_eq!(n, expected);
    for f in [
        files::STL,
        files::ACTING,
        files::META,
        files::REPORT,
        "box_stl_q.png",
        "box_nine_C.png",
        "seeds-stl-2.json",
        "seeds-nine-2.json",
    ] {
        assert!(read(&whole, f) == read(&merged, f), "{f} differs");
    }
    let report = String::from_utf8(read(&merged, files::REPORT)).unwrap();
    assert!(
        report.contains("## Per seeds file (2 independent GA runs"),
        "{report}"
    );
    assert!(report.contains("| all files pooled |"), "{report}");
    // A shard alone is a strict subset, and merging a shard twice is refused.
    assert_ne!(read(&dirs[0], files::STL), read(&whole, files::STL));
    let e = run::merge(&[dirs[0].clone(), dirs[0].clone()], &tmp.path().join("dup"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("twice"), "{e}");
    // Runs of different experiments of one sweep merge into the same result too.
    let mut parts = Vec::new();
    for e in [Experiment::Nine, Experiment::Stl] {
        let mut c = config(Shard::ALL);
        c.params.experiments = vec![e];
        let d = tmp.path().join(e.name());
        run::run(&c, &d, None).unwrap();
        parts.push(d);
    }
    let by_experiment = tmp.path().join("by_experiment");
    run::merge(&parts, &by_experiment).unwrap();
    for f in [files::STL, files::META, files::REPORT] {
        assert!(read(&whole, f) == read(&by_experiment, f), "{f} differs");
    }
    // `report` regenerates the identical report from the CSVs.
    let ds = run::load_dataset(&merged).unwrap();
    run::write_report(&ds, &merged).unwrap();
    assert!(read(&whole, files::REPORT) == read(&merged, files::REPORT));
}

#[test]
fn shards_with_other_parameters_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = config(Shard { k: 1, n: 2 });
    a.params.experiments = vec![Experiment::Nine];
    a.params.trials = 1;
    let mut b = a.clone();
    b.shard = Shard { k: 2, n: 2 };
    b.params.base_seed = 6;
    run::run(&a, &tmp.path().join("a"), None).unwrap();
    run::run(&b, &tmp.path().join("b"), None).unwrap();
    let e = run::merge(
        &[tmp.path().join("a"), tmp.path().join("b")],
        &tmp.path().join("m"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("parameters differ"), "{e}");
}
