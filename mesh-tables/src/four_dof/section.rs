//! The Poincare section and the apex-to-apex map `P(x; u)`.
//!
//! The section is the flight apex after a rear stance (as for the 8-DOF
//! model). Its coordinates are the state without the forward position x1,
//! which grows from step to step: `s = [y1, th2, th3, x1', y1', th2', th3']`.
//! The apex condition (COM vertical velocity zero) ties y1', th2' and th3'
//! together, so the map's Jacobian has one eigenvalue at (numerically) zero.

use super::control::{Controller, PitchServo};
use super::model::{Model, Params, State, STATE_DIM};
use super::simulation::{Failure, SimConfig, Simulator, StepRecord};
use canid_plant::Terrain;

/// Dimension of the section coordinates.
pub const SECTION_DIM: usize = STATE_DIM - 1;

/// Section coordinates `s`.
pub type Section = [f64; SECTION_DIM];

/// Names of the section coordinates, in order.
pub const SECTION_NAMES: [&str; SECTION_DIM] = [
    "y1_m",
    "th2_rad",
    "th3_rad",
    "x1_dot_mps",
    "y1_dot_mps",
    "th2_dot_radps",
    "th3_dot_radps",
];

/// The section coordinates of a state.
pub fn to_section(x: &State) -> Section {
    core::array::from_fn(|k| x[k + 1])
}

/// The state at section coordinates `s` with the rear hip at `x1`.
pub fn from_section(s: &Section, x1: f64) -> State {
    core::array::from_fn(|k| if k == 0 { x1 } else { s[k - 1] })
}

/// Everything a step needs besides its start and its controller.
#[derive(Debug, Clone)]
pub struct StepMap {
    /// The model.
    pub model: Model,
    /// The body-angle servo.
    pub servo: PitchServo,
    /// Simulation settings.
    pub config: SimConfig,
}

impl StepMap {
    /// The paper's model and servo, with the default (tight) tolerances.
    pub fn paper() -> StepMap {
        StepMap {
            model: Model::new(Params::PAPER),
            servo: PitchServo::PAPER,
            config: SimConfig::default(),
        }
    }

    /// One step on flat ground from section point `s` (rear hip at x1 = 0,
    /// time 0) with controller `u`: a pure function of `(s, u)`.
    pub fn step(&self, s: &Section, u: &Controller) -> Result<StepRecord, Failure> {
        let mut sim = Simulator::at_apex(
            self.model,
            self.servo,
            *u,
            Terrain::flat(),
            self.config,
            from_section(s, 0.0),
        );
        sim.step(*u)
    }

    /// `P(s; u)`, the next apex's section coordinates.
    pub fn map(&self, s: &Section, u: &Controller) -> Result<Section, Failure> {
        Ok(to_section(&self.step(s, u)?.end))
    }

    /// Runs `steps` steps from `s` and returns where they end.
    pub fn settle(&self, s: &Section, u: &Controller, steps: usize) -> Result<Section, Failure> {
        let mut s = *s;
        for _ in 0..steps {
            s = self.map(&s, u)?;
        }
        Ok(s)
    }
}
