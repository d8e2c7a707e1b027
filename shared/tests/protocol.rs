//! The wire protocol: fixed bytes freeze every message's encoding; round
//! trips hold to half a count; the inbox refuses what it must.

use canid_shared::protocol::*;
use canid_shared::{Contact, TerrainAhead};

fn samples() -> [Message; 11] {
    [
        Message::MotorCommand(MotorCommand {
            controller: 5,
            phase: 2,
            rear_hip_torque: -12.34,
            front_hip_torque: 56.78,
            spine_torque: 1.5,
        }),
        Message::LegTargets(LegTargets {
            rear: -1.2566,
            front: -1.9199,
        }),
        Message::LegSensors(LegSensors {
            contact: Contact {
                rear: true,
                front: false,
            },
            contact_event: true,
            rear_length: 0.2871,
            front_length: 0.3,
            rear_rate: -1.234,
            front_rate: 0.5,
        }),
        Message::Imu(Imu {
            rear_angle: 0.0397,
            front_angle: -0.0146,
            rear_rate: -0.611,
            front_rate: 2.5,
        }),
        Message::RearHipEncoder(HipEncoder {
            angle: -1.1453,
            rate: 5.4,
        }),
        Message::FrontHipEncoder(HipEncoder {
            angle: -1.1788,
            rate: -31.6,
        }),
        Message::StateEstimate(StateEstimate {
            hip_height: 0.28958,
            hip_velocity_x: 2.0756,
            hip_velocity_y: -0.1166,
        }),
        Message::TerrainAhead(Some(TerrainAhead {
            distance_to_near_edge: 1.234,
            width: 0.4,
            gap_number: 0,
        })),
        Message::TerrainAhead(None),
        Message::TerrainBeyond(Some(TerrainAhead {
            distance_to_near_edge: 2.5,
            width: 0.25,
            gap_number: 5,
        })),
        Message::TerrainBeyond(None),
    ]
}

/// The bytes of `samples()` encoded with counter 5: changing the layout,
/// a scale, the data ids or the CRC changes these and fails the test.
///
/// Version 3 added the 3-bit gap_number in bits 13..15 of the terrain
/// frames, unused before: a gap numbered 0 has version 2's bytes.
const FROZEN: [(u16, &[u8]); 11] = [
    (0x080, &[0xEF, 0x55, 0x97, 0x3D, 0x63, 0x31, 0x01]),
    (0x090, &[0x0B, 0x05, 0xEA, 0xCE, 0x01, 0xB5]),
    (0x100, &[0xE5, 0x55, 0x37, 0x8B, 0xBB, 0x97, 0xAD, 0x0F]),
    (0x110, &[0xB8, 0x35, 0x06, 0xB6, 0xFF, 0xD9, 0x8F, 0x13]),
    (0x120, &[0x00, 0x15, 0x4D, 0x8F, 0x0A]),
    (0x121, &[0x3B, 0xD5, 0x47, 0x4B, 0xC2]),
    (0x130, &[0x27, 0x05, 0x8F, 0x38, 0x8A, 0x28, 0x72, 0xFB]),
    (0x140, &[0x10, 0x15, 0xD2, 0x04, 0x90, 0x01]),
    (0x140, &[0x3B, 0x05, 0x00, 0x00, 0x00, 0x00]),
    (0x141, &[0x26, 0xB5, 0xC4, 0x09, 0xFA, 0x00]),
    (0x141, &[0x66, 0x05, 0x00, 0x00, 0x00, 0x00]),
];

#[test]
fn fixed_bytes_freeze_every_message() {
    for (message, (id, bytes)) in samples().iter().zip(FROZEN) {
        let frame = message.encode(5);
        assert_eq!(
            (frame.standard_id(), frame.bytes()),
            (id, bytes),
            "{message:?}: got {:02X?}",
            frame.bytes()
        );
    }
}

#[test]
fn round_trips_within_half_a_count() {
    for message in samples() {
        let frame = message.encode(11);
        let back = Message::decode(&frame).unwrap();
        assert_eq!(back.counter, 11);
        assert_eq!(back.message.kind(), message.kind());
        // Re-encoding the decoded message gives the same bytes: nothing is
        // lost beyond the first quantization.
        assert_eq!(back.message.encode(11), frame);
        let spec = message.kind().spec();
        let frame_values = |m: &Message| {
            let f = m.encode(0);
            spec.signals
                .iter()
                .map(|s| s.read(f.bytes()))
                .collect::<Vec<_>>()
        };
        for ((s, a), b) in spec
            .signals
            .iter()
            .zip(frame_values(&message))
            .zip(frame_values(&back.message))
        {
            assert!((a - b).abs() <= s.factor / 2.0, "{}", s.name);
        }
    }
}

#[test]
fn non_finite_values_arrive_as_nan_and_out_of_range_ones_saturate() {
    let m = Message::Imu(Imu {
        rear_angle: f32::NAN,
        front_angle: 100.0,
        rear_rate: f32::NEG_INFINITY,
        front_rate: -100.0,
    });
    let Message::Imu(back) = Message::decode(&m.encode(0)).unwrap().message else {
        panic!("kind changed")
    };
    assert!(back.rear_angle.is_nan() && back.rear_rate.is_nan());
    assert!((back.front_angle - 4095.0 * 0.0004).abs() < 1e-5);
    assert!((back.front_rate + 4095.0 * 0.004).abs() < 1e-4);
}

#[test]
fn non_finite_unsigned_values_arrive_as_nan_not_as_zero() {
    // Leg lengths, hip height and gap width are unsigned: a NaN or an
    // infinity must not become a plausible 0 m.
    let legs = Message::LegSensors(LegSensors {
        rear_length: f32::NAN,
        front_length: f32::INFINITY,
        ..LegSensors::default()
    });
    let Message::LegSensors(back) = Message::decode(&legs.encode(0)).unwrap().message else {
        panic!("kind changed")
    };
    assert!(
        back.rear_length.is_nan() && back.front_length.is_nan(),
        "{back:?}"
    );
    let estimate = Message::StateEstimate(StateEstimate {
        hip_height: f32::NEG_INFINITY,
        ..StateEstimate::default()
    });
    let Message::StateEstimate(back) = Message::decode(&estimate.encode(0)).unwrap().message else {
        panic!("kind changed")
    };
    assert!(back.hip_height.is_nan(), "{back:?}");
    let terrain = Message::TerrainAhead(Some(TerrainAhead {
        distance_to_near_edge: 1.0,
        width: f32::NAN,
        gap_number: 0,
    }));
    let Message::TerrainAhead(Some(back)) = Message::decode(&terrain.encode(0)).unwrap().message
    else {
        panic!("kind changed")
    };
    assert!(back.width.is_nan(), "{back:?}");
    // The largest number still fits, one count below the reserved code.
    let long = Message::LegSensors(LegSensors {
        rear_length: 10.0,
        ..LegSensors::default()
    });
    let Message::LegSensors(back) = Message::decode(&long.encode(0)).unwrap().message else {
        panic!("kind changed")
    };
    assert!((back.rear_length - 0.4094).abs() < 1e-6, "{back:?}");
}

#[test]
fn unsigned_not_available_bytes_are_frozen() {
    // The reserved code is all ones: 0xFFF in 12 bits, 0xFFFF in 16.
    let frames = [
        Message::LegSensors(LegSensors {
            rear_length: f32::NAN,
            front_length: f32::INFINITY,
            ..LegSensors::default()
        }),
        Message::StateEstimate(StateEstimate {
            hip_height: f32::NAN,
            ..StateEstimate::default()
        }),
        Message::TerrainAhead(Some(TerrainAhead {
            distance_to_near_edge: 0.0,
            width: f32::NAN,
            gap_number: 0,
        })),
    ];
    let frozen: [&[u8]; 3] = [
        &[0xC9, 0x05, 0xFF, 0xFF, 0xFF, 0x00, 0x00, 0x00],
        &[0x4D, 0x05, 0xFF, 0xFF, 0x00, 0x00, 0x00, 0x00],
        &[0x50, 0x15, 0x00, 0x00, 0xFF, 0xFF],
    ];
    for (m, bytes) in frames.iter().zip(frozen) {
        let f = m.encode(5);
        assert_eq!(f.bytes(), bytes, "{m:?}: got {:02X?}", f.bytes());
    }
}

#[test]
fn every_controller_code_on_the_wire_names_a_controller() {
    // The controller signal's 3 bits hold exactly the eight controllers
    // (the paper's seven and fl+10), so no value is left undefined.
    for controller in 0..8u8 {
        let frame = Message::MotorCommand(MotorCommand {
            controller,
            ..MotorCommand::default()
        })
        .encode(0);
        match Message::decode(&frame).map(|r| r.message) {
            Ok(Message::MotorCommand(m)) => assert_eq!(m.controller, controller),
            other => panic!("{controller}: {other:?}"),
        }
        assert!(canid_shared::ControllerId::new(controller).is_ok());
    }
    assert_eq!(canid_shared::CONTROLLERS.len(), 8);
}

#[test]
fn every_single_bit_flip_is_caught() {
    for message in samples() {
        let frame = message.encode(3);
        for byte in 0..frame.bytes().len() {
            for bit in 0..8 {
                let mut data = frame.bytes().to_vec();
                data[byte] ^= 1 << bit;
                let bad = CanFrame::standard(frame.standard_id(), &data).unwrap();
                assert!(Message::decode(&bad).is_err());
            }
        }
    }
}

#[test]
fn a_frame_moved_to_another_id_fails_its_crc() {
    let frame = samples()[4].encode(1); // rear hip encoder
    let moved = CanFrame::standard(0x121, frame.bytes()).unwrap();
    assert!(matches!(
        Message::decode(&moved),
        Err(canid_shared::SharedError::FrameCrc { .. })
    ));
}

fn imu(counter: u8) -> CanFrame {
    samples()[3].encode(counter)
}

#[test]
fn the_inbox_refuses_unknown_short_corrupt_repeated_and_replayed_frames() {
    let mut inbox = Inbox::for_receivers(&[Node::Firmware]);
    assert!(inbox.accept_frame(&imu(0), 0).is_ok());
    assert!(inbox.accept_frame(&imu(1), 1000).is_ok());
    // Duplicate.
    assert!(inbox.accept_frame(&imu(1), 1100).is_err());
    // Replay of an old frame (counter behind).
    assert!(inbox.accept_frame(&imu(0), 1200).is_err());
    // Unknown id, wrong length, corrupt CRC.
    let unknown = CanFrame::standard(0x7FF, &[0; 8]).unwrap();
    assert!(inbox.accept_frame(&unknown, 1300).is_err());
    let short = CanFrame::standard(0x110, &imu(2).bytes()[..7]).unwrap();
    assert!(inbox.accept_frame(&short, 1300).is_err());
    let mut corrupt = imu(2).bytes().to_vec();
    corrupt[5] ^= 0x10;
    let corrupt = CanFrame::standard(0x110, &corrupt).unwrap();
    assert!(inbox.accept_frame(&corrupt, 1400).is_err());
    // One lost frame (counter 2) is tolerated and counted.
    assert!(inbox.accept_frame(&imu(3), 2000).is_ok());
    // A motor command is not for the firmware: ignored, not an error.
    assert_eq!(
        inbox.accept_frame(&samples()[0].encode(0), 2000),
        Err(Refusal::NotForUs)
    );
    let s = inbox.stats;
    assert_eq!(
        (
            s.accepted,
            s.repeated,
            s.out_of_sequence,
            s.unknown_id,
            s.bad_length,
            s.bad_crc,
            s.lost
        ),
        (3, 1, 1, 1, 1, 1, 1)
    );
    assert_eq!(s.rejected(), 5);
}

#[test]
fn freshness_follows_the_message_age_and_a_stale_stream_resyncs() {
    let mut inbox = Inbox::for_receivers(&[Node::Firmware]);
    inbox.accept_frame(&imu(7), 10_000).unwrap();
    assert!(inbox.fresh(MessageKind::Imu, 11_500).is_some());
    assert!(inbox.fresh(MessageKind::Imu, 11_501).is_none());
    // After a silence any counter is accepted again (re-sync), once.
    assert!(inbox.accept_frame(&imu(2), 20_000).is_ok());
    assert_eq!(inbox.stats.resyncs, 1);
    assert!(inbox.accept_frame(&imu(2), 20_100).is_err());
}

/// Imu frame `k` of a stream: content and counter of cycle `k`.
fn imu_at(k: u64) -> CanFrame {
    Message::Imu(Imu {
        rear_angle: 0.001 * k as f32,
        ..Imu::default()
    })
    .encode((k % 16) as u8)
}

#[test]
fn a_replayed_frame_is_refused_whatever_its_counter_and_the_live_stream_goes_on() {
    // After every live frame, the frame of `age` cycles before it: a
    // 15-cycle-old frame carries a counter one ahead of the live one.
    for age in 1..=15u64 {
        let mut inbox = Inbox::for_receivers(&[Node::Firmware]);
        for k in 0..100u64 {
            let now = k * 1000;
            let live = inbox.accept_frame(&imu_at(k), now);
            assert!(live.is_ok(), "age {age}, cycle {k}: live frame {live:?}");
            if k >= age {
                let old = inbox.accept_frame(&imu_at(k - age), now + 10);
                assert!(old.is_err(), "age {age}, cycle {k}: old frame taken");
            }
            // The data kept is the live frame's.
            let live = Message::decode(&imu_at(k)).unwrap().message;
            assert_eq!(inbox.fresh(MessageKind::Imu, now + 20), Some(&live));
        }
        assert_eq!(inbox.stats.accepted, 100, "age {age}");
        assert_eq!(inbox.stats.rejected(), 100 - age as u32, "age {age}");
    }
}

#[test]
fn event_frames_repeat_their_period_counter_and_old_ones_are_refused() {
    let legs = |counter: u8, event: bool, length: f32| {
        Message::LegSensors(LegSensors {
            contact_event: event,
            rear_length: length,
            ..LegSensors::default()
        })
        .encode(counter)
    };
    let mut inbox = Inbox::for_receivers(&[Node::Firmware]);
    assert!(inbox.accept_frame(&legs(4, false, 0.30), 0).is_ok());
    // Two contact events in the period, then the next periodic frame.
    assert!(inbox.accept_frame(&legs(4, true, 0.29), 300).is_ok());
    assert!(inbox.accept_frame(&legs(4, true, 0.28), 300).is_ok());
    assert!(inbox.accept_frame(&legs(5, false, 0.27), 1000).is_ok());
    // An old event frame (one counter ahead, or behind).
    assert!(inbox.accept_frame(&legs(6, true, 0.26), 1100).is_err());
    assert!(inbox.accept_frame(&legs(4, true, 0.29), 1200).is_err());
    // A periodic frame with the period's counter is no event either.
    assert!(inbox.accept_frame(&legs(5, false, 0.25), 1300).is_err());
    let s = inbox.stats;
    assert_eq!((s.accepted, s.out_of_sequence, s.early), (4, 2, 1), "{s:?}");
}

#[test]
fn counters_saturate_instead_of_overflowing() {
    // Ten days of 1 kHz frames overflow a u32 counter: with overflow checks
    // on (tests, debug builds) a plain `+=` panics there.
    let mut inbox = Inbox::for_receivers(&[Node::Firmware]);
    let max = u32::MAX;
    inbox.stats = LinkStats {
        accepted: max,
        unknown_id: max,
        foreign_format: max,
        bad_length: max,
        bad_crc: max,
        bad_value: max,
        repeated: max,
        early: max,
        out_of_sequence: max,
        lost: max,
        resyncs: max,
    };
    inbox.accept_frame(&imu(0), 0).unwrap();
    let _ = inbox.accept_frame(&imu(0), 100);
    let _ = inbox.accept_frame(&imu(14), 200);
    inbox.accept_frame(&imu(2), 1000).unwrap();
    inbox.accept_frame(&imu(9), 10_000).unwrap();
    let _ = inbox.accept_frame(&CanFrame::standard(0x7FF, &[0; 8]).unwrap(), 10_000);
    let _ = inbox.accept_frame(&CanFrame::standard(0x110, &[0; 3]).unwrap(), 10_000);
    let _ = inbox.accept_frame(&CanFrame::standard(0x110, &[0; 8]).unwrap(), 10_000);
    assert_eq!(inbox.stats.accepted, max);
    assert_eq!(inbox.stats.lost, max);
    assert_eq!(inbox.stats.rejected(), max);
}
