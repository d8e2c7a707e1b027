//! Table-driven switching: what the navigator does with the schedule at an
//! apex, with and without a gap, open loop and replanning.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use canid_firmware::planner::{Gap, GapTask, RECENT_STEPS};
use canid_firmware::{
    ApexObservation, ApexPlanner, ControllerSchedule, Navigator, NavigatorPolicy, PlanMode,
    ReplanRecovery,
};
use canid_shared::mesh_table::{
    encode, FailureCode, MeshTable, Successor, TableContents, Transition, STATE_DIM,
};
use canid_shared::ControllerId;

fn tr(successor: Successor, adv: f32, rear: f32, front: f32) -> Transition {
    Transition {
        successor,
        hip_advance: adv,
        rear_foothold: Some(rear),
        front_foothold: Some(front),
        rear_last_foothold: None,
        front_last_foothold: None,
        failed_samples: 0,
        rear_spread: 0.0,
        front_spread: 0.0,
        hip_spread: 0.0,
    }
}

/// Node 0 is the limit cycle (0.5 m steps under controller 0); controller 1
/// takes a longer step to node 1, from which controller 0 returns. The
/// other five controllers fail everywhere. Node 0 is a verified goal,
/// node 1 is not.
fn table_bytes() -> Vec<u8> {
    table_bytes_with_long_step_failures(0)
}

/// As [`table_bytes`], with `failed` of the long step's 4 sampled starts
/// failed.
fn table_bytes_with_long_step_failures(failed: u8) -> Vec<u8> {
    let n = |i| Successor::Node(i);
    let fail = tr(Successor::Failed(FailureCode::PitchLimit), 0.0, 0.0, 0.0);
    let mut far = [0.0; STATE_DIM];
    far[0] = 3.0;
    let long = Transition {
        failed_samples: failed,
        ..tr(n(1), 0.875, 0.125, 0.75)
    };
    let mut transitions = vec![tr(n(0), 0.5, 0.25, 0.625), long];
    transitions.extend([fail; 5]);
    transitions.extend([tr(n(0), 0.5, 0.25, 0.625), fail]);
    transitions.extend([fail; 5]);
    encode(&TableContents {
        nodes: vec![[0.0; STATE_DIM], far],
        transitions,
        controller_count: 7,
        limit_cycle_node: 0,
        distance_threshold: 0.5,
        mean_hip_advance: 0.5,
        state_mean: [0.0; STATE_DIM],
        sigma: [1.0; STATE_DIM],
        goal: vec![true, false],
        samples: 4,
        goal_steps: 20,
    })
    .expect("encodes")
}

/// A navigator with `policy` over the table `bytes`.
fn navigator(bytes: &[u8], policy: NavigatorPolicy, mode: PlanMode) -> Navigator<'_, 256> {
    let table = MeshTable::parse(bytes).expect("parses");
    Navigator::new(table, policy, mode)
}

/// A navigator with the default policy over the table `bytes`.
fn default_navigator(bytes: &[u8], mode: PlanMode) -> Navigator<'_, 256> {
    navigator(bytes, NavigatorPolicy::default(), mode)
}

/// The default policy with the paper's rule for a search that finds no
/// plan: u1, the plan in hand dropped.
fn searching_policy() -> NavigatorPolicy {
    NavigatorPolicy {
        keep_plan_when_search_fails: false,
        ..NavigatorPolicy::default()
    }
}

/// The same, steering back to a goal after the gap in replanning too.
fn steering_navigator(bytes: &[u8], mode: PlanMode) -> Navigator<'_, 256> {
    let policy = NavigatorPolicy {
        recover_replan: ReplanRecovery::AtEveryApex,
        ..searching_policy()
    };
    navigator(bytes, policy, mode)
}

fn observation(gap: Option<GapTask>, state0: f32) -> ApexObservation {
    let mut state = [0.0; STATE_DIM];
    state[0] = state0;
    ApexObservation {
        state,
        gap,
        gap_numbers: [None; 2],
        recent_controllers: [None; RECENT_STEPS],
    }
}

/// The same with the terrain sensor's numbers of the gaps in `gap` (the
/// next one is `number`).
fn numbered(gap: GapTask, state0: f32, number: u8) -> ApexObservation {
    let beyond = (gap.gaps().len() > 1).then_some((number + 1) % 8);
    ApexObservation {
        gap_numbers: [Some(number), beyond],
        recent_controllers: [None; RECENT_STEPS],
        ..observation(Some(gap), state0)
    }
}

#[test]
fn plans_across_a_gap_and_queues_the_plan() {
    let bytes = table_bytes();
    let mut nav = default_navigator(&bytes, PlanMode::OpenLoop);
    let mut schedule = ControllerSchedule::new();
    // No gap: nothing planned, the schedule untouched.
    schedule.push(ControllerId::PRIMARY).expect("room");
    assert!(!nav.at_apex(&observation(None, 0.0), &mut schedule));
    assert_eq!(schedule.len(), 1);
    // A gap where u1's front foot lands (0.625 m): the long step avoids it.
    let gap = GapTask::new(0.56, 0.69);
    assert!(nav.at_apex(&observation(Some(gap), 0.0), &mut schedule));
    assert_eq!(nav.stats.plans, 1, "{:?}", nav.stats);
    assert!(!schedule.is_empty());
    assert_eq!(schedule.next_step(), ControllerId::new(1).expect("id"));
    // Open loop: the next apex does not plan again (the same gap, a step
    // closer)...
    let closer = GapTask::new(gap.near_edge() - 0.5, gap.far_edge() - 0.5);
    assert!(!nav.at_apex(&observation(Some(closer), 3.0), &mut schedule));
    assert_eq!(nav.stats.plans, 1);
    // ...but the next gap, once this one is behind, gets a plan of its own.
    let next = GapTask::new(0.56, 0.69);
    assert!(nav.at_apex(&observation(Some(next), 0.0), &mut schedule));
    assert_eq!(nav.stats.plans, 2);
}

#[test]
fn replanning_runs_on_the_plan_in_hand_when_no_search_finds_one() {
    let bytes = table_bytes();
    let long = ControllerId::new(1).expect("id");
    let gap = GapTask::new(0.56, 0.69);
    for (policy, kept) in [
        (NavigatorPolicy::default(), true),
        (searching_policy(), false),
    ] {
        let mut nav = navigator(&bytes, policy, PlanMode::Replan);
        let mut schedule = ControllerSchedule::new();
        assert!(nav.at_apex(&observation(Some(gap), 0.0), &mut schedule));
        assert_eq!(
            schedule.iter().collect::<Vec<_>>(),
            [long, ControllerId::PRIMARY]
        );
        // The same state at the next apex: searched again, the same plan.
        assert!(nav.at_apex(&observation(Some(gap), 0.0), &mut schedule));
        assert_eq!(nav.stats.plans, 2);
        // Measured on node 1 with the gap still ahead: the long step fails
        // from there and u1 lands in the gap, so no search finds a plan.
        let changed = nav.at_apex(&observation(Some(gap), 3.0), &mut schedule);
        assert_eq!((nav.stats.plans, nav.stats.no_plans), (2, 1));
        assert!(nav.stats.last_failure.is_some());
        if kept {
            // The default: the plan in hand runs on.
            assert!(!changed);
            assert_eq!(nav.stats.kept_after_failed_search, 1);
            assert_eq!(
                schedule.iter().collect::<Vec<_>>(),
                [long, ControllerId::PRIMARY]
            );
        } else {
            // The paper's rule: u1.
            assert!(changed);
            assert_eq!(nav.stats.kept_after_failed_search, 0);
            assert!(schedule.is_empty());
        }
        // With no plan in hand, there is nothing to keep: u1.
        let mut empty = ControllerSchedule::new();
        assert!(nav.at_apex(&observation(Some(gap), 3.0), &mut empty));
        assert!(empty.is_empty());
    }
}

#[test]
fn replanning_searches_again_only_from_a_state_near_a_node() {
    let bytes = table_bytes();
    let gap = GapTask::new(0.56, 0.69);
    let mut nav = default_navigator(&bytes, PlanMode::Replan);
    let mut schedule = ControllerSchedule::new();
    assert!(nav.at_apex(&numbered(gap, 0.0, 1), &mut schedule));
    let plan: Vec<_> = schedule.iter().collect();
    // Halfway between the two nodes (1.5 from each, 3 d_thr): beyond
    // replan_radius of both, so the plan in hand runs on unsearched.
    assert!(!nav.at_apex(&numbered(gap, 1.5, 1), &mut schedule));
    assert_eq!((nav.stats.plans, nav.stats.no_plans), (1, 0));
    assert_eq!(nav.stats.kept_far_from_node, 1);
    assert_eq!(schedule.iter().collect::<Vec<_>>(), plan);
    // A gap the plan does not cross is planned for from there all the
    // same (the nearest node of a tie is the first, node 0: the same plan).
    schedule.next_step();
    assert!(nav.at_apex(&numbered(gap, 1.5, 2), &mut schedule));
    assert_eq!(nav.stats.kept_far_from_node, 1);
    assert_eq!((nav.stats.plans, nav.stats.no_plans), (2, 0));
    assert_eq!(schedule.iter().collect::<Vec<_>>(), plan);
    // The radius is 0.75 d_thr (0.375 here): 0.4 from node 0 is beyond it,
    // 0.35 within.
    assert_eq!(canid_firmware::navigator::REPLAN_RADIUS, 0.75);
    assert!(!nav.at_apex(&numbered(gap, 0.4, 2), &mut schedule));
    assert_eq!((nav.stats.plans, nav.stats.kept_far_from_node), (2, 2));
    assert!(nav.at_apex(&numbered(gap, 0.35, 2), &mut schedule));
    assert_eq!((nav.stats.plans, nav.stats.kept_far_from_node), (3, 2));
    let paper = NavigatorPolicy {
        replan_radius: None,
        ..NavigatorPolicy::default()
    };
    let mut nav = navigator(&bytes, paper, PlanMode::Replan);
    assert!(nav.at_apex(&numbered(gap, 0.0, 1), &mut schedule));
    nav.at_apex(&numbered(gap, 1.5, 1), &mut schedule);
    assert_eq!(nav.stats.kept_far_from_node, 0);
    assert_eq!(nav.stats.plans + nav.stats.no_plans, 2);
}

#[test]
fn a_plan_is_not_kept_for_a_gap_it_was_not_made_for() {
    // The plan for gap 1 is still queued when gap 1 is behind; gap 2 then
    // comes into view, and from node 1 no search finds a way across it:
    // u1, not the old plan's tail.
    let bytes = table_bytes();
    let gap = GapTask::new(0.56, 0.69);
    let mut nav = default_navigator(&bytes, PlanMode::Replan);
    let mut schedule = ControllerSchedule::new();
    assert!(nav.at_apex(&numbered(gap, 0.0, 1), &mut schedule));
    assert!(!nav.at_apex(&observation(None, 3.0), &mut schedule));
    assert!(!schedule.is_empty());
    assert!(nav.at_apex(&numbered(gap, 3.0, 2), &mut schedule));
    assert_eq!(
        (nav.stats.no_plans, nav.stats.kept_after_failed_search),
        (1, 0)
    );
    assert!(schedule.is_empty());
}

#[test]
fn replanning_finishes_its_last_plan_after_the_gap_then_steers_back() {
    let bytes = table_bytes();
    for steers_back in [true, false] {
        let policy = NavigatorPolicy {
            recover_replan: if steers_back {
                ReplanRecovery::AfterPlan
            } else {
                ReplanRecovery::Off
            },
            ..searching_policy()
        };
        let mut nav = navigator(&bytes, policy, PlanMode::Replan);
        let mut schedule = ControllerSchedule::new();
        let gap = GapTask::new(0.56, 0.69);
        assert!(nav.at_apex(&observation(Some(gap), 0.0), &mut schedule));
        assert!(nav.at_apex(&observation(Some(gap), 0.0), &mut schedule));
        assert_eq!(nav.stats.plans, 2);
        let queued = schedule.len();
        assert!(queued > 1, "the plan has steps beyond this one: {queued}");
        schedule.next_step();
        // Past the gap, measured on node 1 (off the limit cycle, not a
        // goal): no search, no goal check; the rest of the last plan stays
        // queued.
        assert!(!nav.at_apex(&observation(None, 3.0), &mut schedule));
        assert_eq!(nav.stats.plans, 2, "{:?}", nav.stats);
        assert_eq!(nav.stats.goal_checks, 0, "{:?}", nav.stats);
        assert_eq!(schedule.len(), queued - 1);
        while !schedule.is_empty() {
            schedule.next_step();
        }
        if steers_back {
            // Once it has run out, still on node 1, which is no goal: a
            // plan back to one (u1 takes node 1 to node 0).
            assert!(nav.at_apex(&observation(None, 3.0), &mut schedule));
            assert_eq!((nav.stats.plans, nav.stats.goal_checks), (3, 1));
            assert_eq!(schedule.iter().collect::<Vec<_>>(), [ControllerId::PRIMARY]);
            // That step runs and ends at the goal: the navigator lets go
            // (true: it set the schedule, to nothing), u1 from here, and
            // no more goal checks.
            schedule.next_step();
            assert!(nav.at_apex(&observation(None, 0.0), &mut schedule));
            assert!(schedule.is_empty());
            assert!(!nav.at_apex(&observation(None, 0.0), &mut schedule));
            assert_eq!((nav.stats.plans, nav.stats.goal_checks), (3, 2));
        } else {
            // Without the rule: u1, still no search.
            assert!(!nav.at_apex(&observation(None, 3.0), &mut schedule));
            assert!(schedule.is_empty());
            assert_eq!((nav.stats.plans, nav.stats.goal_checks), (2, 0));
        }
    }
}

#[test]
fn replanning_that_steers_back_plans_every_apex_and_after_the_gap() {
    let bytes = table_bytes();
    let mut nav = steering_navigator(&bytes, PlanMode::Replan);
    let mut schedule = ControllerSchedule::new();
    let gap = GapTask::new(0.56, 0.69);
    assert!(nav.at_apex(&observation(Some(gap), 0.0), &mut schedule));
    assert!(nav.at_apex(&observation(Some(gap), 0.0), &mut schedule));
    assert_eq!(nav.stats.plans, 2);
    // Past the gap, measured on node 1 (off the limit cycle): a plan back.
    assert!(nav.at_apex(&observation(None, 3.0), &mut schedule));
    assert_eq!(nav.stats.plans, 3);
    assert_eq!(schedule.next_step(), ControllerId::PRIMARY);
    // Back on the limit cycle: the schedule is cleared, u1 from here.
    assert!(nav.at_apex(&observation(None, 0.0), &mut schedule));
    assert!(schedule.is_empty());
    // An impossible gap: no plan, u1, and the reason is kept.
    let wall = GapTask::new(0.1, 5.0);
    assert!(nav.at_apex(&observation(Some(wall), 0.0), &mut schedule));
    assert!(schedule.is_empty());
    assert_eq!(nav.stats.no_plans, 1);
    assert!(nav.stats.last_failure.is_some());
}

#[test]
fn open_loop_plans_once_for_the_gap_and_steers_back_after_it() {
    let bytes = table_bytes();
    let mut nav = default_navigator(&bytes, PlanMode::OpenLoop);
    let mut schedule = ControllerSchedule::new();
    let gap = GapTask::new(0.56, 0.69);
    assert!(nav.at_apex(&observation(Some(gap), 0.0), &mut schedule));
    // The same gap at the next apex: no new plan (once per gap).
    assert!(!nav.at_apex(&observation(Some(gap), 3.0), &mut schedule));
    assert_eq!(nav.stats.plans, 1);
    // Past it, the plan still running: no search.
    assert!(!schedule.is_empty());
    assert!(!nav.at_apex(&observation(None, 3.0), &mut schedule));
    assert_eq!(nav.stats.plans, 1);
    // The plan has run out, on node 1 (not a goal): a plan back, as
    // replanning does.
    while !schedule.is_empty() {
        schedule.next_step();
    }
    assert!(nav.at_apex(&observation(None, 3.0), &mut schedule));
    assert_eq!(nav.stats.plans, 2, "{:?}", nav.stats);
    assert_eq!(schedule.next_step(), ControllerId::PRIMARY);
    // At the goal: u1 from here.
    assert!(nav.at_apex(&observation(None, 0.0), &mut schedule));
    assert!(schedule.is_empty());
    assert_eq!(nav.stats.plans, 2);
}

#[test]
fn open_loop_plans_for_the_next_gap_while_steering_back_from_the_last() {
    // The terrain sensor numbers every gap it reports, also one beyond
    // plan_within. A plan back to a goal must not count as crossing it
    // (review: it did, and the next gap went unplanned until the plan back
    // had run out).
    let bytes = table_bytes();
    let mut nav = default_navigator(&bytes, PlanMode::OpenLoop);
    let mut schedule = ControllerSchedule::new();
    let searches = |nav: &Navigator<'_, 256>| nav.stats.plans + nav.stats.no_plans;
    assert!(nav.at_apex(&numbered(GapTask::new(0.56, 0.69), 0.0, 0), &mut schedule));
    while !schedule.is_empty() {
        schedule.next_step();
    }
    // Past gap 0, on node 1; gap 1 in view beyond 2.2 m: steering back.
    assert!(nav.at_apex(&numbered(GapTask::new(2.56, 2.69), 3.0, 1), &mut schedule));
    assert_eq!(searches(&nav), 2, "{:?}", nav.stats);
    assert!(!schedule.is_empty());
    // Gap 1 comes within 2.2 m while the plan back is queued: a search for it.
    assert!(nav.at_apex(&numbered(GapTask::new(2.06, 2.19), 3.0, 1), &mut schedule));
    assert_eq!(searches(&nav), 3, "{:?}", nav.stats);
}

#[test]
fn off_the_mesh_after_the_gap_it_runs_u1_instead_of_steering() {
    let bytes = table_bytes();
    let mut nav = steering_navigator(&bytes, PlanMode::Replan);
    let mut schedule = ControllerSchedule::new();
    let gap = GapTask::new(0.56, 0.69);
    assert!(nav.at_apex(&observation(Some(gap), 0.0), &mut schedule));
    assert_eq!(nav.stats.plans, 1);
    // Past the gap, 1.5 from the nearest node (node 1 at 3.0), beyond d_thr
    // 0.5: no search, u1.
    assert!(nav.at_apex(&observation(None, 4.5), &mut schedule));
    assert_eq!(nav.stats.plans, 1, "{:?}", nav.stats);
    assert_eq!(nav.stats.off_mesh_recoveries, 1);
    assert!(schedule.is_empty());
    // Back within a cell of node 1 (0.3 from it): it steers again.
    assert!(nav.at_apex(&observation(None, 3.3), &mut schedule));
    assert_eq!(nav.stats.plans, 2, "{:?}", nav.stats);
    assert_eq!(schedule.next_step(), ControllerId::PRIMARY);
    assert_eq!(nav.stats.off_mesh_recoveries, 1);
}

#[test]
fn the_fallback_planner_takes_the_risk_the_risk_aware_one_refuses() {
    // The only way across fails from half its sampled starts: above the
    // risk-aware planner's 25%.
    let bytes = table_bytes_with_long_step_failures(2);
    let table = MeshTable::parse(&bytes).expect("parses");
    let gap = GapTask::new(0.56, 0.69);
    let mut schedule = ControllerSchedule::new();
    let no_fallback = NavigatorPolicy {
        fallback: None,
        ..NavigatorPolicy::default()
    };
    let mut nav: Navigator<'_, 256> = Navigator::new(table, no_fallback, PlanMode::Replan);
    assert!(nav.at_apex(&observation(Some(gap), 0.0), &mut schedule));
    assert!(schedule.is_empty(), "no plan: u1");
    assert_eq!((nav.stats.plans, nav.stats.no_plans), (0, 1));
    // The default policy falls back to the paper's planner, which does not
    // weigh risk: a risky plan rather than u1 into the gap.
    let mut nav: Navigator<'_, 256> =
        Navigator::new(table, NavigatorPolicy::default(), PlanMode::Replan);
    assert!(nav.at_apex(&observation(Some(gap), 0.0), &mut schedule));
    assert_eq!(schedule.next_step(), ControllerId::new(1).expect("id"));
    assert_eq!(
        (
            nav.stats.plans,
            nav.stats.fallback_plans,
            nav.stats.no_plans
        ),
        (1, 1, 0)
    );
}

#[test]
fn a_fallback_plan_ends_at_the_crossing_and_steering_back_takes_over() {
    // The fallback's plan is the long step across, then u1 back towards the
    // limit cycle's neighbourhood, a goal never verified to hold the robot.
    // Open loop runs the crossing only, then steers back from the measured
    // state (before, the unverified tail ran: open loop, 2.0 m / 0.70 m,
    // slowed to 1.2 m/s and fell 5 steps after the gap).
    let bytes = table_bytes_with_long_step_failures(2);
    let gap = GapTask::new(0.56, 0.69);
    let queued = |policy: NavigatorPolicy| {
        let table = MeshTable::parse(&bytes).expect("parses");
        let mut nav: Navigator<'_, 256> = Navigator::new(table, policy, PlanMode::OpenLoop);
        let mut schedule = ControllerSchedule::new();
        assert!(nav.at_apex(&observation(Some(gap), 0.0), &mut schedule));
        assert_eq!(nav.stats.fallback_plans, 1);
        let mut steps = Vec::new();
        while !schedule.is_empty() {
            steps.push(schedule.next_step().index());
        }
        (steps, nav.stats.last_plan_steps)
    };
    assert_eq!(queued(NavigatorPolicy::default()), (vec![1], 1));
    // Without steering back in open loop, the whole plan runs.
    let plan_then_u1 = NavigatorPolicy {
        recover_open_loop: false,
        ..NavigatorPolicy::default()
    };
    assert_eq!(queued(plan_then_u1), (vec![1, 0], 2));
}

#[test]
fn a_fallback_plan_across_the_first_of_two_gaps_ends_past_the_first() {
    // No step crosses the second gap (2 m of it): the search falls back to
    // the first gap alone, whose far edge the cut is measured against (the
    // task's last far edge, 3.0 m, is never reached: nothing would be cut).
    let bytes = table_bytes_with_long_step_failures(2);
    let table = MeshTable::parse(&bytes).expect("parses");
    let mut nav: Navigator<'_, 256> =
        Navigator::new(table, NavigatorPolicy::default(), PlanMode::OpenLoop);
    let mut schedule = ControllerSchedule::new();
    let gaps = GapTask::new(0.56, 0.69).then(Gap {
        near_edge: 1.0,
        far_edge: 3.0,
    });
    assert!(nav.at_apex(&numbered(gaps, 0.0, 0), &mut schedule));
    assert_eq!(
        (nav.stats.fallback_plans, nav.stats.first_gap_only_plans),
        (1, 1)
    );
    let mut steps = Vec::new();
    while !schedule.is_empty() {
        steps.push(schedule.next_step().index());
    }
    assert_eq!(steps, [1]);
}

#[test]
fn open_loop_plans_two_gaps_once_and_again_only_for_a_new_one() {
    let bytes = table_bytes();
    let mut nav = default_navigator(&bytes, PlanMode::OpenLoop);
    let mut schedule = ControllerSchedule::new();
    // u1's front foot would land in the first gap, its next front foot in
    // the second: the long step, then u1 twice, lands clear of both.
    let second = Gap {
        near_edge: 1.55,
        far_edge: 1.6,
    };
    let both = GapTask::new(0.56, 0.69).then(second);
    assert!(nav.at_apex(&numbered(both, 0.0, 4), &mut schedule));
    assert_eq!(nav.stats.first_gap_only_plans, 0);
    assert_eq!(schedule.next_step(), ControllerId::new(1).expect("id"));
    let left = schedule.len();
    // After the long step (0.875 m) the second gap is the next one: the
    // plan in hand crosses it, so open loop does not plan again.
    let shift = |g: Gap| Gap {
        near_edge: g.near_edge - 0.875,
        far_edge: g.far_edge - 0.875,
    };
    let now = shift(second);
    let next = GapTask::new(now.near_edge, now.far_edge);
    assert!(!nav.at_apex(&numbered(next, 3.0, 5), &mut schedule));
    assert_eq!((nav.stats.plans, schedule.len()), (1, left));
    // The gap after it dropping out of view (a stale TerrainBeyond) and
    // coming back is no new gap.
    assert!(!nav.at_apex(&numbered(both, 0.0, 4), &mut schedule));
    assert_eq!(nav.stats.plans, 1);
    // A gap coming into view close behind it is new (its far edge is
    // nearer than the last apex's last far edge was: only the number
    // tells): a plan for both.
    let third = Gap {
        near_edge: now.far_edge + 0.1,
        far_edge: now.far_edge + 0.2,
    };
    assert!(nav.at_apex(&numbered(next.then(third), 3.0, 5), &mut schedule));
    assert_eq!(nav.stats.plans, 2);
    // A plan that ran out with a gap still ahead (the robot short of where
    // the plan put it) is made again.
    while !schedule.is_empty() {
        schedule.next_step();
    }
    assert!(nav.at_apex(&numbered(next.then(third), 3.0, 5), &mut schedule));
    assert_eq!(nav.stats.plans, 3);
}

#[test]
fn a_second_gap_no_plan_crosses_leaves_a_plan_for_the_first() {
    let bytes = table_bytes();
    let mut nav = default_navigator(&bytes, PlanMode::OpenLoop);
    let mut schedule = ControllerSchedule::new();
    let wall = Gap {
        near_edge: 1.4,
        far_edge: 6.0,
    };
    let task = GapTask::new(0.56, 0.69).then(wall);
    assert!(nav.at_apex(&numbered(task, 0.0, 7), &mut schedule));
    assert_eq!(schedule.next_step(), ControllerId::new(1).expect("id"));
    assert_eq!(
        (nav.stats.plans, nav.stats.first_gap_only_plans),
        (1, 1),
        "{:?}",
        nav.stats
    );
    // Once the wall is the next gap (its near edge now nearer than the
    // first gap's was: only the gap number tells), open loop searches
    // again: the plan in hand did not cross it.
    let next = GapTask::new(wall.near_edge - 0.875, wall.far_edge - 0.875);
    assert!(nav.at_apex(&numbered(next, 3.0, 0), &mut schedule));
    assert_eq!(nav.stats.no_plans, 1);
}

#[test]
fn the_default_policy_plans_for_a_gap_only_within_plan_within() {
    let bytes = table_bytes();
    let table = MeshTable::parse(&bytes).expect("parses");
    for mode in [PlanMode::OpenLoop, PlanMode::Replan] {
        let mut nav: Navigator<'_, 256> = Navigator::new(table, NavigatorPolicy::default(), mode);
        let mut schedule = ControllerSchedule::new();
        let at = |near: f32| GapTask::new(near, near + 0.13);
        // Beyond 2.2 m: u1 on, nothing planned.
        assert!(!nav.at_apex(&numbered(at(2.56), 0.0, 0), &mut schedule));
        assert_eq!(nav.stats.plans + nav.stats.no_plans, 0, "{mode:?}");
        // Within: planned.
        assert!(nav.at_apex(&numbered(at(2.06), 0.0, 0), &mut schedule));
        assert_eq!(nav.stats.plans, 1, "{mode:?}: {:?}", nav.stats);
    }
    // The paper's policy plans as soon as the gap is in view.
    let mut nav: Navigator<'_, 256> =
        Navigator::new(table, NavigatorPolicy::paper(), PlanMode::OpenLoop);
    let mut schedule = ControllerSchedule::new();
    assert!(nav.at_apex(&numbered(GapTask::new(2.56, 2.69), 0.0, 0), &mut schedule));
}
