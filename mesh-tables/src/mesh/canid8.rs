//! The 8-DOF apex map as a [`SectionMap`]: the firmware in closed loop with
//! the simulator for one apex-to-apex step, sigma from the spread of the
//! reachable states, and the table the firmware reads.
//!
//! sigma of eq. (1) is the spread of the states the controller set reaches
//! ([`reachable_scaling`]): a property of the robot and its controllers,
//! not of d_thr. The paper takes the spread over the mesh's own nodes; here
//! that definition has no usable fixed point: iterated (plainly and damped,
//! at d_thr 1.0) it alternated between meshes of about 200 and about 3000
//! nodes, a small sigma letting the mesh reach far states that widen its
//! spread and a large one keeping it near the limit cycle.

use super::{Mesh, SectionMap, Step};
use crate::MeshToolError;
use canid_firmware::FirmwareConfig;
use canid_host_sim::{apex_map, StepRecord};
use canid_plant::apex::APEX_DIM;
use canid_plant::{ApexState, Failure, Leg, Model, SimConfig};
use canid_shared::mesh_table::{FailureCode, TableContents};
use canid_shared::random::Random;
use canid_shared::{ControllerId, ControllerSet};
use rayon::prelude::*;

/// Random walks that fix sigma: this many walks of [`SCALING_WALK_STEPS`] steps.
pub const SCALING_WALKS: usize = 200;
/// Steps per walk.
pub const SCALING_WALK_STEPS: usize = 20;

/// The numeric failure code stored in the table. A lost link is no failure
/// of the robot (and cannot happen in-process): it is an error, not stored.
pub fn failure_code(f: &Failure) -> Result<FailureCode, MeshToolError> {
    Ok(match f {
        Failure::ToeInGap { .. } => FailureCode::ToeInGap,
        Failure::BodyOnGround { .. } => FailureCode::BodyOnGround,
        Failure::PitchLimit { .. } => FailureCode::PitchLimit,
        Failure::NoApex { .. } => FailureCode::NoApex,
        Failure::NonFinite => FailureCode::NonFinite,
        Failure::EventStorm { .. } => FailureCode::EventStorm,
        Failure::LinkLost => return Err(MeshToolError::LinkLost),
    })
}

/// What the simulator needs to take one mesh step.
#[derive(Debug, Clone)]
pub struct StepContext {
    /// The model.
    pub model: Model,
    /// Simulation settings.
    pub config: SimConfig,
    /// Firmware settings.
    pub firmware: FirmwareConfig,
    /// The controllers the mesh is built over.
    pub controllers: ControllerSet,
}

impl StepContext {
    /// One apex-to-apex step from `start` (rear hip at x = 0).
    pub fn step(&self, start: &ApexState, controller: ControllerId) -> Result<StepRecord, Failure> {
        apex_map(&self.model, &self.config, &self.firmware, controller, start)
    }
}

/// The first touchdown of `leg` in a step, m.
fn first_foothold(step: &StepRecord, leg: Leg) -> Option<f64> {
    step.footholds
        .iter()
        .find(|f| f.leg == leg)
        .map(|f| f.position[0])
}

/// The last touchdown of `leg` in a step when it touched down more than
/// once, m. (Three or more touchdowns of one toe in a step keep only the
/// first and the last.)
fn last_foothold(step: &StepRecord, leg: Leg) -> Option<f64> {
    let mut touchdowns = step.footholds.iter().filter(|f| f.leg == leg);
    let _first = touchdowns.next()?;
    touchdowns.next_back().map(|f| f.position[0])
}

impl SectionMap<APEX_DIM> for StepContext {
    fn controller_count(&self) -> usize {
        self.controllers.len()
    }

    fn step(
        &self,
        start: &[f64; APEX_DIM],
        controller: usize,
    ) -> Result<Result<Step<APEX_DIM>, FailureCode>, MeshToolError> {
        let u = ControllerId::new(controller as u8)
            .ok()
            .filter(|u| self.controllers.contains(*u))
            .ok_or(MeshToolError::Internal("a controller index beyond the set"))?;
        Ok(
            match StepContext::step(self, &ApexState::from_vector(start), u) {
                Ok(s) => Ok(Step {
                    end: s.end_apex().to_vector(),
                    hip_advance: s.hip_advance(),
                    footholds: [
                        first_foothold(&s, Leg::Rear),
                        first_foothold(&s, Leg::Front),
                    ],
                    last_footholds: [last_foothold(&s, Leg::Rear), last_foothold(&s, Leg::Front)],
                }),
                Err(f) => Err(failure_code(&f)?),
            },
        )
    }
}

/// sigma and mean of eq. (1): the spread of the states the paper's
/// controllers reach, from [`SCALING_WALKS`] seeded random walks of
/// [`SCALING_WALK_STEPS`] steps from `seed`, each step under one of the
/// seven drawn uniformly (a walk ends where it fails). For the extended set
/// too: one sigma for both tables, so d_thr means the same in both (the
/// extended table's 2.2 is a coarser mesh than the paper set's 2.0). See
/// the module doc for why not the mesh's own spread.
pub fn reachable_scaling(
    ctx: &StepContext,
    seed: &ApexState,
) -> ([f64; APEX_DIM], [f64; APEX_DIM]) {
    let walks: Vec<Vec<ApexState>> = (0..SCALING_WALKS as u64)
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&w| {
            // One stream per walk: the same walks on any thread.
            let mut draws = Random::new(w);
            let mut x = *seed;
            let mut visited = Vec::with_capacity(SCALING_WALK_STEPS);
            for _ in 0..SCALING_WALK_STEPS {
                // The paper's seven for either set: both tables measure
                // eq. (1) with the same sigma, so their d_thr compare.
                const PAPER: u64 = ControllerSet::Paper.len() as u64;
                let Some(u) = ControllerId::new(draws.below(PAPER) as u8).ok() else {
                    break;
                };
                match ctx.step(&x, u) {
                    Ok(r) => {
                        x = r.end_apex();
                        visited.push(x);
                    }
                    Err(_) => break,
                }
            }
            visited
        })
        .collect();
    let all: Vec<[f64; APEX_DIM]> = walks.iter().flatten().map(|s| s.to_vector()).collect();
    let n = all.len().max(1) as f64;
    let mean: [f64; APEX_DIM] = core::array::from_fn(|k| all.iter().map(|v| v[k]).sum::<f64>() / n);
    let sigma = core::array::from_fn(|k| {
        let var = all
            .iter()
            .map(|v| (v[k] - mean[k]) * (v[k] - mean[k]))
            .sum::<f64>()
            / n;
        // A component that never varies would divide by zero: floor it.
        var.sqrt().max(1e-9)
    });
    (mean, sigma)
}

/// The table contents of an 8-DOF mesh (node 0 is the limit cycle).
pub fn table_contents(mesh: &Mesh<APEX_DIM>, goal_steps: usize) -> TableContents {
    TableContents {
        nodes: mesh.nodes.clone(),
        transitions: mesh.transitions.clone(),
        controller_count: mesh.controller_count as u8,
        limit_cycle_node: 0,
        distance_threshold: mesh.distance_threshold as f32,
        mean_hip_advance: mesh.mean_hip_advance() as f32,
        state_mean: mesh.mean.map(|v| v as f32),
        sigma: mesh.sigma.map(|v| v as f32),
        goal: mesh.goal.clone(),
        samples: mesh.samples.min(u8::MAX as usize) as u8,
        goal_steps: goal_steps.min(u8::MAX as usize) as u8,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lost_link_is_an_error_not_a_stored_failure() {
        assert!(matches!(
            failure_code(&Failure::LinkLost),
            Err(MeshToolError::LinkLost)
        ));
        assert!(matches!(
            failure_code(&Failure::EventStorm {
                events: 13,
                time: 0.0
            }),
            Ok(FailureCode::EventStorm)
        ));
    }
}
