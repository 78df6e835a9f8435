//! `--through-link` (protocol bytes to the virtual robot over a loopback link in tokio's
//! paused time) gives exactly the direct path's results.

use std::process::Command;

use epuck_sim::World;
use epuckd::antibody::LimitsKind;
use epuckd::ga::GaKnobs;
use epuckd::ga::evaluation::{EvalConfig, evaluate_direct};
use epuckd::ga::ltl::Robot;
use epuckd::ga::through_link::evaluate_through_link;

#[test]
fn one_evaluation_is_identical_on_both_paths() {
    let knobs = GaKnobs {
        time_limit_s: 120.0,
        ..GaKnobs::default()
    };
    let limits = LimitsKind::Table2.limits();
    for (world, seed) in [("world1", 3u64), ("world2", 11)] {
        let w = World::builtin(world).unwrap();
        let cfg = EvalConfig::default();
        let mut robot = Robot::null(8);
        // Two runs each: the second starts from the behaviours evolved in the first.
        for run in 0..2 {
            let d = evaluate_direct(&robot, &w, &cfg, limits, &knobs, seed + run, 99 + run);
            let l = evaluate_through_link(&robot, &w, &cfg, limits, &knobs, seed + run, 99 + run)
                .unwrap();
            assert_eq!(d, l, "{world} run {run}");
            assert!(d.stats.steps > 100, "{:?}", d.stats);
            assert!(d.stats.camera_reads > 0, "{:?}", d.stats);
            robot = d.robot;
        }
    }
}

#[test]
fn a_small_ga_through_the_link_writes_the_same_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("small.toml"), "[ga]\ntime_limit_s = 150.0\n").unwrap();
    let run = |out: &str, extra: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_epuckd"))
            .current_dir(d)
            .args([
                "evolve",
                "--world",
                "world1",
                "--populations",
                "2",
                "--size",
                "3",
            ])
            .args(["--max-generations", "2", "--seed", "5", "--quiet"])
            .args(["--config", "small.toml", "--out", out])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read_to_string(d.join(out)).unwrap()
    };
    let direct = run("direct.json", &[]);
    let link = run("link.json", &["--through-link"]);
    assert_eq!(direct, link);
}
