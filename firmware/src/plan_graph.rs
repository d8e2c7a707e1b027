//! What the A* of [`crate::planner`] needs of a mesh, as a trait: the
//! firmware's [`MeshTable`] implements it unchanged (8-DOF), and the offline
//! tools' in-memory 4-DOF mesh implements it too, so both models are planned
//! by the one A*.

use canid_shared::mesh_table::{scaled_distance, MeshTable, Transition};
use canid_shared::ControllerId;

/// A directed mesh graph: nodes, one transition per (node, controller)
/// carrying the step's hip advance and footholds, and the eq.-(1) distance.
pub trait PlanGraph {
    /// How a plan names a controller.
    type Controller: Copy + core::fmt::Debug + PartialEq;
    /// Nodes.
    fn node_count(&self) -> usize;
    /// Controllers per node.
    fn controller_count(&self) -> usize;
    /// The transition of `controller` from `node`.
    fn transition(&self, node: usize, controller: usize) -> Transition;
    /// Share of a transition's sampled starts that failed (0 when unsampled).
    fn risk(&self, t: &Transition) -> f32;
    /// Squared eq.-(1) distance between two nodes' scaled states.
    fn distance2(&self, a: usize, b: usize) -> f32;
    /// The limit-cycle node (the goal of [`crate::planner::Goal::NearLimitCycle`]).
    fn limit_cycle_node(&self) -> usize;
    /// d_thr.
    fn distance_threshold(&self) -> f32;
    /// Mean hip advance over the successful transitions (mu_dx of eq. 30), m.
    fn mean_hip_advance(&self) -> f32;
    /// Verified goal node (the table's goal flag).
    fn is_goal(&self, node: usize) -> bool;
    /// The controller with this index.
    fn controller(&self, index: usize) -> Self::Controller;
}

impl PlanGraph for MeshTable<'_> {
    type Controller = ControllerId;

    fn node_count(&self) -> usize {
        MeshTable::node_count(self)
    }
    fn controller_count(&self) -> usize {
        MeshTable::controller_count(self)
    }
    fn transition(&self, node: usize, controller: usize) -> Transition {
        MeshTable::transition(self, node, controller)
    }
    fn risk(&self, t: &Transition) -> f32 {
        MeshTable::risk(self, t)
    }
    fn distance2(&self, a: usize, b: usize) -> f32 {
        scaled_distance(&self.scaled_state(a), &self.scaled_state(b))
    }
    fn limit_cycle_node(&self) -> usize {
        self.header().limit_cycle_node as usize
    }
    fn distance_threshold(&self) -> f32 {
        self.header().distance_threshold
    }
    fn mean_hip_advance(&self) -> f32 {
        self.header().mean_hip_advance
    }
    fn is_goal(&self, node: usize) -> bool {
        MeshTable::is_goal(self, node)
    }
    fn controller(&self, index: usize) -> ControllerId {
        ControllerId::new(index as u8).unwrap_or(ControllerId::PRIMARY)
    }
}
