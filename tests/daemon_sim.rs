//! The daemon end to end on the simulator, in tokio's paused time.

mod daemon_support;

use std::path::PathBuf;
use std::time::Duration;

use epuck_sim::{Sim, World};
use epuckd::config::Config;
use epuckd::config::daemon::MissedTick;
use epuckd::daemon::notify::Notifier;
use epuckd::daemon::pilot::AnyPilot;
use epuckd::daemon::sim_arena::SimArena;
use epuckd::virtual_robot::SharedBody;

use epuckd::daemon::{Daemon, LoopSettings, Outcome, RunLimits, RunStarts, SystemKind};
use tokio::sync::mpsc;

use daemon_support::DirectIo;

fn settings(runs: u32, state_path: Option<PathBuf>) -> LoopSettings {
    LoopSettings {
        tick: Duration::from_millis(192),
        missed_tick: MissedTick::Skip,
        limits: RunLimits::default(),
        runs: Some(runs),
        backoff_min: Duration::from_millis(250),
        backoff_max: Duration::from_secs(8),
        reconnect_attempts: 0,
        system: SystemKind::Sie,
        state_path,
        record_timing: false,
        wheel_origin: None,
        wake_lead: None,
    }
}

fn sie_pilot(dir: &std::path::Path, seed: u64) -> AnyPilot {
    let seeds = dir.join("seeds.json");
    daemon_support::write_seeds(&seeds, 7);
    AnyPilot::build(&Config::default(), SystemKind::Sie, &seeds, seed).unwrap()
}

/// The SIE, directly on the pen simulator (no wire): finds the target within the caps.
#[tokio::test(start_paused = true)]
async fn sie_direct_finds_the_target_in_the_pen() {
    let dir = tempfile::tempdir().unwrap();
    let world = World::builtin("pen").unwrap();
    let body = SharedBody::new(Sim::new(&world, 3));
    let arena = SimArena::new(body.clone(), 0);
    let (_tx, mut rx) = mpsc::unbounded_channel();
    let mut d = Daemon::new(
        settings(3, None),
        sie_pilot(dir.path(), 3),
        DirectIo::new(body),
        RunStarts::Automatic(Box::new(arena)),
        epuckd::record::Sinks::new(),
        Notifier::disabled(),
        Box::new(std::io::stderr()),
    );
    let report = d.run(&mut rx).await.unwrap();
    assert_eq!(report.summaries.len(), 3);
    for s in &report.summaries {
        eprintln!("{s}");
    }
    assert!(
        report.summaries.iter().all(|s| s.outcome == Outcome::Found),
        "{:?}",
        report.summaries
    );
}
