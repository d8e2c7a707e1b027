//! The compact mesh table (format version 2): what the planner needs of the
//! mesh (paper Alg. 1), and how far to trust it, laid out to be read in
//! place from flash. `docs/mesh-table.md` is its specification.
//!
//! Layout (all integers little-endian):
//!
//! | bytes | content |
//! | --- | --- |
//! | 2 | `h`, the length of the header |
//! | h | [`TableHeader`], postcard-encoded |
//! | 31 n | n node records: 15 x i16, the apex state scaled as `1000 (x - mean) / sigma`, then a flags byte |
//! | 16 n c | n c transition records, node-major: successor u16, hip advance i16 (mm), rear and front foothold i16 (mm), failed samples u8, rear, front and hip spread u8 (mm), rear and front last foothold i16 (mm) |
//! | 4 | CRC-32 (IEEE) of everything before it |
//!
//! A successor `>= 0xFFF0` is a failure, `0xFFF0 + code` with the code of
//! [`FailureCode`]. Footholds are the first touchdown of each toe in the step,
//! and its last when it touched down more than once (a toe can: front,
//! rear, front again before the apex), relative to the rear hip at the
//! step's starting apex; `i16::MIN` means no such touchdown. Each transition was also simulated from
//! `samples` starts in its node's cell (the node's own state first); the
//! record keeps how many of them failed and the largest deviation of each
//! foothold and of the hip advance from the nominal. A node flagged
//! [`NODE_GOAL`] was verified to keep bounding under u1 for `goal_steps`
//! steps from every one of its starts. Fixed-width records give random
//! access without a heap: [`MeshTable::parse`] checks the table once and
//! then borrows it.
//!
//! * `header`: the header and its checks.
//! * `encode` (host): the writer.

use crate::SharedError;
use serde::{Deserialize, Serialize};

mod header;
pub use header::{TableHeader, DISTANCE_THRESHOLD_RANGE, MAX_STATE_MEAN, MEAN_HIP_ADVANCE_RANGE};
#[cfg(any(test, feature = "std"))]
mod encode;
#[cfg(any(test, feature = "std"))]
pub use encode::{encode, TableContents};
#[cfg(test)]
mod tests;

/// Format version this build reads and writes.
pub const FORMAT_VERSION: u16 = 2;
/// Magic bytes at the start of every table.
pub const MAGIC: [u8; 8] = *b"CANIDMSH";
/// Apex-state components per node: the apex state of [`crate::apex`] (the
/// state without x1), in its order.
pub const STATE_DIM: usize = crate::apex::APEX_DIM;
/// Bytes per node record: the scaled state and a flags byte.
pub const NODE_RECORD_LEN: usize = 2 * STATE_DIM + 1;
/// Bytes per transition record.
pub const TRANSITION_RECORD_LEN: usize = 16;
/// Node flag: verified offline to keep bounding under u1 from every start
/// of its cell (the planner's goal).
pub const NODE_GOAL: u8 = 1;
/// The node flags this build defines.
pub const NODE_FLAGS: u8 = NODE_GOAL;
/// Scaled-state units per sigma.
pub const SCALE: f32 = 1000.0;
/// The largest distance from the mean, in sigma, of a state component the
/// mesh keeps as a node (the i16 records hold 32.767 sigma).
pub const MAX_SCALED: f64 = 32.0;
/// The largest header the writer produces, bytes.
pub const MAX_HEADER_LEN: usize = 256;
/// The longest valid table of this format, bytes (65519 nodes of all eight
/// controllers, about 10.4 MB): hosts read no more of a table file
/// than this, so no valid table is refused and nothing else is read for
/// ever. (A board's table budget, 512 KiB, is smaller: docs/mesh.md.)
pub const MAX_TABLE_BYTES: usize = 2
    + MAX_HEADER_LEN
    + (FAILED_BASE as usize - 1)
        * (NODE_RECORD_LEN + crate::controller::CONTROLLERS.len() * TRANSITION_RECORD_LEN)
    + 4;
pub(crate) const FAILED_BASE: u16 = 0xFFF0;
/// Why a table whose limit-cycle node is no goal is refused (the mesh tool
/// refuses to write one: a plan must end at a verified goal, and the limit
/// cycle is the one every plan returns to).
pub(crate) const NO_GOAL_AT_LIMIT_CYCLE: &str =
    "the limit-cycle node is not a verified goal (NODE_GOAL)";
pub(crate) const NO_FOOTHOLD: i16 = i16::MIN;

/// Why a transition failed (the mesh's absorbing state), as stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u8)]
pub enum FailureCode {
    /// A toe touched down in a gap.
    ToeInGap = 0,
    /// A body point reached the ground.
    BodyOnGround = 1,
    /// A body segment pitched beyond the limit.
    PitchLimit = 2,
    /// No apex within the step time limit.
    NoApex = 3,
    /// The state became non-finite.
    NonFinite = 4,
    /// Contact chattering.
    EventStorm = 5,
    /// The step ended in a state the table cannot hold (a component more
    /// than [`MAX_SCALED`] sigma from the mean): far outside anything the
    /// planner can use.
    OutOfRange = 6,
    /// Anything else.
    Other = 15,
}

impl FailureCode {
    /// The code of a stored value, if it is one of the defined codes.
    pub fn from_u8(v: u8) -> Option<FailureCode> {
        Some(match v {
            0 => FailureCode::ToeInGap,
            1 => FailureCode::BodyOnGround,
            2 => FailureCode::PitchLimit,
            3 => FailureCode::NoApex,
            4 => FailureCode::NonFinite,
            5 => FailureCode::EventStorm,
            6 => FailureCode::OutOfRange,
            15 => FailureCode::Other,
            _ => return None,
        })
    }
}

/// Where a transition goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Successor {
    /// To this node.
    Node(u16),
    /// To the failure state, for this reason.
    Failed(FailureCode),
}

/// One (node, controller) transition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// The successor.
    pub successor: Successor,
    /// Rear hip advance over the step, m.
    pub hip_advance: f32,
    /// First rear touchdown, relative to the rear hip at the starting apex, m.
    pub rear_foothold: Option<f32>,
    /// First front touchdown, relative to the rear hip at the starting apex, m.
    pub front_foothold: Option<f32>,
    /// Last rear touchdown of the step when the rear toe touched down more
    /// than once, m (as `rear_foothold`).
    pub rear_last_foothold: Option<f32>,
    /// The same for the front toe, m.
    pub front_last_foothold: Option<f32>,
    /// How many of the header's `samples` starts failed.
    pub failed_samples: u8,
    /// Largest deviation of the rear footholds (first and last) from the
    /// nominal's over the successful samples, m (0.255 means that much or
    /// more).
    pub rear_spread: f32,
    /// The same for the front foothold, m.
    pub front_spread: f32,
    /// The same for the hip advance, m.
    pub hip_spread: f32,
}

/// Spreads are stored in whole millimetres up to this.
pub const MAX_SPREAD_MM: u8 = u8::MAX;

/// A table checked once and read in place.
#[derive(Debug, Clone, Copy)]
pub struct MeshTable<'a> {
    header: TableHeader,
    nodes: &'a [u8],
    transitions: &'a [u8],
}

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320): the `crc`
/// crate's `CRC_32_ISO_HDLC`, table-driven, the table built at compile time.
pub fn crc32(bytes: &[u8]) -> u32 {
    const IEEE: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);
    IEEE.checksum(bytes)
}

fn i16_at(bytes: &[u8], at: usize) -> i16 {
    i16::from_le_bytes([bytes[at], bytes[at + 1]])
}

fn mm(v: i16) -> Option<f32> {
    (v != NO_FOOTHOLD).then_some(v as f32 / 1000.0)
}

impl<'a> MeshTable<'a> {
    /// Checks magic, the header ([`TableHeader::validate`]), lengths,
    /// checksum, every successor index and failure code, then borrows the
    /// table.
    pub fn parse(bytes: &'a [u8]) -> Result<MeshTable<'a>, SharedError> {
        if bytes.len() < 2 + 4 {
            return Err(SharedError::TableTruncated);
        }
        let header_len = u16::from_le_bytes([bytes[0], bytes[1]]) as usize;
        let body_end = bytes.len() - 4;
        if 2 + header_len > body_end {
            return Err(SharedError::TableTruncated);
        }
        let header_bytes = &bytes[2..2 + header_len];
        if header_bytes.len() < MAGIC.len() || header_bytes[..MAGIC.len()] != MAGIC {
            return Err(SharedError::TableBadMagic);
        }
        let (header, rest): (TableHeader, &[u8]) =
            postcard::take_from_bytes(header_bytes).map_err(|_| SharedError::TableHeader)?;
        header.validate()?;
        if !rest.is_empty() {
            return Err(SharedError::TableInconsistent(
                "the header length counts bytes after the header",
            ));
        }
        let n = header.node_count as usize;
        let c = header.controller_count as usize;
        let expected = 2 + header_len + n * NODE_RECORD_LEN + n * c * TRANSITION_RECORD_LEN + 4;
        if bytes.len() != expected {
            return Err(SharedError::TableLength {
                expected,
                found: bytes.len(),
            });
        }
        let stored = u32::from_le_bytes([
            bytes[body_end],
            bytes[body_end + 1],
            bytes[body_end + 2],
            bytes[body_end + 3],
        ]);
        let computed = crc32(&bytes[..body_end]);
        if stored != computed {
            return Err(SharedError::TableChecksum { stored, computed });
        }
        let nodes_start = 2 + header_len;
        let transitions_start = nodes_start + n * NODE_RECORD_LEN;
        let table = MeshTable {
            header,
            nodes: &bytes[nodes_start..transitions_start],
            transitions: &bytes[transitions_start..body_end],
        };
        for i in 0..n {
            if table.nodes[i * NODE_RECORD_LEN + 2 * STATE_DIM] & !NODE_FLAGS != 0 {
                return Err(SharedError::TableInconsistent("unknown node flags"));
            }
        }
        if !table.is_goal(header.limit_cycle_node as usize) {
            return Err(SharedError::TableInconsistent(NO_GOAL_AT_LIMIT_CYCLE));
        }
        for k in 0..n * c {
            let at = k * TRANSITION_RECORD_LEN;
            let s = u16::from_le_bytes([table.transitions[at], table.transitions[at + 1]]);
            if s < FAILED_BASE && s as usize >= n {
                return Err(SharedError::TableSuccessor);
            }
            if s >= FAILED_BASE && FailureCode::from_u8((s - FAILED_BASE) as u8).is_none() {
                return Err(SharedError::TableInconsistent("unknown failure code"));
            }
            if table.transitions[at + 8] > header.samples {
                return Err(SharedError::TableInconsistent(
                    "more failed samples than samples",
                ));
            }
        }
        Ok(table)
    }

    /// The header.
    pub fn header(&self) -> &TableHeader {
        &self.header
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.header.node_count as usize
    }

    /// Number of controllers per node.
    pub fn controller_count(&self) -> usize {
        self.header.controller_count as usize
    }

    /// The controllers the table was meshed over (the header's count names
    /// one; a table naming none is refused when parsed).
    pub fn controller_set(&self) -> crate::controller::ControllerSet {
        crate::controller::ControllerSet::from_len(self.controller_count())
            .unwrap_or(crate::controller::ControllerSet::Paper)
    }

    /// Node `i`'s state scaled by sigma (units of sigma): the space of eq. (1).
    pub fn scaled_state(&self, i: usize) -> [f32; STATE_DIM] {
        let at = i * NODE_RECORD_LEN;
        core::array::from_fn(|k| i16_at(self.nodes, at + 2 * k) as f32 / SCALE)
    }

    /// Node `i`'s apex state in SI units (to the table's resolution, sigma/1000).
    pub fn state(&self, i: usize) -> [f32; STATE_DIM] {
        let z = self.scaled_state(i);
        core::array::from_fn(|k| self.header.state_mean[k] + z[k] * self.header.sigma[k])
    }

    /// A state in the scaled space of eq. (1).
    pub fn scale(&self, state: &[f32; STATE_DIM]) -> [f32; STATE_DIM] {
        core::array::from_fn(|k| (state[k] - self.header.state_mean[k]) / self.header.sigma[k])
    }

    /// True when `node` is a verified goal ([`NODE_GOAL`]).
    pub fn is_goal(&self, node: usize) -> bool {
        self.nodes[node * NODE_RECORD_LEN + 2 * STATE_DIM] & NODE_GOAL != 0
    }

    /// The share of a transition's sampled starts that failed, 0..=1.
    pub fn risk(&self, t: &Transition) -> f32 {
        t.failed_samples as f32 / self.header.samples as f32
    }

    /// Transition of `node` under controller index `controller`.
    pub fn transition(&self, node: usize, controller: usize) -> Transition {
        let at = (node * self.controller_count() + controller) * TRANSITION_RECORD_LEN;
        let t = self.transitions;
        let s = u16::from_le_bytes([t[at], t[at + 1]]);
        Transition {
            // parse() refused unknown codes.
            successor: if s >= FAILED_BASE {
                Successor::Failed(
                    FailureCode::from_u8((s - FAILED_BASE) as u8).unwrap_or(FailureCode::Other),
                )
            } else {
                Successor::Node(s)
            },
            hip_advance: i16_at(t, at + 2) as f32 / 1000.0,
            rear_foothold: mm(i16_at(t, at + 4)),
            front_foothold: mm(i16_at(t, at + 6)),
            failed_samples: t[at + 8],
            rear_spread: t[at + 9] as f32 / 1000.0,
            front_spread: t[at + 10] as f32 / 1000.0,
            hip_spread: t[at + 11] as f32 / 1000.0,
            rear_last_foothold: mm(i16_at(t, at + 12)),
            front_last_foothold: mm(i16_at(t, at + 14)),
        }
    }

    /// The node nearest to `state` (SI units) by eq. (1), and its distance.
    /// A linear scan: the table lives in flash, no index is built.
    pub fn nearest(&self, state: &[f32; STATE_DIM]) -> (usize, f32) {
        let z = self.scale(state);
        let mut best = (0, f32::INFINITY);
        for i in 0..self.node_count() {
            let d = scaled_distance(&z, &self.scaled_state(i));
            if d < best.1 {
                best = (i, d);
            }
        }
        (best.0, libm::sqrtf(best.1))
    }
}

/// Squared Euclidean distance of two scaled states.
pub fn scaled_distance(a: &[f32; STATE_DIM], b: &[f32; STATE_DIM]) -> f32 {
    let mut s = 0.0;
    for k in 0..STATE_DIM {
        let d = a[k] - b[k];
        s += d * d;
    }
    s
}
