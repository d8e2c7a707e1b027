//! What a controller set can cross at all: an exhaustive search over
//! controller sequences in exact simulation, with no mesh and no planner.
//!
//! Why: when the sweep finds no plan for a gap, the cause may be the mesh
//! (a coarse cell, a mispredicted step), the planner, or the controllers
//! themselves. This search tells the last apart: every sequence of up to
//! `depth` controllers from the set, then u1, is simulated from the start
//! apex; a branch ends when a toe touches down inside a gap or the robot
//! falls. A gap no sequence crosses is beyond the set's reach from that
//! start, whatever the mesh.

use crate::sweep::edge_distance;
use canid_firmware::FirmwareConfig;
use canid_host_sim::apex_map;
use canid_plant::{ApexState, Gap, Model, SimConfig};
use canid_shared::{ControllerId, ControllerSet, Coordinate, ModelParams};

/// u1 steps a crossing must still take without a fall or a foothold in a
/// gap once its rear hip is past the last gap's far edge.
pub const STEPS_AFTER: usize = 3;

/// One controller sequence that crosses.
#[derive(Debug, Clone, PartialEq)]
pub struct Crossing {
    /// The controllers, the trailing u1 steps included.
    pub controllers: Vec<ControllerId>,
    /// Least distance of any touchdown to a gap edge, m.
    pub clearance: f64,
}

/// What the search found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Reach {
    /// Every crossing sequence, the widest clearance first (ties in search
    /// order).
    pub crossings: Vec<Crossing>,
    /// Apex-to-apex steps simulated.
    pub simulated_steps: usize,
    /// Sequences dropped still short of the last gap (12 steps past
    /// `depth`): the gaps are further than the search looks.
    pub ran_out: usize,
}

struct Branch {
    controllers: Vec<ControllerId>,
    start: ApexState,
    /// Rear hip position at `start` in the case's frame, m.
    offset: f64,
    clearance: f64,
    /// u1 steps taken since the hip passed the last far edge.
    after: usize,
}

/// [`exhaustive`] for a sweep case: `gaps` as (x_near ahead of the front
/// toe at `start`, width), m, the robot and the firmware at their
/// defaults. Returns the gaps in the search's frame too (merged where
/// they touch, as the sweep's terrain has them).
pub fn case(
    set: ControllerSet,
    start: &ApexState,
    gaps: &[(f64, f64)],
    depth: usize,
) -> (Vec<Gap>, Reach) {
    let (_, _, _, terrain) = crate::sweep::case_ground(start, gaps);
    let gaps = terrain.gaps().to_vec();
    let reach = exhaustive(
        &Model::new(ModelParams::CANID),
        &SimConfig::default(),
        &FirmwareConfig::default(),
        set,
        start,
        &gaps,
        depth,
    );
    (gaps, reach)
}

/// Searches every sequence of at most `depth` controllers of `set` (then
/// u1 until the hip is past the last gap and [`STEPS_AFTER`] more) from
/// `start` (rear hip at x = 0) over `gaps` in that frame. A touchdown in a
/// gap ([`Gap::contains`], as the simulated terrain has it) ends a branch. Sequences still short of the last gap 12 steps past
/// `depth` are dropped and counted in [`Reach::ran_out`] (a run of u1 that
/// never passes the gaps, or gaps further than the search looks).
pub fn exhaustive(
    model: &Model,
    config: &SimConfig,
    firmware: &FirmwareConfig,
    set: ControllerSet,
    start: &ApexState,
    gaps: &[Gap],
    depth: usize,
) -> Reach {
    let last_far = gaps.iter().map(Gap::end).fold(f64::NEG_INFINITY, f64::max);
    let mut reach = Reach::default();
    let mut stack = vec![Branch {
        controllers: Vec::new(),
        start: *start,
        offset: 0.0,
        clearance: f64::INFINITY,
        after: 0,
    }];
    while let Some(branch) = stack.pop() {
        let choices: Vec<ControllerId> = if branch.controllers.len() < depth {
            set.ids().collect()
        } else {
            vec![ControllerId::PRIMARY]
        };
        // Pushed in reverse so the search visits the set in table order.
        for u in choices.into_iter().rev() {
            reach.simulated_steps += 1;
            let Ok(step) = apex_map(model, config, firmware, u, &branch.start) else {
                continue;
            };
            let touchdowns = step.footholds.iter().map(|f| f.position[0] + branch.offset);
            if touchdowns
                .clone()
                .any(|x| gaps.iter().any(|g| g.contains(x)))
            {
                continue;
            }
            let clearance = branch.clearance.min(edge_distance(touchdowns, gaps));
            let hip = step.end[Coordinate::X1.index()] + branch.offset;
            let mut controllers = branch.controllers.clone();
            controllers.push(u);
            let after = branch.after + usize::from(hip > last_far);
            if after > STEPS_AFTER {
                reach.crossings.push(Crossing {
                    controllers,
                    clearance,
                });
                continue;
            }
            if controllers.len() > depth + 12 {
                reach.ran_out += 1;
                continue;
            }
            stack.push(Branch {
                controllers,
                start: ApexState::from_state(&step.end),
                offset: hip,
                clearance,
                after,
            });
        }
    }
    reach
        .crossings
        .sort_by(|a, b| b.clearance.total_cmp(&a.clearance));
    reach
}
