//! The 4-DOF forms of `mesh` and `sweep` (paper Sec. III-C/D).

use canid_mesh_tables::four_dof::mesh::{mesh_four_dof, FourDofMap};
use canid_mesh_tables::MeshToolError;
use std::path::Path;

/// The 4-DOF mesh's default node cap (see the README for why it is needed).
pub const MAX_NODES: usize = 30_000;

/// `mesh --model 4dof`: Alg. 1 from the controllers' fixed points; writes
/// the summary JSON (no wall times in it, so it regenerates byte for byte).
pub fn mesh(
    dthr: f64,
    max_nodes: usize,
    controllers: &Path,
    out: &Path,
) -> Result<(), MeshToolError> {
    if max_nodes == 0 {
        return Err(MeshToolError::Argument(
            "--max-nodes 0: must be at least 1".into(),
        ));
    }
    let map = FourDofMap::from_file(controllers)?;
    let start = std::time::Instant::now();
    let (_, summary) = mesh_four_dof(&map, dthr, max_nodes, &())?;
    let wall = start.elapsed().as_secs_f64();
    canid_host_sim::say!(
        "4-DOF mesh, d_thr {dthr}: {} nodes (paper {}), seeds {:?}, {:.1}% of transitions fail, {} nodes with a successful transition, {} steps in {wall:.1} s on {} threads",
        summary.nodes,
        summary.paper_nodes,
        summary.seeded_by,
        100.0 * summary.failure_fraction,
        summary.nodes_with_a_successful_transition,
        summary.simulated_steps,
        rayon::current_num_threads()
    );
    super::write_json(out, &summary)?;
    canid_host_sim::say!("wrote {}", out.display());
    Ok(())
}
