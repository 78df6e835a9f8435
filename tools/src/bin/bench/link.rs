//! `bench link`: the cost of the wire protocols.
//!
//! * `link_codec_ns_per_cycle`: encode one paper-style e-puck1 cycle (`BC l l r r`, then
//!   `B2 B7 00`) and decode its 109-byte reply (16 proximity + 3 + 90 image bytes) into a
//!   proximity array and an RGB888 15 × 3 image. Target ≤ 5,000 ns.
//! * `link_bytes_per_cycle=<out>/<in>`: bytes on the wire per paper cycle (proximity + camera
//!   every cycle, one actuate), measured through a real session and the virtual robot over an
//!   in-memory link; e-puck1 advanced sercom, plus e-puck2 asercom2 and WiFi for comparison.

use std::hint::black_box;
use std::time::Instant;

use anyhow::Context;
use bytes::BytesMut;
use tokio_util::codec::Decoder;

use epuckd::frame::{RobotModel, SensorRequest, WheelCommand};
use epuckd::link::{LinkConfig, Session};
use epuckd::proto::Protocol;
use epuckd::proto::camera::CameraGeometry;
use epuckd::proto::sercom::{BinCommand, ReplyBlock, SercomCodec, SercomReply};
use epuckd::virtual_robot::{self, Options, PlainBody, VirtualRobot};

fn codec_ns_per_cycle() -> anyhow::Result<f64> {
    let mut codec = SercomCodec::new(RobotModel::Epuck1);
    codec.set_camera(CameraGeometry {
        mode: 1,
        width: 15,
        height: 3,
        zoom: 15,
    });
    let mut reply = Vec::with_capacity(109);
    for i in 0..8u16 {
        reply.extend_from_slice(&(i * 300).to_le_bytes());
    }
    reply.extend_from_slice(&[1, 15, 3]);
    reply.extend((0..90).map(|i| (i * 7) as u8));
    let sense = [BinCommand::Proximity, BinCommand::Image];
    let mut out = BytesMut::with_capacity(64);
    let mut input = BytesMut::with_capacity(256);
    let n = 200_000u32;
    let mut check = 0u64;
    let t = Instant::now();
    for k in 0..n {
        out.clear();
        let cmd = WheelCommand::speeds((k % 2000) as i16 - 1000, 300).clamped(RobotModel::Epuck1);
        codec.encode_commands(
            &[BinCommand::SetSpeed {
                left: cmd.left,
                right: cmd.right,
            }],
            false,
            &mut out,
        );
        codec.encode_commands(&sense, true, &mut out);
        input.extend_from_slice(black_box(&reply));
        let r = codec.decode(&mut input)?.context("incomplete reply")?;
        let SercomReply::Binary(blocks) = r else {
            anyhow::bail!("not a binary reply");
        };
        for b in blocks {
            match b {
                ReplyBlock::Proximity(p) => check += u64::from(p[7]),
                ReplyBlock::Image(img) => check += u64::from(img.to_image().rgb[44][1]),
                _ => {}
            }
        }
        check += out.len() as u64;
    }
    let ns = t.elapsed().as_nanos() as f64 / f64::from(n);
    black_box(check);
    Ok(ns)
}

async fn bytes_per_cycle(model: RobotModel, protocol: Protocol) -> anyhow::Result<(f64, f64)> {
    let robot = virtual_robot::shared(VirtualRobot::new(
        PlainBody::new(),
        model,
        protocol,
        Options::default(),
    ));
    let conn = virtual_robot::loopback(robot, |s| s);
    let mut s = Session::open(conn, model, protocol, &LinkConfig::fast()).await?;
    // Warm-up: the first actuate also sets the LEDs once.
    s.sense(SensorRequest::PROXIMITY_CAMERA).await?;
    s.actuate(WheelCommand::speeds(100, 100)).await?;
    let before = s.counters();
    let n = 100u64;
    for k in 0..n {
        s.sense(SensorRequest::PROXIMITY_CAMERA).await?;
        s.actuate(WheelCommand::speeds(100, 100 + k as i16)).await?;
    }
    let after = s.counters();
    s.close().await?;
    Ok((
        (after.bytes_out - before.bytes_out) as f64 / n as f64,
        (after.bytes_in - before.bytes_in) as f64 / n as f64,
    ))
}

/// Print the link figures.
pub fn run() -> anyhow::Result<()> {
    let ns = codec_ns_per_cycle()?;
    println!("link_codec_ns_per_cycle={ns:.0}");
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let (o, i) = rt.block_on(bytes_per_cycle(RobotModel::Epuck1, Protocol::Sercom))?;
    println!("link_bytes_per_cycle={o:.0}/{i:.0}");
    let (o, i) = rt.block_on(bytes_per_cycle(RobotModel::Epuck2, Protocol::Sercom))?;
    println!("link_bytes_per_cycle_epuck2_asercom2={o:.0}/{i:.0}");
    let (o, i) = rt.block_on(bytes_per_cycle(RobotModel::Epuck2, Protocol::Wifi))?;
    println!("link_bytes_per_cycle_epuck2_wifi={o:.0}/{i:.0}");
    // Time on a 115200-baud link (11,520 B/s) for the e-puck1 cycle's bytes.
    let (o, i) = rt.block_on(bytes_per_cycle(RobotModel::Epuck1, Protocol::Sercom))?;
    println!("link_wire_ms_per_cycle_115200={:.1}", (o + i) / 11.52);
    Ok(())
}
