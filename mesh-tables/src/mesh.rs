//! Meshing the reachable apex states (paper Sec. II-A, Alg. 1).
//!
//! Seeds: the u1 fixed point (node 0) and the absorbing failure state.
//! Breadth-first, layer by layer: from every node of the current layer every
//! controller is simulated for one step; a successful result joins the mesh
//! (and the next layer) when its eq.-(1) distance to every node exceeds
//! d_thr, otherwise the transition points at its nearest node.
//!
//! sigma of eq. (1) is the spread of the states the controller set reaches,
//! fixed *before* meshing from seeded random walks ([`reachable_scaling`]):
//! a property of the robot and its controllers, not of d_thr. The paper
//! takes the spread over the mesh's own nodes; here that definition has no
//! usable fixed point: iterating it (damped, at d_thr 1.0) alternated
//! between meshes of about 200 and about 3000 nodes, a small sigma letting
//! the mesh reach far states that widen its spread and a large one keeping
//! it near the limit cycle. The final mesh's own sigma is reported beside.
//!
//! Determinism: the simulations of a layer run in parallel, but results are
//! inserted one by one in (node, controller) order, so the mesh does not
//! depend on thread timing.

use crate::MeshToolError;
use canid_firmware::FirmwareConfig;
use canid_host_sim::apex::APEX_DIM;
use canid_host_sim::{apex_map, ApexState, Failure, Leg, Model, SimConfig, StepRecord};
use canid_shared::mesh_table::{FailureCode, Successor, TableContents, Transition};
use canid_shared::ControllerId;
use rayon::prelude::*;

/// The table's u16 node indices cap any mesh at this many nodes.
pub const MAX_NODES: usize = 65_000;

/// The mesh: nodes, transitions and the scaling they were made with.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Node apex states (node 0: the u1 fixed point).
    pub nodes: Vec<ApexState>,
    /// Transitions, node-major, one per controller.
    pub transitions: Vec<Transition>,
    /// Offset of the scaled states (mean over the random walks).
    pub mean: [f64; APEX_DIM],
    /// sigma of eq. (1) (standard deviation over the random walks).
    pub sigma: [f64; APEX_DIM],
    /// d_thr.
    pub distance_threshold: f64,
}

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
}

impl StepContext {
    /// One apex-to-apex step from `start` (rear hip at x = 0).
    pub fn step(&self, start: &ApexState, controller: ControllerId) -> Result<StepRecord, Failure> {
        apex_map(&self.model, &self.config, &self.firmware, controller, start)
    }
}

/// The transition record of a simulated step (successor filled in later).
fn transition_of(result: &Result<StepRecord, Failure>, successor: Successor) -> Transition {
    match result {
        Ok(s) => {
            let first = |leg: Leg| {
                s.footholds
                    .iter()
                    .find(|f| f.leg == leg)
                    .map(|f| f.position[0] as f32)
            };
            Transition {
                successor,
                hip_advance: s.hip_advance() as f32,
                rear_foothold: first(Leg::Rear),
                front_foothold: first(Leg::Front),
            }
        }
        Err(_) => Transition {
            successor,
            hip_advance: 0.0,
            rear_foothold: None,
            front_foothold: None,
        },
    }
}

/// Random walks that fix sigma: this many walks of [`SCALING_WALK_STEPS`] steps.
pub const SCALING_WALKS: usize = 200;
/// Steps per walk.
pub const SCALING_WALK_STEPS: usize = 20;

/// sigma and mean of eq. (1): the spread of the states the controller set
/// reaches, from [`SCALING_WALKS`] seeded random walks of
/// [`SCALING_WALK_STEPS`] steps from `seed`, each step under a controller
/// drawn uniformly (a walk ends where it fails). See the module doc for why
/// not the mesh's own spread.
pub fn reachable_scaling(
    ctx: &StepContext,
    seed: &ApexState,
) -> ([f64; APEX_DIM], [f64; APEX_DIM]) {
    let walks: Vec<Vec<ApexState>> = (0..SCALING_WALKS as u64)
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&w| {
            // xorshift64, seeded per walk: the same walks on any thread.
            let mut state = 0x9E37_79B9_7F4A_7C15u64 ^ (w + 1).wrapping_mul(0xD1B5_4A32_D192_ED03);
            let mut draw = move || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                state
            };
            let mut x = *seed;
            let mut visited = Vec::with_capacity(SCALING_WALK_STEPS);
            for _ in 0..SCALING_WALK_STEPS {
                let Some(u) = ControllerId::new((draw() % 7) as u8).ok() else {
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

fn scaled(s: &ApexState, mean: &[f64; APEX_DIM], sigma: &[f64; APEX_DIM]) -> [f64; APEX_DIM] {
    let v = s.to_vector();
    core::array::from_fn(|k| (v[k] - mean[k]) / sigma[k])
}

fn distance2(a: &[f64; APEX_DIM], b: &[f64; APEX_DIM]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Nearest of `nodes[range]` to `z`: (index, squared distance).
fn nearest_in(
    nodes: &[[f64; APEX_DIM]],
    range: std::ops::Range<usize>,
    z: &[f64; APEX_DIM],
) -> (usize, f64) {
    let mut best = (usize::MAX, f64::INFINITY);
    for i in range {
        let d = distance2(z, &nodes[i]);
        if d < best.1 {
            best = (i, d);
        }
    }
    best
}

/// One simulated transition: the step, its scaled end state, and its nearest
/// node among those that existed before the layer (index, squared distance).
type Simulated = (
    Result<StepRecord, Failure>,
    Option<[f64; APEX_DIM]>,
    (usize, f64),
);

/// Progress reporting for [`generate`].
pub trait Progress: Sync {
    /// `done` simulations of `total` known so far.
    fn update(&self, done: u64, total: u64, nodes: usize);
}

impl Progress for () {
    fn update(&self, _: u64, _: u64, _: usize) {}
}

/// Alg. 1 from the seed with threshold `d_thr` and the given scaling.
pub fn generate(
    ctx: &StepContext,
    seed: &ApexState,
    distance_threshold: f64,
    mean: [f64; APEX_DIM],
    sigma: [f64; APEX_DIM],
    max_nodes: usize,
    progress: &dyn Progress,
) -> Result<Mesh, MeshToolError> {
    let max_nodes = max_nodes.min(MAX_NODES);
    let controllers: Vec<ControllerId> = ControllerId::all().collect();
    let c = controllers.len();
    let thr2 = distance_threshold * distance_threshold;
    let mut nodes = vec![*seed];
    let mut zs = vec![scaled(seed, &mean, &sigma)];
    let mut transitions: Vec<Option<Transition>> = vec![None; c];
    let mut layer: Vec<usize> = vec![0];
    let mut done = 0u64;
    while !layer.is_empty() {
        let frozen = nodes.len();
        // Simulate the layer in parallel; nearest neighbours among the nodes
        // that existed before the layer, in parallel too.
        let results: Vec<Simulated> = layer
            .par_iter()
            .flat_map_iter(|&i| controllers.iter().map(move |&u| (i, u)))
            .map(|(i, u)| {
                let r = ctx.step(&nodes[i], u);
                let z = r
                    .as_ref()
                    .ok()
                    .map(|s| scaled(&s.end_apex(), &mean, &sigma));
                let near = z.map_or((usize::MAX, f64::INFINITY), |z| {
                    nearest_in(&zs, 0..frozen, &z)
                });
                (r, z, near)
            })
            .collect();
        done += results.len() as u64;
        let mut next = Vec::new();
        for (k, (result, z, near)) in results.into_iter().enumerate() {
            let (from, u) = (layer[k / c], k % c);
            let successor = match (&result, z) {
                (Err(f), _) => Successor::Failed(failure_code(f)?),
                (Ok(step), Some(z)) => {
                    // Nodes added earlier in this layer count too, in order.
                    let late = nearest_in(&zs, frozen..zs.len(), &z);
                    let (best, d2) = if late.1 < near.1 { late } else { near };
                    if d2 > thr2 {
                        if nodes.len() >= max_nodes {
                            return Err(MeshToolError::TooManyNodes {
                                max: max_nodes,
                                simulated: done,
                            });
                        }
                        nodes.push(step.end_apex());
                        zs.push(z);
                        transitions.extend(std::iter::repeat_n(None, c));
                        next.push(nodes.len() - 1);
                        Successor::Node((nodes.len() - 1) as u16)
                    } else {
                        Successor::Node(best as u16)
                    }
                }
                (Ok(_), None) => Successor::Failed(FailureCode::NonFinite),
            };
            transitions[from * c + u] = Some(transition_of(&result, successor));
        }
        progress.update(done, done + (next.len() * c) as u64, nodes.len());
        layer = next;
    }
    let transitions =
        transitions
            .into_iter()
            .collect::<Option<Vec<_>>>()
            .ok_or(MeshToolError::Internal(
                "a node's transitions were not all simulated",
            ))?;
    Ok(Mesh {
        nodes,
        transitions,
        mean,
        sigma,
        distance_threshold,
    })
}

impl Mesh {
    /// Fraction of transitions that fail.
    pub fn failure_fraction(&self) -> f64 {
        let failed = self
            .transitions
            .iter()
            .filter(|t| matches!(t.successor, Successor::Failed(_)))
            .count();
        failed as f64 / self.transitions.len().max(1) as f64
    }

    /// Mean hip advance over the successful transitions (mu_dx of eq. 30), m.
    pub fn mean_hip_advance(&self) -> f64 {
        let ok: Vec<f64> = self
            .transitions
            .iter()
            .filter(|t| matches!(t.successor, Successor::Node(_)))
            .map(|t| t.hip_advance as f64)
            .collect();
        ok.iter().sum::<f64>() / ok.len().max(1) as f64
    }

    /// sigma of each component over the final mesh (reported beside the walks').
    pub fn own_sigma(&self) -> [f64; APEX_DIM] {
        let n = self.nodes.len() as f64;
        let v: Vec<[f64; APEX_DIM]> = self.nodes.iter().map(|s| s.to_vector()).collect();
        core::array::from_fn(|k| {
            let m = v.iter().map(|x| x[k]).sum::<f64>() / n;
            (v.iter().map(|x| (x[k] - m) * (x[k] - m)).sum::<f64>() / n).sqrt()
        })
    }

    /// The table contents (node 0 is the limit cycle).
    pub fn table_contents(&self) -> TableContents {
        TableContents {
            nodes: self.nodes.iter().map(|s| s.to_vector()).collect(),
            transitions: self.transitions.clone(),
            controller_count: ControllerId::all().count() as u8,
            limit_cycle_node: 0,
            distance_threshold: self.distance_threshold as f32,
            mean_hip_advance: self.mean_hip_advance() as f32,
            state_mean: self.mean.map(|v| v as f32),
            sigma: self.sigma.map(|v| v as f32),
        }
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
