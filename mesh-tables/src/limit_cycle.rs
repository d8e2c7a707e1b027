//! Limit cycles of the apex-to-apex map P(x; u) (SPEC section 4).
//!
//! The fixed point solves `P(x) - x = 0` over the 15 section coordinates
//! (the apex state without x1) by Newton-Raphson with a central
//! finite-difference Jacobian and step halving; stability follows from the
//! eigenvalues of that Jacobian at the fixed point. Because the section is
//! defined by `vy_COM = 0`, one eigenvalue is (numerically) zero: a
//! perturbation along the flow lands back on the same apex.
//!
//! The map is computed with the firmware in the loop through the CAN codec:
//! every sensor value and torque is fixed point (0.4 mrad, 0.1 mm, 0.04 N m
//! quanta), so the map is piecewise constant at that scale and `|P(x) - x|`
//! has a floor of ~1e-3. Hence the Newton tolerance of 2e-3 and
//! finite-difference steps of 1e-2 (relative, central), large against the
//! quanta. Stability is not judged from Newton's difference Jacobian,
//! which hangs on its step, but from least-squares fits over clouds of
//! perturbations at several radii ([`crate::stability`]), through the codec
//! and, as a cross-check, without it.
//! Contact changes tick the firmware at once (see
//! `canid_host_sim::closed_loop`), which keeps the map continuous above
//! that scale.

use crate::stability::{self, RadiusFit, Stability};
use canid_firmware::FirmwareConfig;
use canid_host_sim::closed_loop::{apex_map, apex_map_without_codec, com_velocity};
use canid_host_sim::StepRecord;
use canid_plant::apex::APEX_DIM;
use canid_plant::{ApexState, Failure, Leg, Model, SimConfig};
use canid_shared::ControllerId;
use nalgebra::SMatrix;
use serde::Serialize;

/// The apex map's Jacobian dP/dx.
pub(crate) type Jacobian = SMatrix<f64, APEX_DIM, APEX_DIM>;

/// How many iterates of the map itself are tried when Newton's step no
/// longer lowers the residual (see [`find_limit_cycle`]).
const POLISH_ITERATES: usize = 10;

/// Newton-Raphson settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    /// Largest number of Newton iterations.
    pub max_iterations: usize,
    /// Converged when `max |P(x) - x|` falls below this.
    pub tolerance: f64,
    /// Relative finite-difference step.
    pub fd_step: f64,
    /// How the stability of a converged fixed point is estimated.
    pub stability: StabilitySettings,
}

/// How [`find_limit_cycle`] estimates a fixed point's stability
/// ([`crate::stability`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilitySettings {
    /// Pairs of perturbations per radius of [`stability::RADII`].
    pub pairs: usize,
    /// Also estimate it on the map without the CAN codec (the cross-check
    /// `LimitCycle::without_codec`).
    pub without_codec: bool,
}

impl Default for StabilitySettings {
    fn default() -> Self {
        StabilitySettings {
            pairs: stability::PAIRS,
            without_codec: true,
        }
    }
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            max_iterations: 40,
            // The loop runs on the board's fixed-point CAN signals, so the
            // apex map is piecewise constant at the scale of one quantum
            // (0.4 mrad, 0.1 mm, 0.04 N m): Newton stalls at |P(x) - x|
            // 7e-4..2e-3 whatever the step (measured with --fd-step 1e-3,
            // 3e-3, 1e-2 at --tolerance 1e-6). The tolerance sits just above
            // that floor and the difference step well above the quanta, so
            // the Jacobian sees the slope and not the steps.
            tolerance: 2e-3,
            fd_step: 1e-2,
            stability: StabilitySettings::default(),
        }
    }
}

/// One controller's limit cycle, as written to `results/limit-cycles.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LimitCycle {
    /// Controller name.
    pub name: String,
    /// u = [th_rl_TD, th_fl_TD, th_f], deg.
    pub u_deg: [f32; 3],
    /// Newton reached the tolerance.
    pub converged: bool,
    /// Final `max |P(x) - x|`.
    pub residual: f64,
    /// Newton iterations used.
    pub iterations: usize,
    /// The apex state (fixed point or last iterate).
    pub fixed_point: ApexState,
    /// COM forward velocity in flight, m/s.
    pub flight_velocity_mps: f64,
    /// Rear hip advance per apex-to-apex step, m.
    pub step_length_m: f64,
    /// Apex-to-apex time, s.
    pub period_s: f64,
    /// |eigenvalues| of dP/dx, sorted descending: the best estimate, the
    /// least-squares fit pooled over the clouds of [`stability::RADII`]
    /// (empty when Newton did not converge).
    pub eigenvalue_abs: Vec<f64>,
    /// The range of the largest |eigenvalue| over the radii's own fits.
    pub eigenvalue_abs_interval: Option<[f64; 2]>,
    /// Each radius's fit.
    pub stability_fits: Vec<RadiusFit>,
    /// The same estimate on the map without the CAN codec (the firmware's
    /// f32 sample and command): its largest |eigenvalue| and interval.
    pub without_codec: Option<CodecFreeStability>,
    /// Converged, and the best estimate's largest |lambda| below 1.
    pub stable: bool,
    /// Why the search failed, when it did.
    pub failure: Option<String>,
}

/// The stability estimate of the map without the CAN codec.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CodecFreeStability {
    /// The pooled fit's largest |eigenvalue|.
    pub leading_eigenvalue_abs: f64,
    /// The range of the largest |eigenvalue| over the radii's own fits.
    pub eigenvalue_abs_interval: [f64; 2],
}

/// One controller's apex map in one closed loop (also the apex feedback
/// design's, `crate::apex_feedback`).
pub(crate) struct MapContext<'a> {
    pub(crate) model: &'a Model,
    pub(crate) config: &'a SimConfig,
    pub(crate) firmware: &'a FirmwareConfig,
    pub(crate) controller: ControllerId,
    /// The map through the CAN codec (as on the robot), or without it
    /// (analysis only).
    pub(crate) through_codec: bool,
}

/// Why the apex map has no value at a state.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum MapError {
    /// The robot fell.
    Fell(Failure),
    /// The next apex came without a touchdown of each leg: no stride. A
    /// state with a toe in its dent and the COM about to turn over returns
    /// to the section microseconds later, a trivial "fixed point" the
    /// search found once (f-2, running backwards, period 0.8 us).
    NotAStride,
}

impl core::fmt::Display for MapError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            MapError::Fell(failure) => write!(f, "{failure}"),
            MapError::NotAStride => {
                write!(f, "the next apex came without a touchdown of each leg")
            }
        }
    }
}

impl MapContext<'_> {
    /// The step from `x`, stride or not.
    fn simulate(&self, x: &[f64; APEX_DIM]) -> Result<StepRecord, MapError> {
        let map = if self.through_codec {
            apex_map
        } else {
            apex_map_without_codec
        };
        map(
            self.model,
            self.config,
            self.firmware,
            self.controller,
            &ApexState::from_vector(x),
        )
        .map_err(MapError::Fell)
    }

    /// The stride from `x`.
    fn step(&self, x: &[f64; APEX_DIM]) -> Result<StepRecord, MapError> {
        let step = self.simulate(x)?;
        let touched = |leg: Leg| step.footholds.iter().any(|e| e.leg == leg);
        if touched(Leg::Rear) && touched(Leg::Front) {
            Ok(step)
        } else {
            Err(MapError::NotAStride)
        }
    }

    /// The next apex from `x`.
    pub(crate) fn map(&self, x: &[f64; APEX_DIM]) -> Result<[f64; APEX_DIM], MapError> {
        Ok(self.step(x)?.end_apex().to_vector())
    }

    /// The next apex from `x` for a difference quotient: a state 1e-2
    /// off a candidate need not make a stride for the slope to mean
    /// something, and refusing it would end the search (it ended fl+10's).
    fn difference_point(&self, x: &[f64; APEX_DIM]) -> Result<[f64; APEX_DIM], MapError> {
        Ok(self.simulate(x)?.end_apex().to_vector())
    }

    /// The stability of the fixed point `x` ([`stability::estimate`] over
    /// clouds of `pairs` pairs at each of [`stability::RADII`]).
    fn stability(&self, x: &[f64; APEX_DIM], pairs: usize) -> Option<Stability> {
        let map = |y: &[f64; APEX_DIM]| self.difference_point(y).ok();
        stability::estimate(&map, x, &stability::RADII, pairs)
    }

    /// dP/dx at `x` by central differences of relative step `rel`.
    pub(crate) fn jacobian(&self, x: &[f64; APEX_DIM], rel: f64) -> Result<Jacobian, MapError> {
        let mut j = Jacobian::zeros();
        for c in 0..APEX_DIM {
            let h = rel * x[c].abs().max(1.0);
            let mut xp = *x;
            let mut xm = *x;
            xp[c] += h;
            xm[c] -= h;
            let (fp, fm) = (self.difference_point(&xp)?, self.difference_point(&xm)?);
            for r in 0..APEX_DIM {
                j[(r, c)] = (fp[r] - fm[r]) / (2.0 * h);
            }
        }
        Ok(j)
    }
}

/// |eigenvalues| of `j`, descending; all NaN when `j` is not finite or
/// its Schur iteration does not settle (nalgebra's own
/// `complex_eigenvalues` iterates without a bound, for ever on a NaN).
pub(crate) fn eigenvalue_abs(j: &Jacobian) -> Vec<f64> {
    const SCHUR_ITERATIONS: usize = 100_000;
    let schur = j
        .iter()
        .all(|v| v.is_finite())
        .then(|| nalgebra::Schur::try_new(*j, 1e-14, SCHUR_ITERATIONS))
        .flatten();
    let Some(schur) = schur else {
        return vec![f64::NAN; APEX_DIM];
    };
    let mut v: Vec<f64> = schur
        .complex_eigenvalues()
        .iter()
        .map(|c| c.norm())
        .collect();
    v.sort_by(|a, b| b.total_cmp(a));
    v
}

fn max_abs(v: &[f64; APEX_DIM]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// `max |P(x) - x|` for `x` and its image `p`.
fn residual_of(x: &[f64; APEX_DIM], p: &[f64; APEX_DIM]) -> f64 {
    max_abs(&core::array::from_fn(|i| p[i] - x[i]))
}

/// Finds the limit cycle of `controller` from the initial apex guess.
pub fn find_limit_cycle(
    model: &Model,
    config: &SimConfig,
    firmware: &FirmwareConfig,
    controller: ControllerId,
    guess: &ApexState,
    settings: &NewtonSettings,
) -> LimitCycle {
    let ctx = MapContext {
        model,
        config,
        firmware,
        controller,
        through_codec: true,
    };
    let mut x = guess.to_vector();
    let mut residual = f64::INFINITY;
    let mut iterations = 0;
    let mut failure = None;
    let mut last_jacobian = None;
    for it in 0..settings.max_iterations {
        iterations = it;
        let fx = match ctx.map(&x) {
            Ok(p) => p,
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        };
        let f: [f64; APEX_DIM] = core::array::from_fn(|i| fx[i] - x[i]);
        residual = max_abs(&f);
        if residual < settings.tolerance {
            break;
        }
        let j = match ctx.jacobian(&x, settings.fd_step) {
            Ok(j) => j,
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        };
        let a = j - Jacobian::identity();
        let rhs = nalgebra::SVector::<f64, APEX_DIM>::from_iterator(f.iter().map(|v| -v));
        last_jacobian = Some(j);
        let Some(dx) = a.lu().solve(&rhs) else {
            failure = Some("singular Newton matrix (an eigenvalue at 1)".into());
            break;
        };
        // Step halving: accept the first step that lowers the residual.
        let mut accepted = false;
        let mut scale = 1.0;
        for _ in 0..8 {
            let trial: [f64; APEX_DIM] = core::array::from_fn(|i| x[i] + scale * dx[i]);
            if let Ok(p) = ctx.map(&trial) {
                let r = residual_of(&trial, &p);
                if r < residual {
                    x = trial;
                    accepted = true;
                    break;
                }
            }
            scale *= 0.5;
        }
        if !accepted {
            // Newton has stalled on the map's quantization floor. A stable
            // cycle's own map still draws the state about the fixed point
            // (each iterate lands elsewhere in the floor's noise), so a few
            // iterates may reach below the tolerance where the last Newton
            // step did not: keep the first that lowers the residual and go
            // on from there. (An unstable cycle's iterates usually move
            // away; stability is judged afterwards from the eigenvalues.)
            let mut trial = fx;
            for _ in 0..POLISH_ITERATES {
                let Ok(p) = ctx.map(&trial) else { break };
                let r = residual_of(&trial, &p);
                if r < residual {
                    x = trial;
                    accepted = true;
                    break;
                }
                trial = p;
            }
        }
        if !accepted {
            break;
        }
        iterations = it + 1;
    }
    let step = ctx.step(&x);
    // The residual of the state reported (a step accepted in the last
    // iteration was never measured again).
    if let Ok(s) = &step {
        residual = residual_of(&x, &s.end_apex().to_vector());
    }
    let converged = failure.is_none() && residual < settings.tolerance;
    let _ = last_jacobian;
    // Eigenvalues mean stability only at a fixed point.
    let pairs = settings.stability.pairs;
    let estimate = if converged {
        ctx.stability(&x, pairs)
    } else {
        None
    };
    let cross_check = settings.stability.without_codec;
    let without_codec = estimate.as_ref().filter(|_| cross_check).and_then(|_| {
        MapContext {
            through_codec: false,
            ..ctx
        }
        .stability(&x, pairs)
        .map(|s| CodecFreeStability {
            leading_eigenvalue_abs: s.eigenvalue_abs.first().copied().unwrap_or(0.0),
            eigenvalue_abs_interval: s.eigenvalue_abs_interval,
        })
    });
    let (eigenvalue_abs, eigenvalue_abs_interval, stability_fits) = match estimate {
        Some(s) => (s.eigenvalue_abs, Some(s.eigenvalue_abs_interval), s.radii),
        None => (Vec::new(), None, Vec::new()),
    };
    let u = controller.controller();
    let (flight_velocity_mps, step_length_m, period_s) = match &step {
        Ok(s) => (com_velocity(model, &s.end)[0], s.hip_advance(), s.period()),
        Err(e) => {
            failure.get_or_insert(e.to_string());
            (f64::NAN, f64::NAN, f64::NAN)
        }
    };
    let stable = converged && eigenvalue_abs.first().is_some_and(|l| *l < 1.0);
    LimitCycle {
        name: controller.name().to_string(),
        u_deg: u.as_degrees(),
        converged,
        residual,
        iterations,
        fixed_point: ApexState::from_vector(&x),
        flight_velocity_mps,
        step_length_m,
        period_s,
        eigenvalue_abs,
        eigenvalue_abs_interval,
        stability_fits,
        without_codec,
        stable,
        failure,
    }
}

/// A crude apex for `controller`: body level, legs at its touchdown angles
/// and at rest length, hip 0.40 m up, 2.1 m/s forward, at rest otherwise.
pub fn crude_apex(model: &Model, controller: ControllerId) -> ApexState {
    let u = controller.controller();
    let rest = model.params.leg_rest_length;
    ApexState::from_vector(&[
        (u.rear_touchdown_deg as f64).to_radians(),
        0.0,
        0.0,
        (u.front_touchdown_deg as f64).to_radians(),
        rest,
        rest,
        0.40,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        2.1,
        0.0,
    ])
}

/// Runs `settle` steps of `controller`'s map from `start` and returns the
/// last apex: a guess for Newton that is already on (or near) the
/// controller's attractor when it has one. Fails if any step fails.
pub fn settle_guess(
    model: &Model,
    config: &SimConfig,
    firmware: &FirmwareConfig,
    controller: ControllerId,
    start: &ApexState,
    settle: usize,
) -> Result<ApexState, Failure> {
    let mut a = *start;
    for _ in 0..settle {
        a = apex_map(model, config, firmware, controller, &a)?.end_apex();
    }
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use canid_shared::ModelParams;

    /// The state the search once took for f-2's fixed point (running
    /// backwards, the rear toe 2 mm deep in its dent, the COM turning over):
    /// its "step" returns to the section within a millisecond (a stride
    /// takes about 0.3 s), without a touchdown. The map refuses it; u1's
    /// fixed point maps to a stride.
    #[test]
    fn a_return_to_the_section_without_a_touchdown_of_each_leg_is_no_stride() {
        let model = Model::new(ModelParams::CANID);
        let (config, firmware) = (SimConfig::reference(), FirmwareConfig::default());
        let map = |controller, x: &ApexState| {
            MapContext {
                model: &model,
                config: &config,
                firmware: &firmware,
                controller,
                through_codec: true,
            }
            .map(&x.to_vector())
        };
        let trivial = ApexState::from_vector(&[
            -2.3450107990460256,
            0.16436962181533052,
            0.25532323939795953,
            -1.143366422173257,
            0.29574130062476217,
            0.2994498554138206,
            0.21113615056342327,
            7.310826973014965,
            -4.674602826271932,
            -4.41994176868771,
            -0.07527062730489743,
            -0.8590929645223812,
            0.04458812585178438,
            -2.1622059216193112,
            1.1070107451553588,
        ]);
        let f_minus_2 = ControllerId::all()
            .find(|c| c.name() == "f-2")
            .expect("f-2 is a controller");
        let step = apex_map(&model, &config, &firmware, f_minus_2, &trivial)
            .expect("the simulator returns this step");
        assert!(step.period() < 1e-3, "period {}", step.period());
        assert_eq!(map(f_minus_2, &trivial), Err(MapError::NotAStride));
        let u1 = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
        assert!(map(ControllerId::PRIMARY, &u1).is_ok());
    }
}
