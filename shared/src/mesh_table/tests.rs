//! The format's tests: fixed bytes, round trips, refusals.

use super::*;

fn small() -> TableContents {
    let t = |s: Successor, adv: f32| Transition {
        successor: s,
        hip_advance: adv,
        rear_foothold: Some(0.25),
        front_foothold: None,
        failed_samples: 0,
        rear_spread: 0.0,
        front_spread: 0.0,
        hip_spread: 0.0,
        rear_last_foothold: None,
        front_last_foothold: None,
    };
    // Seven controllers (the paper's set); the last five of each node
    // repeat u1's step.
    let mut transitions = vec![
        Transition {
            failed_samples: 1,
            rear_spread: 0.012,
            hip_spread: 0.003,
            rear_last_foothold: Some(0.4),
            ..t(Successor::Node(1), 0.5)
        },
        t(Successor::Failed(FailureCode::PitchLimit), 0.0),
    ];
    transitions.extend([t(Successor::Node(1), 0.5); 5]);
    transitions.extend([t(Successor::Node(0), 0.52), t(Successor::Node(1), -0.01)]);
    transitions.extend([t(Successor::Node(0), 0.52); 5]);
    TableContents {
        nodes: vec![[0.0; STATE_DIM], [0.5; STATE_DIM]],
        transitions,
        controller_count: 7,
        limit_cycle_node: 0,
        distance_threshold: 0.5,
        mean_hip_advance: 0.5,
        state_mean: [0.25; STATE_DIM],
        sigma: [0.5; STATE_DIM],
        goal: vec![true, false],
        samples: 4,
        goal_steps: 20,
    }
}

#[test]
fn crc32_matches_the_ieee_check_value() {
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
}

#[test]
fn round_trip_and_fixed_bytes() {
    let bytes = encode(&small()).unwrap();
    // Frozen format: the header, the first node record, the first
    // transition record and the length.
    assert_eq!(&bytes[2..12], b"CANIDMSH\x02\x02");
    let header_len = u16::from_le_bytes([bytes[0], bytes[1]]) as usize;
    let node0 = &bytes[2 + header_len..2 + header_len + NODE_RECORD_LEN];
    assert_eq!(&node0[..4], &[0x0C, 0xFE, 0x0C, 0xFE]); // -500 = 0xFE0C
    assert_eq!(node0[30], NODE_GOAL);
    let tr0 = 2 + header_len + 2 * NODE_RECORD_LEN;
    assert_eq!(
        &bytes[tr0..tr0 + TRANSITION_RECORD_LEN],
        &[1, 0, 0xF4, 0x01, 0xFA, 0x00, 0x00, 0x80, 1, 12, 0, 3, 0x90, 0x01, 0x00, 0x80]
    );
    assert_eq!(bytes.len(), 2 + header_len + 2 * 31 + 14 * 16 + 4);
    let t = MeshTable::parse(&bytes).unwrap();
    assert_eq!(t.node_count(), 2);
    assert_eq!(t.state(1)[3], 0.5);
    assert_eq!(
        t.transition(0, 1).successor,
        Successor::Failed(FailureCode::PitchLimit)
    );
    assert_eq!(t.transition(1, 0).successor, Successor::Node(0));
    assert_eq!(t.transition(1, 1).hip_advance, -0.01);
    assert_eq!(t.transition(0, 0).rear_foothold, Some(0.25));
    assert_eq!(t.transition(0, 0).front_foothold, None);
    assert_eq!(t.nearest(&[0.4; STATE_DIM]).0, 1);
    // What v2 adds: the goal flag, the risk and the spreads.
    assert!(t.is_goal(0) && !t.is_goal(1));
    let first = t.transition(0, 0);
    assert_eq!(t.risk(&first), 0.25);
    assert_eq!(
        (first.rear_spread, first.front_spread, first.hip_spread),
        (0.012, 0.0, 0.003)
    );
    assert_eq!((t.header().samples, t.header().goal_steps), (4, 20));
    assert_eq!(
        (first.rear_last_foothold, first.front_last_foothold),
        (Some(0.4), None)
    );
}

#[test]
fn spreads_saturate_and_negative_or_nan_ones_are_refused() {
    let mut c = small();
    c.transitions[0].front_spread = 0.9;
    let t_bytes = encode(&c).unwrap();
    let t = MeshTable::parse(&t_bytes).unwrap();
    assert_eq!(t.transition(0, 0).front_spread, 0.255);
    for bad in [-0.001, f32::NAN] {
        c.transitions[0].front_spread = bad;
        assert_eq!(encode(&c).err(), Some(SharedError::TableValueRange));
    }
    let mut c = small();
    c.transitions[0].failed_samples = 5;
    assert!(matches!(encode(&c), Err(SharedError::TableInconsistent(_))));
}

/// `good` with byte `at` set to `value` and the CRC made valid again.
fn patched(good: &[u8], at: usize, value: u8) -> Vec<u8> {
    let mut bad = good.to_vec();
    bad[at] = value;
    let end = bad.len() - 4;
    let crc = crc32(&bad[..end]);
    bad[end..].copy_from_slice(&crc.to_le_bytes());
    bad
}

#[test]
fn unknown_node_flags_and_impossible_sample_counts_are_refused() {
    let good = encode(&small()).unwrap();
    let header_len = u16::from_le_bytes([good[0], good[1]]) as usize;
    let flags1 = 2 + header_len + NODE_RECORD_LEN + 30;
    let failed0 = 2 + header_len + 2 * NODE_RECORD_LEN + 8;
    for (what, at, value) in [("flags", flags1, 0x80), ("failed samples", failed0, 5)] {
        match MeshTable::parse(&patched(&good, at, value)) {
            Err(SharedError::TableInconsistent(_)) => {}
            other => panic!("{what}: {other:?}"),
        }
    }
}

#[test]
fn corrupt_truncated_and_foreign_tables_are_refused() {
    let good = encode(&small()).unwrap();
    let mut flipped = good.clone();
    flipped[40] ^= 0x10;
    assert!(matches!(
        MeshTable::parse(&flipped),
        Err(SharedError::TableChecksum { .. })
    ));
    assert!(matches!(
        MeshTable::parse(&good[..good.len() - 9]),
        Err(SharedError::TableLength { .. })
    ));
    assert_eq!(
        MeshTable::parse(&good[..3]).err(),
        Some(SharedError::TableTruncated)
    );
    assert_eq!(
        MeshTable::parse(&[]).err(),
        Some(SharedError::TableTruncated)
    );
    let mut foreign = good.clone();
    foreign[2] = b'X';
    assert_eq!(
        MeshTable::parse(&foreign).err(),
        Some(SharedError::TableBadMagic)
    );
    // A version this build does not read, with a valid checksum.
    let mut future = good.clone();
    future[10] = 3;
    let end = future.len() - 4;
    let crc = crc32(&future[..end]);
    future[end..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(
        MeshTable::parse(&future).err(),
        Some(SharedError::TableVersion {
            found: 3,
            supported: 2
        })
    );
    // A successor beyond the nodes, with a valid checksum.
    let mut dangling = good;
    let header_len = u16::from_le_bytes([dangling[0], dangling[1]]) as usize;
    let tr0 = 2 + header_len + 2 * NODE_RECORD_LEN;
    dangling[tr0] = 9;
    let end = dangling.len() - 4;
    let crc = crc32(&dangling[..end]);
    dangling[end..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(
        MeshTable::parse(&dangling).err(),
        Some(SharedError::TableSuccessor)
    );
}

/// A table with `edit` applied to the header of a good one, its CRC
/// valid: what a generator with a bug (or a forger) could write.
fn forged(edit: impl Fn(&mut TableHeader)) -> Vec<u8> {
    let good = encode(&small()).unwrap();
    let header_len = u16::from_le_bytes([good[0], good[1]]) as usize;
    let mut header: TableHeader = postcard::from_bytes(&good[2..2 + header_len]).unwrap();
    edit(&mut header);
    let mut buffer = [0u8; MAX_HEADER_LEN];
    let header_bytes = postcard::to_slice(&header, &mut buffer).unwrap();
    let mut body = good[2 + header_len..good.len() - 4].to_vec();
    // A different controller count: as many transition records as it says.
    let n = header.node_count as usize;
    let c = header.controller_count as usize;
    body.resize(n * NODE_RECORD_LEN + n * c * TRANSITION_RECORD_LEN, 0);
    let mut out = (header_bytes.len() as u16).to_le_bytes().to_vec();
    out.extend_from_slice(header_bytes);
    out.extend_from_slice(&body);
    let crc = crc32(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

#[test]
fn tables_with_impossible_headers_are_refused_with_the_reason() {
    assert!(MeshTable::parse(&forged(|_| {})).is_ok());
    type Edit = fn(&mut TableHeader);
    let cases: [(&str, Edit); 17] = [
        // Found by the table fuzzer: a finite sigma so large that the
        // node states (mean + 32.767 sigma at most) overflow to inf.
        ("sigma overflowing the states", |h| h.sigma[5] = 3e37),
        ("mean and sigma overflowing the states", |h| {
            h.state_mean[5] = 3.0e38;
            h.sigma[5] = 2.0e37;
        }),
        ("sigma subnormal", |h| h.sigma[7] = 1e-40),
        ("sigma 0", |h| h.sigma[3] = 0.0),
        ("sigma NaN", |h| h.sigma[0] = f32::NAN),
        ("sigma negative", |h| h.sigma[14] = -0.5),
        ("sigma infinite", |h| h.sigma[1] = f32::INFINITY),
        ("d_thr NaN", |h| h.distance_threshold = f32::NAN),
        ("d_thr inf", |h| h.distance_threshold = f32::INFINITY),
        ("d_thr 0", |h| h.distance_threshold = 0.0),
        ("d_thr negative", |h| h.distance_threshold = -1.0),
        ("mu 0", |h| h.mean_hip_advance = 0.0),
        ("mu NaN", |h| h.mean_hip_advance = f32::NAN),
        ("mu negative", |h| h.mean_hip_advance = -0.4),
        ("mean NaN", |h| h.state_mean[2] = f32::NAN),
        ("9 controllers", |h| h.controller_count = 9),
        ("6 controllers", |h| h.controller_count = 6),
    ];
    for (what, edit) in cases {
        match MeshTable::parse(&forged(edit)) {
            Err(e @ SharedError::TableInconsistent(_)) => {
                assert!(e.to_string().contains("inconsistent"), "{what}: {e}")
            }
            other => panic!("{what}: {other:?}"),
        }
    }
}

#[test]
fn headers_outside_the_physical_bounds_are_refused_with_the_reason() {
    // Before, these parsed: CRC-valid, finite and positive, but no mesh of
    // this robot can have them (the planner still planned over a table
    // whose every node was 1e38 away from any state of the robot).
    type Edit = fn(&mut TableHeader);
    let cases: [(&str, Edit); 12] = [
        ("mean 1e38", |h| h.state_mean[3] = 1e38),
        ("mean -1e38", |h| h.state_mean[0] = -1e38),
        ("mean 101", |h| h.state_mean[13] = 101.0),
        ("d_thr 1e-45", |h| h.distance_threshold = 1e-45),
        ("d_thr 3.4e38", |h| h.distance_threshold = 3.4e38),
        ("d_thr below the records' resolution", |h| {
            h.distance_threshold = 0.000_9
        }),
        ("d_thr beyond the records' reach", |h| {
            h.distance_threshold = 33.0
        }),
        ("mu 1e-45", |h| h.mean_hip_advance = 1e-45),
        ("mu 3.4e38", |h| h.mean_hip_advance = 3.4e38),
        ("mu below a millimetre", |h| h.mean_hip_advance = 0.000_9),
        ("mu beyond the records' range", |h| {
            h.mean_hip_advance = 33.0
        }),
        ("goal_steps 0", |h| h.goal_steps = 0),
    ];
    for (what, edit) in cases {
        match MeshTable::parse(&forged(edit)) {
            Err(e @ SharedError::TableInconsistent(_)) => {
                assert!(e.to_string().contains("inconsistent"), "{what}: {e}")
            }
            other => panic!("{what}: {other:?}"),
        }
    }
    // The bounds themselves are inside.
    for edit in [
        (|h: &mut TableHeader| h.state_mean[3] = 100.0) as Edit,
        |h| h.state_mean[3] = -100.0,
        |h| h.distance_threshold = 0.001,
        |h| h.distance_threshold = 32.767,
        |h| h.mean_hip_advance = 0.001,
        |h| h.mean_hip_advance = 32.767,
        |h| h.goal_steps = 1,
    ] {
        assert!(MeshTable::parse(&forged(edit)).is_ok());
    }
}

#[test]
fn a_table_whose_limit_cycle_node_is_no_goal_is_refused() {
    // Before, a table without a goal-flagged node parsed: every search for
    // a plan back to the limit cycle fails on it.
    let good = encode(&small()).unwrap();
    let header_len = u16::from_le_bytes([good[0], good[1]]) as usize;
    let flags0 = 2 + header_len + 30;
    assert_eq!(good[flags0], NODE_GOAL);
    match MeshTable::parse(&patched(&good, flags0, 0)) {
        Err(e @ SharedError::TableInconsistent(_)) => {
            assert!(e.to_string().contains("goal"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    // The writer refuses it too.
    let mut c = small();
    c.goal = vec![false, true];
    assert!(matches!(encode(&c), Err(SharedError::TableInconsistent(_))));
}

#[test]
fn bytes_the_header_length_counts_beyond_the_header_are_refused() {
    // Before, 16 junk bytes counted in the header length parsed (postcard
    // stops at the header's end).
    let good = encode(&small()).unwrap();
    let header_len = u16::from_le_bytes([good[0], good[1]]) as usize;
    let mut bad = ((header_len + 16) as u16).to_le_bytes().to_vec();
    bad.extend_from_slice(&good[2..2 + header_len]);
    bad.extend_from_slice(&[0xA5; 16]);
    bad.extend_from_slice(&good[2 + header_len..good.len() - 4]);
    let crc = crc32(&bad);
    bad.extend_from_slice(&crc.to_le_bytes());
    match MeshTable::parse(&bad) {
        Err(e @ SharedError::TableInconsistent(_)) => {
            assert!(e.to_string().contains("header length"), "{e}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_committed_tables_pass_every_check() {
    for file in ["canid8.mesh", "canid8-paper.mesh"] {
        let path = format!(
            "{}/../mesh-tables/tables/{file}",
            env!("CARGO_MANIFEST_DIR")
        );
        let bytes = std::fs::read(&path).unwrap();
        let t = MeshTable::parse(&bytes).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(t.is_goal(t.header().limit_cycle_node as usize), "{file}");
    }
}

#[test]
fn unknown_failure_codes_are_refused() {
    let good = encode(&small()).unwrap();
    let header_len = u16::from_le_bytes([good[0], good[1]]) as usize;
    let tr1 = 2 + header_len + 2 * NODE_RECORD_LEN + TRANSITION_RECORD_LEN;
    // Transition (0, 1) is a failure (0xFFF0 + 2): make its code 9.
    assert_eq!(&good[tr1..tr1 + 2], &[0xF2, 0xFF]);
    let mut bad = good;
    bad[tr1] = 0xF9;
    let end = bad.len() - 4;
    let crc = crc32(&bad[..end]);
    bad[end..].copy_from_slice(&crc.to_le_bytes());
    assert!(
        matches!(
            MeshTable::parse(&bad),
            Err(SharedError::TableInconsistent(_))
        ),
        "{:?}",
        MeshTable::parse(&bad).map(|t| t.transition(0, 1))
    );
}

#[test]
fn the_writer_refuses_what_the_reader_would() {
    let mut c = small();
    c.sigma[4] = 0.0;
    assert!(matches!(encode(&c), Err(SharedError::TableInconsistent(_))));
}

#[test]
fn the_longest_valid_table_is_within_the_read_limit() {
    let bytes = encode(&small()).unwrap();
    let header_len = u16::from_le_bytes([bytes[0], bytes[1]]) as usize;
    assert!(header_len <= MAX_HEADER_LEN);
    // 65519 nodes of the extended set's eight controllers: 31 + 8 x 16 =
    // 159 bytes each.
    assert_eq!(MAX_TABLE_BYTES, 2 + 256 + 65_519 * 159 + 4);
}

#[test]
fn values_outside_the_fixed_point_range_are_refused() {
    let mut c = small();
    c.nodes[1][0] = 1e6;
    assert_eq!(encode(&c).err(), Some(SharedError::TableValueRange));
}
