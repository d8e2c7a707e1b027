//! The mesh-table parser and what reads a parsed table.

use canid_firmware::planner::{GapTask, Planner, PlannerConfig};
use canid_shared::mesh_table::{crc32, MeshTable, Successor, STATE_DIM};

/// Parses the bytes as a mesh table after writing a valid CRC-32 over
/// them (else only the checksum test would be reached). A table that
/// parses must be usable: every node state finite, every successor a node,
/// the nearest node a node, and a plan across a gap (found or not) made of
/// the table's own controllers only (a paper-set table never yields fl+10).
pub fn table(data: &[u8]) {
    let mut bytes = data.to_vec();
    if bytes.len() >= 6 {
        let end = bytes.len() - 4;
        let crc = crc32(&bytes[..end]);
        bytes[end..].copy_from_slice(&crc.to_le_bytes());
    }
    let Ok(table) = MeshTable::parse(&bytes) else {
        return;
    };
    let n = table.node_count();
    for i in 0..n {
        assert!(table.state(i).iter().all(|v| v.is_finite()), "node {i}");
        for u in 0..table.controller_count() {
            if let Successor::Node(j) = table.transition(i, u).successor {
                assert!(usize::from(j) < n, "node {i}, controller {u}: {j}");
            }
        }
    }
    let (nearest, distance) = table.nearest(&[0.0; STATE_DIM]);
    assert!(nearest < n && !distance.is_nan(), "{nearest} {distance}");
    let mut planner: Box<Planner<256>> = Box::default();
    let gap = GapTask::new(0.3, 0.6);
    if let Ok(plan) = planner.plan(&table, nearest, &gap, &PlannerConfig::default()) {
        for step in &plan.steps {
            assert!(step.controller.index() < table.controller_count());
        }
    }
}
