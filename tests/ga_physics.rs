//! The GA's evaluation on the rapier backend: repeatable, and the same through the wire
//! protocol and the virtual robot as on the direct path (one sensor code path over the
//! backend's poses).

use epuck_sim::{Physics, SimConfig, World};
use epuckd::antibody::LimitsKind;
use epuckd::ga::GaKnobs;
use epuckd::ga::evaluation::{EvalConfig, evaluate_direct};
use epuckd::ga::ltl::Robot;
use epuckd::ga::through_link::evaluate_through_link;

#[test]
fn a_rapier_evaluation_is_repeatable_and_identical_through_the_link() {
    let knobs = GaKnobs {
        time_limit_s: 100.0,
        ..GaKnobs::default()
    };
    let limits = LimitsKind::Table2.limits();
    // world2 has a wandering robot: a dynamic body the mission robot can shove.
    let w = World::builtin("world2").unwrap_or_else(|e| panic!("{e}"));
    let cfg = EvalConfig {
        sim: SimConfig {
            physics: Physics::Rapier,
            ..SimConfig::default()
        },
        ..EvalConfig::default()
    };
    let robot = Robot::null(8);
    let d = evaluate_direct(&robot, &w, &cfg, limits, &knobs, 11, 99);
    let again = evaluate_direct(&robot, &w, &cfg, limits, &knobs, 11, 99);
    assert_eq!(d, again);
    let l = evaluate_through_link(&robot, &w, &cfg, limits, &knobs, 11, 99)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(d, l);
    assert!(d.stats.steps > 100, "{:?}", d.stats);
    // The backend is really in use: this run touches something, and the runs part there.
    let kin = evaluate_direct(&robot, &w, &EvalConfig::default(), limits, &knobs, 11, 99);
    assert_ne!(d.outcome, kin.outcome);
}
