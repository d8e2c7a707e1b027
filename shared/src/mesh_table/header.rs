//! The table header and its checks.

use super::{FORMAT_VERSION, MAGIC, SCALE, STATE_DIM};
use crate::SharedError;
use serde::{Deserialize, Serialize};

/// The table header.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TableHeader {
    /// [`MAGIC`].
    pub magic: [u8; 8],
    /// [`FORMAT_VERSION`].
    pub version: u16,
    /// Number of nodes.
    pub node_count: u32,
    /// Number of controllers (transitions per node).
    pub controller_count: u8,
    /// The node of the u1 limit cycle (the planner's goal state x*).
    pub limit_cycle_node: u32,
    /// The d_thr the mesh was made with.
    pub distance_threshold: f32,
    /// Mean hip advance over the mesh's successful transitions, m (mu_dx).
    pub mean_hip_advance: f32,
    /// Per-component offset of the scaled states.
    pub state_mean: [f32; STATE_DIM],
    /// Per-component sigma of eq. (1).
    pub sigma: [f32; STATE_DIM],
    /// Starts each transition was simulated from (the node's own state and
    /// perturbed ones in its cell), at least 1.
    pub samples: u8,
    /// u1 steps the goal nodes were verified for.
    pub goal_steps: u8,
}

impl TableHeader {
    /// Checks that the header describes a table this build can use: its
    /// version, the counts, and every number the planner divides by or
    /// compares with. The one place these rules live: the reader
    /// ([`MeshTable::parse`](super::MeshTable::parse)) and the writer (`encode`) both call it, and a
    /// later format version extends it here.
    pub fn validate(&self) -> Result<(), SharedError> {
        if self.magic != MAGIC {
            return Err(SharedError::TableBadMagic);
        }
        if self.version != FORMAT_VERSION {
            return Err(SharedError::TableVersion {
                found: self.version,
                supported: FORMAT_VERSION,
            });
        }
        let inconsistent = |why| Err(SharedError::TableInconsistent(why));
        let n = self.node_count as usize;
        if n == 0 {
            return inconsistent("no nodes");
        }
        if n >= super::FAILED_BASE as usize {
            return inconsistent("more nodes than the u16 successors can name (65520)");
        }
        if crate::controller::ControllerSet::from_len(self.controller_count as usize).is_none() {
            return inconsistent(
                "controller count is neither the paper's seven nor the extended eight",
            );
        }
        if self.limit_cycle_node as usize >= n {
            return inconsistent("the limit-cycle node is not a node");
        }
        if self.samples == 0 {
            return inconsistent("no samples per transition");
        }
        if !(self.distance_threshold.is_finite() && self.distance_threshold > 0.0) {
            return inconsistent("d_thr is not a positive number");
        }
        if !(self.mean_hip_advance.is_finite() && self.mean_hip_advance > 0.0) {
            return inconsistent("the mean hip advance mu_dx is not a positive number");
        }
        if !self.state_mean.iter().all(|m| m.is_finite()) {
            return inconsistent("a state mean is not a number");
        }
        if !self.sigma.iter().all(|s| s.is_normal() && *s > 0.0) {
            return inconsistent("a sigma is not a positive (normal) number");
        }
        // Every node state the records can hold (mean +- 32.767 sigma) must
        // be a number too.
        let reach = i16::MAX as f32 / SCALE;
        if !self
            .state_mean
            .iter()
            .zip(&self.sigma)
            .all(|(m, s)| (libm::fabsf(*m) + reach * s).is_finite())
        {
            return inconsistent("mean and sigma put node states beyond f32");
        }
        Ok(())
    }
}
