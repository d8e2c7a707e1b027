//! The writer (host side): the mesh generator's output as a table.

use super::{
    crc32, Successor, TableHeader, Transition, FAILED_BASE, FORMAT_VERSION, MAGIC, MAX_HEADER_LEN,
    MAX_SPREAD_MM, NODE_GOAL, NODE_RECORD_LEN, NO_FOOTHOLD, SCALE, STATE_DIM,
    TRANSITION_RECORD_LEN,
};
use crate::SharedError;

/// Everything a table is made from (the mesh generator's output).
#[derive(Debug, Clone, PartialEq)]
pub struct TableContents {
    /// Node states, SI units.
    pub nodes: Vec<[f64; STATE_DIM]>,
    /// Transitions, node-major, `controller_count` per node.
    pub transitions: Vec<Transition>,
    /// Controllers per node.
    pub controller_count: u8,
    /// The limit-cycle node.
    pub limit_cycle_node: u32,
    /// d_thr.
    pub distance_threshold: f32,
    /// mu_dx, m.
    pub mean_hip_advance: f32,
    /// Scaling offsets.
    pub state_mean: [f32; STATE_DIM],
    /// sigma of eq. (1).
    pub sigma: [f32; STATE_DIM],
    /// Which nodes are verified goals, one per node.
    pub goal: Vec<bool>,
    /// Starts per transition.
    pub samples: u8,
    /// u1 steps the goals were verified for.
    pub goal_steps: u8,
}

fn to_i16(v: f64) -> Result<i16, SharedError> {
    let r = v.round();
    if r.is_finite() && r > i16::MIN as f64 && r <= i16::MAX as f64 {
        Ok(r as i16)
    } else {
        Err(SharedError::TableValueRange)
    }
}

/// Encodes a table (host side). Refuses a header [`TableHeader::validate`]
/// refuses and values the fixed-point fields cannot hold.
pub fn encode(c: &TableContents) -> Result<Vec<u8>, SharedError> {
    let n = c.nodes.len();
    if n == 0
        || n >= FAILED_BASE as usize
        || c.transitions.len() != n * c.controller_count as usize
        || c.goal.len() != n
    {
        return Err(SharedError::TableHeader);
    }
    let header = TableHeader {
        magic: MAGIC,
        version: FORMAT_VERSION,
        node_count: n as u32,
        controller_count: c.controller_count,
        limit_cycle_node: c.limit_cycle_node,
        distance_threshold: c.distance_threshold,
        mean_hip_advance: c.mean_hip_advance,
        state_mean: c.state_mean,
        sigma: c.sigma,
        samples: c.samples,
        goal_steps: c.goal_steps,
    };
    header.validate()?;
    if !c.goal[c.limit_cycle_node as usize] {
        return Err(SharedError::TableInconsistent(
            super::NO_GOAL_AT_LIMIT_CYCLE,
        ));
    }
    let mut buffer = [0u8; MAX_HEADER_LEN];
    let header_bytes: &[u8] =
        postcard::to_slice(&header, &mut buffer).map_err(|_| SharedError::TableHeader)?;
    let mut out = Vec::with_capacity(
        2 + header_bytes.len()
            + n * (NODE_RECORD_LEN + TRANSITION_RECORD_LEN * c.controller_count as usize)
            + 4,
    );
    out.extend_from_slice(&(header_bytes.len() as u16).to_le_bytes());
    out.extend_from_slice(header_bytes);
    for (node, goal) in c.nodes.iter().zip(&c.goal) {
        for k in 0..STATE_DIM {
            let z = (node[k] - c.state_mean[k] as f64) / c.sigma[k] as f64 * SCALE as f64;
            out.extend_from_slice(&to_i16(z)?.to_le_bytes());
        }
        out.push(if *goal { NODE_GOAL } else { 0 });
    }
    let spread = |v: f32| -> Result<u8, SharedError> {
        if v.is_finite() && v >= 0.0 {
            Ok((v * 1000.0).round().min(MAX_SPREAD_MM as f32) as u8)
        } else {
            Err(SharedError::TableValueRange)
        }
    };
    let foothold = |v: Option<f32>| v.map_or(Ok(NO_FOOTHOLD), |x| to_i16(x as f64 * 1000.0));
    for t in &c.transitions {
        let s = match t.successor {
            Successor::Node(i) if (i as usize) < n => i,
            Successor::Node(_) => return Err(SharedError::TableSuccessor),
            Successor::Failed(code) => FAILED_BASE + code as u16,
        };
        out.extend_from_slice(&s.to_le_bytes());
        out.extend_from_slice(&to_i16(t.hip_advance as f64 * 1000.0)?.to_le_bytes());
        out.extend_from_slice(&foothold(t.rear_foothold)?.to_le_bytes());
        out.extend_from_slice(&foothold(t.front_foothold)?.to_le_bytes());
        if t.failed_samples > c.samples {
            return Err(SharedError::TableInconsistent(
                "more failed samples than samples",
            ));
        }
        out.push(t.failed_samples);
        out.push(spread(t.rear_spread)?);
        out.push(spread(t.front_spread)?);
        out.push(spread(t.hip_spread)?);
        out.extend_from_slice(&foothold(t.rear_last_foothold)?.to_le_bytes());
        out.extend_from_slice(&foothold(t.front_last_foothold)?.to_le_bytes());
    }
    let crc = crc32(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(out)
}
