//! The fuzz harnesses, briefly, in the test suite: from seeded
//! pseudo-random inputs (reproducible; a few seconds in all) and from the
//! committed corpus (`fuzz/corpus/<harness>/`, what cargo-fuzz kept). A
//! harness panics on any broken invariant, which fails the test.
#![allow(clippy::expect_used, clippy::panic, clippy::unwrap_used)]

use canid_fuzz::input::Rng;
use canid_shared::mesh_table::{encode, FailureCode, Successor, TableContents, Transition};
use std::path::Path;

/// Every corpus file of `harness`, through it; how many there were.
fn corpus<T>(harness: &str, run: fn(&[u8]) -> T) -> usize {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("corpus")
        .join(harness);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    files.sort();
    for f in &files {
        let bytes = std::fs::read(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        run(&bytes);
    }
    files.len()
}

#[test]
fn the_codec_and_the_inbox_hold_on_random_frames() {
    let mut rng = Rng(0x00C0_DEC0_FFEE_1234);
    for _ in 0..10_000 {
        let len = rng.below(600);
        canid_fuzz::codec(&rng.bytes(len));
    }
    assert!(corpus("codec", canid_fuzz::codec) > 0);
}

#[test]
fn the_firmware_node_holds_on_random_frames() {
    let mut rng = Rng(0x0F1F_2F3F_4F5F_6F7F);
    for _ in 0..1500 {
        let len = rng.below(3000);
        canid_fuzz::firmware_node(&rng.bytes(len));
    }
    assert!(corpus("firmware_node", canid_fuzz::firmware_node) > 0);
    // The seed from a real bus log controls (the harness reaches the
    // control law, not only the checks in front of it).
    let seed = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/firmware_node/sensor-cycles-start"),
    )
    .unwrap_or_else(|e| panic!("seed: {e}"));
    let run = canid_fuzz::firmware_node(&seed);
    assert!(
        run.commands > 200 && run.safe_commands * 10 < run.commands,
        "{run:?}"
    );
}

/// A valid table of the paper's seven controllers, three nodes.
fn seed_table() -> Vec<u8> {
    seed_table_of(7)
}

/// The same with `controllers` per node (7 or 8).
fn seed_table_of(controllers: u16) -> Vec<u8> {
    let t = |s: Successor, adv: f32| Transition {
        successor: s,
        hip_advance: adv,
        rear_foothold: Some(0.25),
        front_foothold: Some(0.5),
        rear_last_foothold: None,
        front_last_foothold: Some(0.75),
        failed_samples: 1,
        rear_spread: 0.02,
        front_spread: 0.03,
        hip_spread: 0.01,
    };
    let mut transitions = Vec::new();
    for node in 0..3u16 {
        for u in 0..controllers {
            transitions.push(if u == 3 {
                t(Successor::Failed(FailureCode::PitchLimit), 0.0)
            } else {
                t(Successor::Node((node + u) % 3), 0.4 + 0.01 * f32::from(u))
            });
        }
    }
    encode(&TableContents {
        nodes: vec![[0.0; 15], [0.3; 15], [-0.2; 15]],
        transitions,
        controller_count: controllers as u8,
        limit_cycle_node: 0,
        distance_threshold: 0.5,
        mean_hip_advance: 0.45,
        state_mean: [0.1; 15],
        sigma: [0.5; 15],
        goal: vec![true, false, true],
        samples: 4,
        goal_steps: 20,
    })
    .unwrap_or_else(|e| panic!("the seed table: {e}"))
}

#[test]
fn the_table_parser_holds_on_mutated_tables() {
    let seeds = [seed_table(), seed_table_of(8)];
    let mut rng = Rng(0x7AB1_E5EE_D000_0001);
    for seed in &seeds {
        canid_fuzz::table(seed);
    }
    for k in 0..20_000 {
        let mut bytes = seeds[k % 2].clone();
        // Mostly the header (the first ~150 bytes), sometimes anywhere.
        let span = if k % 4 == 0 { bytes.len() } else { 150 };
        for _ in 0..1 + rng.below(4) {
            let at = rng.below(span);
            bytes[at] ^= 1 << rng.below(8);
        }
        match rng.below(10) {
            0 => bytes.truncate(rng.below(bytes.len())),
            1 => {
                let extra = rng.below(64);
                bytes.extend(rng.bytes(extra));
            }
            _ => {}
        }
        canid_fuzz::table(&bytes);
    }
    for _ in 0..2000 {
        let len = rng.below(400);
        canid_fuzz::table(&rng.bytes(len));
    }
    assert!(corpus("table", canid_fuzz::table) > 0);
}

#[test]
fn the_replay_holds_on_random_logs() {
    // Random stamps (small steps, jumps forward and back, far beyond the
    // log clock's bound), lengths and ids through both clocks: no panic,
    // the work of a line bounded, the counters consistent.
    let mut rng = Rng(0x2E91_A710_0000_0031);
    let mut refused = 0;
    for _ in 0..400 {
        let len = rng.below(2000);
        refused += canid_fuzz::replay_log(&rng.bytes(len)).refused;
    }
    assert!(refused > 0, "no stamp was refused");
    assert!(corpus("replay_log", canid_fuzz::replay_log) > 0);
    // The seed from a real bus log replays its own commands.
    let seed =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/replay_log/bound-start"))
            .unwrap_or_else(|e| panic!("seed: {e}"));
    let run = canid_fuzz::replay_log(&seed);
    assert!(run.matched > 100, "{run:?}");
}
