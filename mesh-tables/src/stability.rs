//! The stability of a fixed point of the apex map, estimated so that it
//! does not hang on one finite-difference step.
//!
//! The apex map runs the firmware through the CAN codec, whose fixed point
//! (0.4 mrad, 0.1 mm, 0.04 N m quanta) makes the map piecewise constant at
//! small scales; on top of that, an event that crosses the 1 ms control
//! grid puts a kink in it. A central difference of one step then sees
//! those steps and kinks as much as the slope: u1's largest |lambda| came
//! out 0.45 to 0.80 for steps of 3e-3 to 2e-2 (docs/limit-cycles.md).
//!
//! Instead, at each of a few radii r, a cloud of symmetric pairs of random
//! perturbations `x +- d` (a random direction, component c scaled by
//! `max(|x_c|, 1)` as the differences are, of total size r) gives the half
//! differences `y = (P(x + d) - P(x - d)) / 2`, and the Jacobian is the
//! least-squares fit `J = Y D^T (D D^T)^-1` over the cloud, refitted once
//! without the pairs that miss the first fit by more than
//! [`TRIM_FACTOR`] times the median miss (a pair across a kink). The best
//! estimate pools the clouds (each pair weighted 1/r, so every radius
//! counts alike); its interval is the range of the leading |lambda| over
//! the radii's own fits. The same estimate on the map without the codec
//! ([`canid_host_sim::closed_loop::apex_map_without_codec`]) tells the
//! codec's part from the dynamics'.

use crate::limit_cycle::{eigenvalue_abs, Jacobian};
use canid_plant::apex::APEX_DIM;
use canid_shared::random::Random;
use rayon::prelude::*;
use serde::Serialize;

/// A state of the section.
type Vector = [f64; APEX_DIM];

/// The radii of the clouds, relative (a perturbation's size in the scaled
/// coordinates). The smallest moves each component by about 7 of the
/// codec's quanta at least (1e-2 spread over 15 components, against a
/// quantum of 0.1 mm on 0.3 m and 0.4 mrad on 1 rad): below it the map's
/// steps and the control grid's kinks dominate the cloud (at 5e-3 the
/// leading |lambda| of u1 came out 0.41, at 3e-3 0.76). The largest stays
/// where a perturbation changes no step's structure: at 4e-2 u1's cloud
/// gave 9.6, with the codec and without it alike (docs/limit-cycles.md).
pub const RADII: [f64; 3] = [1e-2, 1.5e-2, 2e-2];

/// Pairs of perturbations per radius: each radius's own fit then has the
/// statistical spread of its estimate below the width the interval is
/// meant to show (u1 at 120 pairs: 0.71 and 0.56 at the two ends).
pub const PAIRS: usize = 480;

/// A pair that misses the first fit by more than this many times the
/// median miss is left out of the second.
pub const TRIM_FACTOR: f64 = 3.0;

/// One radius's cloud and fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RadiusFit {
    /// The cloud's radius.
    pub radius: f64,
    /// Pairs whose two states both mapped to an apex.
    pub pairs: usize,
    /// Of those, the pairs the refit kept.
    pub kept: usize,
    /// The largest |eigenvalue| of this radius's fit.
    pub leading_eigenvalue_abs: f64,
}

/// The stability estimate of a fixed point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stability {
    /// |eigenvalues| of the pooled fit, descending.
    pub eigenvalue_abs: Vec<f64>,
    /// The range of the leading |eigenvalue| over the radii's own fits.
    pub eigenvalue_abs_interval: [f64; 2],
    /// Each radius's fit.
    pub radii: Vec<RadiusFit>,
}

/// A pair's perturbation and half difference, and the weight it gets.
struct Pair {
    d: Vector,
    y: Vector,
    weight: f64,
}

/// The least-squares Jacobian over `pairs`, `None` when their directions do
/// not span the section.
fn fit(pairs: &[&Pair]) -> Option<Jacobian> {
    let mut dd = Jacobian::zeros();
    let mut yd = Jacobian::zeros();
    for p in pairs {
        let w2 = p.weight * p.weight;
        for r in 0..APEX_DIM {
            for c in 0..APEX_DIM {
                dd[(r, c)] += w2 * p.d[r] * p.d[c];
                yd[(r, c)] += w2 * p.y[r] * p.d[c];
            }
        }
    }
    dd.try_inverse()
        .map(|inverse| yd * inverse)
        .filter(|j| j.iter().all(|v| v.is_finite()))
}

/// How far `pair` is from `j`'s prediction, relative to its size.
fn miss(j: &Jacobian, pair: &Pair) -> f64 {
    let mut sum = 0.0;
    for r in 0..APEX_DIM {
        let predicted: f64 = (0..APEX_DIM).map(|c| j[(r, c)] * pair.d[c]).sum();
        sum += (predicted - pair.y[r]).powi(2);
    }
    sum.sqrt() * pair.weight
}

/// The fit of `pairs` refitted without the pairs that miss it by more than
/// [`TRIM_FACTOR`] times the median miss, and the pairs it kept.
fn trimmed_fit<'a>(pairs: &[&'a Pair]) -> Option<(Jacobian, Vec<&'a Pair>)> {
    if pairs.len() < APEX_DIM {
        return None;
    }
    let first = fit(pairs)?;
    let mut misses: Vec<f64> = pairs.iter().map(|p| miss(&first, p)).collect();
    let mut sorted = misses.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let kept: Vec<&Pair> = pairs
        .iter()
        .zip(misses.drain(..))
        .filter(|(_, m)| *m <= TRIM_FACTOR * median)
        .map(|(p, _)| *p)
        .collect();
    Some((fit(&kept)?, kept))
}

/// The cloud of `pairs` pairs at `radius` about `x` (pair k of radius
/// number `index` from its own random stream, so the cloud is the same on
/// any number of threads), without the pairs a side of which did not map.
fn cloud<F>(map: &F, x: &Vector, index: usize, radius: f64, pairs: usize) -> Vec<Pair>
where
    F: Fn(&Vector) -> Option<Vector> + Sync,
{
    (0..pairs)
        .into_par_iter()
        .filter_map(|k| {
            let mut draws = Random::new(((index as u64) << 32) | k as u64);
            let n: Vector = core::array::from_fn(|_| draws.normal());
            let norm = n.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
            let d: Vector = core::array::from_fn(|c| radius * x[c].abs().max(1.0) * n[c] / norm);
            let plus = map(&core::array::from_fn(|c| x[c] + d[c]))?;
            let minus = map(&core::array::from_fn(|c| x[c] - d[c]))?;
            Some(Pair {
                d,
                y: core::array::from_fn(|c| 0.5 * (plus[c] - minus[c])),
                weight: 1.0 / radius,
            })
        })
        .collect()
}

/// The stability of `map`'s fixed point `x` from clouds at `radii` of
/// `pairs` pairs each; `None` when a cloud's directions do not span the
/// section (too many of its states failed to map).
pub fn estimate<F>(map: &F, x: &Vector, radii: &[f64], pairs: usize) -> Option<Stability>
where
    F: Fn(&Vector) -> Option<Vector> + Sync,
{
    let clouds: Vec<Vec<Pair>> = radii
        .iter()
        .enumerate()
        .map(|(index, &radius)| cloud(map, x, index, radius, pairs))
        .collect();
    let mut fits = Vec::with_capacity(radii.len());
    for (cloud, &radius) in clouds.iter().zip(radii) {
        let refs: Vec<&Pair> = cloud.iter().collect();
        let (j, kept) = trimmed_fit(&refs)?;
        fits.push(RadiusFit {
            radius,
            pairs: cloud.len(),
            kept: kept.len(),
            leading_eigenvalue_abs: eigenvalue_abs(&j).first().copied().unwrap_or(0.0),
        });
    }
    let pooled: Vec<&Pair> = clouds.iter().flatten().collect();
    let (j, _) = trimmed_fit(&pooled)?;
    let leading = fits.iter().map(|f| f.leading_eigenvalue_abs);
    let interval = [
        leading.clone().fold(f64::INFINITY, f64::min),
        leading.fold(0.0, f64::max),
    ];
    Some(Stability {
        eigenvalue_abs: eigenvalue_abs(&j),
        eigenvalue_abs_interval: interval,
        radii: fits,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear map with known eigenvalues, plus a staircase of quanta
    /// far below the radii (as the codec's): the fit finds the
    /// eigenvalues; one difference step of a quantum's size would not.
    #[test]
    fn the_fit_finds_a_linear_maps_eigenvalues_through_a_staircase() {
        let lambdas: Vector = core::array::from_fn(|i| 0.9 * 0.7f64.powi(i as i32));
        // A rotation mixes the coordinates, so the map is not diagonal.
        let map = |x: &Vector| -> Option<Vector> {
            let mut y: Vector = core::array::from_fn(|i| lambdas[i] * x[i]);
            let (a, b) = (y[0], y[1]);
            let (c, s) = (0.6, 0.8);
            y[0] = c * a - s * b;
            y[1] = s * a + c * b;
            Some(core::array::from_fn(|i| (y[i] / 1e-5).round() * 1e-5))
        };
        let x: Vector = [0.0; APEX_DIM];
        let s = estimate(&map, &x, &RADII, PAIRS).expect("the directions span");
        // The rotation turns the first two into a complex pair of modulus
        // sqrt(det) = sqrt(0.9 * 0.63) (a rotation's determinant is 1).
        let expected = (lambdas[0] * lambdas[1]).sqrt();
        assert!(
            (s.eigenvalue_abs[0] - expected).abs() < 0.01,
            "{:?}",
            s.eigenvalue_abs
        );
        assert!(s.eigenvalue_abs_interval[1] - s.eigenvalue_abs_interval[0] < 0.01);
        assert!(s.eigenvalue_abs_interval[0] <= s.eigenvalue_abs[0] + 0.01);
        for f in &s.radii {
            assert_eq!(f.pairs, PAIRS);
        }
    }

    #[test]
    fn pairs_that_do_not_map_are_left_out_and_too_few_give_none() {
        let halve = |x: &Vector| Some(x.map(|v| 0.5 * v));
        // Where x[0] > 2e-3 the map fails: the pairs with a side there are
        // left out, the rest still give the slope.
        let part = |x: &Vector| (x[0] <= 2e-3).then(|| x.map(|v| 0.5 * v));
        let x: Vector = [0.0; APEX_DIM];
        let s = estimate(&halve, &x, &[1e-2], 60).expect("spans");
        assert!((s.eigenvalue_abs[0] - 0.5).abs() < 1e-9, "{:?}", s);
        let p = estimate(&part, &x, &[1e-2], 200).expect("enough pairs map");
        assert!(
            p.radii[0].pairs < 200 && p.radii[0].pairs > 15,
            "{:?}",
            p.radii
        );
        assert!((p.eigenvalue_abs[0] - 0.5).abs() < 1e-9);
        let never = |_: &Vector| None;
        assert!(estimate(&never, &x, &[1e-2], 60).is_none());
    }

    #[test]
    fn a_matrix_that_is_not_finite_has_no_eigenvalues_and_does_not_hang() {
        let mut j = Jacobian::identity();
        j[(3, 4)] = f64::NAN;
        assert!(eigenvalue_abs(&j).iter().all(|v| v.is_nan()));
    }
}
