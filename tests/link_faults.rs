//! Fault injection between the session and the virtual robot (tokio paused time): corrupted
//! bytes, a disconnect in the middle of a reply, random replies. The session must recover
//! within one cycle and leave a stop on the wire.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use epuckd::frame::{RobotModel, SensorRequest, WheelCommand};
use epuckd::link::impair::{Impairment, impair};
use epuckd::link::{BoxStream, LinkConfig, LinkError, LoopbackConnector, Session, Tap, TapHandle};
use epuckd::proto::Protocol;
use epuckd::virtual_robot::{self, Options, PlainBody, SharedBody, VirtualRobot};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tokio::io::{AsyncReadExt, AsyncWriteExt};

mod link_support;

use epuckd::proto::sercom::STOP_LINE as STOP;
use link_support::body;

const CYCLE_IN: u64 = 109;

/// A connector to a virtual e-puck1 whose first connection gets `faults` on the bytes the
/// robot sends; every connection's session-side bytes are recorded.
fn connector(
    b: &SharedBody<PlainBody>,
    faults: Impairment,
) -> (LoopbackConnector, Arc<Mutex<Vec<TapHandle>>>) {
    let robot = virtual_robot::shared(VirtualRobot::new(
        b.clone(),
        RobotModel::Epuck1,
        Protocol::Sercom,
        Options::default(),
    ));
    let taps = Arc::new(Mutex::new(Vec::new()));
    let t = taps.clone();
    let conn = virtual_robot::loopback_with(
        robot,
        |_, s| s,
        move |n, s| {
            let s = if n == 0 { impair(s, faults.clone()) } else { s };
            let (tap, h) = Tap::new(s);
            t.lock().unwrap().push(h);
            Box::new(tap) as BoxStream
        },
    );
    (conn, taps)
}

/// Bytes the robot sends during `Session::open` (measured on a clean link).
async fn handshake_bytes() -> u64 {
    let (conn, _) = connector(&body(), Impairment::default());
    let s = Session::open(
        conn,
        RobotModel::Epuck1,
        Protocol::Sercom,
        &LinkConfig::default(),
    )
    .await
    .unwrap();
    s.counters().bytes_in
}

async fn cycle(s: &mut Session, k: i16) -> Result<(), LinkError> {
    tokio::time::sleep(Duration::from_millis(192)).await;
    s.sense(SensorRequest::PROXIMITY_CAMERA).await?;
    s.actuate(WheelCommand::speeds(100 + k, 100 + k)).await
}

fn written(taps: &Arc<Mutex<Vec<TapHandle>>>, i: usize) -> Vec<u8> {
    taps.lock().unwrap()[i].lock().unwrap().written.clone()
}

#[tokio::test(start_paused = true)]
async fn corrupted_byte_then_disconnect_mid_frame_recovers_and_stops() {
    let h = handshake_bytes().await;
    // Cycle 2: the high byte of proximity[0] is flipped (value > 4095 → garbage → resync,
    // which costs one more handshake). Cycle 5: the link drops 50 bytes into the reply.
    let corrupt = h + 2 * CYCLE_IN + 1;
    let cut = h + 3 * CYCLE_IN + h + 2 * CYCLE_IN + 50;
    let faults = Impairment {
        corrupt_down_at: vec![corrupt],
        disconnect_after_down_bytes: Some(cut),
        ..Impairment::default()
    };
    let b = body();
    let (conn, taps) = connector(&b, faults);
    let mut s = Session::open(
        conn,
        RobotModel::Epuck1,
        Protocol::Sercom,
        &LinkConfig::default(),
    )
    .await
    .unwrap();
    let mut results = Vec::new();
    for k in 0..9 {
        results.push(cycle(&mut s, k).await.map_err(|e| e.to_string()));
    }
    let errs: Vec<usize> = results
        .iter()
        .enumerate()
        .filter(|(_, r)| r.is_err())
        .map(|(i, _)| i)
        .collect();
    assert_eq!(errs, vec![2, 5], "{results:?}");
    assert!(
        results[2].as_ref().unwrap_err().contains("proximity value"),
        "{results:?}"
    );
    assert!(
        results[5].as_ref().unwrap_err().contains("closed"),
        "{results:?}"
    );
    let c = s.counters();
    assert_eq!((c.garbage, c.resyncs, c.reconnects), (1, 1, 1), "{c:?}");

    // After the reconnect the first speed command on the wire is the stop.
    let w1 = written(&taps, 1);
    let first_d = w1.iter().position(|&x| x == b'D').unwrap();
    assert_eq!(&w1[first_d..first_d + 6], STOP);
    // The resync also stopped the robot on the first connection.
    let w0 = written(&taps, 0);
    assert!(w0.windows(6).filter(|w| *w == STOP).count() >= 2);
    assert!(link_support::stop_is_first(RobotModel::Epuck1, &w1).is_ok());

    s.close().await.unwrap();
    let w1 = written(&taps, 1);
    assert_eq!(&w1[w1.len() - 6..], STOP, "the last bytes are a stop");
    link_support::stop_is_last(RobotModel::Epuck1, &w1).unwrap();
    tokio::time::sleep(Duration::from_millis(5)).await;
    assert_eq!(b.with(|b| b.wheel_speeds()), [0, 0]);
}

#[tokio::test(start_paused = true)]
async fn mutated_replies_never_panic_and_resync_within_one_cycle() {
    let h = handshake_bytes().await;
    for seed in 0..12u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Mutate a few bytes anywhere in cycle 3's reply.
        let start = h + 3 * CYCLE_IN;
        let n = rng.random_range(1..6);
        let at: Vec<u64> = (0..n)
            .map(|_| start + rng.random_range(0..CYCLE_IN))
            .collect();
        let faults = Impairment {
            corrupt_down_at: at,
            ..Impairment::default()
        };
        let (conn, _) = connector(&body(), faults);
        let mut s = Session::open(
            conn,
            RobotModel::Epuck1,
            Protocol::Sercom,
            &LinkConfig::default(),
        )
        .await
        .unwrap();
        for k in 0..8 {
            let r = cycle(&mut s, k).await;
            if k != 3 {
                assert!(r.is_ok(), "seed {seed} cycle {k}: {r:?}");
            }
        }
        s.close().await.unwrap();
    }
}

#[tokio::test(start_paused = true)]
async fn dropped_bytes_time_out_and_resync() {
    let faults = Impairment {
        drop_rate: 0.002,
        seed: 7,
        ..Impairment::default()
    };
    let cfg = LinkConfig::fast();
    // The handshake itself may lose a byte: retry like a daemon would.
    let mut s = None;
    for attempt in 0..5u64 {
        let f = Impairment {
            seed: faults.seed + attempt,
            ..faults.clone()
        };
        if let Ok(x) = Session::open(
            connector(&body(), f).0,
            RobotModel::Epuck1,
            Protocol::Sercom,
            &cfg,
        )
        .await
        {
            s = Some(x);
            break;
        }
    }
    let mut s = s.expect("no open in 5 attempts");
    let mut ok = 0;
    for k in 0..60 {
        if cycle(&mut s, k).await.is_ok() {
            ok += 1;
        }
    }
    assert!(ok > 30, "{ok} good cycles of 60, {:?}", s.counters());
    assert!(s.counters().timeouts > 0, "{:?}", s.counters());
    s.close().await.unwrap();
}

#[tokio::test(start_paused = true)]
async fn a_robot_that_talks_garbage_gives_errors_not_panics() {
    for seed in 0..8u64 {
        let conn = LoopbackConnector::new("garbage", move || {
            let (near, mut far) = tokio::io::duplex(1 << 16);
            tokio::spawn(async move {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let mut buf = [0u8; 256];
                while let Ok(n) = far.read(&mut buf).await {
                    if n == 0 {
                        break;
                    }
                    let junk: Vec<u8> = (0..rng.random_range(0..300))
                        .map(|_| rng.random())
                        .collect();
                    if far.write_all(&junk).await.is_err() {
                        break;
                    }
                }
            });
            Ok(Box::new(near) as BoxStream)
        });
        let cfg = LinkConfig {
            reconnect_attempts: 2,
            ..LinkConfig::fast()
        };
        match Session::open(conn, RobotModel::Epuck1, Protocol::Sercom, &cfg).await {
            Err(e) => assert!(e.is_transient(), "{e}"),
            Ok(mut s) => {
                for _ in 0..5 {
                    let _ = s.sense(SensorRequest::PROXIMITY_CAMERA).await;
                }
                let _ = s.close().await;
            }
        }
    }
}
