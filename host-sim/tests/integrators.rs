//! The fast path's apex map against the reference (DOPRI5 at relative
//! 1e-10), on the u1 cycle and on 100 mesh-like steps: random maneuver
//! sequences of up to three steps from the u1 fixed point, then one step of
//! a random controller.
//!
//! Every value crosses the bus as fixed point, so the map is piecewise
//! constant at the scale of the signal quanta and a perturbation of any size
//! above ~1e-8 flips some quantized value in some tick and moves the end
//! apex by a quantum or more. The yardstick is therefore the reference's own
//! spread: the same steps from starts moved by 1e-5 m/s (a twentieth of the
//! velocity quantum) differ from it beyond one quantum in about a fifth of
//! the cases and beyond three in a few percent. The fast path is held to:
//! the same outcome (fall or not) everywhere, u1 within one quantum, and
//! within one and within three quanta in every component in nearly as many
//! cases as that spread (ten and five points below it at most).

use canid_firmware::FirmwareConfig;
use canid_host_sim::{apex_map, cycles};
use canid_plant::{ApexState, Model, SimConfig};
use canid_shared::{ControllerId, ModelParams};

/// The quantum of each apex component as the firmware sees it
/// (docs/can-protocol.md): body angles and hip joints 0.4 mrad (a leg angle
/// adds two), leg lengths 0.1 mm, hip height 0.02 mm, body rates 4 mrad/s,
/// joint rates 8 mrad/s (a leg rate adds both), leg rates 2 mm/s, hip
/// velocities 0.2 and 0.1 mm/s.
const QUANTA: [f64; 15] = [
    8e-4, 4e-4, 4e-4, 8e-4, 1e-4, 1e-4, 2e-5, 1.2e-2, 4e-3, 4e-3, 1.2e-2, 2e-3, 2e-3, 2e-4, 1e-4,
];

/// The largest component difference in quanta.
fn quanta_apart(a: &ApexState, b: &ApexState) -> f64 {
    let (a, b) = (a.to_vector(), b.to_vector());
    (0..15)
        .map(|i| (a[i] - b[i]).abs() / QUANTA[i])
        .fold(0.0, f64::max)
}

#[test]
fn the_fast_apex_map_is_as_close_to_the_reference_as_the_reference_is_to_itself() {
    let start = cycles::committed_u1().expect("committed limit cycle");
    let model = Model::new(ModelParams::CANID);
    let firmware = FirmwareConfig::default();
    let (fast, reference) = (SimConfig::default(), SimConfig::reference());
    let mut seed = 0xACC0_4A7Eu64;
    let mut next = move |n: u64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed % n
    };
    let controller = |i: u64| ControllerId::new(i as u8).expect("one of the seven");
    let mut cases = vec![(start, ControllerId::PRIMARY)];
    while cases.len() < 101 {
        let mut s = start;
        let ok = (0..next(4)).all(|_| {
            match apex_map(&model, &reference, &firmware, controller(next(7)), &s) {
                Ok(r) => {
                    s = r.end_apex();
                    true
                }
                Err(_) => false,
            }
        });
        if ok {
            cases.push((s, controller(next(7))));
        }
    }
    let (mut within_one, mut within_three, mut compared) = (0, 0, 0);
    let (mut self_one, mut self_three) = (0, 0);
    for (k, (s, u)) in cases.iter().enumerate() {
        let a = apex_map(&model, &fast, &firmware, *u, s);
        let b = apex_map(&model, &reference, &firmware, *u, s);
        let moved = ApexState {
            x1_dot: s.x1_dot + 1e-5,
            ..*s
        };
        if let (Ok(m), Ok(b)) = (apex_map(&model, &reference, &firmware, *u, &moved), &b) {
            let apart = quanta_apart(&m.end_apex(), &b.end_apex());
            self_one += usize::from(apart <= 1.0);
            self_three += usize::from(apart <= 3.0);
        }
        match (a, b) {
            (Ok(a), Ok(b)) => {
                let apart = quanta_apart(&a.end_apex(), &b.end_apex());
                if k == 0 {
                    assert!(apart <= 1.0, "u1: {apart} quanta from the reference");
                }
                compared += 1;
                within_one += usize::from(apart <= 1.0);
                within_three += usize::from(apart <= 3.0);
            }
            (Err(_), Err(_)) => {}
            (a, b) => panic!(
                "case {k}: the fast path {} where the reference {}",
                a.map_or_else(|e| format!("fails ({e})"), |_| "bounds".into()),
                b.map_or_else(|e| format!("fails ({e})"), |_| "bounds".into())
            ),
        }
    }
    let share = |n: usize| n as f64 / compared as f64;
    eprintln!(
        "fast vs reference over {compared} steps: {:.0}% within one quantum, {:.0}% within three; the reference from starts moved 1e-5 m/s: {:.0}% and {:.0}%",
        100.0 * share(within_one),
        100.0 * share(within_three),
        100.0 * share(self_one),
        100.0 * share(self_three)
    );
    assert!(compared > 90, "{compared} comparable steps");
    assert!(
        share(within_one) >= (share(self_one) - 0.10).min(0.70),
        "{within_one} of {compared} within one quantum"
    );
    assert!(
        share(within_three) >= (share(self_three) - 0.05).min(0.85),
        "{within_three} of {compared} within three"
    );
}
