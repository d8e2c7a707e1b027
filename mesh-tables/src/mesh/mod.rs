//! Meshing the reachable section states (paper Sec. II-A, Alg. 1), generic
//! over the model: the 8-DOF apex map ([`canid8`]) and the 4-DOF one use
//! the same code.
//!
//! Seeds: the limit-cycle fixed point (node 0) and the absorbing failure
//! state. Breadth-first, layer by layer: from every node of the current
//! layer every controller is simulated for one step; a successful result
//! joins the mesh (and the next layer) when its eq.-(1) distance to every
//! node exceeds d_thr, otherwise the transition points at its nearest node,
//! and the state is kept (up to a number per node) as one of the starts the
//! node stands for: [`samples`] simulates every transition again from them,
//! so the table knows how far its nominal transitions can be trusted.
//!
//! sigma of eq. (1) is fixed *before* meshing (for the 8-DOF model, from
//! the spread of the reachable states: [`canid8::reachable_scaling`]).
//!
//! Determinism: the simulations of a layer run in parallel, but results are
//! inserted one by one in (node, controller) order, so the mesh does not
//! depend on thread timing. A map that remembers something of the steps it
//! took (the 8-DOF map, the linkages at each end apex:
//! [`canid8::StepContext`]) is asked only from states whose step has
//! finished: a layer steps from the nodes the layer before made, the
//! samples from the nodes and mapped states of the finished mesh, a goal
//! check or a walk from the apex its own last step reached.

pub mod canid8;
pub mod samples;
pub mod walks;

use crate::MeshToolError;
use canid_shared::mesh_table::{FailureCode, Successor, Transition, MAX_SCALED};
use rayon::prelude::*;

/// The table's u16 node indices cap any mesh at this many nodes.
pub const MAX_NODES: usize = 65_000;

/// One simulated step of a section map: where it ends and what the table
/// keeps of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step<const N: usize> {
    /// The end state on the section.
    pub end: [f64; N],
    /// Rear hip advance, m.
    pub hip_advance: f64,
    /// First [rear, front] touchdown relative to the rear hip at the start, m.
    pub footholds: [Option<f64>; 2],
    /// Last [rear, front] touchdown, where that toe touched down more than
    /// once in the step, m.
    pub last_footholds: [Option<f64>; 2],
}

/// What Alg. 1 needs of a model: one step between section crossings.
pub trait SectionMap<const N: usize>: Sync {
    /// Controllers available at each node.
    fn controller_count(&self) -> usize;
    /// One step from `start` under controller `controller`: the step, or
    /// why the robot failed (the failure state). An `Err` is a tool error
    /// (a bug, not a fall).
    fn step(
        &self,
        start: &[f64; N],
        controller: usize,
    ) -> Result<Result<Step<N>, FailureCode>, MeshToolError>;
    /// One step from `start`, a state that stands for the state `near`
    /// (a start in the cell of the node `near`): a map whose section does
    /// not hold all of its state (the 8-DOF map's linkages) may take the
    /// rest from `near`'s. By default the step from `start`.
    fn step_near(
        &self,
        start: &[f64; N],
        near: &[f64; N],
        controller: usize,
    ) -> Result<Result<Step<N>, FailureCode>, MeshToolError> {
        let _ = near;
        self.step(start, controller)
    }
    /// [`SectionMap::step_near`] for the `sample`-th sampled start of the
    /// mesh (numbered over all transitions): a map that samples its
    /// transitions on plants unlike the nominal one picks the sample's
    /// plant from it. By default the nominal step.
    fn step_sample(
        &self,
        start: &[f64; N],
        near: &[f64; N],
        controller: usize,
        sample: usize,
    ) -> Result<Result<Step<N>, FailureCode>, MeshToolError> {
        let _ = sample;
        self.step_near(start, near, controller)
    }
}

/// The mesh: nodes, transitions, the scaling they were made with, and the
/// starts each node stands for.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh<const N: usize> {
    /// Node states (node 0: the limit-cycle fixed point).
    pub nodes: Vec<[f64; N]>,
    /// Transitions, node-major, one per controller.
    pub transitions: Vec<Transition>,
    /// Controllers per node.
    pub controller_count: usize,
    /// Offset of the scaled states.
    pub mean: [f64; N],
    /// sigma of eq. (1).
    pub sigma: [f64; N],
    /// d_thr.
    pub distance_threshold: f64,
    /// Per node, the first states that were mapped to it while meshing
    /// (the end states of transitions that did not make a new node).
    pub mapped: Vec<Vec<[f64; N]>>,
    /// Starts per transition behind the table's error fields (1 until
    /// [`samples::sample_transitions`] ran).
    pub samples: usize,
    /// Verified goal nodes (all false until [`samples::verify_goals`] ran).
    pub goal: Vec<bool>,
    /// Steps simulated to make the mesh, samples included.
    pub simulated_steps: u64,
}

/// Progress reporting for [`generate`].
pub trait Progress: Sync {
    /// `done` simulations of `total` known so far.
    fn update(&self, done: u64, total: u64, nodes: usize);
}

impl Progress for () {
    fn update(&self, _: u64, _: u64, _: usize) {}
}

/// `s` in the scaled space of eq. (1).
pub fn scaled<const N: usize>(s: &[f64; N], mean: &[f64; N], sigma: &[f64; N]) -> [f64; N] {
    core::array::from_fn(|k| (s[k] - mean[k]) / sigma[k])
}

fn distance2<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Nearest of `nodes[range]` to `z`: (index, squared distance).
fn nearest_in<const N: usize>(
    nodes: &[[f64; N]],
    range: std::ops::Range<usize>,
    z: &[f64; N],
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

/// The transition record of a step (successor filled in by the caller).
fn transition_of<const N: usize>(
    result: &Result<Step<N>, FailureCode>,
    successor: Successor,
) -> Transition {
    let (hip_advance, footholds, last) = match result {
        Ok(s) => (
            s.hip_advance as f32,
            s.footholds.map(|f| f.map(|x| x as f32)),
            s.last_footholds.map(|f| f.map(|x| x as f32)),
        ),
        Err(_) => (0.0, [None; 2], [None; 2]),
    };
    Transition {
        successor,
        hip_advance,
        rear_foothold: footholds[0],
        front_foothold: footholds[1],
        rear_last_foothold: last[0],
        front_last_foothold: last[1],
        failed_samples: u8::from(result.is_err()),
        rear_spread: 0.0,
        front_spread: 0.0,
        hip_spread: 0.0,
    }
}

/// Alg. 1 from `seed` with threshold `distance_threshold` and the given
/// scaling, keeping up to `keep_mapped` mapped states per node.
#[allow(clippy::too_many_arguments)]
pub fn generate<const N: usize, M: SectionMap<N>>(
    map: &M,
    seed: &[f64; N],
    distance_threshold: f64,
    mean: [f64; N],
    sigma: [f64; N],
    max_nodes: usize,
    keep_mapped: usize,
    progress: &dyn Progress,
) -> Result<Mesh<N>, MeshToolError> {
    generate_from_seeds(
        map,
        core::slice::from_ref(seed),
        distance_threshold,
        mean,
        sigma,
        max_nodes,
        keep_mapped,
        progress,
    )
}

/// Alg. 1 from several seeds (paper Sec. III-C: the nine controllers'
/// fixed points; the failure state is always there, as
/// [`Successor::Failed`]). The seeds are the first layer, in order (node 0
/// is `seeds[0]`); a seed within `distance_threshold` of an earlier one is
/// that node, not a new one. With one seed this is [`generate`].
#[allow(clippy::too_many_arguments)]
pub fn generate_from_seeds<const N: usize, M: SectionMap<N>>(
    map: &M,
    seeds: &[[f64; N]],
    distance_threshold: f64,
    mean: [f64; N],
    sigma: [f64; N],
    max_nodes: usize,
    keep_mapped: usize,
    progress: &dyn Progress,
) -> Result<Mesh<N>, MeshToolError> {
    let max_nodes = max_nodes.min(MAX_NODES);
    let c = map.controller_count();
    let thr2 = distance_threshold * distance_threshold;
    let mut nodes: Vec<[f64; N]> = Vec::new();
    let mut zs: Vec<[f64; N]> = Vec::new();
    for seed in seeds {
        let z = scaled(seed, &mean, &sigma);
        if nearest_in(&zs, 0..zs.len(), &z).1 > thr2 {
            nodes.push(*seed);
            zs.push(z);
        }
    }
    if nodes.is_empty() {
        return Err(MeshToolError::Internal("Alg. 1 needs a seed"));
    }
    let mut mapped: Vec<Vec<[f64; N]>> = vec![Vec::new(); nodes.len()];
    let mut transitions: Vec<Option<Transition>> = vec![None; c * nodes.len()];
    let mut layer: Vec<usize> = (0..nodes.len()).collect();
    let mut done = 0u64;
    while !layer.is_empty() {
        let frozen = nodes.len();
        // Simulate the layer in parallel; nearest neighbours among the nodes
        // that existed before the layer, in parallel too.
        type Simulated<const N: usize> =
            (Result<Step<N>, FailureCode>, Option<[f64; N]>, (usize, f64));
        let results: Vec<Simulated<N>> = layer
            .par_iter()
            .flat_map_iter(|&i| (0..c).map(move |u| (i, u)))
            .map(|(i, u)| {
                let r = map.step(&nodes[i], u)?;
                let z = r.as_ref().ok().map(|s| scaled(&s.end, &mean, &sigma));
                let near = z.map_or((usize::MAX, f64::INFINITY), |z| {
                    nearest_in(&zs, 0..frozen, &z)
                });
                Ok((r, z, near))
            })
            .collect::<Result<_, MeshToolError>>()?;
        done += results.len() as u64;
        let mut next = Vec::new();
        for (k, (result, z, near)) in results.into_iter().enumerate() {
            let (from, u) = (layer[k / c], k % c);
            let successor = match (&result, z) {
                (Err(code), _) => Successor::Failed(*code),
                // A state the table's records cannot hold is of no use to
                // the planner: it is a failure, named as such.
                (Ok(_), Some(z)) if z.iter().any(|v| v.abs() > MAX_SCALED) => {
                    Successor::Failed(FailureCode::OutOfRange)
                }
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
                        nodes.push(step.end);
                        mapped.push(Vec::new());
                        zs.push(z);
                        transitions.extend(std::iter::repeat_n(None, c));
                        next.push(nodes.len() - 1);
                        Successor::Node((nodes.len() - 1) as u16)
                    } else {
                        if mapped[best].len() < keep_mapped {
                            mapped[best].push(step.end);
                        }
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
    let n = nodes.len();
    Ok(Mesh {
        nodes,
        transitions,
        controller_count: c,
        mean,
        sigma,
        distance_threshold,
        mapped,
        samples: 1,
        goal: vec![false; n],
        simulated_steps: done,
    })
}

impl<const N: usize> Mesh<N> {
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

    /// sigma of each component over the final mesh (reported beside the one
    /// it was made with).
    pub fn own_sigma(&self) -> [f64; N] {
        let n = self.nodes.len() as f64;
        core::array::from_fn(|k| {
            let m = self.nodes.iter().map(|x| x[k]).sum::<f64>() / n;
            (self
                .nodes
                .iter()
                .map(|x| (x[k] - m) * (x[k] - m))
                .sum::<f64>()
                / n)
                .sqrt()
        })
    }

    /// The node's scaled state.
    pub fn scaled_node(&self, i: usize) -> [f64; N] {
        scaled(&self.nodes[i], &self.mean, &self.sigma)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-dimensional map: controller u moves the state by u + 1 and
    /// controller 2 fails (toe in gap).
    struct Walk;

    impl SectionMap<1> for Walk {
        fn controller_count(&self) -> usize {
            3
        }
        fn step(
            &self,
            start: &[f64; 1],
            controller: usize,
        ) -> Result<Result<Step<1>, FailureCode>, MeshToolError> {
            Ok(if controller == 2 {
                Err(FailureCode::ToeInGap)
            } else {
                Ok(Step {
                    end: [start[0] + (controller + 1) as f64],
                    hip_advance: 0.5,
                    footholds: [Some(0.1), None],
                    last_footholds: [None; 2],
                })
            })
        }
    }

    #[test]
    fn several_seeds_are_the_first_layer_and_near_ones_merge() {
        // Seeds 0, 0.2 (within d_thr 0.5 of 0: merged) and 10.5.
        let mesh = generate_from_seeds(
            &Walk,
            &[[0.0], [0.2], [10.5]],
            0.5,
            [0.0],
            [1.0],
            1000,
            0,
            &(),
        )
        .expect("mesh");
        assert_eq!(mesh.nodes[..2], [[0.0], [10.5]]);
        // The first layer's successors follow both seeds, in seed order.
        assert_eq!(mesh.nodes[2..6], [[1.0], [2.0], [11.5], [12.5]]);
        let one = generate(&Walk, &[0.0], 0.5, [0.0], [1.0], 1000, 4, &()).expect("mesh");
        let same =
            generate_from_seeds(&Walk, &[[0.0]], 0.5, [0.0], [1.0], 1000, 4, &()).expect("mesh");
        assert_eq!(one, same);
    }

    #[test]
    fn states_beyond_the_table_range_are_failures_not_nodes() {
        let mesh = generate(&Walk, &[0.0], 0.5, [0.0], [1.0], 1000, 4, &()).expect("mesh");
        // Nodes 0, 1, ..., 32 sigma; 33 is beyond MAX_SCALED.
        assert_eq!(mesh.nodes.len(), 33);
        assert!(mesh.nodes.iter().all(|x| x[0].abs() <= MAX_SCALED));
        let last = mesh.nodes.len() - 1;
        for u in 0..2 {
            assert_eq!(
                mesh.transitions[last * 3 + u].successor,
                Successor::Failed(FailureCode::OutOfRange)
            );
        }
        // Node i is the state i (breadth-first order); node 1 under
        // controller 2 fails, under controller 0 it goes to node 2.
        assert_eq!(
            mesh.transitions[3 + 2].successor,
            Successor::Failed(FailureCode::ToeInGap)
        );
        assert_eq!(mesh.transitions[3].successor, Successor::Node(2));
        assert_eq!(mesh.mapped[2], vec![[2.0]]);
    }
}
