//! Fixed points of the apex-to-apex map and their stability: Newton-Raphson
//! on `P(s) - s = 0` with a central finite-difference Jacobian and step
//! halving, then the eigenvalues of `dP/ds` at the fixed point (|lambda| < 1
//! for all of them: a stable limit cycle).

use super::section::{Section, SECTION_DIM};
use nalgebra::SMatrix;
use serde::Serialize;

/// `dP/ds`.
pub type Jacobian = SMatrix<f64, SECTION_DIM, SECTION_DIM>;
const N: usize = SECTION_DIM;

/// Newton settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FixedPointSettings {
    /// Most Newton iterations.
    pub max_iterations: usize,
    /// Converged when `max |P(s) - s|` is below this.
    pub tolerance: f64,
    /// Difference step, relative to `max(|s_i|, 1)`.
    pub difference_step: f64,
    /// Most halvings of a Newton step that does not lower the residual.
    pub max_halvings: usize,
    /// A Newton step is halved until no coordinate moves more than this
    /// (m, rad, m/s, rad/s): far from a fixed point the linear model is no
    /// guide, and a wild step can land on a state that steps without falling.
    pub max_step: f64,
}

impl Default for FixedPointSettings {
    fn default() -> Self {
        FixedPointSettings {
            max_iterations: 30,
            // The map is integrated to 1e-9 relative: its residual floor is
            // ~1e-9, and the difference step sits well above it.
            tolerance: 1e-8,
            difference_step: 1e-5,
            max_halvings: 30,
            max_step: 0.5,
        }
    }
}

/// One eigenvalue of the Jacobian.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Eigenvalue {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
    /// Modulus.
    pub abs: f64,
}

/// What Newton found.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedPoint {
    /// The fixed point (or the last iterate).
    pub point: Section,
    /// Final `max |P(s) - s|`.
    pub residual: f64,
    /// Newton iterations used.
    pub iterations: usize,
    /// The residual reached the tolerance.
    pub converged: bool,
    /// Eigenvalues of `dP/ds` at the point, largest modulus first (at the
    /// last iterate if Newton did not converge; empty if the map failed there).
    pub eigenvalues: Vec<Eigenvalue>,
    /// Converged and every |lambda| < 1.
    pub stable: bool,
    /// Why Newton stopped early, if it did.
    pub failure: Option<String>,
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Central-difference Jacobian of `map` at `s`.
pub fn jacobian<E>(
    map: &impl Fn(&Section) -> Result<Section, E>,
    s: &Section,
    relative_step: f64,
) -> Result<Jacobian, E> {
    let mut j = Jacobian::zeros();
    for c in 0..N {
        let h = relative_step * s[c].abs().max(1.0);
        let (mut sp, mut sm) = (*s, *s);
        sp[c] += h;
        sm[c] -= h;
        let (fp, fm) = (map(&sp)?, map(&sm)?);
        for r in 0..N {
            j[(r, c)] = (fp[r] - fm[r]) / (2.0 * h);
        }
    }
    Ok(j)
}

/// Eigenvalues of `j`, largest modulus first (ties by real, then imaginary part).
pub fn eigenvalues(j: &Jacobian) -> Vec<Eigenvalue> {
    let mut e: Vec<Eigenvalue> = j
        .complex_eigenvalues()
        .iter()
        .map(|c| Eigenvalue {
            re: c.re,
            im: c.im,
            abs: c.norm(),
        })
        .collect();
    e.sort_by(|a, b| {
        b.abs
            .total_cmp(&a.abs)
            .then(b.re.total_cmp(&a.re))
            .then(b.im.total_cmp(&a.im))
    });
    e
}

/// Newton-Raphson for `map(s) = s` from `guess`.
pub fn find_fixed_point<E: ToString>(
    map: &impl Fn(&Section) -> Result<Section, E>,
    guess: &Section,
    settings: &FixedPointSettings,
) -> FixedPoint {
    let mut s = *guess;
    let mut residual = f64::INFINITY;
    let mut iterations = 0;
    let mut failure = None;
    while iterations <= settings.max_iterations {
        let f = match map(&s) {
            Ok(p) => core::array::from_fn::<f64, SECTION_DIM, _>(|i| p[i] - s[i]),
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        };
        residual = max_abs(&f);
        if residual < settings.tolerance || iterations == settings.max_iterations {
            break;
        }
        let j = match jacobian(map, &s, settings.difference_step) {
            Ok(j) => j,
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        };
        let rhs = nalgebra::SVector::<f64, N>::from_iterator(f.iter().map(|v| -v));
        let Some(ds) = (j - Jacobian::identity()).lu().solve(&rhs) else {
            failure = Some("singular Newton matrix (an eigenvalue at 1)".into());
            break;
        };
        // Step halving: the first step that lowers the residual.
        let mut scale = (settings.max_step / max_abs(ds.as_slice())).min(1.0);
        let mut next = None;
        for _ in 0..=settings.max_halvings {
            let trial: Section = core::array::from_fn(|i| s[i] + scale * ds[i]);
            if let Ok(p) = map(&trial) {
                let r = max_abs(&core::array::from_fn::<f64, SECTION_DIM, _>(|i| {
                    p[i] - trial[i]
                }));
                if r < residual {
                    next = Some(trial);
                    break;
                }
            }
            scale *= 0.5;
        }
        let Some(trial) = next else {
            failure = Some("no Newton step lowers the residual".into());
            break;
        };
        s = trial;
        iterations += 1;
    }
    let converged = failure.is_none() && residual < settings.tolerance;
    // At the last iterate too when Newton stalled: an eigenvalue near 1
    // there says why (a fold of the fixed points).
    let eigenvalues = match jacobian(map, &s, settings.difference_step) {
        Ok(j) => eigenvalues(&j),
        Err(e) => {
            failure.get_or_insert(e.to_string());
            Vec::new()
        }
    };
    let stable = converged && !eigenvalues.is_empty() && eigenvalues.iter().all(|e| e.abs < 1.0);
    FixedPoint {
        point: s,
        residual,
        iterations,
        converged,
        eigenvalues,
        stable,
        failure,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `P(s) = A s + b` with A upper triangular: its eigenvalues are the diagonal.
    fn affine(diagonal: [f64; N]) -> impl Fn(&Section) -> Result<Section, String> {
        move |s: &Section| {
            Ok(core::array::from_fn(|i| {
                let coupling = if i + 1 < N { 0.1 * s[i + 1] } else { 0.0 };
                diagonal[i] * s[i] + coupling + 1.0
            }))
        }
    }

    #[test]
    fn finds_the_fixed_point_and_eigenvalues_of_a_contracting_affine_map() {
        let diagonal = [0.5, -0.2, 0.0, 0.9, 0.3, -0.7, 0.1];
        let map = affine(diagonal);
        let fp = find_fixed_point(&map, &[0.0; N], &FixedPointSettings::default());
        assert!(fp.converged && fp.stable, "{fp:?}");
        let p = map(&fp.point).unwrap();
        assert!((0..N).all(|i| (p[i] - fp.point[i]).abs() < 1e-9));
        let mut expected: Vec<f64> = diagonal.iter().map(|d| d.abs()).collect();
        expected.sort_by(|a, b| b.total_cmp(a));
        for (e, x) in fp.eigenvalues.iter().zip(expected) {
            assert!((e.abs - x).abs() < 1e-6, "{e:?} vs {x}");
        }
    }

    #[test]
    fn an_expanding_map_is_found_but_not_stable() {
        let map = affine([3.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]);
        let fp = find_fixed_point(&map, &[5.0; N], &FixedPointSettings::default());
        assert!(fp.converged && !fp.stable, "{fp:?}");
        assert!((fp.eigenvalues[0].abs - 3.0).abs() < 1e-6);
    }

    #[test]
    fn a_failing_map_is_a_reason_not_a_panic() {
        let map = |_: &Section| -> Result<Section, String> { Err("fell".into()) };
        let fp = find_fixed_point(&map, &[0.0; N], &FixedPointSettings::default());
        assert!(!fp.converged && fp.failure.as_deref() == Some("fell"));
    }
}
