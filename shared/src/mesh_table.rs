//! The compact mesh table (format version 1): what the planner needs of the
//! mesh (paper Alg. 1), laid out to be read in place from flash.
//!
//! Layout (all integers little-endian):
//!
//! | bytes | content |
//! | --- | --- |
//! | 2 | `h`, the length of the header |
//! | h | [`TableHeader`], postcard-encoded |
//! | 30 n | n node records: 15 x i16, the apex state scaled as `1000 (x - mean) / sigma` |
//! | 8 n c | n c transition records, node-major: successor u16, hip advance i16 (mm), rear and front foothold i16 (mm) |
//! | 4 | CRC-32 (IEEE) of everything before it |
//!
//! A successor `>= 0xFFF0` is a failure, `0xFFF0 + code` with the code of
//! [`FailureCode`]. Footholds are the first touchdown of each toe in the step,
//! relative to the rear hip at the step's starting apex; `i16::MIN` means the
//! toe did not touch down. Fixed-width records give random access without a
//! heap: [`MeshTable::parse`] checks the table once and then borrows it.

use crate::SharedError;
use serde::{Deserialize, Serialize};

/// Format version this build reads and writes.
pub const FORMAT_VERSION: u16 = 1;
/// Magic bytes at the start of every table.
pub const MAGIC: [u8; 8] = *b"CANIDMSH";
/// Apex-state components per node (the state without x1).
pub const STATE_DIM: usize = 15;
/// Bytes per node record.
pub const NODE_RECORD_LEN: usize = 2 * STATE_DIM;
/// Bytes per transition record.
pub const TRANSITION_RECORD_LEN: usize = 8;
/// Scaled-state units per sigma.
pub const SCALE: f32 = 1000.0;
/// The largest header the writer produces, bytes.
pub const MAX_HEADER_LEN: usize = 256;
/// The longest valid table of this format, bytes (65519 nodes of the
/// seven controllers, about 5.6 MB): hosts read no more of a table file
/// than this, so no valid table is refused and nothing else is read for
/// ever. (A board's flash budget, 512 KiB, is smaller: see the README.)
pub const MAX_TABLE_BYTES: usize = 2
    + MAX_HEADER_LEN
    + (FAILED_BASE as usize - 1)
        * (NODE_RECORD_LEN + crate::controller::CONTROLLERS.len() * TRANSITION_RECORD_LEN)
    + 4;
const FAILED_BASE: u16 = 0xFFF0;
const NO_FOOTHOLD: i16 = i16::MIN;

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
            15 => FailureCode::Other,
            _ => return None,
        })
    }
}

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
    /// Per-component sigma of eq. (1), over the mesh.
    pub sigma: [f32; STATE_DIM],
}

impl TableHeader {
    /// Checks that the header describes a table this build can use: its
    /// version, the counts, and every number the planner divides by or
    /// compares with. The one place these rules live: the reader
    /// ([`MeshTable::parse`]) and the writer ([`encode`]) both call it, and a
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
        if n >= FAILED_BASE as usize {
            return inconsistent("more nodes than the u16 successors can name (65520)");
        }
        if self.controller_count as usize != crate::controller::CONTROLLERS.len() {
            return inconsistent("controller count is not the seven controllers");
        }
        if self.limit_cycle_node as usize >= n {
            return inconsistent("the limit-cycle node is not a node");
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
}

/// A table checked once and read in place.
#[derive(Debug, Clone, Copy)]
pub struct MeshTable<'a> {
    header: TableHeader,
    nodes: &'a [u8],
    transitions: &'a [u8],
}

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320).
pub fn crc32(bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut t = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            t[i] = c;
            i += 1;
        }
        t
    };
    let mut c = !0u32;
    for b in bytes {
        c = TABLE[((c ^ *b as u32) & 0xFF) as usize] ^ (c >> 8);
    }
    !c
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
        let header: TableHeader =
            postcard::from_bytes(header_bytes).map_err(|_| SharedError::TableHeader)?;
        header.validate()?;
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
        for k in 0..n * c {
            let s = u16::from_le_bytes([
                table.transitions[k * TRANSITION_RECORD_LEN],
                table.transitions[k * TRANSITION_RECORD_LEN + 1],
            ]);
            if s < FAILED_BASE && s as usize >= n {
                return Err(SharedError::TableSuccessor);
            }
            if s >= FAILED_BASE && FailureCode::from_u8((s - FAILED_BASE) as u8).is_none() {
                return Err(SharedError::TableInconsistent("unknown failure code"));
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

/// Everything a table is made from (the mesh generator's output).
#[cfg(any(test, feature = "std"))]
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
}

#[cfg(any(test, feature = "std"))]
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
#[cfg(any(test, feature = "std"))]
pub fn encode(c: &TableContents) -> Result<Vec<u8>, SharedError> {
    let n = c.nodes.len();
    if n == 0 || n >= FAILED_BASE as usize || c.transitions.len() != n * c.controller_count as usize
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
    };
    header.validate()?;
    let mut buffer = [0u8; MAX_HEADER_LEN];
    let header_bytes: &[u8] =
        postcard::to_slice(&header, &mut buffer).map_err(|_| SharedError::TableHeader)?;
    let mut out = Vec::with_capacity(2 + header_bytes.len() + n * (NODE_RECORD_LEN + 8 * 7) + 4);
    out.extend_from_slice(&(header_bytes.len() as u16).to_le_bytes());
    out.extend_from_slice(header_bytes);
    for node in &c.nodes {
        for k in 0..STATE_DIM {
            let z = (node[k] - c.state_mean[k] as f64) / c.sigma[k] as f64 * SCALE as f64;
            out.extend_from_slice(&to_i16(z)?.to_le_bytes());
        }
    }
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
    }
    let crc = crc32(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> TableContents {
        let t = |s: Successor, adv: f32| Transition {
            successor: s,
            hip_advance: adv,
            rear_foothold: Some(0.25),
            front_foothold: None,
        };
        // Seven controllers (as every table has); the last five of each node
        // repeat u1's step.
        let mut transitions = vec![
            t(Successor::Node(1), 0.5),
            t(Successor::Failed(FailureCode::PitchLimit), 0.0),
        ];
        transitions.extend([t(Successor::Node(1), 0.5); 5]);
        transitions.extend([t(Successor::Node(0), 0.52), t(Successor::Node(1), -0.01)]);
        transitions.extend([t(Successor::Node(0), 0.52); 5]);
        TableContents {
            nodes: vec![[0.0; STATE_DIM], [0.5; STATE_DIM]],
            transitions,
            controller_count: 7,
            limit_cycle_node: 0,
            distance_threshold: 0.5,
            mean_hip_advance: 0.5,
            state_mean: [0.25; STATE_DIM],
            sigma: [0.5; STATE_DIM],
        }
    }

    #[test]
    fn crc32_matches_the_ieee_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn round_trip_and_fixed_bytes() {
        let bytes = encode(&small()).unwrap();
        // Frozen format: the header, the first node record, the first
        // transition record and the length.
        assert_eq!(&bytes[2..12], b"CANIDMSH\x01\x02");
        let header_len = u16::from_le_bytes([bytes[0], bytes[1]]) as usize;
        let node0 = &bytes[2 + header_len..2 + header_len + 4];
        assert_eq!(node0, &[0x0C, 0xFE, 0x0C, 0xFE]); // -500 = 0xFE0C
        let tr0 = 2 + header_len + 2 * NODE_RECORD_LEN;
        assert_eq!(
            &bytes[tr0..tr0 + 8],
            &[1, 0, 0xF4, 0x01, 0xFA, 0x00, 0x00, 0x80]
        );
        assert_eq!(bytes.len(), 2 + header_len + 2 * 30 + 14 * 8 + 4);
        let t = MeshTable::parse(&bytes).unwrap();
        assert_eq!(t.node_count(), 2);
        assert_eq!(t.state(1)[3], 0.5);
        assert_eq!(
            t.transition(0, 1).successor,
            Successor::Failed(FailureCode::PitchLimit)
        );
        assert_eq!(t.transition(1, 0).successor, Successor::Node(0));
        assert_eq!(t.transition(1, 1).hip_advance, -0.01);
        assert_eq!(t.transition(0, 0).rear_foothold, Some(0.25));
        assert_eq!(t.transition(0, 0).front_foothold, None);
        assert_eq!(t.nearest(&[0.4; STATE_DIM]).0, 1);
    }

    #[test]
    fn corrupt_truncated_and_foreign_tables_are_refused() {
        let good = encode(&small()).unwrap();
        let mut flipped = good.clone();
        flipped[40] ^= 0x10;
        assert!(matches!(
            MeshTable::parse(&flipped),
            Err(SharedError::TableChecksum { .. })
        ));
        assert!(matches!(
            MeshTable::parse(&good[..good.len() - 9]),
            Err(SharedError::TableLength { .. })
        ));
        assert_eq!(
            MeshTable::parse(&good[..3]).err(),
            Some(SharedError::TableTruncated)
        );
        assert_eq!(
            MeshTable::parse(&[]).err(),
            Some(SharedError::TableTruncated)
        );
        let mut foreign = good.clone();
        foreign[2] = b'X';
        assert_eq!(
            MeshTable::parse(&foreign).err(),
            Some(SharedError::TableBadMagic)
        );
        // A version this build does not read, with a valid checksum.
        let mut future = good.clone();
        future[10] = 2;
        let end = future.len() - 4;
        let crc = crc32(&future[..end]);
        future[end..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(
            MeshTable::parse(&future).err(),
            Some(SharedError::TableVersion {
                found: 2,
                supported: 1
            })
        );
        // A successor beyond the nodes, with a valid checksum.
        let mut dangling = good;
        let header_len = u16::from_le_bytes([dangling[0], dangling[1]]) as usize;
        let tr0 = 2 + header_len + 2 * NODE_RECORD_LEN;
        dangling[tr0] = 9;
        let end = dangling.len() - 4;
        let crc = crc32(&dangling[..end]);
        dangling[end..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(
            MeshTable::parse(&dangling).err(),
            Some(SharedError::TableSuccessor)
        );
    }

    /// A table with `edit` applied to the header of a good one, its CRC
    /// valid: what a generator with a bug (or a forger) could write.
    fn forged(edit: impl Fn(&mut TableHeader)) -> Vec<u8> {
        let good = encode(&small()).unwrap();
        let header_len = u16::from_le_bytes([good[0], good[1]]) as usize;
        let mut header: TableHeader = postcard::from_bytes(&good[2..2 + header_len]).unwrap();
        edit(&mut header);
        let mut buffer = [0u8; MAX_HEADER_LEN];
        let header_bytes = postcard::to_slice(&header, &mut buffer).unwrap();
        let mut body = good[2 + header_len..good.len() - 4].to_vec();
        // A different controller count: as many transition records as it says.
        let n = header.node_count as usize;
        let c = header.controller_count as usize;
        body.resize(n * NODE_RECORD_LEN + n * c * TRANSITION_RECORD_LEN, 0);
        let mut out = (header_bytes.len() as u16).to_le_bytes().to_vec();
        out.extend_from_slice(header_bytes);
        out.extend_from_slice(&body);
        let crc = crc32(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    #[test]
    fn tables_with_impossible_headers_are_refused_with_the_reason() {
        assert!(MeshTable::parse(&forged(|_| {})).is_ok());
        type Edit = fn(&mut TableHeader);
        let cases: [(&str, Edit); 17] = [
            // Found by the table fuzzer: a finite sigma so large that the
            // node states (mean + 32.767 sigma at most) overflow to inf.
            ("sigma overflowing the states", |h| h.sigma[5] = 3e37),
            ("mean and sigma overflowing the states", |h| {
                h.state_mean[5] = 3.0e38;
                h.sigma[5] = 2.0e37;
            }),
            ("sigma subnormal", |h| h.sigma[7] = 1e-40),
            ("sigma 0", |h| h.sigma[3] = 0.0),
            ("sigma NaN", |h| h.sigma[0] = f32::NAN),
            ("sigma negative", |h| h.sigma[14] = -0.5),
            ("sigma infinite", |h| h.sigma[1] = f32::INFINITY),
            ("d_thr NaN", |h| h.distance_threshold = f32::NAN),
            ("d_thr inf", |h| h.distance_threshold = f32::INFINITY),
            ("d_thr 0", |h| h.distance_threshold = 0.0),
            ("d_thr negative", |h| h.distance_threshold = -1.0),
            ("mu 0", |h| h.mean_hip_advance = 0.0),
            ("mu NaN", |h| h.mean_hip_advance = f32::NAN),
            ("mu negative", |h| h.mean_hip_advance = -0.4),
            ("mean NaN", |h| h.state_mean[2] = f32::NAN),
            ("8 controllers", |h| h.controller_count = 8),
            ("6 controllers", |h| h.controller_count = 6),
        ];
        for (what, edit) in cases {
            match MeshTable::parse(&forged(edit)) {
                Err(e @ SharedError::TableInconsistent(_)) => {
                    assert!(e.to_string().contains("inconsistent"), "{what}: {e}")
                }
                other => panic!("{what}: {other:?}"),
            }
        }
    }

    #[test]
    fn unknown_failure_codes_are_refused() {
        let good = encode(&small()).unwrap();
        let header_len = u16::from_le_bytes([good[0], good[1]]) as usize;
        let tr1 = 2 + header_len + 2 * NODE_RECORD_LEN + TRANSITION_RECORD_LEN;
        // Transition (0, 1) is a failure (0xFFF0 + 2): make its code 9.
        assert_eq!(&good[tr1..tr1 + 2], &[0xF2, 0xFF]);
        let mut bad = good;
        bad[tr1] = 0xF9;
        let end = bad.len() - 4;
        let crc = crc32(&bad[..end]);
        bad[end..].copy_from_slice(&crc.to_le_bytes());
        assert!(
            matches!(
                MeshTable::parse(&bad),
                Err(SharedError::TableInconsistent(_))
            ),
            "{:?}",
            MeshTable::parse(&bad).map(|t| t.transition(0, 1))
        );
    }

    #[test]
    fn the_writer_refuses_what_the_reader_would() {
        let mut c = small();
        c.sigma[4] = 0.0;
        assert!(matches!(encode(&c), Err(SharedError::TableInconsistent(_))));
    }

    #[test]
    fn the_longest_valid_table_is_within_the_read_limit() {
        let bytes = encode(&small()).unwrap();
        let header_len = u16::from_le_bytes([bytes[0], bytes[1]]) as usize;
        assert!(header_len <= MAX_HEADER_LEN);
        // 65519 nodes of seven controllers: 86 bytes each.
        assert_eq!(MAX_TABLE_BYTES, 2 + 256 + 65_519 * 86 + 4);
    }

    #[test]
    fn values_outside_the_fixed_point_range_are_refused() {
        let mut c = small();
        c.nodes[1][0] = 1e6;
        assert_eq!(encode(&c).err(), Some(SharedError::TableValueRange));
    }
}
