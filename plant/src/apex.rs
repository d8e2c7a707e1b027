//! The Poincare section: the flight apex state without the horizontal
//! position (SPEC section 4), 15 numbers, in f64. The section itself (its
//! components, their order and names) is [`canid_shared::apex`], the one
//! definition the firmware and the mesh table use too.

/// Number of apex-state components: x without x1.
pub use canid_shared::apex::APEX_DIM;

/// An apex state with named components (SI units, absolute angles), in the
/// simulator's f64; [`to_state`](canid_shared::ApexState::to_state) and
/// [`from_state`](canid_shared::ApexState::from_state) convert to and from
/// its [`State`](crate::model::State).
pub type ApexState = canid_shared::apex::ApexState<f64>;

use crate::model::{split, Leg, Model};
use canid_shared::apex::APEX_NAMES;
use canid_shared::kinematics::{Pose, BODY_POINT_NAMES};
use core::fmt;

/// How deep a toe may start below the ground, m: an apex can come the
/// instant a toe leaves the ground, the toe still in the dent it made
/// ([`crate::Simulator::new`]), and a liftoff leaves a dent of about
/// `tau_gnd * v_toe` (1.5 mm at 1 m/s). 5 mm is a wide margin above that;
/// a toe deeper than this is in the floor, not on it.
pub const START_DENT_DEPTH: f64 = 0.005;

/// The largest |rate| of a leg or body angle at a start, rad/s: 200 rad/s,
/// twice the natural frequency of the legs' 30 pi rad/s PD law, far beyond
/// any gait's.
pub const START_ANGULAR_RATE: f64 = 200.0;

/// The largest |velocity| of the hip or a leg length at a start, m/s:
/// 20 m/s, far beyond any gait's.
pub const START_SPEED: f64 = 20.0;

/// Why a state is no physical start for a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unphysical {
    /// A component is not a number or infinite.
    NotFinite {
        /// Its name ([`APEX_NAMES`]).
        component: &'static str,
    },
    /// A component is outside the range a robot can start from.
    OutOfRange {
        /// Its name.
        component: &'static str,
        /// Its value (SI).
        value: f64,
        /// The range allowed, inclusive.
        range: (f64, f64),
        /// The unit, for the message.
        unit: &'static str,
    },
    /// A toe is deeper below the ground than a dent a liftoff leaves.
    ToeInTheFloor {
        /// Which toe.
        leg: Leg,
        /// Its height, m.
        height: f64,
    },
    /// A body point is at or below the ground.
    BodyOnGround {
        /// Which point.
        point: &'static str,
        /// Its height, m.
        height: f64,
    },
}

impl fmt::Display for Unphysical {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Unphysical::NotFinite { component } => write!(f, "{component} is not finite"),
            Unphysical::OutOfRange {
                component,
                value,
                range,
                unit,
            } => write!(
                f,
                "{component} = {} {unit} is outside [{}, {}] {unit}",
                number(*value),
                number(range.0),
                number(range.1)
            ),
            Unphysical::ToeInTheFloor { leg, height } => write!(
                f,
                "the {} toe starts {:.1} mm below the ground (a dent is at most {} mm deep)",
                leg.name(),
                -height * 1e3,
                START_DENT_DEPTH * 1e3
            ),
            Unphysical::BodyOnGround { point, height } => {
                write!(
                    f,
                    "the {point} starts at y = {height:.4} m, not above the ground"
                )
            }
        }
    }
}

/// A value for a message: four decimals, or in exponent form where those
/// would not show it.
fn number(v: f64) -> String {
    if v.is_finite() && v != 0.0 && !(1e-3..1e4).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v:.4}")
    }
}

/// Whether `apex` is a state a run can start from: every component finite;
/// leg and body angles within a half turn and the body pitches within
/// `pitch_limit` (beyond it a run fails at once); leg lengths within half
/// their rest length of it; angular rates within [`START_ANGULAR_RATE`],
/// speeds within [`START_SPEED`]; every body point above the ground and
/// no toe deeper below it than [`START_DENT_DEPTH`].
pub fn check_start(model: &Model, pitch_limit: f64, apex: &ApexState) -> Result<(), Unphysical> {
    let v = apex.to_vector();
    if let Some(i) = v.iter().position(|c| !c.is_finite()) {
        return Err(Unphysical::NotFinite {
            component: APEX_NAMES[i],
        });
    }
    let pi = core::f64::consts::PI;
    let rest = model.params.leg_rest_length;
    let limit = |name: &str| -> (f64, f64, &'static str) {
        match name {
            "th1" | "th4" => (-pi, pi, "rad"),
            "th2" | "th3" => (-pitch_limit, pitch_limit, "rad"),
            "r1" | "r4" => (0.5 * rest, 1.5 * rest, "m"),
            "y1" => (0.0, f64::INFINITY, "m"),
            "th1_dot" | "th2_dot" | "th3_dot" | "th4_dot" => {
                (-START_ANGULAR_RATE, START_ANGULAR_RATE, "rad/s")
            }
            _ => (-START_SPEED, START_SPEED, "m/s"),
        }
    };
    for (i, value) in v.iter().enumerate() {
        let (lo, hi, unit) = limit(APEX_NAMES[i]);
        if !(lo..=hi).contains(value) {
            return Err(Unphysical::OutOfRange {
                component: APEX_NAMES[i],
                value: *value,
                range: (lo, hi),
                unit,
            });
        }
    }
    let (q, _) = split(&apex.to_state(0.0));
    let pose = Pose::new(&q);
    for (point, name) in model.kinematics.body_points.iter().zip(BODY_POINT_NAMES) {
        let height = point.position(&pose)[1];
        if height <= 0.0 {
            return Err(Unphysical::BodyOnGround {
                point: name,
                height,
            });
        }
    }
    // The deeper toe names the fault.
    let toe = |leg: Leg| model.kinematics.toes[leg.index()].position(&pose)[1];
    let (leg, height) = Leg::BOTH.map(|leg| (leg, toe(leg))).into_iter().fold(
        (Leg::Rear, f64::INFINITY),
        |a, b| if b.1 < a.1 { b } else { a },
    );
    if height < -START_DENT_DEPTH {
        return Err(Unphysical::ToeInTheFloor { leg, height });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use canid_shared::ModelParams;

    /// A flight apex: level body 0.3 m up, legs 70 deg down and rest long.
    fn apex() -> ApexState {
        let mut x = [0.0; 2 * canid_shared::DOF];
        x[0] = (-110f64).to_radians();
        x[3] = (-70f64).to_radians();
        x[4] = 0.3;
        x[5] = 0.3;
        x[7] = 0.3;
        x[8 + 6] = 2.0;
        ApexState::from_state(&x)
    }

    #[test]
    fn a_start_must_be_finite_in_range_and_above_the_ground() {
        let model = Model::new(ModelParams::CANID);
        let limit = 60f64.to_radians();
        assert_eq!(check_start(&model, limit, &apex()), Ok(()));
        let refused = |change: &dyn Fn(&mut ApexState)| {
            let mut a = apex();
            change(&mut a);
            check_start(&model, limit, &a).expect_err("refused")
        };
        assert_eq!(
            refused(&|a| a.th3_dot = f64::NAN),
            Unphysical::NotFinite {
                component: "th3_dot"
            }
        );
        assert!(matches!(
            refused(&|a| a.x1_dot = 1e308),
            Unphysical::OutOfRange {
                component: "x1_dot",
                ..
            }
        ));
        assert!(matches!(
            refused(&|a| a.th1 = 1e6),
            Unphysical::OutOfRange {
                component: "th1",
                ..
            }
        ));
        assert!(matches!(
            refused(&|a| a.y1 = -1.0),
            Unphysical::OutOfRange {
                component: "y1",
                ..
            }
        ));
        assert!(matches!(
            refused(&|a| a.th2 = 1.1),
            Unphysical::OutOfRange {
                component: "th2",
                ..
            }
        ));
        // The hips low enough to put the toes 58 mm into the floor.
        let reach = 0.3 * 70f64.to_radians().sin();
        let deep = refused(&|a| a.y1 = reach - 0.058);
        assert!(matches!(deep, Unphysical::ToeInTheFloor { .. }), "{deep:?}");
        assert!(deep.to_string().contains("below the ground"), "{deep}");
        // A toe in the dent of a liftoff at the apex is a start.
        let mut dent = apex();
        dent.y1 = reach - 0.001;
        assert_eq!(check_start(&model, limit, &dent), Ok(()));
    }
}
