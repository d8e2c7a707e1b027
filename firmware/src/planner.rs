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
//! Beyond the paper ([`PlannerConfig::default`]; [`PlannerConfig::paper`]
//! is the paper's algorithm as it is), the planner uses what the table
//! knows of its own error (format v2):
//! * a transition whose sampled starts failed in more than `max_risk` of
//!   the cases is pruned, and the step cost adds `risk_weight` times its
//!   failure share;
//! * footholds count in their worst case: each is an interval, the nominal
//!   plus and minus its stored spread and a `margin`, which must clear the
//!   gap, and `dx_gap` is that interval's distance to the nearest edge;
//! * the step cost adds `hip_spread_weight` times the transition's
//!   hip-advance spread: a step whose end apex moves over its cell moves
//!   every later foothold with it, which no single step's foothold
//!   interval shows (plans through steps with wide hip spreads were the
//!   far gaps' falls: docs/planner.md, "The hip-spread cost");
//! * the goal is a node verified offline to keep bounding under u1 from
//!   every start of its cell ([`canid_shared::mesh_table::NODE_GOAL`]);
//! * a [`GapTask`] may hold the gap after the next one as well: footholds
//!   must clear both, `dx_gap` is the distance to the nearest edge of
//!   either, and `x_far` is the last one's far edge.
//!
//! CLOSED holds (node, hip position in 1 cm bins): two sequences that reach
//! the same node at the same place are one. With a
//! [`PlannerConfig::sequence_rule`] that is no longer exact: a (node, hip)
//! first closed by a path with the rule's `after` among its last steps stays closed to a
//! later path that would allow its `then`, so a search may miss a plan
//! ([`NoPlan::Infeasible`]) or return a costlier one. Keying CLOSED by the
//! rule's state too would be exact, and enlarges the search: measured with
//! the rule's window at two steps, it found a few more plans and ran out
//! of search memory in many more searches, more so at the board's 2048
//! nodes (docs/planner.md, "A*"); a window of three has more states to key.
//!
//! The search runs over any [`PlanGraph`]: the firmware's mesh table and
//! the offline 4-DOF mesh. [`CostTerms`] picks the cost: eqs. (29-30) of
//! the 8-DOF study (with the risk terms above), or the 4-DOF study's eqs.
//! (10-13) with its goal [`Goal::Crossed`] ([`PlannerConfig::four_dof`]).

pub use crate::gap_task::{Gap, GapTask, MAX_GAPS};
use crate::plan_graph::PlanGraph;
use crate::sequences::ControllerMask;
pub use crate::sequences::{SequenceRule, BASIN_FALLS, FL5_AFTER_FL10, RECENT_STEPS};
use canid_shared::mesh_table::{Successor, Transition};
use canid_shared::ControllerId;
use core::fmt;
use heapless::binary_heap::{BinaryHeap, Min};
use heapless::index_set::FnvIndexSet;
use heapless::Vec;

/// Longest plan, steps.
pub const MAX_PLAN_STEPS: usize = 32;

/// Where a plan may end (always with the rear hip past the far edge).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Goal {
    /// The paper's: within the goal radius of the limit-cycle node.
    NearLimitCycle,
    /// A node verified to keep bounding under u1 (the table's goal flag).
    Verified,
    /// The 4-DOF study's (Sec. III-C, "leaping over a gap"): the last
    /// step's rear foothold is past the far edge, so both toes are across,
    /// at a goal node of the graph ([`PlanGraph::is_goal`]: for the 4-DOF
    /// mesh, one the nominal controller keeps bounding from).
    Crossed,
}

/// Which cost terms A* adds up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CostTerms {
    /// The 8-DOF study's eqs. (29-30): `g += 1 + alpha / dx_gap (+ risk)`,
    /// `h = beta * distance to the limit cycle + (x_far - x1) / mu_dx`.
    Eq29And30,
    /// The 4-DOF study's eqs. (10-13): `g += 1 / min(d_rg, d_fg)` (eq. 13,
    /// the least distance of the step's footholds to a gap edge: eqs. 10-11
    /// with d_g the nearer edge), `h = 1 / d_f` (eq. 12, d_f the front
    /// foothold's distance from the start; 0 before the first step).
    Eq10To13,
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
    /// For [`Goal::NearLimitCycle`]: within this scaled distance of the
    /// limit-cycle node; `None`: the table's d_thr.
    pub goal_radius: Option<f32>,
    /// Where a plan may end.
    pub goal: Goal,
    /// Step cost per unit of a transition's failure share (0: ignore risk).
    pub risk_weight: f32,
    /// Transitions that failed from more than this share of their sampled
    /// starts are pruned (1: none).
    pub max_risk: f32,
    /// Take each foothold's stored spread into account.
    pub use_spread: bool,
    /// Extra clearance around every foothold, m.
    pub margin: f32,
    /// Step cost per metre of a transition's hip-advance spread: a step
    /// whose end apex moves a lot over its cell moves every later foothold
    /// with it (0: ignore).
    pub hip_spread_weight: f32,
    /// The cost terms.
    pub costs: CostTerms,
    /// A controller not planned soon after another (beyond the paper;
    /// `None`: any sequence). See [`FL5_AFTER_FL10`].
    pub sequence_rule: Option<SequenceRule>,
    /// Controller sequences (mesh-table indices, at most
    /// [`RECENT_STEPS`] + 1 long) the planner does not complete, counting
    /// the steps run before the search (beyond the paper; empty: any).
    /// See [`BASIN_FALLS`].
    pub forbidden_sequences: &'static [&'static [u8]],
}

/// The risk-aware planner's extra clearance around every foothold, m.
///
/// Why 2 cm: with `fl+10` in the table, replanning at 1 cm landed a rear
/// toe in the gap (a step its cell mispredicts by more than a centimetre).
/// Chosen on the sweep's grid from 1, 1.5, 2, 2.5 and 3 cm: the smallest
/// with the widest guaranteed width; the paper's table crosses the same grid
/// cases at 1 and 2 cm. The figures: docs/planner.md, "The foothold
/// margin: 2 cm".
pub const MARGIN: f32 = 0.02;

impl Default for PlannerConfig {
    /// The risk-aware planner (beyond the paper).
    fn default() -> Self {
        PlannerConfig {
            risk_weight: 10.0,
            max_risk: 0.25,
            use_spread: true,
            margin: MARGIN,
            hip_spread_weight: 50.0,
            goal: Goal::Verified,
            sequence_rule: Some(FL5_AFTER_FL10),
            forbidden_sequences: BASIN_FALLS,
            ..PlannerConfig::paper()
        }
    }
}

impl PlannerConfig {
    /// The paper's planner: eqs. (29-30) on the nominal transitions, the
    /// goal near the limit cycle.
    pub const fn paper() -> PlannerConfig {
        PlannerConfig {
            alpha: 1.0,
            beta: 4.0,
            mean_advance: None,
            max_steps: 24,
            goal_radius: None,
            goal: Goal::NearLimitCycle,
            risk_weight: 0.0,
            max_risk: 1.0,
            use_spread: false,
            margin: 0.0,
            hip_spread_weight: 0.0,
            costs: CostTerms::Eq29And30,
            sequence_rule: None,
            forbidden_sequences: &[],
        }
    }

    /// The 4-DOF study's planner (Sec. III-C): eqs. (10-13) on the nominal
    /// transitions, the goal both toes across the gap.
    pub const fn four_dof() -> PlannerConfig {
        PlannerConfig {
            max_steps: 24,
            goal: Goal::Crossed,
            costs: CostTerms::Eq10To13,
            ..PlannerConfig::paper()
        }
    }
}

/// Why there is no plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoPlan {
    /// Every sequence within the step limit fails or lands in the gap (or,
    /// with a sequence rule, none the search tried: see the module docs).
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

/// One planned step (`C`: how the mesh names a controller).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedStep<C = ControllerId> {
    /// The controller.
    pub controller: C,
    /// Predicted footholds [rear, front], relative to the start rear hip, m.
    pub footholds: [Option<f32>; 2],
    /// Predicted rear hip position at the step's end apex, m.
    pub hip_after: f32,
}

/// A plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan<C = ControllerId> {
    /// The steps, in order.
    pub steps: Vec<PlannedStep<C>, MAX_PLAN_STEPS>,
    /// Least predicted foothold distance to a gap edge, m: in the worst
    /// case of the stored spreads and the margin when the planner uses them.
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
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct OpenEntry {
    // f >= 0, so its bits order like the value.
    f_bits: u32,
    index: u16,
}

/// The A* planner with room for `N` search nodes (`N` a power of two).
pub struct Planner<const N: usize> {
    /// The controllers of the last [`RECENT_STEPS`] steps run before the
    /// search, the last first (`u8::MAX`: none known).
    recent: [u8; RECENT_STEPS],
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

/// A foothold as the interval it may fall in, relative to the start, m.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Interval {
    low: f32,
    high: f32,
}

/// Where the toes of transition `t` may touch down, taken from hip position
/// `hip`: one interval per toe, widened by its spread (when used) and the
/// margin.
///
/// A toe that touched down more than once in the step gets the hull of its
/// first and its last touchdown. The table keeps only those two
/// ([`Transition::rear_last_foothold`]), and a toe may touch down three or
/// more times in one step (a long step of u1's fast irregular bound, or a
/// maneuver that skips an apex, has up to three front touchdowns): the
/// ones between lie between them, as the toes only move forward from one
/// touchdown to the next, and the planner must not take the ground between
/// as clear. Measured on the sweep: the small gaps the extended set lost
/// were such middle touchdowns (docs/sweep.md, "What is still lost").
fn foothold_intervals(t: &Transition, hip: f32, config: &PlannerConfig) -> [Option<Interval>; 2] {
    let spread = |s: f32| if config.use_spread { s } else { 0.0 };
    let hull = |first: Option<f32>, last: Option<f32>, s: f32| {
        first.map(|first| {
            let last = last.unwrap_or(first);
            let w = spread(s) + config.margin;
            Interval {
                low: first.min(last) + hip - w,
                high: first.max(last) + hip + w,
            }
        })
    };
    [
        hull(t.rear_foothold, t.rear_last_foothold, t.rear_spread),
        hull(t.front_foothold, t.front_last_foothold, t.front_spread),
    ]
}

/// Least distance of the footholds' intervals to an edge of any of the
/// task's gaps, m.
fn clearance(footholds: &[Option<Interval>], task: &GapTask) -> f32 {
    let mut d = f32::INFINITY;
    for gap in task.gaps() {
        for f in footholds.iter().flatten() {
            let below = gap.near_edge - f.high;
            let above = f.low - gap.far_edge;
            d = d.min(if below >= 0.0 { below } else { above.max(0.0) });
        }
    }
    d
}

/// True when a foothold's interval overlaps one of the task's gaps
/// `[near, far)`.
fn in_gap(footholds: &[Option<Interval>], task: &GapTask) -> bool {
    task.gaps().iter().any(|gap| {
        footholds
            .iter()
            .flatten()
            .any(|f| f.high >= gap.near_edge && f.low < gap.far_edge)
    })
}

impl<const N: usize> Planner<N> {
    /// An empty planner.
    pub const fn new() -> Self {
        Planner {
            recent: [u8::MAX; RECENT_STEPS],
            pool: Vec::new(),
            open: BinaryHeap::new(),
            closed: FnvIndexSet::new(),
        }
    }

    /// Tells the next searches which controllers ran in the last
    /// [`RECENT_STEPS`] steps (the last first; `u8::MAX` where none is
    /// known), for [`PlannerConfig::sequence_rule`]. It holds until set
    /// again: every [`Planner::plan`] reads it.
    pub fn set_recent_controllers(&mut self, recent: [u8; RECENT_STEPS]) {
        self.recent = recent;
    }

    /// The controllers of the [`RECENT_STEPS`] steps before search node
    /// `n`, the last first: its own path's, then those run before the
    /// search.
    fn recent_at(&self, n: &SearchNode) -> [u8; RECENT_STEPS] {
        let mut recent = [u8::MAX; RECENT_STEPS];
        let mut node = *n;
        let mut own = 0;
        // The root's controller field is no step.
        while own < RECENT_STEPS && node.parent != ROOT {
            recent[own] = node.controller;
            node = self.pool[node.parent as usize];
            own += 1;
        }
        recent[own..].copy_from_slice(&self.recent[..RECENT_STEPS - own]);
        recent
    }

    /// Eq. (30) (`Eq29And30`) or eq. (12) (`Eq10To13`) at a search node.
    #[allow(clippy::too_many_arguments)]
    fn heuristic<G: PlanGraph>(
        table: &G,
        node: usize,
        front_foothold: Option<f32>,
        hip: f32,
        gap: &GapTask,
        config: &PlannerConfig,
        mu: f32,
    ) -> f32 {
        match config.costs {
            CostTerms::Eq29And30 => {
                let goal = table.limit_cycle_node();
                let mut h = config.beta * libm::sqrtf(table.distance2(node, goal));
                if hip < gap.far_edge() {
                    h += (gap.far_edge() - hip) / mu;
                }
                h
            }
            CostTerms::Eq10To13 => front_foothold.map_or(0.0, |d_f| 1.0 / d_f.max(1e-3)),
        }
    }

    /// The path cost after a step from a node of cost `g`: eq. (29) (plus
    /// the risk term) or eq. (13).
    fn step_cost(config: &PlannerConfig, g: f32, clearance: f32, t: &Transition, risk: f32) -> f32 {
        match config.costs {
            CostTerms::Eq29And30 => {
                g + 1.0
                    + config.alpha / clearance.max(1e-3)
                    + config.risk_weight * risk
                    + config.hip_spread_weight * t.hip_spread
            }
            CostTerms::Eq10To13 => g + 1.0 / clearance.max(1e-3),
        }
    }

    /// Plans from mesh node `start` across every gap of `gap`, the plan
    /// ending with the rear hip past the last one's far edge.
    pub fn plan<G: PlanGraph>(
        &mut self,
        table: &G,
        start: usize,
        gap: &GapTask,
        config: &PlannerConfig,
    ) -> Result<Plan<G::Controller>, NoPlan> {
        if start >= table.node_count() {
            return Err(NoPlan::BadStart);
        }
        self.pool.clear();
        self.open.clear();
        self.closed.clear();
        let goal_node = table.limit_cycle_node();
        let radius = config.goal_radius.unwrap_or(table.distance_threshold());
        let radius2 = radius * radius;
        let mu = config
            .mean_advance
            .unwrap_or(table.mean_hip_advance())
            .max(1e-3);
        let controllers = table.controller_count();
        let root = SearchNode {
            node: start as u16,
            parent: ROOT,
            controller: 0,
            steps: 0,
            hip: 0.0,
            g: 0.0,
        };
        let h0 = Self::heuristic(table, start, None, 0.0, gap, config, mu);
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
            let at_goal = match config.goal {
                Goal::NearLimitCycle => {
                    table.distance2(current.node as usize, goal_node) <= radius2
                }
                Goal::Verified => table.is_goal(current.node as usize),
                Goal::Crossed => {
                    self.rear_foothold(table, &current)
                        .is_some_and(|r| r >= gap.far_edge())
                        && table.is_goal(current.node as usize)
                }
            };
            if current.hip >= gap.far_edge() && at_goal {
                return Ok(self.unwind(table, gap, config, entry.index, expanded, current.g));
            }
            expanded += 1;
            if current.steps as usize >= config.max_steps.min(MAX_PLAN_STEPS) {
                continue;
            }
            // What the recent steps rule out, worked out once per expansion
            // rather than once per controller (the basin list's 26
            // sequences made that 208 checks an expansion).
            let excluded = ControllerMask::excluded(
                config.sequence_rule,
                config.forbidden_sequences,
                &self.recent_at(&current),
            );
            for u in 0..controllers {
                if excluded.contains(u) {
                    continue;
                }
                let t = table.transition(current.node as usize, u);
                let Successor::Node(next) = t.successor else {
                    continue;
                };
                let risk = table.risk(&t);
                if risk > config.max_risk {
                    continue;
                }
                let intervals = foothold_intervals(&t, current.hip, config);
                if in_gap(&intervals, gap) {
                    continue;
                }
                let hip = current.hip + t.hip_advance;
                if self
                    .closed
                    .contains(&(next, libm::roundf(hip * 100.0) as i32))
                {
                    continue;
                }
                let worst = clearance(&intervals, gap);
                let g = Self::step_cost(config, current.g, worst, &t, risk);
                let front = t.front_foothold.map(|x| x + current.hip);
                let h = Self::heuristic(table, next as usize, front, hip, gap, config, mu);
                let index = self.pool.len() as u16;
                self.pool
                    .push(SearchNode {
                        node: next,
                        parent: entry.index,
                        controller: u as u8,
                        steps: current.steps + 1,
                        hip,
                        g,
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

    /// The rear foothold of the step that reached search node `n`, m from
    /// the start (none for the root).
    fn rear_foothold<G: PlanGraph>(&self, table: &G, n: &SearchNode) -> Option<f32> {
        if n.parent == ROOT {
            return None;
        }
        let parent = self.pool[n.parent as usize];
        table
            .transition(parent.node as usize, n.controller as usize)
            .rear_foothold
            .map(|x| x + parent.hip)
    }

    /// The plan ending at pool entry `index`. A step's footholds and
    /// clearance are computed again from its parent here rather than kept
    /// in every search node: the pool is most of the board's RAM.
    fn unwind<G: PlanGraph>(
        &self,
        table: &G,
        gap: &GapTask,
        config: &PlannerConfig,
        mut index: u16,
        expanded: u32,
        cost: f32,
    ) -> Plan<G::Controller> {
        let mut reversed: Vec<PlannedStep<G::Controller>, MAX_PLAN_STEPS> = Vec::new();
        let mut min_clearance = f32::INFINITY;
        while index != ROOT {
            let n = self.pool[index as usize];
            if n.parent == ROOT {
                break;
            }
            let parent = self.pool[n.parent as usize];
            let t = table.transition(parent.node as usize, n.controller as usize);
            let intervals = foothold_intervals(&t, parent.hip, config);
            min_clearance = min_clearance.min(clearance(&intervals, gap));
            // Plans are at most MAX_PLAN_STEPS long by construction.
            let _ = reversed.push(PlannedStep {
                controller: table.controller(n.controller as usize),
                footholds: [
                    t.rear_foothold.map(|x| x + parent.hip),
                    t.front_foothold.map(|x| x + parent.hip),
                ],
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
