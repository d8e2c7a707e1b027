//! The 4-DOF mesh of paper Sec. III-C: the apex map of [`StepMap`] under
//! the nine controllers of `results/4dof/controllers.json` as a
//! [`SectionMap`], meshed by the same Alg. 1 as the 8-DOF model
//! ([`crate::mesh::generate_from_seeds`]).
//!
//! Seeds (the paper: "the nine fixed points ... in addition to a failure
//! state"): every controller's converged fixed point, the nominal `L+0`
//! first (node 0). A controller whose Newton did not converge has no fixed
//! point and seeds nothing: its last iterate is not a state the robot
//! reaches, and the controller is still applied from every node. The
//! failure state is Alg. 1's absorbing [`Successor::Failed`].
//!
//! sigma of eq. (1): the spread of 200 seeded random walks of 20 steps from
//! the seeds ([`random_walk_scaling`]), fixed before meshing as for the
//! 8-DOF mesh (see [`crate::mesh::canid8`] for why not the mesh's own).

use super::control::Controller;
use super::model::Leg;
use super::section::{to_section, Section, StepMap, SECTION_DIM};
use super::simulation::{Failure, StepRecord};
use crate::mesh::walks::random_walk_scaling;
use crate::mesh::{generate_from_seeds, Mesh, Progress, SectionMap, Step};
use crate::MeshToolError;
use canid_shared::mesh_table::{FailureCode, Successor};
use serde::Serialize;
use std::path::Path;

/// The paper's d_thr for the 4-DOF mesh (Sec. III-C).
pub const PAPER_DISTANCE_THRESHOLD: f64 = 5e-3;
/// Our d_thr: the finest of 0.5, 0.3, 0.2, 0.1 whose mesh closes within
/// 30000 nodes (0.1 does not, nor the paper's 5e-3, which the growth from
/// 0.5 to 0.2 puts at tens of millions of nodes: docs/four-dof.md, "The
/// mesh").
pub const DISTANCE_THRESHOLD: f64 = 0.2;
/// The paper's node count (Sec. III-C).
pub const PAPER_NODE_COUNT: usize = 1720;
/// Random walks that fix sigma.
pub const SCALING_WALKS: usize = 200;
/// Steps per walk.
pub const SCALING_WALK_STEPS: usize = 20;

/// One of the nine controllers, as the mesh uses it.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshController {
    /// Its name in `controllers.json` (`L+10`).
    pub name: String,
    /// u.
    pub u: Controller,
    /// Its fixed point, where Newton converged.
    pub fixed_point: Option<Section>,
}

/// The 4-DOF apex map under a controller set.
#[derive(Debug, Clone)]
pub struct FourDofMap {
    /// Model, servo and tolerances.
    pub map: StepMap,
    /// The controllers, in the order of `controllers.json` (`L-20` .. `L+20`).
    pub controllers: Vec<MeshController>,
}

/// The stored failure code of a 4-DOF failure.
pub fn failure_code(f: &Failure) -> FailureCode {
    match f {
        Failure::ToeInGap { .. } => FailureCode::ToeInGap,
        Failure::BodyOnGround { .. } => FailureCode::BodyOnGround,
        Failure::PitchLimit { .. } => FailureCode::PitchLimit,
        Failure::NoApex => FailureCode::NoApex,
        Failure::NonFinite => FailureCode::NonFinite,
        Failure::EventStorm => FailureCode::EventStorm,
        Failure::SpineLimit { .. } | Failure::LegCollapsed { .. } | Failure::MissingFootfall => {
            FailureCode::Other
        }
    }
}

/// First and (where it touched down again) last touchdown of `leg`,
/// relative to the rear hip at the start apex (which a mesh step puts at 0).
pub fn footholds(step: &StepRecord, leg: Leg) -> (Option<f64>, Option<f64>) {
    let origin = step.start[0];
    let mut xs = step
        .touchdowns
        .iter()
        .filter(|t| t.leg == leg)
        .map(|t| t.x - origin);
    let first = xs.next();
    (first, xs.next_back())
}

/// The mesh's record of a simulated step.
pub fn mesh_step(step: &StepRecord) -> Step<SECTION_DIM> {
    let (rear, rear_last) = footholds(step, Leg::Rear);
    let (front, front_last) = footholds(step, Leg::Front);
    Step {
        end: to_section(&step.end),
        hip_advance: step.hip_advance(),
        footholds: [rear, front],
        last_footholds: [rear_last, front_last],
    }
}

impl SectionMap<SECTION_DIM> for FourDofMap {
    fn controller_count(&self) -> usize {
        self.controllers.len()
    }

    fn step(
        &self,
        start: &Section,
        controller: usize,
    ) -> Result<Result<Step<SECTION_DIM>, FailureCode>, MeshToolError> {
        let c = self
            .controllers
            .get(controller)
            .ok_or(MeshToolError::Internal(
                "a 4-DOF controller index beyond the set",
            ))?;
        Ok(match self.map.step(start, &c.u) {
            Ok(record) => Ok(mesh_step(&record)),
            Err(f) => Err(failure_code(&f)),
        })
    }
}

fn number(v: &serde_json::Value, key: &str) -> Result<f64, MeshToolError> {
    v.get(key)
        .and_then(serde_json::Value::as_f64)
        .ok_or_else(|| MeshToolError::FourDof(format!("controllers.json: no number {key}")))
}

fn controller_of(record: &serde_json::Value) -> Result<MeshController, MeshToolError> {
    let u = record
        .get("u")
        .ok_or_else(|| MeshToolError::FourDof("controllers.json: a controller without u".into()))?;
    let p = record.get("fixed_point").ok_or_else(|| {
        MeshToolError::FourDof("controllers.json: a controller without fixed_point".into())
    })?;
    let converged = record
        .get("fixed_point_converged")
        .and_then(serde_json::Value::as_bool)
        .unwrap_or(false);
    let fixed: Section = [
        number(p, "y1_m")?,
        number(p, "th2_rad")?,
        number(p, "th3_rad")?,
        number(p, "x1_dot_mps")?,
        number(p, "y1_dot_mps")?,
        number(p, "th2_dot_radps")?,
        number(p, "th3_dot_radps")?,
    ];
    Ok(MeshController {
        name: record
            .get("name")
            .and_then(serde_json::Value::as_str)
            .unwrap_or("?")
            .to_string(),
        u: Controller {
            rear_touchdown: number(u, "rear_touchdown")?,
            front_touchdown: number(u, "front_touchdown")?,
            k1: number(u, "k1")?,
            k2: number(u, "k2")?,
            t_switch: number(u, "t_switch")?,
            delta_theta: number(u, "delta_theta")?,
        },
        fixed_point: converged.then_some(fixed),
    })
}

/// The nine controllers of a `controllers.json`, in its order.
pub fn load_controllers(path: &Path) -> Result<Vec<MeshController>, MeshToolError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| MeshToolError::FourDof(format!("{}: {e}", path.display())))?;
    let json: serde_json::Value = serde_json::from_str(&text)?;
    json.get("controllers")
        .and_then(serde_json::Value::as_array)
        .ok_or_else(|| MeshToolError::FourDof(format!("{}: no controllers", path.display())))?
        .iter()
        .map(controller_of)
        .collect()
}

impl FourDofMap {
    /// The paper's model under the controllers of `controllers.json`.
    pub fn from_file(path: &Path) -> Result<FourDofMap, MeshToolError> {
        Ok(FourDofMap {
            map: StepMap::paper(),
            controllers: load_controllers(path)?,
        })
    }

    /// Index of the nominal controller (`L+0`).
    pub fn nominal_index(&self) -> Result<usize, MeshToolError> {
        self.controllers
            .iter()
            .position(|c| c.name == "L+0")
            .ok_or_else(|| MeshToolError::FourDof("no L+0 controller".into()))
    }

    /// The seeds: the converged fixed points, the nominal's first.
    pub fn seeds(&self) -> Result<Vec<Section>, MeshToolError> {
        let nominal = self.nominal_index()?;
        let mut order = vec![nominal];
        order.extend((0..self.controllers.len()).filter(|&i| i != nominal));
        Ok(order
            .into_iter()
            .filter_map(|i| self.controllers[i].fixed_point)
            .collect())
    }
}

/// What `four-dof mesh` reports (results/4dof/mesh.json).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshSummary {
    /// d_thr used.
    pub distance_threshold: f64,
    /// The paper's d_thr.
    pub paper_distance_threshold: f64,
    /// Node cap the run was given.
    pub max_nodes: usize,
    /// Nodes.
    pub nodes: usize,
    /// The paper's nodes.
    pub paper_nodes: usize,
    /// Controllers per node.
    pub controllers: Vec<String>,
    /// Names of the controllers whose fixed points seeded the mesh.
    pub seeded_by: Vec<String>,
    /// Names of the controllers without a fixed point (no seed).
    pub no_fixed_point: Vec<String>,
    /// Share of the transitions that fail.
    pub failure_fraction: f64,
    /// Failed transitions by cause.
    pub failures_by_cause: std::collections::BTreeMap<String, usize>,
    /// Nodes from which at least one controller does not fail.
    pub nodes_with_a_successful_transition: usize,
    /// Mean hip advance over the successful transitions, m.
    pub mean_hip_advance_m: f64,
    /// Steps simulated.
    pub simulated_steps: u64,
    /// Mean of the scaling.
    pub mean: [f64; SECTION_DIM],
    /// sigma of eq. (1) (random walks).
    pub sigma: [f64; SECTION_DIM],
    /// sigma over the mesh's own nodes (the paper's definition), for comparison.
    pub own_sigma: [f64; SECTION_DIM],
    /// Section coordinates' names.
    pub coordinates: [&'static str; SECTION_DIM],
}

/// The 4-DOF mesh and its summary.
pub fn mesh_four_dof(
    map: &FourDofMap,
    distance_threshold: f64,
    max_nodes: usize,
    progress: &dyn Progress,
) -> Result<(Mesh<SECTION_DIM>, MeshSummary), MeshToolError> {
    let seeds = map.seeds()?;
    if seeds.is_empty() {
        return Err(MeshToolError::FourDof(
            "no controller has a fixed point to seed the mesh".into(),
        ));
    }
    let (mean, sigma) = random_walk_scaling(map, &seeds, SCALING_WALKS, SCALING_WALK_STEPS)?;
    let mesh = generate_from_seeds(
        map,
        &seeds,
        distance_threshold,
        mean,
        sigma,
        max_nodes,
        0,
        progress,
    )?;
    let mut failures_by_cause = std::collections::BTreeMap::new();
    for t in &mesh.transitions {
        if let Successor::Failed(code) = t.successor {
            *failures_by_cause.entry(format!("{code:?}")).or_insert(0) += 1;
        }
    }
    let c = mesh.controller_count;
    let alive = (0..mesh.nodes.len())
        .filter(|&i| {
            mesh.transitions[i * c..(i + 1) * c]
                .iter()
                .any(|t| matches!(t.successor, Successor::Node(_)))
        })
        .count();
    let nominal = map.nominal_index()?;
    let mut seeded_by = vec![map.controllers[nominal].name.clone()];
    seeded_by.extend(
        map.controllers
            .iter()
            .enumerate()
            .filter(|(i, c)| *i != nominal && c.fixed_point.is_some())
            .map(|(_, c)| c.name.clone()),
    );
    let summary = MeshSummary {
        distance_threshold,
        paper_distance_threshold: PAPER_DISTANCE_THRESHOLD,
        max_nodes,
        nodes: mesh.nodes.len(),
        paper_nodes: PAPER_NODE_COUNT,
        controllers: map.controllers.iter().map(|c| c.name.clone()).collect(),
        seeded_by,
        no_fixed_point: map
            .controllers
            .iter()
            .filter(|c| c.fixed_point.is_none())
            .map(|c| c.name.clone())
            .collect(),
        failure_fraction: mesh.failure_fraction(),
        failures_by_cause,
        nodes_with_a_successful_transition: alive,
        mean_hip_advance_m: mesh.mean_hip_advance(),
        simulated_steps: mesh.simulated_steps,
        mean,
        sigma,
        own_sigma: mesh.own_sigma(),
        coordinates: super::section::SECTION_NAMES,
    };
    Ok((mesh, summary))
}
