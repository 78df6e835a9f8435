//! The daemon end to end through the wire: the virtual robot (e-puck1 advanced sercom) on
//! the pen simulator over the in-memory loopback, exactly as `epuckd --transport sim` runs
//! it, in tokio's paused time.

mod daemon_support;
mod link_support;

use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::Duration;

use epuckd::config::Config;
use epuckd::config::daemon::TransportKind;
use epuckd::daemon::launch::{self, Finished, LaunchOptions};
use epuckd::daemon::pilot::AnyPilot;
use epuckd::daemon::{Control, Outcome, SystemKind, state};
use epuckd::link::BoxStream;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::sync::mpsc;

/// The robot's end of a loopback stream, recording every byte the robot receives; on the
/// connection chosen, the link is cut (EOF, broken pipe) after `cut_after` received bytes.
struct Tap {
    inner: BoxStream,
    log: Arc<Mutex<Vec<u8>>>,
    seen: usize,
    cut_after: Option<usize>,
}

impl Tap {
    fn cut(&self) -> bool {
        self.cut_after.is_some_and(|n| self.seen >= n)
    }
}

impl AsyncRead for Tap {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<std::io::Result<()>> {
        if self.cut() {
            return Poll::Ready(Ok(()));
        }
        let before = buf.filled().len();
        let r = Pin::new(&mut self.inner).poll_read(cx, buf);
        if let Poll::Ready(Ok(())) = r {
            let new = buf.filled()[before..].to_vec();
            self.seen += new.len();
            self.log.lock().unwrap().extend_from_slice(&new);
        }
        r
    }
}

impl AsyncWrite for Tap {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<std::io::Result<usize>> {
        if self.cut() {
            return Poll::Ready(Err(std::io::ErrorKind::BrokenPipe.into()));
        }
        Pin::new(&mut self.inner).poll_write(cx, buf)
    }
    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.inner).poll_flush(cx)
    }
    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}

/// Per connection, the bytes the robot received.
type Wire = Arc<Mutex<Vec<Arc<Mutex<Vec<u8>>>>>>;

/// A wrap hook recording each connection; connection `cut_conn` is cut after `cut_after`
/// bytes.
fn tap(wire: &Wire, cut: Option<(usize, usize)>) -> launch::StreamWrap {
    let wire = wire.clone();
    Box::new(move |inner: BoxStream| {
        let log = Arc::new(Mutex::new(Vec::new()));
        let mut conns = wire.lock().unwrap();
        let n = conns.len();
        conns.push(log.clone());
        Box::new(Tap {
            inner,
            log,
            seen: 0,
            cut_after: cut.and_then(|(c, after)| (c == n).then_some(after)),
        }) as BoxStream
    })
}

fn sim_config(dir: &std::path::Path, runs: Option<u32>) -> Config {
    let seeds = dir.join("seeds.json");
    daemon_support::write_seeds(&seeds, 7);
    let mut cfg = Config::default();
    cfg.daemon.transport = Some(TransportKind::Sim);
    cfg.daemon.seeds = seeds;
    cfg.daemon.seed = 3;
    cfg.daemon.runs = runs;
    cfg.daemon.fast = true;
    cfg
}

fn opts(wrap: Option<launch::StreamWrap>) -> LaunchOptions {
    LaunchOptions {
        out: Box::new(std::io::stderr()),
        sim_wrap: wrap,
        ..LaunchOptions::default()
    }
}

/// Let the virtual robot's task read what is still in the pipe.
async fn settle() {
    tokio::time::sleep(Duration::from_secs(1)).await;
}

fn readings(pilot: &AnyPilot) -> u64 {
    match pilot {
        AnyPilot::Ais(p) => p.controller().network().counters().readings,
        AnyPilot::Hdc(_) | AnyPilot::Teleop(_) => 0,
    }
}

/// The e-puck1 stop line, the last bytes of every stop sequence.
const STOP: &[u8] = epuckd::proto::sercom::STOP_LINE;

#[tokio::test(start_paused = true)]
async fn sie_through_the_wire_finds_the_target_in_the_pen() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = sim_config(dir.path(), Some(2));
    let wire: Wire = Arc::default();
    let (_tx, mut rx) = mpsc::unbounded_channel();
    let Finished { report, pilot } = launch::run(&cfg, &mut rx, opts(Some(tap(&wire, None))))
        .await
        .unwrap();
    let report = report.unwrap();
    assert_eq!(report.summaries.len(), 2);
    for s in &report.summaries {
        assert_eq!(s.outcome, Outcome::Found, "{s}");
        assert!(s.t_s < 4000.0 && s.collisions < 100, "{s}");
    }
    assert_eq!(report.link_faults, 0);
    let cycles: u64 = report.summaries.iter().map(|s| s.cycles).sum();
    assert_eq!(readings(&pilot), cycles);
    // One connection, and it ends with the stop.
    settle().await;
    let conns = wire.lock().unwrap();
    assert_eq!(conns.len(), 1);
    assert!(conns[0].lock().unwrap().ends_with(STOP));
}

#[tokio::test(start_paused = true)]
async fn shutdown_puts_a_stop_last_on_the_wire() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = sim_config(dir.path(), None);
    let wire: Wire = Arc::default();
    let (tx, mut rx) = mpsc::unbounded_channel();
    let stopper = tokio::spawn(async move {
        // Mid-run: the robot is driving.
        tokio::time::sleep(Duration::from_secs(7)).await;
        tx.send(Control::Shutdown).unwrap();
    });
    let fin = launch::run(&cfg, &mut rx, opts(Some(tap(&wire, None))))
        .await
        .unwrap();
    stopper.await.unwrap();
    let report = fin.report.unwrap();
    assert_eq!(report.summaries.len(), 1);
    assert_eq!(report.summaries[0].outcome, Outcome::Interrupted);
    assert!(report.summaries[0].cycles > 30);
    settle().await;
    let conns = wire.lock().unwrap();
    let bytes = conns.last().unwrap().lock().unwrap();
    assert!(
        bytes.ends_with(STOP),
        "last bytes on the wire: {:02X?}",
        &bytes[bytes.len().saturating_sub(16)..]
    );
}

#[tokio::test(start_paused = true)]
async fn a_disconnect_mid_run_reconnects_stops_first_and_carries_on() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = sim_config(dir.path(), Some(1));
    let wire: Wire = Arc::default();
    let (_tx, mut rx) = mpsc::unbounded_channel();
    // Connection 0 dies after 600 bytes from the PC (≈ 50 cycles): mid-run.
    let Finished { report, pilot } =
        launch::run(&cfg, &mut rx, opts(Some(tap(&wire, Some((0, 600))))))
            .await
            .unwrap();
    let report = report.unwrap();
    let s = &report.summaries[0];
    assert_eq!(s.outcome, Outcome::Found, "{s}");
    assert!(s.link_faults >= 1, "{s}");
    assert!(s.cycles > 60, "the run went on after the fault: {s}");
    // The same network, its counters continuing: one reading per cycle of the one run.
    assert_eq!(readings(&pilot), s.cycles);
    settle().await;
    let conns = wire.lock().unwrap();
    assert!(conns.len() >= 2, "a reconnect happened");
    // After the reconnect, the first motor command the robot's parser executes is a stop.
    let second = conns[1].lock().unwrap();
    link_support::stop_is_first(epuckd::frame::RobotModel::Epuck1, &second).unwrap();
    drop(second);
    assert!(conns.last().unwrap().lock().unwrap().ends_with(STOP));
}

#[tokio::test(start_paused = true)]
async fn the_state_file_survives_a_restart() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("state.json");
    let mut cfg = sim_config(dir.path(), Some(1));
    cfg.daemon.state = Some(path.clone());

    let (_tx, mut rx) = mpsc::unbounded_channel();
    let first = launch::run(&cfg, &mut rx, opts(None)).await.unwrap();
    let r1 = first.report.unwrap();
    let st1 = state::load(&path, SystemKind::Sie).unwrap().unwrap();
    assert_eq!(st1.runs_completed, 1);
    assert_eq!(
        st1.controller["counters"]["readings"],
        r1.summaries[0].cycles
    );

    // A new daemon: run 2, the same network carrying on.
    let (_tx, mut rx) = mpsc::unbounded_channel();
    let second = launch::run(&cfg, &mut rx, opts(None)).await.unwrap();
    let r2 = second.report.unwrap();
    assert_eq!(r2.summaries[0].run, 2);
    assert_eq!(r2.totals.runs, 2);
    let st2 = state::load(&path, SystemKind::Sie).unwrap().unwrap();
    assert_eq!(st2.runs_completed, 2);
    assert_eq!(
        readings(&second.pilot),
        r1.summaries[0].cycles + r2.summaries[0].cycles
    );
    assert_eq!(
        st2.controller["counters"]["readings"],
        readings(&second.pilot)
    );
    // The file is not a fresh network: the first run's learning is in it.
    assert_ne!(st2.controller["paratope"], serde_json::Value::Null);
}
