//! The table header and its checks.

use super::{FORMAT_VERSION, MAGIC, SCALE, STATE_DIM};

/// The largest state mean a table may have, in any component (SI units:
/// rad, m, rad/s, m/s). The mean is the centre of the mesh's apex states;
/// those of this robot are within 40 of zero in every component (the
/// committed meshes' nodes: angles within 3 rad, lengths and heights under
/// 0.7 m, rates within 37 rad/s, speeds within 3.4 m/s), so a mean beyond
/// 100 is no mesh of it: every node would be far from any state it bounds
/// through.
pub const MAX_STATE_MEAN: f32 = 100.0;

/// The range of d_thr, in sigma: from the node records' resolution (1/1000
/// sigma: a smaller threshold tells apart states the records cannot) to
/// their reach (32.767 sigma from the mean: a node's cell would be larger
/// than the whole range the records hold).
pub const DISTANCE_THRESHOLD_RANGE: (f32, f32) = (1.0 / SCALE, i16::MAX as f32 / SCALE);

/// The range of mu_dx, m: the hip advances it is the mean of are stored as
/// whole millimetres in an i16, so it cannot be beyond 32.767 m, and a
/// mean below their 1 mm resolution is a gait that does not advance (the
/// planner divides the distance to go by it).
pub const MEAN_HIP_ADVANCE_RANGE: (f32, f32) = (0.001, i16::MAX as f32 / 1000.0);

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
        if self.goal_steps == 0 {
            return inconsistent("the goal nodes were verified for no steps (goal_steps 0)");
        }
        if !(self.distance_threshold.is_finite() && self.distance_threshold > 0.0) {
            return inconsistent("d_thr is not a positive number");
        }
        let (lo, hi) = DISTANCE_THRESHOLD_RANGE;
        if !(lo..=hi).contains(&self.distance_threshold) {
            return inconsistent(
                "d_thr is outside 0.001 to 32.767 sigma (the node records' resolution and reach)",
            );
        }
        if !(self.mean_hip_advance.is_finite() && self.mean_hip_advance > 0.0) {
            return inconsistent("the mean hip advance mu_dx is not a positive number");
        }
        let (lo, hi) = MEAN_HIP_ADVANCE_RANGE;
        if !(lo..=hi).contains(&self.mean_hip_advance) {
            return inconsistent(
                "the mean hip advance mu_dx is outside 1 mm to 32.767 m (the transition records' resolution and range)",
            );
        }
        if !self.state_mean.iter().all(|m| m.is_finite()) {
            return inconsistent("a state mean is not a number");
        }
        if !self
            .state_mean
            .iter()
            .all(|m| libm::fabsf(*m) <= MAX_STATE_MEAN)
        {
            return inconsistent("a state mean is beyond 100 (no apex state of this robot is)");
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
