//! The step-to-step feedback's gain, designed offline (beyond the paper;
//! docs/basin.md, "The apex feedback"): a discrete LQR on the apex map's finite-difference
//! Jacobians at the u1 fixed point x*,
//! `x_{k+1} - x* = A (x_k - x*) + B du_k`, `du = K (x - x*)` with
//! `K = -(R + B^T P B)^-1 B^T P A` and P the Riccati equation's fixed point.
//! The firmware applies it at each apex ([`canid_firmware::feedback`]).
//!
//! The state is weighted by the mesh's sigma (eq. 1's scaling: `Q =
//! diag(1 / sigma^2)`, sigma from the paper set's random walks under the
//! plain firmware, the committed tables' sigma), the three controller
//! parameters (deg) by `effort` each.

use crate::limit_cycle::{eigenvalue_abs, MapContext};
use canid_firmware::feedback::ApexFeedback;
use canid_firmware::FirmwareConfig;
use canid_plant::{ApexState, Model, SimConfig};
use canid_shared::{ControllerId, ModelParams, APEX_DIM};
use nalgebra::{SMatrix, SVector};
use serde::Serialize;

type StateMatrix = SMatrix<f64, APEX_DIM, APEX_DIM>;
type InputMatrix = SMatrix<f64, APEX_DIM, 3>;

/// Relative finite-difference step of the state (the limit-cycle search's:
/// the map through the codec is flat below the bus's quanta).
const STATE_STEP: f64 = 1e-2;
/// Finite-difference step of the controller parameters, deg.
const INPUT_STEP: f64 = 0.5;

/// The designed law and what it was designed from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Design {
    /// The gain K (deg per SI unit), rows rear touchdown, front touchdown,
    /// force angle.
    pub gain: [[f32; APEX_DIM]; 3],
    /// The correction limit, deg.
    pub limit_deg: f32,
    /// The input weight (per deg^2; the state's is 1 per sigma^2).
    pub effort: f64,
    /// |eigenvalues| of A, descending: u1 on its own.
    pub open_loop_eigenvalue_abs: Vec<f64>,
    /// |eigenvalues| of A + B K, descending: under the feedback.
    pub closed_loop_eigenvalue_abs: Vec<f64>,
}

impl Design {
    /// The firmware's law at `fixed_point`.
    pub fn law(&self, fixed_point: &ApexState) -> ApexFeedback {
        ApexFeedback {
            reference: fixed_point.to_vector().map(|v| v as f32),
            gain: self.gain,
            limit: [self.limit_deg; 3],
        }
    }
}

/// The law that corrects the step from `start` by exactly `du` (deg): a
/// gain on one component, with the reference 1 below the start's value.
fn constant_offset(start: &ApexState, du: [f64; 3]) -> ApexFeedback {
    // x1_dot: any component works (the reference sits 1 below the start's).
    const COMPONENT: usize = 13;
    let mut reference = start.to_vector().map(|v| v as f32);
    reference[COMPONENT] -= 1.0;
    let mut gain = [[0.0; APEX_DIM]; 3];
    for (row, d) in gain.iter_mut().zip(du) {
        row[COMPONENT] = d as f32;
    }
    ApexFeedback {
        reference,
        gain,
        limit: [90.0; 3],
    }
}

/// A and B of the u1 apex map at `fixed_point`, by central differences on
/// the reference integrator.
pub fn jacobians(fixed_point: &ApexState) -> Result<(StateMatrix, InputMatrix), String> {
    let model = Model::new(ModelParams::CANID);
    let config = SimConfig::reference();
    let plain = FirmwareConfig::default();
    fn map<'a>(
        model: &'a Model,
        config: &'a SimConfig,
        firmware: &'a FirmwareConfig,
    ) -> MapContext<'a> {
        MapContext {
            model,
            config,
            firmware,
            controller: ControllerId::PRIMARY,
            through_codec: true,
        }
    }
    let x = fixed_point.to_vector();
    let a = map(&model, &config, &plain)
        .jacobian(&x, STATE_STEP)
        .map_err(|f| f.to_string())?;
    let mut b = InputMatrix::zeros();
    for c in 0..3 {
        let offset = |sign: f64| {
            let mut du = [0.0; 3];
            du[c] = sign * INPUT_STEP;
            FirmwareConfig {
                feedback: Some(constant_offset(fixed_point, du)),
                ..plain
            }
        };
        let (plus, minus) = (offset(1.0), offset(-1.0));
        let fp = map(&model, &config, &plus)
            .map(&x)
            .map_err(|f| f.to_string())?;
        let fm = map(&model, &config, &minus)
            .map(&x)
            .map_err(|f| f.to_string())?;
        for r in 0..APEX_DIM {
            b[(r, c)] = (fp[r] - fm[r]) / (2.0 * INPUT_STEP);
        }
    }
    Ok((a, b))
}

/// The discrete LQR gain for `(a, b)` with state weights `1 / sigma^2` and
/// input weight `effort`; `None` when the Riccati iteration does not settle.
pub fn lqr(
    a: &StateMatrix,
    b: &InputMatrix,
    sigma: &[f64; APEX_DIM],
    effort: f64,
) -> Option<SMatrix<f64, 3, APEX_DIM>> {
    let q = StateMatrix::from_diagonal(&SVector::from_fn(|i, _| 1.0 / (sigma[i] * sigma[i])));
    let r = SMatrix::<f64, 3, 3>::identity() * effort;
    let mut p = q;
    for _ in 0..10_000 {
        let btpa = b.transpose() * p * a;
        let gain = (r + b.transpose() * p * b).try_inverse()? * btpa;
        let next = q + a.transpose() * p * a - btpa.transpose() * gain;
        let change = (next - p).abs().max() / next.abs().max().max(1e-300);
        p = next;
        if change < 1e-12 {
            let btpa = b.transpose() * p * a;
            return Some(-(r + b.transpose() * p * b).try_inverse()? * btpa);
        }
    }
    None
}

/// The design at `fixed_point`.
pub fn design(
    fixed_point: &ApexState,
    sigma: &[f64; APEX_DIM],
    effort: f64,
    limit_deg: f32,
) -> Result<Design, String> {
    let (a, b) = jacobians(fixed_point)?;
    let k = lqr(&a, &b, sigma, effort).ok_or("the Riccati iteration did not settle")?;
    let closed: StateMatrix = a + b * k;
    Ok(Design {
        gain: core::array::from_fn(|r| core::array::from_fn(|c| k[(r, c)] as f32)),
        limit_deg,
        effort,
        open_loop_eigenvalue_abs: eigenvalue_abs(&a),
        closed_loop_eigenvalue_abs: eigenvalue_abs(&closed),
    })
}

/// The sigma the design weights the state by: the random walks of the
/// mesh's scaling (the paper set's controllers) under the plain firmware,
/// as in the committed tables' headers.
pub fn design_sigma(fixed_point: &ApexState) -> [f64; APEX_DIM] {
    let ctx = crate::mesh::canid8::StepContext::new(
        Model::new(ModelParams::CANID),
        SimConfig::default(),
        FirmwareConfig::default(),
        canid_shared::ControllerSet::Paper,
    );
    crate::mesh::canid8::reachable_scaling(&ctx, fixed_point).1
}

/// The firmware under the feedback designed with `effort` and `limit_deg`
/// at `fixed_point`, and the design.
pub fn firmware_with_feedback(
    fixed_point: &ApexState,
    effort: f64,
    limit_deg: f32,
) -> Result<(FirmwareConfig, Design), String> {
    let d = design(fixed_point, &design_sigma(fixed_point), effort, limit_deg)?;
    let firmware = FirmwareConfig {
        feedback: Some(d.law(fixed_point)),
        ..FirmwareConfig::default()
    };
    Ok((firmware, d))
}
