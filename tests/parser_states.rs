//! The stop from every parser state (docs/protocols.md §1.2, §5.2 item 3), both generations.
//!
//! What epuckd writes is recorded from a real [`Session`] (connect, cycles with images and
//! changing speeds, a resync, the final stop). Every prefix of it, and prefixes made of
//! random garbage, put the robot's parser (the byte-exact firmware model) into some state.
//! From each such state the stop sequence epuckd sends on connect, on resync and on exit
//! must:
//! * start no command before the stop (the first command it starts is a stop); a command
//!   the parser had half received may be completed by its zeros, and then commands no
//!   wheel speed beyond what epuckd sent or the 255 steps/s of a half-received speed;
//! * leave the wheels at 0 and the parser idle;
//! * let the `V` probe that follows get its banner.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use bytes::BytesMut;
use epuckd::frame::{RobotModel, SensorRequest, WheelCommand};
use epuckd::link::{BoxStream, LinkConfig, Session, Tap, TapHandle};
use epuckd::proto::Protocol;
use epuckd::proto::sercom::{SercomCodec, SercomRequest};
use epuckd::virtual_robot::firmware::{Exec, Executed};
use epuckd::virtual_robot::{self, Options, PlainBody, SercomFirmware, VirtualRobot};
use proptest::prelude::*;
use tokio_util::codec::Encoder;

/// What a session writes over its life: connect, 12 cycles, a resync, 4 cycles, close.
fn session_bytes(model: RobotModel) -> Vec<u8> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .start_paused(true)
        .build()
        .unwrap();
    rt.block_on(async move {
        let robot = virtual_robot::shared(VirtualRobot::new(
            PlainBody::new(),
            model,
            Protocol::Sercom,
            Options::default(),
        ));
        let taps: Arc<Mutex<Vec<TapHandle>>> = Arc::default();
        let t = taps.clone();
        let conn = virtual_robot::loopback_with(
            robot,
            |_, s| s,
            move |_, s| {
                let (tap, h) = Tap::new(s);
                t.lock().unwrap().push(h);
                Box::new(tap) as BoxStream
            },
        );
        let mut s = Session::open(conn, model, Protocol::Sercom, &LinkConfig::default())
            .await
            .unwrap();
        for k in 0..16i16 {
            if k == 12 {
                s.resync().await.unwrap();
            }
            tokio::time::sleep(Duration::from_millis(192)).await;
            let req = if k % 2 == 0 {
                SensorRequest::PROXIMITY_CAMERA
            } else {
                SensorRequest::default()
            };
            s.sense(req).await.unwrap();
            s.actuate(WheelCommand::speeds(37 * k - 300, 500 - 61 * k))
                .await
                .unwrap();
        }
        s.close().await.unwrap();
        let t = taps.lock().unwrap();
        t.iter()
            .flat_map(|h| h.lock().unwrap().written.clone())
            .collect()
    })
}

fn stop_sequence(model: RobotModel) -> Vec<u8> {
    let mut b = BytesMut::new();
    SercomCodec::new(model)
        .encode(SercomRequest::Resync, &mut b)
        .unwrap();
    b.to_vec()
}

/// The sequence before this round: zeros, `\r`, then the binary stop as a batch.
fn old_stop_sequence(model: RobotModel) -> Vec<u8> {
    let mut b = vec![0u8; 40];
    b.push(b'\r');
    match model {
        RobotModel::Epuck1 => b.extend_from_slice(&[0xBC, 0, 0, 0, 0, 0]),
        RobotModel::Epuck2 => {
            b.push(0xF7);
            b.extend_from_slice(&[0; 19]);
            b.push(0);
        }
    }
    b
}

/// Units that do something: known binary commands and lines with a known letter.
fn acts(u: &Executed) -> bool {
    match &u.what {
        Exec::Binary { .. } => true,
        Exec::Line(l) => b"AbBCDEFGgHIJKLMNOPQRSTUVWYZ".contains(&match l[0] {
            b'b' | b'g' => l[0],
            c => c.to_ascii_uppercase(),
        }),
        _ => false,
    }
}

/// Feed `prefix`, then `seq`; check the stop rules. `sent` holds every wheel speed epuckd
/// put on the wire (an interrupted command may complete with one of those).
fn check(
    model: RobotModel,
    prefix: &[u8],
    seq: &[u8],
    sent: &[i16],
    exact_prefix: bool,
) -> Result<(), String> {
    let mut fw = SercomFirmware::new(model);
    let mut body = PlainBody::new();
    let mut out = Vec::new();
    fw.feed(&mut body, prefix, &mut out);
    let state = fw.state();
    fw.record(true);
    let at = prefix.len() as u64;
    fw.feed(&mut body, seq, &mut out);
    let log = fw.take_log();
    let ctx = || format!("{model:?}, from {state:?} after {} bytes", prefix.len());
    let first = log.iter().find(|u| u.start >= at && acts(u));
    match first {
        Some(u) if u.is_stop(model) => {}
        other => return Err(format!("{}: first command started is {other:?}", ctx())),
    }
    let earlier: Vec<&Executed> = log.iter().filter(|u| u.start < at && acts(u)).collect();
    if earlier.len() > 1 {
        return Err(format!(
            "{}: {} interrupted commands ran",
            ctx(),
            earlier.len()
        ));
    }
    if exact_prefix && let Some(u) = earlier.first() {
        for v in u.wheels(model).unwrap_or_default() {
            let v = v as i16;
            if v.unsigned_abs() > 255 && !sent.contains(&v) {
                return Err(format!(
                    "{}: the interrupted {u:?} completes to speed {v}",
                    ctx()
                ));
            }
        }
    }
    if !fw.state().is_idle() || fw.speeds() != [0, 0] {
        return Err(format!(
            "{}: ends in {:?} with wheels {:?}",
            ctx(),
            fw.state(),
            fw.speeds()
        ));
    }
    let mut reply = Vec::new();
    fw.feed(&mut body, b"V\r", &mut reply);
    if !String::from_utf8_lossy(&reply).starts_with("v,Version") {
        return Err(format!("{}: the probe gets {reply:?}", ctx()));
    }
    Ok(())
}

fn speeds_sent(model: RobotModel, bytes: &[u8]) -> Vec<i16> {
    let mut fw = SercomFirmware::new(model);
    fw.record(true);
    fw.feed(&mut PlainBody::new(), bytes, &mut Vec::new());
    fw.take_log()
        .iter()
        .filter_map(|u| u.wheels(model))
        .flatten()
        .map(|v| v as i16)
        .collect()
}

#[test]
fn the_stop_runs_first_from_every_state_epuckd_can_leave() {
    for model in [RobotModel::Epuck1, RobotModel::Epuck2] {
        let wire = session_bytes(model);
        assert!(wire.len() > 250, "{model:?}: only {} bytes", wire.len());
        let sent = speeds_sent(model, &wire);
        let seq = stop_sequence(model);
        // The session's own writes, cut at every byte; and the stop sequence cut at every
        // byte (a stop interrupted by a dropped link).
        let mut prefixes: Vec<Vec<u8>> = (0..=wire.len()).map(|k| wire[..k].to_vec()).collect();
        prefixes.extend((0..=seq.len()).map(|k| [&wire[..], &seq[..k]].concat()));
        let mut states = std::collections::HashSet::new();
        for p in &prefixes {
            check(model, p, &seq, &sent, true).unwrap();
            let mut fw = SercomFirmware::new(model);
            fw.feed(&mut PlainBody::new(), p, &mut Vec::new());
            states.insert(format!("{:?}", fw.state()));
        }
        // Every kind of state is among them: idle, lines, arguments, batches.
        for kind in ["Idle", "SkipLineBreaks", "Line", "Arguments", "Batch"] {
            assert!(
                states.iter().any(|s| s.starts_with(kind)),
                "{model:?}: no prefix leaves the parser in {kind}: {states:?}"
            );
        }
        // The session itself leaves the parser idle and stopped, with a stop last.
        let (log, open) = {
            let mut fw = SercomFirmware::new(model);
            fw.record(true);
            fw.feed(&mut PlainBody::new(), &wire, &mut Vec::new());
            (fw.take_log(), !fw.state().is_idle())
        };
        assert!(!open, "{model:?}: the session leaves the parser busy");
        let last = log.iter().rev().find(|u| acts(u)).unwrap();
        assert!(last.is_stop(model), "{model:?}: last command {last:?}");
    }
}

#[test]
fn the_old_sequence_fails_the_same_check() {
    // The check can fail: the binary stop behind the `\r` is swallowed by the line it opens.
    for model in [RobotModel::Epuck1, RobotModel::Epuck2] {
        let e = check(model, b"", &old_stop_sequence(model), &[], true).unwrap_err();
        assert!(e.contains("first command"), "{e}");
    }
}

fn garbage() -> impl Strategy<Value = Vec<u8>> {
    let piece = prop_oneof![
        prop::collection::vec(any::<u8>(), 0..8),
        Just(vec![b'\r']),
        Just(vec![b'\n']),
        Just(vec![0]),
        Just(vec![0xBC, 0x10]),
        Just(vec![0x89]),
        Just(vec![0xF7, 1, 2]),
        Just(b"D,12".to_vec()),
        Just(b"J,1,".to_vec()),
        Just(vec![0xB2, 0xB7]),
    ];
    prop::collection::vec(piece, 0..12).prop_map(|v| v.concat())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn the_stop_runs_first_after_any_garbage(model in prop::sample::select(vec![RobotModel::Epuck1, RobotModel::Epuck2]),
                                            prefix in garbage()) {
        let r = check(model, &prefix, &stop_sequence(model), &[], false);
        prop_assert!(r.is_ok(), "{:?}", r);
    }
}
