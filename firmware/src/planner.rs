//! A* over the mesh (paper Sec. II-B and IV-D, Alg. 2, eqs. 29-30), with
//! bounded memory: the one planner the firmware and the sweep tools share.
//!
//! A search node is a mesh node reached at a hip position (relative to the
//! rear hip at the start apex) by a controller sequence. Children whose step
//! fails or puts a foothold in the gap are pruned. Step cost (eq. 29):
//! `g = g_parent + 1 + alpha / dx_gap`, `dx_gap` the least distance of the
//! step's footholds to a gap edge. Heuristic (eq. 30): `beta` times the scaled
//! distance to the limit-cycle node, plus `(x_far - x1) / mu_dx` while the hip
//! is short of the far edge. With the paper's beta = 4 the heuristic is not
//! admissible: plans are short rather than optimal (as in the paper).
//!
//! The goal: the rear hip past the far edge, on a node within the table's
//! d_thr of the limit-cycle node. CLOSED holds (node, hip position in 1 cm
//! bins): two sequences that reach the same node at the same place are one.

use canid_shared::mesh_table::{scaled_distance, MeshTable, Successor, STATE_DIM};
use canid_shared::ControllerId;
use core::fmt;
use heapless::binary_heap::{BinaryHeap, Min};
use heapless::index_set::FnvIndexSet;
use heapless::Vec;

/// Longest plan, steps.
pub const MAX_PLAN_STEPS: usize = 32;

/// A gap to cross, relative to the rear hip at the start apex, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapTask {
    /// Near edge.
    pub near_edge: f32,
    /// Far edge (near edge + width).
    pub far_edge: f32,
}

/// Planner weights and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerConfig {
    /// alpha of eq. (29).
    pub alpha: f32,
    /// beta of eq. (30).
    pub beta: f32,
    /// mu_dx of eq. (30), m; `None`: the table's mean hip advance.
    pub mean_advance: Option<f32>,
    /// Plans longer than this are not searched.
    pub max_steps: usize,
    /// Goal: within this scaled distance of the limit-cycle node; `None`:
    /// the table's d_thr.
    pub goal_radius: Option<f32>,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            alpha: 1.0,
            beta: 4.0,
            mean_advance: None,
            max_steps: 24,
            goal_radius: None,
        }
    }
}

/// Why there is no plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoPlan {
    /// Every sequence within the step limit fails or lands in the gap.
    Infeasible,
    /// The search ran out of its bounded memory first.
    SearchMemoryExhausted,
    /// The start node index is not in the table.
    BadStart,
}

impl fmt::Display for NoPlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NoPlan::Infeasible => write!(f, "no controller sequence crosses the gap"),
            NoPlan::SearchMemoryExhausted => write!(f, "search memory exhausted"),
            NoPlan::BadStart => write!(f, "start node not in the mesh"),
        }
    }
}

/// One planned step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedStep {
    /// The controller.
    pub controller: ControllerId,
    /// Predicted footholds [rear, front], relative to the start rear hip, m.
    pub footholds: [Option<f32>; 2],
    /// Predicted rear hip position at the step's end apex, m.
    pub hip_after: f32,
}

/// A plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The steps, in order.
    pub steps: Vec<PlannedStep, MAX_PLAN_STEPS>,
    /// Least predicted foothold distance to a gap edge, m.
    pub min_clearance: f32,
    /// Path cost g of the goal.
    pub cost: f32,
    /// Search nodes expanded.
    pub expanded: u32,
}

#[derive(Debug, Clone, Copy)]
struct SearchNode {
    node: u16,
    parent: u16,
    controller: u8,
    steps: u8,
    hip: f32,
    g: f32,
    footholds: [Option<f32>; 2],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct OpenEntry {
    // f >= 0, so its bits order like the value.
    f_bits: u32,
    index: u16,
}

/// The A* planner with room for `N` search nodes (`N` a power of two).
pub struct Planner<const N: usize> {
    pool: Vec<SearchNode, N>,
    open: BinaryHeap<OpenEntry, Min, N>,
    closed: FnvIndexSet<(u16, i32), N>,
}

impl<const N: usize> Default for Planner<N> {
    fn default() -> Self {
        Self::new()
    }
}

const ROOT: u16 = u16::MAX;

fn clearance(footholds: &[Option<f32>; 2], gap: &GapTask) -> f32 {
    let mut d = f32::INFINITY;
    for x in footholds.iter().flatten() {
        d = d
            .min(libm::fabsf(x - gap.near_edge))
            .min(libm::fabsf(x - gap.far_edge));
    }
    d
}

fn in_gap(footholds: &[Option<f32>; 2], gap: &GapTask) -> bool {
    footholds
        .iter()
        .flatten()
        .any(|x| *x >= gap.near_edge && *x < gap.far_edge)
}

impl<const N: usize> Planner<N> {
    /// An empty planner.
    pub const fn new() -> Self {
        Planner {
            pool: Vec::new(),
            open: BinaryHeap::new(),
            closed: FnvIndexSet::new(),
        }
    }

    fn heuristic(
        &self,
        z: &[f32; STATE_DIM],
        goal: &[f32; STATE_DIM],
        hip: f32,
        gap: &GapTask,
        beta: f32,
        mu: f32,
    ) -> f32 {
        let mut h = beta * libm::sqrtf(scaled_distance(z, goal));
        if hip < gap.far_edge {
            h += (gap.far_edge - hip) / mu;
        }
        h
    }

    /// Plans from mesh node `start` across `gap`.
    pub fn plan(
        &mut self,
        table: &MeshTable<'_>,
        start: usize,
        gap: &GapTask,
        config: &PlannerConfig,
    ) -> Result<Plan, NoPlan> {
        if start >= table.node_count() {
            return Err(NoPlan::BadStart);
        }
        self.pool.clear();
        self.open.clear();
        self.closed.clear();
        let header = table.header();
        let goal_node = header.limit_cycle_node as usize;
        let goal_z = table.scaled_state(goal_node);
        let radius = config.goal_radius.unwrap_or(header.distance_threshold);
        let radius2 = radius * radius;
        let mu = config
            .mean_advance
            .unwrap_or(header.mean_hip_advance)
            .max(1e-3);
        let controllers = table.controller_count();
        let root = SearchNode {
            node: start as u16,
            parent: ROOT,
            controller: 0,
            steps: 0,
            hip: 0.0,
            g: 0.0,
            footholds: [None, None],
        };
        let h0 = self.heuristic(
            &table.scaled_state(start),
            &goal_z,
            0.0,
            gap,
            config.beta,
            mu,
        );
        self.pool
            .push(root)
            .map_err(|_| NoPlan::SearchMemoryExhausted)?;
        self.open
            .push(OpenEntry {
                f_bits: h0.max(0.0).to_bits(),
                index: 0,
            })
            .map_err(|_| NoPlan::SearchMemoryExhausted)?;
        let mut expanded = 0u32;
        while let Some(entry) = self.open.pop() {
            let current = self.pool[entry.index as usize];
            let key = (current.node, libm::roundf(current.hip * 100.0) as i32);
            if self.closed.contains(&key) {
                continue; // a stale duplicate
            }
            self.closed
                .insert(key)
                .map_err(|_| NoPlan::SearchMemoryExhausted)?;
            let z = table.scaled_state(current.node as usize);
            if current.hip >= gap.far_edge && scaled_distance(&z, &goal_z) <= radius2 {
                return Ok(self.unwind(entry.index, gap, expanded, current.g));
            }
            expanded += 1;
            if current.steps as usize >= config.max_steps.min(MAX_PLAN_STEPS) {
                continue;
            }
            for u in 0..controllers {
                let t = table.transition(current.node as usize, u);
                let Successor::Node(next) = t.successor else {
                    continue;
                };
                let footholds = [
                    t.rear_foothold.map(|x| x + current.hip),
                    t.front_foothold.map(|x| x + current.hip),
                ];
                if in_gap(&footholds, gap) {
                    continue;
                }
                let hip = current.hip + t.hip_advance;
                if self
                    .closed
                    .contains(&(next, libm::roundf(hip * 100.0) as i32))
                {
                    continue;
                }
                let dx = clearance(&footholds, gap).max(1e-3);
                let g = current.g + 1.0 + config.alpha / dx;
                let h = self.heuristic(
                    &table.scaled_state(next as usize),
                    &goal_z,
                    hip,
                    gap,
                    config.beta,
                    mu,
                );
                let index = self.pool.len() as u16;
                self.pool
                    .push(SearchNode {
                        node: next,
                        parent: entry.index,
                        controller: u as u8,
                        steps: current.steps + 1,
                        hip,
                        g,
                        footholds,
                    })
                    .map_err(|_| NoPlan::SearchMemoryExhausted)?;
                self.open
                    .push(OpenEntry {
                        f_bits: (g + h).max(0.0).to_bits(),
                        index,
                    })
                    .map_err(|_| NoPlan::SearchMemoryExhausted)?;
            }
        }
        Err(NoPlan::Infeasible)
    }

    fn unwind(&self, mut index: u16, gap: &GapTask, expanded: u32, cost: f32) -> Plan {
        let mut reversed: Vec<PlannedStep, MAX_PLAN_STEPS> = Vec::new();
        let mut min_clearance = f32::INFINITY;
        while index != ROOT {
            let n = self.pool[index as usize];
            if n.parent == ROOT {
                break;
            }
            min_clearance = min_clearance.min(clearance(&n.footholds, gap));
            // Plans are at most MAX_PLAN_STEPS long by construction.
            let _ = reversed.push(PlannedStep {
                controller: ControllerId::new(n.controller).unwrap_or(ControllerId::PRIMARY),
                footholds: n.footholds,
                hip_after: n.hip,
            });
            index = n.parent;
        }
        let mut steps = Vec::new();
        for s in reversed.iter().rev() {
            let _ = steps.push(*s);
        }
        Plan {
            steps,
            min_clearance,
            cost,
            expanded,
        }
    }
}
