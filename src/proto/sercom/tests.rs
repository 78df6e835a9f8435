//! Tests of the sercom codec: worked examples, framing, and proptest round trips.

use bytes::{BufMut, BytesMut};
use tokio_util::codec::{Decoder, Encoder};

use super::*;
use crate::frame::RobotModel;
use crate::proto::ProtoError;
use crate::proto::camera::CameraGeometry;
use crate::proto::epuck2::{ACTUATORS_LEN, Actuators, AllSensors};
use proptest::prelude::*;

fn enc(codec: &mut SercomCodec, req: SercomRequest) -> Vec<u8> {
    let mut b = BytesMut::new();
    codec.encode(req, &mut b).unwrap();
    b.to_vec()
}

#[test]
fn worked_example_set_speed() {
    let mut c = SercomCodec::new(RobotModel::Epuck1);
    let b = enc(
        &mut c,
        SercomRequest::Binary {
            commands: vec![BinCommand::SetSpeed {
                left: 300,
                right: -300,
            }],
            terminate: true,
        },
    );
    assert_eq!(b, [0xBC, 0x2C, 0x01, 0xD4, 0xFE, 0x00]);
    assert!(c.is_idle(), "set speed has no reply");
}

#[test]
fn worked_example_prox_and_steps_is_20_bytes() {
    let mut c = SercomCodec::new(RobotModel::Epuck1);
    let b = enc(
        &mut c,
        SercomRequest::Binary {
            commands: vec![BinCommand::Proximity, BinCommand::Steps],
            terminate: true,
        },
    );
    assert_eq!(b, [0xB2, 0xAF, 0x00]);
    let mut src = BytesMut::from(&[1u8; 19][..]);
    assert_eq!(c.decode(&mut src).unwrap(), None);
    src.put_u8(0);
    let r = c.decode(&mut src).unwrap().unwrap();
    assert_eq!(
        r,
        SercomReply::Binary(vec![
            ReplyBlock::Proximity([0x0101; 8]),
            ReplyBlock::Steps([0x0101, 0x0001]),
        ])
    );
    assert!(src.is_empty());
}

#[test]
fn worked_example_epuck2_cycle_is_22_then_103() {
    let mut c = SercomCodec::new(RobotModel::Epuck2);
    let mut b = BytesMut::new();
    c.encode_commands(
        &[
            BinCommand::SetAllActuators(Actuators::default()),
            BinCommand::GetAllSensors,
        ],
        true,
        &mut b,
    );
    assert_eq!(b.len(), 22);
    assert_eq!(b[0], 0xF7);
    assert_eq!(&b[20..], &[0xF8, 0x00]);
    let mut s = AllSensors::default();
    s.proximity[3] = 77;
    let mut src = BytesMut::from(&s.to_bytes(103)[..]);
    assert_eq!(src.len(), 103);
    let r = c.decode(&mut src).unwrap().unwrap();
    assert_eq!(
        r,
        SercomReply::Binary(vec![ReplyBlock::AllSensors(Box::new(s))])
    );
}

#[test]
fn paper_cycle_is_8_out() {
    let mut c = SercomCodec::new(RobotModel::Epuck1);
    c.set_camera(CameraGeometry {
        mode: 1,
        width: 15,
        height: 3,
        zoom: 15,
    });
    let mut b = BytesMut::new();
    c.encode_commands(&[BinCommand::SetSpeed { left: 1, right: 2 }], false, &mut b);
    assert_eq!(b.len(), 5);
    c.encode_commands(&[BinCommand::Proximity, BinCommand::Image], true, &mut b);
    assert_eq!(b.len(), 8);
    let mut reply = vec![0u8; 16];
    reply.extend_from_slice(&[1, 15, 3]);
    reply.extend_from_slice(&[0xF8; 90]);
    assert_eq!(reply.len(), 109);
    let r = c.decode(&mut BytesMut::from(&reply[..])).unwrap().unwrap();
    let SercomReply::Binary(blocks) = r else {
        panic!()
    };
    let ReplyBlock::Image(img) = &blocks[1] else {
        panic!()
    };
    assert_eq!((img.width, img.height, img.pixels.len()), (15, 3, 90));
}

#[test]
fn image_fallback_is_recognised() {
    let mut c = SercomCodec::new(RobotModel::Epuck1);
    c.set_camera(CameraGeometry {
        mode: 1,
        width: 60,
        height: 60,
        zoom: 4,
    });
    let _ = enc(
        &mut c,
        SercomRequest::Binary {
            commands: vec![BinCommand::Image],
            terminate: true,
        },
    );
    let mut reply = vec![1u8, 40, 40];
    reply.extend(std::iter::repeat_n(0u8, 3200));
    let r = c.decode(&mut BytesMut::from(&reply[..])).unwrap().unwrap();
    assert!(c.camera_fell_back());
    assert!(
        matches!(r, SercomReply::Binary(ref b) if matches!(&b[0], ReplyBlock::Image(i) if i.width == 40))
    );
}

#[test]
fn bad_header_and_unexpected_bytes_are_errors() {
    let mut c = SercomCodec::new(RobotModel::Epuck1);
    let e = c.decode(&mut BytesMut::from(&b"x"[..])).unwrap_err();
    assert!(e.to_string().contains("0x78"), "{e}");
    let _ = enc(
        &mut c,
        SercomRequest::Binary {
            commands: vec![BinCommand::Image],
            terminate: true,
        },
    );
    let e = c
        .decode(&mut BytesMut::from(&[7u8, 1, 1, 0][..]))
        .unwrap_err();
    assert!(matches!(e, ProtoError::BadImageHeader { .. }));
    assert!(c.is_idle());
}

#[test]
fn lines_and_mic_buffer() {
    let mut c = SercomCodec::new(RobotModel::Epuck1);
    let b = enc(
        &mut c,
        SercomRequest::Line {
            text: "V".into(),
            reply_lines: 2,
        },
    );
    assert_eq!(b, b"V\r");
    let mut src =
        BytesMut::from(&b"v,Version 1.2.2 August 2008 GCtronic\r\nHW version: 1234\r\n"[..]);
    assert_eq!(
        c.decode(&mut src).unwrap(),
        Some(SercomReply::Lines(vec![
            "v,Version 1.2.2 August 2008 GCtronic".into(),
            "HW version: 1234".into()
        ]))
    );
    let _ = enc(
        &mut c,
        SercomRequest::Binary {
            commands: vec![BinCommand::Proximity, BinCommand::MicBuffer],
            terminate: true,
        },
    );
    // `-'U'` answers nothing in either parser: the reply is the proximity alone.
    let mut src = BytesMut::from(&vec![0u8; 16][..]);
    let r = c.decode(&mut src).unwrap().unwrap();
    assert!(matches!(r, SercomReply::Binary(ref b) if b.len() == 1));
    assert!(c.is_idle() && src.is_empty());
}

#[test]
fn resync_is_zeros_one_cr_and_the_stop_line() {
    for model in [RobotModel::Epuck1, RobotModel::Epuck2] {
        let mut c = SercomCodec::new(model);
        c.expect_lines(1);
        let b = enc(&mut c, SercomRequest::Resync);
        assert!(b[..RESYNC_ZEROS].iter().all(|&x| x == 0));
        assert_eq!(&b[RESYNC_ZEROS..RESYNC_ZEROS + 7], b"\rD,0,0\r");
        let rest = &b[RESYNC_ZEROS + 7..];
        match model {
            RobotModel::Epuck1 => assert!(rest.is_empty()),
            RobotModel::Epuck2 => {
                assert_eq!(rest.len(), 1 + ACTUATORS_LEN + 1);
                assert_eq!(rest[0], cmd::ALL_ACTUATORS);
                assert!(rest[1..].iter().all(|&x| x == 0));
            }
        }
        assert!(c.is_idle());
    }
}

#[test]
fn line_after_open_batch_terminates_it() {
    let mut c = SercomCodec::new(RobotModel::Epuck1);
    let mut b = BytesMut::new();
    c.encode_commands(&[BinCommand::SetSpeed { left: 0, right: 0 }], false, &mut b);
    c.encode(
        SercomRequest::Line {
            text: "S".into(),
            reply_lines: 1,
        },
        &mut b,
    )
    .unwrap();
    assert_eq!(&b[..], &[0xBC, 0, 0, 0, 0, 0, b'S', b'\r']);
    assert!(
        c.encode(
            SercomRequest::Line {
                text: "\rS".into(),
                reply_lines: 1
            },
            &mut b
        )
        .is_err()
    );
}

fn arb_command(model: RobotModel) -> impl Strategy<Value = BinCommand> {
    use BinCommand as C;
    let common = prop_oneof![
        (any::<i16>(), any::<i16>()).prop_map(|(left, right)| C::SetSpeed { left, right }),
        (any::<i16>(), any::<i16>()).prop_map(|(left, right)| C::SetSteps { left, right }),
        (any::<u8>(), any::<u8>()).prop_map(|(led, value)| C::Led { led, value }),
        (any::<u8>(), any::<u8>(), any::<u8>()).prop_map(|(module, register, value)| {
            C::I2cWrite {
                module,
                register,
                value,
            }
        }),
        any::<[u8; 32]>().prop_map(|a| {
            let mut b = [0u8; 35];
            b[..32].copy_from_slice(&a);
            C::RgbPanel(b)
        }),
        prop::sample::select(vec![
            C::GetSpeed,
            C::Proximity,
            C::Ambient,
            C::Steps,
            C::Image,
            C::AccelRaw,
            C::AccelSpherical,
            C::Battery,
            C::Gyro,
            C::Floor,
            C::MicVolume,
            C::Temperature,
        ]),
        (0x80u8..=0xFF)
            .prop_filter("unknown", move |b| args_len(model, *b).is_none())
            .prop_map(C::Unknown),
    ];
    let e2 = prop_oneof![
        (
            any::<u8>(),
            any::<i16>(),
            any::<i16>(),
            any::<u8>(),
            any::<[u8; 12]>(),
            any::<u8>()
        )
            .prop_map(|(settings, left, right, leds, c, sound)| {
                let mut rgb = [[0u8; 3]; 4];
                for i in 0..4 {
                    rgb[i].copy_from_slice(&c[3 * i..3 * i + 3]);
                }
                C::SetAllActuators(Actuators {
                    settings,
                    left,
                    right,
                    leds,
                    rgb,
                    sound,
                })
            }),
        any::<[u8; 12]>().prop_map(C::RgbLeds),
        any::<u8>().prop_map(C::MagnetometerEnable),
        any::<u8>().prop_map(C::ProximityMode),
        any::<u8>().prop_map(C::TofEnable),
        (any::<u8>(), any::<u8>()).prop_map(|(module, register)| C::I2cRead { module, register }),
        prop::sample::select(vec![
            C::GetAllSensors,
            C::Button,
            C::Mics,
            C::Tof,
            C::SdState
        ]),
    ];
    match model {
        RobotModel::Epuck1 => common.boxed(),
        RobotModel::Epuck2 => prop_oneof![common, e2].boxed(),
    }
}

fn arb_model() -> impl Strategy<Value = RobotModel> {
    prop::sample::select(vec![RobotModel::Epuck1, RobotModel::Epuck2])
}

/// The robot side's answer to a command, as the virtual robot would build it.
fn answer(model: RobotModel, c: &BinCommand, seed: u16, g: CameraGeometry) -> Option<ReplyBlock> {
    let v = |k: u16| (seed.wrapping_mul(31).wrapping_add(k)) % 4096;
    Some(match c {
        BinCommand::GetSpeed => ReplyBlock::Speed([seed as i16, -(seed as i16)]),
        BinCommand::Proximity => ReplyBlock::Proximity(std::array::from_fn(|i| v(i as u16))),
        BinCommand::Ambient => ReplyBlock::Ambient(std::array::from_fn(|i| v(100 + i as u16))),
        BinCommand::Steps => ReplyBlock::Steps([seed as i16, 3]),
        BinCommand::Image => ReplyBlock::Image(RawImage {
            mode: g.mode,
            width: g.width,
            height: g.height,
            pixels: (0..g.pixel_bytes())
                .map(|i| (i as u16 ^ seed) as u8)
                .collect(),
        }),
        BinCommand::GetAllSensors => {
            let mut s = AllSensors {
                proximity: std::array::from_fn(|i| v(i as u16)),
                steps: [seed as i16, 1],
                ..Default::default()
            };
            s.extras.tof_mm = seed;
            ReplyBlock::AllSensors(Box::new(s))
        }
        other => {
            let len = reply_len(model, other.byte())?;
            if len == 0 {
                return None;
            }
            ReplyBlock::Raw {
                command: other.byte(),
                bytes: (0..len).map(|i| (i as u16 + seed) as u8).collect(),
            }
        }
    })
}

proptest! {
    #[test]
    fn replies_round_trip(model in arb_model(),
                          cmds in prop::collection::vec(arb_command(RobotModel::Epuck2), 1..10),
                          seed in any::<u16>(), chunk in 1usize..200) {
        let cmds: Vec<BinCommand> = cmds.into_iter()
            .filter(|c| args_len(model, c.byte()).is_some())
            .collect();
        let g = CameraGeometry { mode: 1, width: 15, height: 3, zoom: 15 };
        let mut pc = SercomCodec::new(model);
        pc.set_camera(g);
        let mut wire = BytesMut::new();
        pc.encode_commands(&cmds, true, &mut wire);
        let want: Vec<ReplyBlock> = cmds.iter().filter_map(|c| answer(model, c, seed, g)).collect();
        let mut bytes = Vec::new();
        for b in &want { b.write(&mut bytes); }
        let mut src = BytesMut::new();
        let mut got = None;
        for piece in bytes.chunks(chunk) {
            src.extend_from_slice(piece);
            if let Some(r) = pc.decode(&mut src).unwrap() { got = Some(r); }
        }
        if want.is_empty() {
            prop_assert!(got.is_none());
        } else {
            prop_assert_eq!(got, Some(SercomReply::Binary(want)));
        }
        prop_assert!(src.is_empty());
        prop_assert!(pc.is_idle());
    }

    #[test]
    fn random_bytes_never_panic(model in arb_model(), bytes in prop::collection::vec(any::<u8>(), 0..600),
                                cmds in prop::collection::vec(arb_command(RobotModel::Epuck2), 0..6)) {
        let mut pc = SercomCodec::new(model);
        let mut wire = BytesMut::new();
        pc.encode_commands(&cmds, true, &mut wire);
        let _ = pc.encode(SercomRequest::Line { text: "V".into(), reply_lines: 2 }, &mut wire);
        let mut src = BytesMut::from(&bytes[..]);
        for _ in 0..8 { let _ = pc.decode(&mut src); }
    }
}
