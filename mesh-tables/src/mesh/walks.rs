//! sigma of eq. (1) for any [`SectionMap`]: the spread of the states its
//! controller set reaches in seeded random walks (the rule
//! [`super::canid8::reachable_scaling`] applies to the 8-DOF map, for maps
//! with several seeds: the walks start from each seed in turn).

use super::SectionMap;
use crate::MeshToolError;
use canid_shared::random::Random;
use rayon::prelude::*;

/// Mean and sigma of the states `walks` random walks of `steps` steps reach,
/// walk `w` starting from `seeds[w % seeds.len()]`, each step under a
/// controller drawn uniformly (one stream of [`Random`] per walk, so the same walks
/// on any thread); a walk ends where it fails. With no state reached, the
/// seeds themselves. A component that never varies gets sigma 1e-9.
pub fn random_walk_scaling<const N: usize, M: SectionMap<N>>(
    map: &M,
    seeds: &[[f64; N]],
    walks: usize,
    steps: usize,
) -> Result<([f64; N], [f64; N]), MeshToolError> {
    if seeds.is_empty() {
        return Err(MeshToolError::Internal("random walks need a seed"));
    }
    let c = map.controller_count().max(1) as u64;
    let visited: Vec<Vec<[f64; N]>> = (0..walks as u64)
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&w| {
            let mut draws = Random::new(w);
            let mut x = seeds[w as usize % seeds.len()];
            let mut visited = Vec::with_capacity(steps);
            for _ in 0..steps {
                match map.step(&x, draws.below(c) as usize)? {
                    Ok(step) => {
                        x = step.end;
                        visited.push(x);
                    }
                    Err(_) => break,
                }
            }
            Ok(visited)
        })
        .collect::<Result<_, MeshToolError>>()?;
    let mut all: Vec<[f64; N]> = visited.into_iter().flatten().collect();
    if all.is_empty() {
        all = seeds.to_vec();
    }
    let n = all.len() as f64;
    let mean: [f64; N] = core::array::from_fn(|k| all.iter().map(|v| v[k]).sum::<f64>() / n);
    let sigma = core::array::from_fn(|k| {
        let var = all
            .iter()
            .map(|v| (v[k] - mean[k]) * (v[k] - mean[k]))
            .sum::<f64>()
            / n;
        var.sqrt().max(1e-9)
    });
    Ok((mean, sigma))
}
