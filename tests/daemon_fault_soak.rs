//! Fault soak in virtual time: the whole daemon (`--transport sim --fast`, the virtual
//! e-puck1 over the in-memory loopback) through 100+ link faults — disconnects, corrupted
//! bytes both ways, and a firmware that freezes (reads, answers nothing) — then SIGTERM.
//!
//! On every connection the first command the robot receives is a stop (after the zeros that
//! close a half-open batch), it arrives within one cycle of the link being back, the daemon
//! counts the ticks lost to recovery, and the last command on the wire is a stop. Prints
//! `key=value` figures (max fault → stop time).

mod daemon_support;
mod link_support;

use std::sync::{Arc, Mutex};
use std::time::Duration;

use epuckd::config::Config;
use epuckd::config::daemon::TransportKind;
use epuckd::daemon::Control;
use epuckd::daemon::launch::{self, LaunchOptions};
use epuckd::frame::RobotModel;
use epuckd::link::BoxStream;
use epuckd::link::impair::{Impairment, impair};
use link_support::{Recorder, WireLog, first_stop_at, lock, stop_is_first, stop_is_last};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tokio::sync::mpsc;
use tokio::time::Instant;

const FAULTS: usize = 100;
const CYCLE: Duration = Duration::from_millis(192);

#[derive(Debug, Clone, Copy, PartialEq)]
enum Fault {
    Disconnect,
    Corrupt,
    Freeze,
}

type Conns = Arc<Mutex<Vec<(Fault, WireLog)>>>;

/// Connection n gets one fault, in turn: a disconnect after 0.3–4 s, corrupted bytes (both
/// directions, then a disconnect), or a freeze after 0.3–2 s.
fn faulty(conns: &Conns, seed: u64) -> launch::StreamWrap {
    let conns = conns.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Box::new(move |inner: BoxStream| {
        let mut c = conns.lock().unwrap();
        let n = c.len();
        let fault = [Fault::Disconnect, Fault::Corrupt, Fault::Freeze][n % 3];
        let secs =
            |rng: &mut ChaCha8Rng, a: f64, b: f64| Duration::from_secs_f64(rng.random_range(a..b));
        let freeze = (fault == Fault::Freeze).then(|| Instant::now() + secs(&mut rng, 0.3, 2.0));
        let (rec, log) = Recorder::new(inner, freeze);
        c.push((fault, log));
        let imp = match fault {
            Fault::Disconnect => Impairment {
                disconnect_every: Some(secs(&mut rng, 0.3, 4.0)),
                seed: seed + n as u64,
                ..Impairment::default()
            },
            Fault::Corrupt => Impairment {
                corrupt_rate: 0.002,
                disconnect_every: Some(secs(&mut rng, 2.0, 5.0)),
                seed: seed + n as u64,
                ..Impairment::default()
            },
            Fault::Freeze => Impairment::default(),
        };
        impair(Box::new(rec), imp)
    })
}

fn config(dir: &std::path::Path) -> Config {
    let seeds = dir.join("seeds.json");
    daemon_support::write_seeds(&seeds, 7);
    let mut cfg = Config::default();
    cfg.daemon.transport = Some(TransportKind::Sim);
    cfg.daemon.seeds = seeds;
    cfg.daemon.seed = 5;
    cfg.daemon.fast = true;
    cfg
}

#[tokio::test(start_paused = true)]
async fn fault_soak_stop_is_first_on_every_connect_and_last_at_exit() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = config(dir.path());
    let telemetry = dir.path().join("telemetry.jsonl");
    cfg.daemon.telemetry = Some(telemetry.clone());
    let conns: Conns = Arc::default();
    let (tx, mut rx) = mpsc::unbounded_channel();
    let c = conns.clone();
    let stopper = tokio::spawn(async move {
        while c.lock().unwrap().len() <= FAULTS {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        // A few cycles on the last connection, then SIGTERM.
        tokio::time::sleep(Duration::from_secs(1)).await;
        tx.send(Control::Shutdown).unwrap();
        Instant::now()
    });
    let opts = LaunchOptions {
        out: Box::new(std::io::sink()),
        sim_wrap: Some(faulty(&conns, 11)),
        ..LaunchOptions::default()
    };
    let fin = launch::run(&cfg, &mut rx, opts)
        .await
        .expect("the daemon ends cleanly");
    let signalled = stopper.await.unwrap();
    let exit_after = signalled.elapsed();
    let report = fin.report.expect("a report");
    tokio::time::sleep(Duration::from_secs(1)).await;

    let conns = conns.lock().unwrap();
    let mut open_to_stop = Duration::ZERO;
    // Per fault of the previous connection: its last byte → the stop on the next one.
    let mut down_to_stop = [Duration::ZERO; 3];
    let mut prev: Option<(Fault, Instant)> = None;
    let t0 = lock(&conns[0].1).received[0].at;
    let mut counts = [0usize; 3];
    for (i, (fault, log)) in conns.iter().enumerate() {
        let w = lock(log);
        counts[*fault as usize] += 1;
        let bytes = w.bytes();
        if bytes.is_empty() {
            continue;
        }
        stop_is_first(RobotModel::Epuck1, &bytes)
            .unwrap_or_else(|e| panic!("connection {i} ({fault:?}): {e}"));
        let opened = w.received[0].at;
        let stop = first_stop_at(RobotModel::Epuck1, &w).expect("a stop");
        open_to_stop = open_to_stop.max(stop - opened);
        if std::env::var_os("SOAK_TRACE").is_some() {
            eprintln!(
                "conn {i} {fault:?} opened={:.3} stop={:.3} last={:.3} bytes={}",
                (opened - t0).as_secs_f64(),
                (stop - t0).as_secs_f64(),
                (w.received.last().unwrap().at - t0).as_secs_f64(),
                bytes.len()
            );
        }
        if let Some((f, end)) = prev {
            let d = &mut down_to_stop[f as usize];
            *d = (*d).max(stop.saturating_duration_since(end));
        }
        prev = w.received.last().map(|c| (*fault, c.at));
    }
    let (_, last) = conns.last().unwrap();
    stop_is_last(RobotModel::Epuck1, &lock(last).bytes()).expect("the stop is last at exit");
    let link_down: f64 = report.summaries.iter().map(|s| s.link_down_s).sum();
    println!(
        "connections={} disconnects={} corruptions={} freezes={} link_faults={} \
         max_connect_to_stop_ms={:.1} max_link_end_to_stop_ms_after_disconnect={:.1} \
         max_link_end_to_stop_ms_after_corruption={:.1} max_link_end_to_stop_ms_after_freeze={:.1} \
         missed_ticks={} link_down_s={link_down:.1} exit_after_sigterm_ms={:.1}",
        conns.len(),
        counts[0],
        counts[1],
        counts[2],
        report.link_faults,
        open_to_stop.as_secs_f64() * 1e3,
        down_to_stop[0].as_secs_f64() * 1e3,
        down_to_stop[1].as_secs_f64() * 1e3,
        down_to_stop[2].as_secs_f64() * 1e3,
        report.missed_ticks,
        exit_after.as_secs_f64() * 1e3,
    );
    assert!(conns.len() > FAULTS);
    // Through all of it, the learned numbers stay finite (NaN was written as null).
    let text = std::fs::read_to_string(&telemetry).unwrap();
    for (i, l) in text.lines().enumerate() {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        if v["kind"] == "cycle" {
            for k in ["p", "concentration"] {
                assert!(
                    v[k].as_array()
                        .is_some_and(|a| a.iter().all(|x| x.is_f64())),
                    "telemetry line {}: {k} = {}",
                    i + 1,
                    v[k]
                );
            }
        }
    }
    assert!(
        open_to_stop <= CYCLE,
        "a stop came {open_to_stop:?} after its connection opened"
    );
    assert!(
        report.link_faults as usize >= FAULTS / 2,
        "{}",
        report.link_faults
    );
    // Every tick spent recovering is a tick without a completed cycle.
    let down_ticks = (report.link_down.as_secs_f64() / CYCLE.as_secs_f64()) as u64;
    assert!(
        report.missed_ticks >= down_ticks,
        "missed_ticks={} but the link was down for {:?} ({down_ticks} ticks)",
        report.missed_ticks,
        report.link_down
    );
    assert!(
        exit_after <= Duration::from_secs(1),
        "exit took {exit_after:?}"
    );
}

/// The robot freezes (reads, answers nothing) 2 s into the run, for good. SIGTERM comes at
/// several points of the daemon's recovery (exchange timeout, resync drain, `V` probe,
/// reconnect backoff): each time the daemon exits within a second and the last command on
/// the wire is a complete stop (it was `V\r`, after 11.7 s, before).
#[tokio::test(start_paused = true)]
async fn frozen_robot_sigterm_exits_within_a_second_with_a_stop_last() {
    for after_freeze_ms in [500u64, 2100, 2600, 3300, 4700, 6100, 9000] {
        let dir = tempfile::tempdir().unwrap();
        let cfg = config(dir.path());
        let conns: Conns = Arc::default();
        let freeze = Instant::now() + Duration::from_secs(2);
        let c = conns.clone();
        let wrap: launch::StreamWrap = Box::new(move |inner: BoxStream| {
            let (rec, log) = Recorder::new(inner, Some(freeze));
            c.lock().unwrap().push((Fault::Freeze, log));
            Box::new(rec) as BoxStream
        });
        let (tx, mut rx) = mpsc::unbounded_channel();
        let stopper = tokio::spawn(async move {
            tokio::time::sleep_until(freeze + Duration::from_millis(after_freeze_ms)).await;
            tx.send(Control::Shutdown).unwrap();
            Instant::now()
        });
        let opts = LaunchOptions {
            out: Box::new(std::io::sink()),
            sim_wrap: Some(wrap),
            ..LaunchOptions::default()
        };
        let fin = launch::run(&cfg, &mut rx, opts).await.expect("a clean end");
        let exit_after = stopper.await.unwrap().elapsed();
        tokio::time::sleep(Duration::from_secs(1)).await;
        assert!(fin.report.is_some());
        assert!(
            exit_after <= Duration::from_secs(1),
            "SIGTERM {after_freeze_ms} ms after the freeze: exit took {exit_after:?}"
        );
        let conns = conns.lock().unwrap();
        let (_, last) = conns
            .iter()
            .rev()
            .find(|(_, l)| lock(l).received.len() > 1)
            .expect("bytes on the wire");
        stop_is_last(RobotModel::Epuck1, &lock(last).bytes())
            .unwrap_or_else(|e| panic!("SIGTERM {after_freeze_ms} ms after the freeze: {e}"));
    }
}
