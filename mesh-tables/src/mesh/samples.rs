//! How far the mesh can be trusted (beyond the paper): every transition
//! simulated again from the other starts its node stands for, and the goal
//! nodes verified.
//!
//! A node stands for a cell of radius d_thr (eq. 1): the robot's actual
//! state at an apex is somewhere in it, and the planner predicts with the
//! node's nominal transition. The starts of a node are its own state, the
//! states that were mapped to it while meshing (real end states of mesh
//! steps), and, where those are fewer than needed, states on the sphere of
//! radius d_thr / 2 around it (seeded, so reproducible); each restarts
//! with what the section does not hold of the state it stands for
//! ([`SectionMap::step_near`]: the 8-DOF map's linkages, a mapped state's
//! own, a ball state's its node's). From each start
//! every controller is simulated once more; the table keeps how many
//! starts failed and the largest deviation of each foothold and of the hip
//! advance from the nominal, which the planner uses as its risk and its
//! worst-case foothold margins.

use super::{scaled, Mesh, SectionMap};
use crate::MeshToolError;
use canid_shared::mesh_table::Successor;
use canid_shared::random::Random;
use rayon::prelude::*;

/// Starts per transition (the node's own state and seven more).
pub const SAMPLES: usize = 8;

/// What a goal node must do under u1 (controller 0) from each of its
/// starts: keep bounding for `steps` steps, and be back at the limit
/// cycle at the end: each of the last `back_steps` apexes within
/// `back_radius` d_thr of the limit-cycle node. Surviving is not enough:
/// after some maneuvers u1 bounds on for tens of steps (for ever, with a
/// retraction that costs its work) in an irregular regime of long
/// three-foothold steps at 2.2-2.6 m/s, far from its limit cycle
/// (docs/limit-cycles.md, "u1's irregular regime"); a plan that ends
/// there has not returned to the nominal gait.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalCheck {
    /// Candidates lie within this many d_thr of the limit-cycle node.
    pub radius: f64,
    /// u1 steps a goal is verified for.
    pub steps: usize,
    /// The last apexes lie within this many d_thr of the limit-cycle node.
    pub back_radius: f64,
    /// How many of the last apexes must.
    pub back_steps: usize,
}

/// The committed tables' goal check.
pub const GOAL_CHECK: GoalCheck = GoalCheck {
    radius: 2.0,
    steps: 20,
    back_radius: 1.0,
    back_steps: 5,
};

/// The `samples` starts node `i` stands for (its own state first).
pub fn starts<const N: usize>(mesh: &Mesh<N>, i: usize, samples: usize) -> Vec<[f64; N]> {
    let mut out = vec![mesh.nodes[i]];
    out.extend(mesh.mapped[i].iter().take(samples.saturating_sub(1)));
    let mut draws = Random::new(i as u64);
    let radius = 0.5 * mesh.distance_threshold;
    while out.len() < samples {
        let direction: [f64; N] = core::array::from_fn(|_| draws.normal());
        let norm = direction
            .iter()
            .map(|d| d * d)
            .sum::<f64>()
            .sqrt()
            .max(1e-12);
        out.push(core::array::from_fn(|k| {
            mesh.nodes[i][k] + mesh.sigma[k] * radius * direction[k] / norm
        }));
    }
    out
}

/// Simulates every transition of `mesh` from its node's starts (the first
/// is the nominal the mesh already has) and fills in each record's failed
/// samples and spreads. Returns how many sampled footholds fell on the
/// other side of the step's end apex from the nominal (not in the spreads).
pub fn sample_transitions<const N: usize, M: SectionMap<N>>(
    map: &M,
    mesh: &mut Mesh<N>,
    samples: usize,
) -> Result<u64, MeshToolError> {
    let c = mesh.controller_count;
    let all_starts: Vec<Vec<[f64; N]>> = (0..mesh.nodes.len())
        .map(|i| starts(mesh, i, samples))
        .collect();
    let mesh_ref = &*mesh;
    let sampled: Vec<(u8, [f32; 3], u64, u64)> = (0..mesh.transitions.len())
        .into_par_iter()
        .map(|k| {
            let nominal = &mesh_ref.transitions[k];
            if matches!(nominal.successor, Successor::Failed(_)) {
                return Ok((samples as u8, [0.0; 3], 0, 0));
            }
            let (node, u) = (k / c, k % c);
            let mut failed = 0u8;
            let mut spread = [0.0f32; 3];
            let mut steps = 0u64;
            let mut across = 0u64;
            for (j, start) in all_starts[node][1..].iter().enumerate() {
                steps += 1;
                let sample = k * samples + j;
                match map.step_sample(start, &mesh_ref.nodes[node], u, sample)? {
                    Err(_) => failed += 1,
                    Ok(s) => {
                        let predicted = [
                            [nominal.rear_foothold, nominal.rear_last_foothold],
                            [nominal.front_foothold, nominal.front_last_foothold],
                        ];
                        let sampled = [
                            [s.footholds[0], s.last_footholds[0]],
                            [s.footholds[1], s.last_footholds[1]],
                        ];
                        for leg in 0..2 {
                            for which in 0..2 {
                                // A toe that touches down (once more) in
                                // only one of the two steps touched down
                                // near the apex that ends them (measured:
                                // front footholds ~0.2 m ahead of the front
                                // hip, at the end of the step): the other
                                // step's touchdown comes right after, in the
                                // next step, whose own transition predicts
                                // it. It is counted, not taken as a spread.
                                match (predicted[leg][which], sampled[leg][which]) {
                                    (Some(p), Some(x)) => {
                                        spread[leg] = spread[leg].max((x as f32 - p).abs())
                                    }
                                    (None, None) => {}
                                    _ => across += 1,
                                }
                            }
                        }
                        let d = (s.hip_advance as f32 - nominal.hip_advance).abs();
                        spread[2] = spread[2].max(d);
                    }
                }
            }
            Ok((failed, spread, steps, across))
        })
        .collect::<Result<_, MeshToolError>>()?;
    let mut touchdowns_across_the_apex = 0;
    for (t, (failed, spread, steps, across)) in mesh.transitions.iter_mut().zip(sampled) {
        touchdowns_across_the_apex += across;
        t.failed_samples = failed;
        t.rear_spread = spread[0];
        t.front_spread = spread[1];
        t.hip_spread = spread[2];
        mesh.simulated_steps += steps;
    }
    mesh.samples = samples;
    Ok(touchdowns_across_the_apex)
}

/// Marks as goals the nodes within `check.radius` d_thr of the
/// limit-cycle node (node 0) from every start of which controller 0 (u1)
/// keeps bounding for `check.steps` steps and is back near the limit
/// cycle at the end ([`GoalCheck`]). Returns (candidates, goals).
pub fn verify_goals<const N: usize, M: SectionMap<N>>(
    map: &M,
    mesh: &mut Mesh<N>,
    samples: usize,
    check: &GoalCheck,
) -> Result<(usize, usize), MeshToolError> {
    let z0 = mesh.scaled_node(0);
    let within = |x: &[f64; N], radius: f64| {
        let reach = radius * mesh.distance_threshold;
        let z = scaled(x, &mesh.mean, &mesh.sigma);
        super::distance2(&z, &z0) <= reach * reach
    };
    let candidates: Vec<usize> = (0..mesh.nodes.len())
        .filter(|&i| within(&mesh.nodes[i], check.radius))
        .collect();
    let mesh_ref = &*mesh;
    let verdicts: Vec<(bool, u64)> = candidates
        .par_iter()
        .map(|&i| {
            let mut simulated = 0u64;
            for start in starts(mesh_ref, i, samples) {
                let mut x = start;
                for k in 0..check.steps {
                    simulated += 1;
                    // The first step from a start in the node's cell; the
                    // others from the apex the last one reached.
                    let step = if k == 0 {
                        map.step_near(&x, &mesh_ref.nodes[i], 0)?
                    } else {
                        map.step(&x, 0)?
                    };
                    match step {
                        Ok(s) => x = s.end,
                        Err(_) => return Ok((false, simulated)),
                    }
                    let last = k + check.back_steps >= check.steps;
                    if last && !within(&x, check.back_radius) {
                        return Ok((false, simulated));
                    }
                }
            }
            Ok((true, simulated))
        })
        .collect::<Result<_, MeshToolError>>()?;
    let mut goals = 0;
    for (&i, (ok, simulated)) in candidates.iter().zip(verdicts) {
        mesh.goal[i] = ok;
        goals += usize::from(ok);
        mesh.simulated_steps += simulated;
    }
    Ok((candidates.len(), goals))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ball_starts_are_reproducible_and_at_half_d_thr() {
        let mesh = Mesh::<3> {
            nodes: vec![[1.0, 2.0, 3.0]],
            transitions: Vec::new(),
            controller_count: 0,
            mean: [0.0; 3],
            sigma: [0.1, 1.0, 10.0],
            distance_threshold: 2.0,
            mapped: vec![vec![[1.1, 2.0, 3.0]]],
            samples: 1,
            goal: vec![false],
            simulated_steps: 0,
        };
        let a = starts(&mesh, 0, 5);
        assert_eq!(a, starts(&mesh, 0, 5));
        assert_eq!(a.len(), 5);
        assert_eq!(a[0], [1.0, 2.0, 3.0]);
        assert_eq!(a[1], [1.1, 2.0, 3.0]);
        for s in &a[2..] {
            let z: f64 = (0..3)
                .map(|k| ((s[k] - a[0][k]) / mesh.sigma[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!((z - 1.0).abs() < 1e-12, "{z}");
        }
    }
}
