//! How the nominal bound was chosen: a random sample of controllers and
//! starting apexes, each run for a while, Newton on where it settled, and
//! the candidates ranked by the rule of [`is_candidate`] and the spectral
//! radius (`docs/four-dof-model.md`). The paper gives no nominal controller.

use super::control::{Controller, DEG};
use super::fixed_point::{find_fixed_point, FixedPointSettings};
use super::model::{split, Leg};
use super::section::{Section, StepMap};
use super::study::SectionRecord;
use canid_plant::integrator::Tolerances;
use canid_shared::random::Random;
use rayon::prelude::*;
use serde::Serialize;

/// The box the sample is drawn from, uniformly: `[low, high]` per entry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SampleBox {
    /// u1..u6 (angles in rad).
    pub controller: [[f64; 2]; 6],
    /// Apex height y1 (m), forward speed (m/s), body pitch th2 = th3 (rad).
    pub start: [[f64; 2]; 3],
}

impl Default for SampleBox {
    fn default() -> Self {
        SampleBox {
            controller: [
                [-70.0 * DEG, -40.0 * DEG],
                [-75.0 * DEG, -60.0 * DEG],
                [0.0, 8.0],
                [3.0, 40.0],
                [0.01, 0.12],
                [-20.0 * DEG, 15.0 * DEG],
            ],
            start: [[0.3, 0.45], [0.5, 2.5], [-20.0 * DEG, 5.0 * DEG]],
        }
    }
}

/// One sampled bound with a fixed point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// Index in the sample.
    pub index: usize,
    /// The controller.
    pub u: Controller,
    /// Its fixed point.
    pub fixed_point: SectionRecord,
    /// Largest |lambda|.
    pub spectral_radius: f64,
    /// COM vertical velocity at the section: 0 at a true apex, negative when
    /// the COM already fell at the rear liftoff (the section is then the liftoff).
    pub apex_com_vertical_velocity_mps: f64,
    /// COM forward velocity at the section, m/s.
    pub forward_velocity_mps: f64,
    /// Step length L, m.
    pub step_length_m: f64,
    /// Rear touchdown time minus front touchdown time, s.
    pub footfall_gap_s: f64,
}

/// A true flight apex: the COM's vertical velocity is zero at the section
/// (not a rear liftoff with the COM already falling).
pub fn is_true_apex(c: &Candidate) -> bool {
    c.apex_com_vertical_velocity_mps.abs() < 1e-6
}

/// The rule: a stable bound with a true flight apex, running between 1 and
/// 3 m/s (the Canid robot's regime: the 8-DOF model's primary bound runs at
/// 2.1 m/s, SPEC section 4; see the doc for when this bound was added).
pub fn is_candidate(c: &Candidate) -> bool {
    is_true_apex(c) && (1.0..=3.0).contains(&c.forward_velocity_mps) && c.spectral_radius < 1.0
}

/// What the sample found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sample {
    /// The box.
    pub sample_box: SampleBox,
    /// Samples drawn.
    pub samples: usize,
    /// The generator's seed.
    pub seed: u64,
    /// Steps each sample runs before Newton.
    pub settle_steps: usize,
    /// Samples with a converged fixed point.
    pub fixed_points: usize,
    /// Of those, stable.
    pub stable: usize,
    /// The range of L over the stable fixed points with a true apex, m.
    pub stable_step_length_range_m: [f64; 2],
    /// The range of L over all the fixed points, m.
    pub step_length_range_m: [f64; 2],
    /// The stable bounds with a true apex faster than 3 m/s, smallest
    /// spectral radius first (outside the rule; listed for the doc).
    pub fast_stable: Vec<Candidate>,
    /// Candidates by [`is_candidate`], smallest spectral radius first.
    pub candidates: Vec<Candidate>,
}

fn try_one(
    map: &StepMap,
    coarse: &StepMap,
    index: usize,
    u: Controller,
    start: Section,
    settle_steps: usize,
) -> Option<Candidate> {
    let settled = coarse.settle(&start, &u, settle_steps).ok()?;
    let fp = find_fixed_point(
        &|s: &Section| map.map(s, &u),
        &settled,
        &FixedPointSettings::default(),
    );
    if !fp.converged {
        return None;
    }
    let record = map.step(&fp.point, &u).ok()?;
    let first = |leg: Leg| {
        record
            .touchdowns
            .iter()
            .find(|t| t.leg == leg)
            .map(|t| t.time)
    };
    let (z, zd) = split(&record.start);
    let (_, velocity) = map.model.com(&z, &zd);
    Some(Candidate {
        index,
        u,
        fixed_point: SectionRecord::new(&fp.point),
        spectral_radius: fp.eigenvalues.first().map_or(f64::INFINITY, |e| e.abs),
        apex_com_vertical_velocity_mps: velocity[1],
        forward_velocity_mps: velocity[0],
        step_length_m: record.step_length().ok()?,
        footfall_gap_s: first(Leg::Rear)? - first(Leg::Front)?,
    })
}

/// Draws `samples` (controller, apex) pairs from `sample_box` with `seed`,
/// settles each `settle_steps` steps (integrated to 1e-7, enough to see
/// whether it bounds) and looks for its fixed point with the study's map.
pub fn sample_nominal(
    map: &StepMap,
    sample_box: &SampleBox,
    samples: usize,
    seed: u64,
    settle_steps: usize,
) -> Sample {
    let mut rng = Random::new(seed);
    let draws: Vec<(Controller, Section)> = (0..samples)
        .map(|_| {
            let u: [f64; 6] = core::array::from_fn(|k| {
                rng.uniform(sample_box.controller[k][0], sample_box.controller[k][1])
            });
            let [h, v, pitch] = sample_box.start.map(|r| rng.uniform(r[0], r[1]));
            (
                Controller::from_vector(&u),
                [h, pitch, pitch, v, 0.0, 0.0, 0.0],
            )
        })
        .collect();
    let coarse = StepMap {
        config: super::simulation::SimConfig {
            tolerances: Tolerances {
                relative: 1e-7,
                absolute: 1e-9,
                ..Tolerances::default()
            },
            ..map.config
        },
        ..map.clone()
    };
    let found: Vec<Candidate> = draws
        .par_iter()
        .enumerate()
        .filter_map(|(i, (u, s))| try_one(map, &coarse, i, *u, *s, settle_steps))
        .collect();
    let ranked = |keep: &dyn Fn(&Candidate) -> bool| {
        let mut v: Vec<Candidate> = found.iter().filter(|c| keep(c)).cloned().collect();
        v.sort_by(|a, b| {
            a.spectral_radius
                .total_cmp(&b.spectral_radius)
                .then(a.index.cmp(&b.index))
        });
        v
    };
    let range = |keep: &dyn Fn(&Candidate) -> bool| {
        found
            .iter()
            .filter(|c| keep(c))
            .fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], c| {
                [lo.min(c.step_length_m), hi.max(c.step_length_m)]
            })
    };
    let stable_apex = |c: &Candidate| is_true_apex(c) && c.spectral_radius < 1.0;
    Sample {
        sample_box: *sample_box,
        samples,
        seed,
        settle_steps,
        fixed_points: found.len(),
        stable: found.iter().filter(|c| c.spectral_radius < 1.0).count(),
        stable_step_length_range_m: range(&stable_apex),
        step_length_range_m: range(&|_| true),
        fast_stable: ranked(&|c| stable_apex(c) && c.forward_velocity_mps > 3.0),
        candidates: ranked(&is_candidate),
    }
}
