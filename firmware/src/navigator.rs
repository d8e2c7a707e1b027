//! Table-driven switching (paper Sec. IV-D, and beyond it): at every apex the
//! firmware finds the mesh node nearest its measured apex state, plans across
//! the gap its terrain sensor reports, and queues the plan, one controller a
//! step. The paper planned once and ran the plan open loop; [`PlanMode::Replan`]
//! plans again at every apex from the measured state (the paper's rule:
//! with no plan, u1). Beyond the paper, the default policy's replanning
//! does not search from a state beyond [`REPLAN_RADIUS`] d_thr of every
//! node, and runs on the plan in hand when no search finds one
//! ([`NavigatorPolicy::replan_radius`],
//! [`NavigatorPolicy::keep_plan_when_search_fails`]).
//! Beyond the paper, the navigator passes on to the planner the
//! controllers of the last three steps as the firmware reports them in the
//! observation, so the default planner's sequence rule
//! ([`crate::planner::FL5_AFTER_FL10`]) counts them in a plan's first
//! steps.
//! Beyond the paper, the default policy plans for a gap only once it is
//! within [`PLAN_WITHIN`] of the rear hip ([`NavigatorPolicy::plan_within`]).
//! Open loop plans once per gap: when a gap the plan in hand does not
//! cross comes into view (told by the terrain sensor's gap numbers), and
//! when the plan ran out with a gap still ahead. After the gap, the
//! default policy runs the rest of the last plan (a risk-aware plan ends
//! at a verified goal, a fallback plan near the limit cycle) and, once it
//! has run out, steers back to a goal from the measured state, in both
//! modes (at every apex until the measured state is at one; u1 from a
//! state off the mesh): the plan ends at a goal the robot reaches only as
//! well as the mesh predicts it (see [`NavigatorPolicy::default`] for
//! why replanning does not search while the plan runs).
//!
//! Beyond the paper, when the risk-aware search finds nothing, a second
//! search with [`NavigatorPolicy::fallback`]'s rules (by default the
//! paper's planner, with the default's sequence rule) may find a riskier
//! plan: that beats walking into the gap under u1. When neither search finds a plan while replanning, the
//! default policy runs on the plan in hand rather than u1
//! ([`NavigatorPolicy::keep_plan_when_search_fails`]). Where the navigator
//! steers back after a gap, a fallback plan ends with the step that takes
//! the rear hip past the far edge of the last gap it crosses: its goal is
//! not verified, and its steps beyond the crossing are not needed.

use crate::planner::{
    GapTask, Goal, NoPlan, Plan, Planner, PlannerConfig, FL5_AFTER_FL10, MAX_GAPS, MAX_PLAN_STEPS,
    RECENT_STEPS,
};
use crate::schedule::ControllerSchedule;
use canid_shared::apex::APEX_DIM;
use canid_shared::mesh_table::MeshTable;
use canid_shared::ControllerId;

/// What the firmware knows at an apex.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApexObservation {
    /// The measured apex state (th1..th4, r1, r4, y1 and the eight rates),
    /// in the order of [`canid_shared::ApexState::to_vector`].
    pub state: [f32; APEX_DIM],
    /// The gaps ahead relative to the rear hip (the next one and, when the
    /// terrain sensor sees it, the one after it), if it sees any.
    pub gap: Option<GapTask>,
    /// The terrain sensor's numbers of the gaps in `gap`: the next one's,
    /// and the one after it's when `gap` holds it (merged or apart). `None`
    /// where there is no number (a caller without the sensor's numbers:
    /// open loop then tells a new gap by its near edge jumping forward).
    pub gap_numbers: [Option<u8>; MAX_GAPS],
    /// The controllers of the last [`RECENT_STEPS`] steps as the firmware
    /// ran them, the last first (`None`: no such step yet since the
    /// start), for the planner's [`crate::planner::SequenceRule`].
    pub recent_controllers: [Option<ControllerId>; RECENT_STEPS],
}

/// A planner the firmware consults at each apex.
pub trait ApexPlanner {
    /// Called at each apex, and once at start, before the step's controller
    /// is chosen. Returns true when it replaced the schedule.
    fn at_apex(&mut self, observation: &ApexObservation, schedule: &mut ControllerSchedule)
        -> bool;
}

/// No planner: the schedule is left as the user set it.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoPlanner;

impl ApexPlanner for NoPlanner {
    fn at_apex(&mut self, _: &ApexObservation, _: &mut ControllerSchedule) -> bool {
        false
    }
}

impl<T: ApexPlanner> ApexPlanner for Option<T> {
    fn at_apex(
        &mut self,
        observation: &ApexObservation,
        schedule: &mut ControllerSchedule,
    ) -> bool {
        match self {
            Some(p) => p.at_apex(observation, schedule),
            None => false,
        }
    }
}

/// Plan once per gap (the paper's way) or at every apex.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanMode {
    /// Plan when a gap first comes into view, then run the plan open loop
    /// (and, with [`NavigatorPolicy::recover_open_loop`], steer back to a
    /// goal once it has run out past the gap).
    OpenLoop,
    /// Plan again at every apex from the measured state (the default
    /// policy: from a state near a node, [`NavigatorPolicy::replan_radius`]),
    /// and after the gap as [`NavigatorPolicy::recover_replan`] says.
    Replan,
}

/// Counters of the navigator.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NavigatorStats {
    /// Plans found.
    pub plans: u32,
    /// Searches without a plan.
    pub no_plans: u32,
    /// The last search's failure, if it failed.
    pub last_failure: Option<NoPlan>,
    /// Length of the last plan, steps.
    pub last_plan_steps: u8,
    /// Scaled distance of the last measured apex to its nearest mesh node.
    pub last_node_distance: f32,
    /// Apexes after a gap at which the nearest node was looked up to see
    /// whether the robot is back at a goal (a table scan, as costly as a
    /// short search on a board).
    pub goal_checks: u32,
    /// Apexes after a gap at which the measured state was beyond d_thr of
    /// every node, so the robot ran u1 instead of steering back.
    pub off_mesh_recoveries: u32,
    /// Plans found by the fallback search.
    pub fallback_plans: u32,
    /// Plans across the first of two gaps only, no search having crossed
    /// both.
    pub first_gap_only_plans: u32,
    /// Apexes in replanning mode at which no search found a plan and the
    /// plan in hand ran on ([`NavigatorPolicy::keep_plan_when_search_fails`]);
    /// also counted in `no_plans`.
    pub kept_after_failed_search: u32,
    /// Apexes in replanning mode at which the measured state was beyond
    /// [`NavigatorPolicy::replan_radius`] of its nearest node, so the plan
    /// in hand ran on without a search.
    pub kept_far_from_node: u32,
}

impl NavigatorStats {
    /// Table scans: searches, goal checks and nearest-node lookups that
    /// kept the plan in hand without a search, the work a board runs
    /// outside its control tick. An apex that checks for a goal and then
    /// searches counts twice.
    pub fn table_scans(&self) -> u32 {
        self.plans
            .saturating_add(self.no_plans)
            .saturating_add(self.goal_checks)
            .saturating_add(self.kept_far_from_node)
    }
}

/// What replanning does after the gap. Steering back means planning, at
/// each apex, a way from the measured state's node to a goal (a verified
/// node, or the limit cycle's neighbourhood: the planner's
/// [`crate::planner::Goal`]) until that node is one; from a state off the
/// mesh (beyond d_thr of every node) u1 runs instead, until the state is
/// back within a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplanRecovery {
    /// Search no more while the rest of the last plan runs, then run u1.
    Off,
    /// Search no more while the rest of the last plan runs, then steer
    /// back (the default policy; open loop's
    /// [`NavigatorPolicy::recover_open_loop`] does the same).
    AfterPlan,
    /// Steer back at every apex after the gap, the last plan cut short
    /// (the paper's replanning).
    AtEveryApex,
}

/// How a navigator plans: the planner's rules and what it does with plans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavigatorPolicy {
    /// Planner weights and rules.
    pub config: PlannerConfig,
    /// What replanning does after the gap: see [`ReplanRecovery`].
    pub recover_replan: ReplanRecovery,
    /// In open loop, once its plan has run out after the gap, steer back
    /// to a goal as [`ReplanRecovery`] describes; otherwise open loop runs
    /// u1 then (the paper's way).
    pub recover_open_loop: bool,
    /// A second search's rules when the first finds no plan (`None`: u1).
    pub fallback: Option<PlannerConfig>,
    /// Plan for a gap only once its near edge is at most this far ahead
    /// of the rear hip, m, and bound on under the primary controller until
    /// then (`None`: as soon as it is in view, the paper's way). The mesh
    /// predicts u1's steps from its limit cycle best, and every planned
    /// step adds its cell's error: a plan made from further away chains
    /// more of them.
    pub plan_within: Option<f32>,
    /// In replanning mode, when no search finds a plan from the measured
    /// state while a gap the plan in hand was made for is ahead (not a new
    /// one: its tail after an earlier gap, or a plan across the first of
    /// two gaps only, is not kept), run on that plan (found from an
    /// earlier apex) rather than u1 (the paper's rule: no plan, u1). From
    /// a state the mesh predicts no way across, u1 is a guess as well, and
    /// usually one the table says lands in the gap; the plan in hand was
    /// feasible from a state the mesh knew better.
    pub keep_plan_when_search_fails: bool,
    /// In replanning mode, search again only from a measured state within
    /// this many d_thr of its nearest node; from farther out the plan in
    /// hand runs on (`None`: search at every apex, the paper's way). A gap
    /// the plan does not cross is planned for all the same, as far as the
    /// navigator can tell a new gap: by the terrain sensor's gap numbers,
    /// or without them by the next gap's near edge jumping forward (a
    /// second gap appearing behind an unchanged next one is not seen as
    /// new). The table knows a node's steps from starts within d_thr / 2
    /// of it and from the states mapped to it; a state farther out gets a
    /// new plan no better founded than the one in hand, whose start the
    /// mesh knew better.
    pub replan_radius: Option<f32>,
}

impl NavigatorPolicy {
    /// The paper's planner (eqs. 29-30 on nominal transitions), searching
    /// again at every apex when replanning, steering back to the limit
    /// cycle after the gap when replanning; open loop runs its plan, then
    /// u1.
    pub const fn paper() -> NavigatorPolicy {
        NavigatorPolicy {
            config: PlannerConfig::paper(),
            recover_replan: ReplanRecovery::AtEveryApex,
            recover_open_loop: false,
            fallback: None,
            plan_within: None,
            keep_plan_when_search_fails: false,
            replan_radius: None,
        }
    }

    /// Searches `table` from node `start` across `gap` with the policy's
    /// rules and, when they find no plan, with its fallback's. When `gap`
    /// holds two gaps and neither search crosses both, the two search the
    /// first gap alone: crossing it beats walking into it, and the second
    /// is planned for once it is the next. The error is the last search's.
    /// The navigator and the sweep's first plan both search so.
    pub fn search<const N: usize>(
        &self,
        planner: &mut Planner<N>,
        table: &MeshTable<'_>,
        start: usize,
        gap: &GapTask,
    ) -> Result<Found, NoPlan> {
        let found = self.search_task(planner, table, start, gap);
        match found {
            Err(_) if gap.gaps().len() > 1 => self
                .search_task(planner, table, start, &gap.first())
                .map(|found| Found {
                    first_gap_only: true,
                    ..found
                }),
            found => found,
        }
    }

    /// The rules' search, then the fallback's, across all of `gap`.
    fn search_task<const N: usize>(
        &self,
        planner: &mut Planner<N>,
        table: &MeshTable<'_>,
        start: usize,
        gap: &GapTask,
    ) -> Result<Found, NoPlan> {
        let found = |plan, by_fallback| Found {
            plan,
            by_fallback,
            first_gap_only: false,
        };
        match (
            planner.plan(table, start, gap, &self.config),
            &self.fallback,
        ) {
            (Err(_), Some(fallback)) => planner
                .plan(table, start, gap, fallback)
                .map(|plan| found(plan, true)),
            (result, _) => result.map(|plan| found(plan, false)),
        }
    }
}

/// What [`NavigatorPolicy::search`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    /// The plan.
    pub plan: Plan,
    /// The fallback's rules found it.
    pub by_fallback: bool,
    /// It crosses the first of two gaps only (no search crossed both).
    pub first_gap_only: bool,
}

/// [`NavigatorPolicy::plan_within`] of the default policy, m. The mesh
/// predicts u1's steps best, and every planned maneuver step adds its
/// cell's error, so a plan made from farther out chains more mispredicted
/// steps. Chosen on the gap sweep's grid from 1.8, 2.0, 2.2, 2.4 and
/// 2.6 m: the most cases crossed, every small gap crossed in both modes;
/// the off-grid set played no part in the choice. The figures:
/// docs/planner.md, "Planning from 2.2 m".
pub const PLAN_WITHIN: f32 = 2.2;

/// [`NavigatorPolicy::replan_radius`] of the default policy, in d_thr.
/// Beyond it the table knows little of a node's steps, and a new search
/// from there chains mispredicted maneuvers. Chosen from 0.5, 0.75 and 1.0
/// over the Cholesky solver's five extended tables (the grid's small gaps
/// and guaranteed width, the off-grid set as a check): the radius gives up
/// some wide gaps for the small ones. The figures: docs/planner.md,
/// "Replanning keeps its plan where a new search knows no more".
pub const REPLAN_RADIUS: f32 = 0.75;

impl Default for NavigatorPolicy {
    /// The risk-aware planner (beyond the paper), see [`PlannerConfig::default`],
    /// planning for a gap from [`PLAN_WITHIN`] on. Replanning does not
    /// search from a state beyond [`REPLAN_RADIUS`] d_thr of every node,
    /// and runs on the plan in hand when no search finds one. After the
    /// gap, both modes run the rest of the last plan (a risk-aware one
    /// ends at a verified goal) and steer back to a goal once it has run
    /// out.
    ///
    /// Why the modes differ, measured over tables made by the same code
    /// from u1's fixed point moved far below a bus quantum: replanning that
    /// steers back by searching again at every apex fell after the gap far
    /// more often than finishing the last plan or dropping it for u1 at
    /// once (its searches chain maneuvers predicted from nodes up to d_thr
    /// away: fl-5 from 0.5 d_thr off its node falls where u1 bounds on);
    /// open loop fell less steering back than running u1 after its plan.
    /// The figures: docs/planner.md, "Replanning searches no more once the
    /// gap is behind".
    ///
    /// Why replanning steers back once its plan has run out, like open
    /// loop: the plan's last step is predicted to end at a verified goal,
    /// and need not (on the earlier model's table, at 1.1 m / 0.45 m it
    /// ended off the mesh, far from the limit cycle, at a node that is no
    /// goal, and u1 from there pitched the rear body past 60 deg eleven
    /// steps later; on the committed table u1 after a plan stays in its
    /// fast irregular bound (tests/tests/gap.rs), and falls in a few grid
    /// cases where steering back crosses, such as 1.05 m / 0.1 m).
    /// With the sequence rule's window of three steps, that rule took
    /// replanning's falls after the gap to none on the window study's five
    /// tables; with the window of two it chose fl-5 three steps after
    /// fl+10 and fell more often than without it. The figures:
    /// docs/planner.md, "The sequence rule: no fl-5 within three steps
    /// after fl+10".
    fn default() -> Self {
        NavigatorPolicy {
            config: PlannerConfig::default(),
            recover_replan: ReplanRecovery::AfterPlan,
            recover_open_loop: true,
            plan_within: Some(PLAN_WITHIN),
            // The paper's rules with the default's sequence rule and
            // basin list: the falls they avoid are no less likely in a
            // fallback plan.
            fallback: Some(PlannerConfig {
                sequence_rule: Some(FL5_AFTER_FL10),
                forbidden_sequences: crate::planner::BASIN_FALLS,
                ..PlannerConfig::paper()
            }),
            keep_plan_when_search_fails: true,
            replan_radius: Some(REPLAN_RADIUS),
        }
    }
}

/// The mesh, the planner and the policy.
pub struct Navigator<'t, const N: usize> {
    table: MeshTable<'t>,
    planner: Planner<N>,
    /// How it plans.
    pub policy: NavigatorPolicy,
    /// Open loop or replanning.
    pub mode: PlanMode,
    planned: bool,
    /// The schedule holds a plan a search found (the last one, or one
    /// kept when a later search found none).
    plan_found: bool,
    /// The sensor's numbers of the gaps the plan in hand crosses.
    covered: [Option<u8>; MAX_GAPS],
    /// Without numbers: the next gap's near edge at the last apex, relative
    /// to the rear hip (a new next gap shows as a jump forward of it, since
    /// the same gap's comes closer by a step each apex).
    last_near_edge: Option<f32>,
    /// Counters.
    pub stats: NavigatorStats,
}

impl<'t, const N: usize> Navigator<'t, N> {
    /// A navigator over `table`.
    pub fn new(table: MeshTable<'t>, policy: NavigatorPolicy, mode: PlanMode) -> Self {
        Navigator {
            table,
            planner: Planner::new(),
            policy,
            mode,
            planned: false,
            plan_found: false,
            covered: [None; MAX_GAPS],
            last_near_edge: None,
            stats: NavigatorStats::default(),
        }
    }

    /// The mesh table.
    pub fn table(&self) -> &MeshTable<'t> {
        &self.table
    }
}

/// How far forward a gap's near edge must jump between two apexes to be
/// taken for a new gap, m.
const NEW_GAP_JUMP: f32 = 0.05;

impl<const N: usize> Navigator<'_, N> {
    /// True when the policy steers back to a goal after a gap in this mode.
    fn recovers(&self) -> bool {
        match self.mode {
            PlanMode::Replan => self.policy.recover_replan != ReplanRecovery::Off,
            PlanMode::OpenLoop => self.policy.recover_open_loop,
        }
    }

    /// True when `node` is where the planner's goal rule lets a plan end.
    fn at_goal(&self, node: usize) -> bool {
        match self.policy.config.goal {
            Goal::Verified => self.table.is_goal(node),
            Goal::NearLimitCycle => {
                let lc = self.table.header().limit_cycle_node as usize;
                let radius = self
                    .policy
                    .config
                    .goal_radius
                    .unwrap_or(self.table.header().distance_threshold);
                let z = self.table.scaled_state(node);
                canid_shared::mesh_table::scaled_distance(&z, &self.table.scaled_state(lc))
                    <= radius * radius
            }
            // The 4-DOF rule's node part (its foothold part is the planner's).
            Goal::Crossed => self.table.is_goal(node),
        }
    }
}

impl<const N: usize> ApexPlanner for Navigator<'_, N> {
    fn at_apex(
        &mut self,
        observation: &ApexObservation,
        schedule: &mut ControllerSchedule,
    ) -> bool {
        // The firmware says which controllers ran: it knows, where the
        // schedule handed over here need not be what runs (a board adopts
        // a plan later, or drops a late one).
        self.planner.set_recent_controllers(
            observation
                .recent_controllers
                .map(|c| c.map_or(u8::MAX, |c| c.index() as u8)),
        );
        // A gap further ahead than plan_within is not planned for yet.
        let within = self.policy.plan_within.unwrap_or(f32::INFINITY);
        let observed = observation
            .gap
            .filter(|g| g.far_edge() > 0.0 && g.near_edge() <= within);
        // Open loop plans again for a gap in view that the plan in hand
        // does not cross, and when that plan ran out short of a gap.
        let numbered = observation.gap_numbers.iter().any(|n| n.is_some());
        let new_gap = match observed {
            None => false,
            Some(_) if !self.planned || (self.plan_found && schedule.is_empty()) => true,
            Some(_) if numbered => observation
                .gap_numbers
                .iter()
                .flatten()
                .any(|n| !self.covered.contains(&Some(*n))),
            Some(g) => self
                .last_near_edge
                .is_none_or(|last| g.near_edge() > last + NEW_GAP_JUMP),
        };
        self.last_near_edge = observed.map(|g| g.near_edge());
        // The nearest node, when the recovery's goal check has found it
        // already (one table scan per apex: on a board it costs as much as
        // a short search).
        let mut nearest = None;
        let gap = match observed {
            Some(gap) => gap,
            None if self.planned && self.recovers() => {
                // Beyond the paper: after a gap, steer back to a goal
                // through the mesh until the measured state is at one,
                // once the plan has run out (unless replanning steers at
                // every apex, ReplanRecovery::AtEveryApex): the plan ends at a
                // goal the robot reaches only as well as the mesh predicts
                // it. A plan still running crosses a gap beyond plan_within
                // it was made for: it is not cut short.
                let waits = self.mode == PlanMode::OpenLoop
                    || self.policy.recover_replan != ReplanRecovery::AtEveryApex;
                if waits && !schedule.is_empty() {
                    return false;
                }
                let (node, distance) = self.table.nearest(&observation.state);
                nearest = Some((node, distance));
                self.stats.goal_checks = self.stats.goal_checks.saturating_add(1);
                if self.at_goal(node) {
                    self.planned = false;
                    let _ = schedule.set(&[]);
                    return true;
                }
                if distance > self.table.header().distance_threshold {
                    // Off the mesh (beyond d_thr of every node): the mesh
                    // cannot predict a way back, and u1 is the one
                    // controller stable on its own. Steer again once the
                    // state is back within a cell.
                    self.stats.off_mesh_recoveries =
                        self.stats.off_mesh_recoveries.saturating_add(1);
                    let _ = schedule.set(&[]);
                    return true;
                }
                GapTask::behind()
            }
            None => {
                // No gap to plan for (none ahead, the gap behind the rear
                // hip, or the next beyond plan_within): the rest of the
                // plan in hand, if any, then u1.
                self.planned = false;
                return false;
            }
        };
        // The paper's way: plan once per gap, then run the plan open loop.
        if self.mode == PlanMode::OpenLoop && self.planned && !new_gap && observed.is_some() {
            return false;
        }
        let (start, distance) = nearest.unwrap_or_else(|| self.table.nearest(&observation.state));
        self.stats.last_node_distance = distance;
        let recovery = observed.is_none();
        // Replanning with a searched plan for this gap still queued: the
        // plan the two keep rules may run on.
        let plan_for_this_gap = self.mode == PlanMode::Replan
            && !recovery
            && !new_gap
            && self.plan_found
            && !schedule.is_empty();
        if let Some(radius) = self.policy.replan_radius {
            if plan_for_this_gap && distance > radius * self.table.header().distance_threshold {
                self.stats.kept_far_from_node = self.stats.kept_far_from_node.saturating_add(1);
                return false;
            }
        }
        let found = self
            .policy
            .search(&mut self.planner, &self.table, start, &gap);
        let steps: heapless::Vec<_, MAX_PLAN_STEPS> = match found {
            Ok(found) => {
                self.stats.plans = self.stats.plans.saturating_add(1);
                if found.by_fallback {
                    self.stats.fallback_plans = self.stats.fallback_plans.saturating_add(1);
                }
                self.plan_found = true;
                // A plan back to a goal crosses no gap: the next one, still
                // beyond plan_within, gets a plan of its own when in range.
                self.covered = if recovery {
                    [None; MAX_GAPS]
                } else {
                    observation.gap_numbers
                };
                if found.first_gap_only {
                    self.stats.first_gap_only_plans =
                        self.stats.first_gap_only_plans.saturating_add(1);
                    self.covered[1..].fill(None);
                }
                self.stats.last_failure = None;
                let mut steps = found.plan.steps.as_slice();
                if found.by_fallback && !recovery && self.recovers() {
                    // The fallback's goal (the limit cycle's neighbourhood)
                    // was never verified to hold the robot: its steps after
                    // the crossing slowed it until it fell (open loop,
                    // 2.0 m / 0.70 m). Run them up to the one whose rear
                    // hip passes the last far edge, then steer back to a
                    // verified goal from the measured state.
                    let far_edge = if found.first_gap_only {
                        gap.first().far_edge()
                    } else {
                        gap.far_edge()
                    };
                    if let Some(last) = steps.iter().position(|s| s.hip_after >= far_edge) {
                        steps = &steps[..=last];
                    }
                }
                self.stats.last_plan_steps = steps.len() as u8;
                steps.iter().map(|s| s.controller).collect()
            }
            Err(e) if plan_for_this_gap && self.policy.keep_plan_when_search_fails => {
                self.stats.no_plans = self.stats.no_plans.saturating_add(1);
                self.stats.last_failure = Some(e);
                self.stats.kept_after_failed_search =
                    self.stats.kept_after_failed_search.saturating_add(1);
                return false;
            }
            Err(e) => {
                self.plan_found = false;
                self.covered = [None; MAX_GAPS];
                self.stats.no_plans = self.stats.no_plans.saturating_add(1);
                self.stats.last_failure = Some(e);
                heapless::Vec::new()
            }
        };
        self.planned = true;
        // A plan cannot be longer than the schedule: both hold MAX_PLAN_STEPS.
        let _ = schedule.set(&steps);
        true
    }
}
