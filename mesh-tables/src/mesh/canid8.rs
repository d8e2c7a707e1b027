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
use canid_host_sim::{apex_map_with_linkages, StepRecord};
use canid_plant::apex::APEX_DIM;
use canid_plant::{ApexState, Failure, Leg, Linkages, Model, SimConfig};
use canid_shared::mesh_table::{FailureCode, TableContents};
use canid_shared::random::Random;
use canid_shared::{ControllerId, ControllerSet};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::{Mutex, PoisonError};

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

/// The exact bits of an apex state: the key a step's end is remembered by.
type ApexBits = [u64; APEX_DIM];

fn bits(apex: &[f64; APEX_DIM]) -> ApexBits {
    apex.map(f64::to_bits)
}

/// The linkages at the end apexes of the steps taken so far
/// ([`StepRecord::end_linkages`]), by the exact bits of the apex state.
///
/// The apex state does not hold the linkages, and at nearly half the
/// apexes of a run a retraction or an extension is still under way
/// ([`Linkages`]). Every start the mesh steps from but the seed is the
/// end of a step it took (a node, a state mapped to one, the next apex of
/// a goal check or a random walk) or stands for a node (the samples in a
/// node's cell): remembered, a step from there continues the run that
/// reached it, with its linkages, instead of settling them at the apex.
/// (The extended mesh remembers about 110 000 ends.)
///
/// Equal bits come from the same computation (the same start, linkages
/// and controller): two different steps do not end on the same 15 doubles,
/// so an entry is the same whichever thread inserts it first, and the
/// mesh asks only for ends whose step has finished
/// ([`super`]'s determinism).
#[derive(Debug, Default)]
pub struct LinkageMemory(Mutex<HashMap<ApexBits, Linkages>>);

impl LinkageMemory {
    fn map(&self) -> std::sync::MutexGuard<'_, HashMap<ApexBits, Linkages>> {
        // A panic elsewhere cannot leave the map half-written: an insert
        // is one call.
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The linkages at `apex`, if a step ended exactly there.
    pub fn get(&self, apex: &[f64; APEX_DIM]) -> Option<Linkages> {
        self.map().get(&bits(apex)).copied()
    }

    /// Remembers the linkages a step ended at `apex` with (the first kept).
    pub fn remember(&self, apex: &[f64; APEX_DIM], linkages: Linkages) {
        self.map().entry(bits(apex)).or_insert(linkages);
    }

    /// How many end apexes are remembered.
    pub fn len(&self) -> usize {
        self.map().len()
    }

    /// Whether none is.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl Clone for LinkageMemory {
    /// A copy of what is remembered now (not shared with the original).
    fn clone(&self) -> Self {
        LinkageMemory(Mutex::new(self.map().clone()))
    }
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
    /// The linkages at the end of every step taken so far, which the steps
    /// from those ends restart with.
    pub linkages: LinkageMemory,
    /// Robots unlike the model the sampled starts are stepped on, the
    /// `k`-th sample on plant `k % len` (empty: every sample on the
    /// nominal one). The nodes, their nominal transitions and the goal
    /// check stay nominal; the samples' failures and spreads then cover
    /// the plants too (`mesh --robust`).
    pub sample_plants: Vec<SamplePlant>,
}

/// A robot a mesh's samples may be stepped on: its model, floor, loop
/// effects, and the firmware that runs it.
#[derive(Debug, Clone)]
pub struct SamplePlant {
    /// The plant's model.
    pub model: Model,
    /// Its floor (friction).
    pub config: SimConfig,
    /// Its latency, noise and motors.
    pub effects: canid_host_sim::effects::LoopEffects,
    /// The firmware (told the loop delay it is told on such robots).
    pub firmware: FirmwareConfig,
}

impl StepContext {
    /// A context that has taken no step yet.
    pub fn new(
        model: Model,
        config: SimConfig,
        firmware: FirmwareConfig,
        controllers: ControllerSet,
    ) -> StepContext {
        StepContext {
            model,
            config,
            firmware,
            controllers,
            linkages: LinkageMemory::default(),
            sample_plants: Vec::new(),
        }
    }

    /// One apex-to-apex step from `start` (rear hip at x = 0): with the
    /// linkages of the step that ended there, if this context took it,
    /// else with those settled at the apex ([`canid_host_sim::apex_map`]).
    pub fn step(&self, start: &ApexState, controller: ControllerId) -> Result<StepRecord, Failure> {
        let own = self.linkages.get(&start.to_vector());
        self.step_with(start, own.as_ref(), controller)
    }

    /// One step from `start`, which stands for the state `near` (a start
    /// in a node's cell): with `start`'s own linkages if a step ended
    /// there, else with `near`'s, else settled.
    pub fn step_near(
        &self,
        start: &ApexState,
        near: &ApexState,
        controller: ControllerId,
    ) -> Result<StepRecord, Failure> {
        let linkages = self.linkages_near(&start.to_vector(), &near.to_vector());
        self.step_with(start, linkages.as_ref(), controller)
    }

    /// The linkages a step from `start`, standing for `near`, restarts
    /// with: `start`'s own if a step ended there, else `near`'s.
    fn linkages_near(&self, start: &[f64; APEX_DIM], near: &[f64; APEX_DIM]) -> Option<Linkages> {
        self.linkages.get(start).or_else(|| self.linkages.get(near))
    }

    fn step_with(
        &self,
        start: &ApexState,
        linkages: Option<&Linkages>,
        controller: ControllerId,
    ) -> Result<StepRecord, Failure> {
        let step = apex_map_with_linkages(
            &self.model,
            &self.config,
            &self.firmware,
            controller,
            start,
            linkages,
        );
        if let Ok(s) = &step {
            self.linkages
                .remember(&s.end_apex().to_vector(), s.end_linkages);
        }
        step
    }

    fn controller(&self, controller: usize) -> Result<ControllerId, MeshToolError> {
        ControllerId::new(controller as u8)
            .ok()
            .filter(|u| self.controllers.contains(*u))
            .ok_or(MeshToolError::Internal("a controller index beyond the set"))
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
        let u = self.controller(controller)?;
        section_step(StepContext::step(self, &ApexState::from_vector(start), u))
    }

    fn step_near(
        &self,
        start: &[f64; APEX_DIM],
        near: &[f64; APEX_DIM],
        controller: usize,
    ) -> Result<Result<Step<APEX_DIM>, FailureCode>, MeshToolError> {
        let u = self.controller(controller)?;
        let (start, near) = (ApexState::from_vector(start), ApexState::from_vector(near));
        section_step(StepContext::step_near(self, &start, &near, u))
    }

    fn step_sample(
        &self,
        start: &[f64; APEX_DIM],
        near: &[f64; APEX_DIM],
        controller: usize,
        sample: usize,
    ) -> Result<Result<Step<APEX_DIM>, FailureCode>, MeshToolError> {
        if self.sample_plants.is_empty() {
            return SectionMap::step_near(self, start, near, controller);
        }
        let u = self.controller(controller)?;
        let plant = &self.sample_plants[sample % self.sample_plants.len()];
        let linkages = self.linkages_near(start, near);
        // Not remembered: no step starts from a sample's end.
        section_step(canid_host_sim::apex_map_on(
            &plant.model,
            &plant.config,
            &plant.firmware,
            u,
            &ApexState::from_vector(start),
            linkages.as_ref(),
            &plant.effects,
        ))
    }
}

/// What the mesh keeps of a step.
fn section_step(
    step: Result<StepRecord, Failure>,
) -> Result<Result<Step<APEX_DIM>, FailureCode>, MeshToolError> {
    Ok(match step {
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
    })
}

/// sigma and mean of eq. (1): the spread of the states the paper's
/// controllers reach, from [`SCALING_WALKS`] seeded random walks of
/// [`SCALING_WALK_STEPS`] steps from `seed`, each step under one of the
/// seven drawn uniformly (a walk ends where it fails). For the extended set
/// too: one sigma for both tables, so d_thr means the same in both (the
/// extended table's 2.2 is a coarser mesh than the paper set's 2.0). See
/// the module doc for why not the mesh's own spread. Each step of a walk
/// goes on with the linkages the last one ended with (`ctx` remembers
/// them), as the robot's run does.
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
