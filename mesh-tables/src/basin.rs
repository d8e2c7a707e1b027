//! The primary gait's basin (beyond the paper; results in docs/basin.md):
//! which perturbed apex states, and which maneuver sequences from the u1
//! fixed point, the primary controller carries through 20 more steps, and
//! how many of those end back near the fixed point.
//!
//! Measured with the firmware as configured (the paper's controllers as
//! they are, or under the step-to-step feedback of [`crate::apex_feedback`])
//! in the closed loop the sweep uses, flat ground.

use canid_firmware::FirmwareConfig;
use canid_host_sim::apex_map;
use canid_plant::model::split;
use canid_plant::{ApexState, Leg, Model, SimConfig};
use canid_shared::mesh_table::{scaled_distance, MeshTable};
use canid_shared::{ControllerId, ControllerSet, ModelParams};
use indicatif::ParallelProgressIterator;
use rayon::prelude::*;
use serde::Serialize;

/// Steps of the primary gait after a perturbation or a maneuver sequence.
pub const STEPS_AFTER: usize = 20;

/// One perturbation direction of the apex state.
#[derive(Debug, Clone, Copy)]
pub struct Direction {
    /// Its name in the report.
    pub name: &'static str,
    /// The unit the amounts are in.
    pub unit: &'static str,
    /// The amounts tried, each with both signs.
    pub amounts: &'static [f64],
    /// Applies `amount` to the state.
    pub apply: fn(&mut ApexState, f64),
}

/// The five directions: forward speed, height, body pitch, pitch rate and
/// the spine. Pitch turns both body halves (the legs' absolute angles kept,
/// as the swing control holds them); the spine bends them apart. A start
/// that puts a toe below the ground (the u1 apex has the front toe 2.8 cm
/// above it) is no start: it is reported and left out of the counts.
pub const DIRECTIONS: [Direction; 5] = [
    Direction {
        name: "speed",
        unit: "m/s",
        amounts: &[0.1, 0.2, 0.4, 0.8, 1.2],
        apply: |s, a| s.x1_dot += a,
    },
    Direction {
        name: "height",
        unit: "m",
        amounts: &[0.005, 0.01, 0.02, 0.04],
        apply: |s, a| s.y1 += a,
    },
    Direction {
        name: "pitch",
        unit: "rad",
        amounts: &[0.025, 0.05, 0.1, 0.2, 0.3],
        apply: |s, a| {
            s.th2 += a;
            s.th3 += a;
        },
    },
    Direction {
        name: "pitch rate",
        unit: "rad/s",
        amounts: &[0.5, 1.0, 2.0, 4.0],
        apply: |s, a| {
            s.th2_dot += a;
            s.th3_dot += a;
        },
    },
    Direction {
        name: "spine",
        unit: "rad",
        amounts: &[0.05, 0.1, 0.2, 0.3],
        apply: |s, a| {
            s.th2 -= a / 2.0;
            s.th3 += a / 2.0;
        },
    },
];

/// What the primary gait did from one start.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outcome {
    /// What the start was (a perturbation, or a maneuver sequence).
    pub start: String,
    /// The perturbation's direction and amount (none for a sequence).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub perturbation: Option<(&'static str, f64)>,
    /// It bounded all the steps without falling.
    pub stood: bool,
    /// False for a perturbed start with a toe below the ground (not run).
    pub valid_start: bool,
    /// The step it fell in (1-based, counting the maneuvers), and why.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fell: Option<(usize, String)>,
    /// Its last apex's distance from the fixed point in the mesh's scaled
    /// space (eq. 1), in units of the table's d_thr (at most 1: a goal
    /// by the paper's rule).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_distance_dthr: Option<f64>,
}

/// The report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Basin {
    /// Whether the apex feedback was on.
    pub feedback: bool,
    /// One outcome per perturbation (direction, amount, sign).
    pub perturbations: Vec<Outcome>,
    /// One outcome per maneuver sequence of the set (1 to 3 steps long in
    /// the `basin` command).
    pub sequences: Vec<Outcome>,
}

impl Basin {
    /// The outcomes of the perturbations in `direction`.
    pub fn in_direction(&self, direction: &str) -> Vec<Outcome> {
        self.perturbations
            .iter()
            .filter(|o| o.perturbation.is_some_and(|(d, _)| d == direction))
            .cloned()
            .collect()
    }

    /// The largest amount of `direction` up to which every amount was run
    /// and stood with both signs (0 when the smallest did not); an amount
    /// with a start that was no start ends it.
    pub fn largest_stood(&self, direction: &Direction) -> f64 {
        let of = self.in_direction(direction.name);
        direction
            .amounts
            .iter()
            .take_while(|&&a| {
                of.iter()
                    .filter(|o| o.perturbation.is_some_and(|(_, x)| x.abs() == a))
                    .all(|o| o.stood && o.valid_start)
            })
            .last()
            .copied()
            .unwrap_or(0.0)
    }

    /// The outcomes of the sequences of `length` steps.
    pub fn of_length(&self, length: usize) -> Vec<Outcome> {
        self.sequences
            .iter()
            .filter(|o| o.start.split(',').count() == length)
            .cloned()
            .collect()
    }

    /// Starts of `outcomes` that stood, and of those, how many ended within
    /// d_thr of the fixed point.
    pub fn counts(outcomes: &[Outcome]) -> (usize, usize) {
        let outcomes: Vec<&Outcome> = outcomes.iter().filter(|o| o.valid_start).collect();
        let stood = outcomes.iter().filter(|o| o.stood).count();
        let back = outcomes
            .iter()
            .filter(|o| o.stood && o.final_distance_dthr.is_some_and(|d| d <= 1.0))
            .count();
        (stood, back)
    }
}

/// Runs `first` then [`STEPS_AFTER`] primary steps from `start`.
pub fn run(
    firmware: &FirmwareConfig,
    table: &MeshTable<'_>,
    fixed_point: &ApexState,
    start: &ApexState,
    first: &[ControllerId],
    name: String,
) -> Outcome {
    let model = Model::new(ModelParams::CANID);
    let config = SimConfig::default();
    let mut state = *start;
    let steps = first
        .iter()
        .copied()
        .chain(std::iter::repeat_n(ControllerId::PRIMARY, STEPS_AFTER));
    for (k, controller) in steps.enumerate() {
        match apex_map(&model, &config, firmware, controller, &state) {
            Ok(step) => state = step.end_apex(),
            Err(failure) => {
                return Outcome {
                    start: name,
                    perturbation: None,
                    stood: false,
                    valid_start: true,
                    fell: Some((k + 1, failure.to_string())),
                    final_distance_dthr: None,
                }
            }
        }
    }
    let f32s = |s: &ApexState| s.to_vector().map(|v| v as f32);
    let distance = scaled_distance(
        &table.scale(&f32s(&state)),
        &table.scale(&f32s(fixed_point)),
    )
    .sqrt() as f64
        / table.header().distance_threshold as f64;
    Outcome {
        start: name,
        perturbation: None,
        stood: true,
        valid_start: true,
        fell: None,
        final_distance_dthr: Some(distance),
    }
}

/// True when both toes of the apex state `s` are above the ground.
fn toes_above_ground(s: &ApexState) -> bool {
    let model = Model::new(ModelParams::CANID);
    let (q, _) = split(&s.to_state(0.0));
    [Leg::Rear, Leg::Front]
        .iter()
        .all(|&leg| model.toe_position(leg, &q)[1] > 0.0)
}

/// Every sequence of 1 to `max_length` controllers of `set` other than the
/// primary alone (u1 within a sequence counts: u1, fl+5 is a sequence).
pub fn sequences(set: ControllerSet, max_length: usize) -> Vec<Vec<ControllerId>> {
    let ids: Vec<ControllerId> = set.ids().collect();
    let mut all: Vec<Vec<ControllerId>> = vec![Vec::new()];
    let mut out = Vec::new();
    for _ in 0..max_length {
        all = all
            .iter()
            .flat_map(|s| {
                ids.iter().map(move |u| {
                    let mut t = s.clone();
                    t.push(*u);
                    t
                })
            })
            .collect();
        out.extend(
            all.iter()
                .filter(|s| s.iter().any(|u| *u != ControllerId::PRIMARY))
                .cloned(),
        );
    }
    out
}

/// The basin of the primary gait around `fixed_point`, with `firmware`'s
/// feedback (or none), the sequences over `set` up to `max_length` steps.
pub fn measure(
    firmware: &FirmwareConfig,
    table: &MeshTable<'_>,
    fixed_point: &ApexState,
    set: ControllerSet,
    max_length: usize,
) -> Basin {
    measure_with_progress(
        firmware,
        table,
        fixed_point,
        set,
        max_length,
        &indicatif::ProgressBar::hidden(),
    )
}

/// [`measure`], counting the runs on `progress` (its length set to their
/// number): the same report.
pub fn measure_with_progress(
    firmware: &FirmwareConfig,
    table: &MeshTable<'_>,
    fixed_point: &ApexState,
    set: ControllerSet,
    max_length: usize,
    progress: &indicatif::ProgressBar,
) -> Basin {
    let mut starts = Vec::new();
    for d in &DIRECTIONS {
        for &a in d.amounts {
            for sign in [1.0, -1.0] {
                let mut s = *fixed_point;
                (d.apply)(&mut s, sign * a);
                let name = format!("{} {:+} {}", d.name, sign * a, d.unit);
                starts.push(((d.name, sign * a), name, s));
            }
        }
    }
    let sequences = sequences(set, max_length);
    progress.set_length((starts.len() + sequences.len()) as u64);
    let perturbations = starts
        .par_iter()
        .progress_with(progress.clone())
        .map(|(perturbation, name, s)| {
            let outcome = if toes_above_ground(s) {
                run(firmware, table, fixed_point, s, &[], name.clone())
            } else {
                Outcome {
                    start: name.clone(),
                    perturbation: None,
                    stood: false,
                    valid_start: false,
                    fell: None,
                    final_distance_dthr: None,
                }
            };
            Outcome {
                perturbation: Some(*perturbation),
                ..outcome
            }
        })
        .collect();
    let sequences = sequences
        .par_iter()
        .progress_with(progress.clone())
        .map(|seq| {
            let name = seq.iter().map(|u| u.name()).collect::<Vec<_>>().join(",");
            run(firmware, table, fixed_point, fixed_point, seq, name)
        })
        .collect();
    Basin {
        feedback: firmware.feedback.is_some(),
        perturbations,
        sequences,
    }
}
