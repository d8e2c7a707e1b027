//! What the robot's sensors report (SPEC section 3): the simulator's state
//! reduced to a [`SensorFrame`], in f32 as a board would receive it.

use crate::model::{split, Leg};
use crate::simulation::Simulator;
use canid_shared::{Contact, Coordinate, SensorFrame, TerrainAhead, GAP_NUMBERS};

/// The sensor sample for the simulator's current state.
pub fn sense(sim: &Simulator) -> SensorFrame {
    use Coordinate::*;
    let (q, qd) = split(&sim.state.x);
    let g = |c: Coordinate| q[c.index()] as f32;
    let gd = |c: Coordinate| qd[c.index()] as f32;
    // The foot switches, not the contact itself: a switch opens only once
    // the toe is its travel off the ground.
    let stance = |leg: Leg| sim.state.switch[leg.index()];
    // The next two gaps the rear hip has not yet passed, measured from the
    // front hip (so the distance goes negative while the body is over the
    // first), each numbered by its place along the course.
    let front_hip_x = sim.model.kinematics.hips[1].position(&sim.pose())[0];
    let mut ahead = sim
        .terrain
        .gaps_ahead(q[X1.index()])
        .map(|(index, gap)| TerrainAhead {
            distance_to_near_edge: (gap.start - front_hip_x) as f32,
            width: gap.width as f32,
            gap_number: (index % usize::from(GAP_NUMBERS)) as u8,
        });
    let terrain = ahead.next();
    let terrain_beyond = ahead.next();
    SensorFrame {
        rear_body_angle: g(Th2),
        front_body_angle: g(Th3),
        rear_body_rate: gd(Th2),
        front_body_rate: gd(Th3),
        rear_hip_joint: (q[Th1.index()] - q[Th2.index()]) as f32,
        front_hip_joint: (q[Th4.index()] - q[Th3.index()]) as f32,
        rear_hip_joint_rate: (qd[Th1.index()] - qd[Th2.index()]) as f32,
        front_hip_joint_rate: (qd[Th4.index()] - qd[Th3.index()]) as f32,
        rear_leg_length: g(R1),
        front_leg_length: g(R4),
        rear_leg_rate: gd(R1),
        front_leg_rate: gd(R4),
        contact: Contact {
            rear: stance(Leg::Rear),
            front: stance(Leg::Front),
        },
        hip_height: g(Y1),
        hip_velocity_x: gd(X1),
        hip_velocity_y: gd(Y1),
        terrain,
        terrain_beyond,
    }
}
