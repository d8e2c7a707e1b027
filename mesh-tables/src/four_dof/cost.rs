//! The cost of eqs. (6)-(8): how far one step from `x` with controller `u`
//! is from the desired step length and from returning to `x`.
//!
//! With `e = L - L_d` in centimetres and `dx = s(x^(k+1)) - s(x^(k))` the
//! change of the section coordinates (SI units, as the paper weighs them):
//!
//! ```text
//! C1 = e W_p e + dx^T W_s dx = w_p |e|^3 + (w_s / |e|) |dx|^2     (7), (8)
//! C  = C2 if the step fails, C1 otherwise                          (6)
//! ```
//!
//! C1 is a smooth function `c(r)` of the residual `r = [e, dx]` wherever
//! `e != 0`, and convex there: its Hessian in `r` is positive definite
//! (`2 w_s / |e|` on the dx block, Schur complement `6 w_p |e|` on e). So
//! the generalized Gauss-Newton matrix `J^T (d2c/dr2) J` of the search is
//! positive semi-definite and its Newton step a descent direction.

use super::section::{Section, SECTION_DIM};
use serde::Serialize;

/// Length of the residual `r = [e, dx]`.
pub const RESIDUAL_DIM: usize = 1 + SECTION_DIM;

/// The residual `r = [e (cm), dx]`.
pub type Residual = [f64; RESIDUAL_DIM];

/// The weights of eqs. (6) and (8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CostWeights {
    /// w_p, on the step length error (in cm): 5.
    pub step_weight: f64,
    /// w_s, on the change of state: 1.
    pub state_weight: f64,
    /// C2, the cost of a failed step: 1e5.
    pub failure_cost: f64,
    /// |e| below this (cm) counts as this in `W_s` (ours: eq. (8) divides
    /// by |e|, which would be infinite at a perfect step).
    pub error_floor_cm: f64,
}

impl Default for CostWeights {
    fn default() -> Self {
        CostWeights {
            step_weight: 5.0,
            state_weight: 1.0,
            failure_cost: 1e5,
            error_floor_cm: 1e-9,
        }
    }
}

/// The residual of a step of length `step_length_m` from `start` to `end`
/// when `target_m` is wanted.
pub fn residual(step_length_m: f64, target_m: f64, start: &Section, end: &Section) -> Residual {
    core::array::from_fn(|k| {
        if k == 0 {
            100.0 * (step_length_m - target_m)
        } else {
            end[k - 1] - start[k - 1]
        }
    })
}

fn state_change_squared(r: &Residual) -> f64 {
    r[1..].iter().map(|v| v * v).sum()
}

impl CostWeights {
    fn error(&self, r: &Residual) -> f64 {
        r[0].abs().max(self.error_floor_cm)
    }

    /// C1 of eq. (7) with W of eq. (8).
    pub fn cost(&self, r: &Residual) -> f64 {
        let e = self.error(r);
        self.step_weight * e * r[0] * r[0] + self.state_weight * state_change_squared(r) / e
    }

    /// The gradient and Hessian of C1 with respect to `r`.
    pub fn derivatives(&self, r: &Residual) -> (Residual, [[f64; RESIDUAL_DIM]; RESIDUAL_DIM]) {
        let (wp, ws) = (self.step_weight, self.state_weight);
        let e = self.error(r);
        let floored = r[0].abs() < self.error_floor_cm;
        // d|e|/de, zero where the floor holds |e| fixed.
        let sign = if floored { 0.0 } else { r[0].signum() };
        let d2 = state_change_squared(r);
        let mut g = [0.0; RESIDUAL_DIM];
        let mut h = [[0.0; RESIDUAL_DIM]; RESIDUAL_DIM];
        // w_p |e|^3 (with the floor: w_p e_f e^2).
        g[0] = if floored {
            2.0 * wp * e * r[0]
        } else {
            3.0 * wp * e * r[0]
        } - ws * d2 * sign / (e * e);
        h[0][0] = if floored { 2.0 * wp * e } else { 6.0 * wp * e }
            + 2.0 * ws * d2 * sign * sign / (e * e * e);
        for k in 1..RESIDUAL_DIM {
            g[k] = 2.0 * ws * r[k] / e;
            h[k][k] = 2.0 * ws / e;
            h[0][k] = -2.0 * ws * r[k] * sign / (e * e);
            h[k][0] = h[0][k];
        }
        (g, h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Residual {
        [0.7, 0.01, -0.02, 0.03, 0.2, -0.1, 0.05, 0.3]
    }

    #[test]
    fn the_cost_is_eq_7_with_the_weights_of_eq_8() {
        let r = sample();
        let w = CostWeights::default();
        let d2: f64 = r[1..].iter().map(|v| v * v).sum();
        let expected = 5.0 * 0.7 * 0.7 * 0.7 + d2 / 0.7;
        assert!((w.cost(&r) - expected).abs() < 1e-14);
        // Symmetric in the sign of the error.
        let mut m = r;
        m[0] = -0.7;
        assert!((w.cost(&m) - expected).abs() < 1e-14);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let w = CostWeights::default();
        for e in [0.7, -0.3] {
            let mut r = sample();
            r[0] = e;
            let (g, h) = w.derivatives(&r);
            let d = 1e-6;
            for i in 0..RESIDUAL_DIM {
                let shifted = |s: f64| {
                    let mut p = r;
                    p[i] += s;
                    p
                };
                let fd = (w.cost(&shifted(d)) - w.cost(&shifted(-d))) / (2.0 * d);
                assert!((fd - g[i]).abs() < 1e-6 * fd.abs().max(1.0), "g[{i}]");
                let (gp, _) = w.derivatives(&shifted(d));
                let (gm, _) = w.derivatives(&shifted(-d));
                for j in 0..RESIDUAL_DIM {
                    let fd = (gp[j] - gm[j]) / (2.0 * d);
                    assert!(
                        (fd - h[j][i]).abs() < 1e-5 * fd.abs().max(1.0),
                        "h[{j}][{i}]"
                    );
                }
            }
        }
    }

    #[test]
    fn the_hessian_in_the_residual_is_positive_definite() {
        let w = CostWeights::default();
        let (_, h) = w.derivatives(&sample());
        let m = nalgebra::SMatrix::<f64, RESIDUAL_DIM, RESIDUAL_DIM>::from_fn(|i, j| h[i][j]);
        assert!(m.cholesky().is_some());
    }
}
