//! The firmware crosses a gap with the committed mesh table, planning on
//! board from its own sensors, open loop and replanning.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used, clippy::panic)]

use canid_firmware::sequences::{SequenceRule, FL5_AFTER_FL10};
use canid_firmware::{
    Navigator, NavigatorPolicy, NavigatorStats, PlanMode, ReplanRecovery, HOST_PLANNER_NODES,
};
use canid_host_sim::files::load_table;
use canid_host_sim::ClosedLoop;
use canid_plant::model::split;
use canid_plant::{Gap, Leg, Terrain};
use canid_shared::Coordinate;
use canid_tests::u1_closed_loop;

fn cross(mode: PlanMode, x_near: f64, width: f64) -> (Vec<f64>, f64) {
    let crossing = cross_gaps(mode, &[(x_near, width)]);
    (crossing.feet, crossing.hip_speed_error)
}

/// The committed default table (the extended controllers).
const TABLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../mesh-tables/tables/canid8.mesh"
);
/// The committed table of the paper's seven controllers.
const PAPER_TABLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../mesh-tables/tables/canid8-paper.mesh"
);

/// What a crossing did.
struct Crossing {
    /// Every touchdown's x, m.
    feet: Vec<f64>,
    /// The hip speed's distance from the limit cycle's at the end, m/s.
    hip_speed_error: f64,
    /// The navigator's counters.
    stats: NavigatorStats,
    /// The controller of each step.
    controllers: Vec<&'static str>,
}

fn cross_gaps(mode: PlanMode, gaps: &[(f64, f64)]) -> Crossing {
    cross_gaps_with(TABLE, NavigatorPolicy::default(), mode, gaps)
}

/// Crosses gaps given as (distance ahead of the front toe, width), m, with
/// the table at `table` and `policy`.
fn cross_gaps_with(
    table: &str,
    policy: NavigatorPolicy,
    mode: PlanMode,
    gaps: &[(f64, f64)],
) -> Crossing {
    cross_gaps_for(STEPS, table, policy, mode, gaps)
}

/// The same, over `steps` steps.
fn cross_gaps_for(
    steps: usize,
    table: &str,
    policy: NavigatorPolicy,
    mode: PlanMode,
    gaps: &[(f64, f64)],
) -> Crossing {
    let mut cl = over_gaps(table, policy, mode, gaps);
    // The run starts at u1's fixed point.
    let limit_cycle_speed = cl.sim.state.x[8 + Coordinate::X1.index()];
    let all_gaps = cl.sim.terrain.gaps().to_vec();
    let gap = *all_gaps.last().expect("a gap");
    let mut feet = Vec::new();
    let mut controllers = Vec::new();
    let mut last = None;
    for k in 0..steps {
        let step = cl
            .run_step()
            .unwrap_or_else(|e| panic!("{mode:?}: fell in step {}: {e}", k + 1));
        feet.extend(step.footholds.iter().map(|f| f.position[0]));
        controllers.push(step.controller.name());
        last = Some(step);
    }
    let end = last.expect("steps").end;
    assert!(
        end[Coordinate::X1.index()] > gap.end() + 2.0,
        "did not get past the gap"
    );
    for x in &feet {
        assert!(
            !all_gaps.iter().any(|g| g.contains(*x)),
            "{mode:?}: a foothold at {x} in a gap"
        );
    }
    let stats = cl
        .firmware()
        .expect("in-process")
        .planner()
        .0
        .as_ref()
        .expect("navigator")
        .stats();
    assert!(stats.plans >= 1, "{stats:?}");
    Crossing {
        feet,
        hip_speed_error: end[8 + Coordinate::X1.index()] - limit_cycle_speed,
        stats,
        controllers,
    }
}

/// The u1 bound from its fixed point over gaps given as (distance ahead of
/// the front toe, width), m, planning with the table at `table` and
/// `policy`.
fn over_gaps(
    table: &str,
    policy: NavigatorPolicy,
    mode: PlanMode,
    gaps: &[(f64, f64)],
) -> ClosedLoop {
    let table = load_table(table.as_ref()).expect("committed table");
    let mut cl = u1_closed_loop().expect("limit cycle");
    let front_toe = cl
        .sim
        .model
        .toe_position(Leg::Front, &split(&cl.sim.state.x).0)[0];
    cl.sim.terrain = Terrain::with_gaps(
        gaps.iter()
            .map(|&(x_near, width)| Gap {
                start: front_toe + x_near,
                width,
            })
            .collect(),
    );
    cl.with_navigator(Box::new(Navigator::<HOST_PLANNER_NODES>::new(
        table, policy, mode,
    )))
}

/// Steps each crossing runs. After the maneuvers u1 keeps bounding but
/// comes back slowly, through a transient of longer steps (measured:
/// `bound --plan fl+5,fl-5,rl+5,fl-5 --steps 60` is back within 0.01 m/s of
/// the limit cycle's apex speed from step 40 on).
const STEPS: usize = 48;

/// Steps the 0.4 m crossing of README.md runs: its return is slower than
/// [`STEPS`] allow.
const SLOW_RETURN_STEPS: usize = 80;

#[test]
fn crosses_a_0_4_m_gap_and_returns_to_bounding() {
    // The example of README.md and docs/running.md, 1.2 m ahead, which the
    // sweep reports crossed in both modes, but not back on the limit cycle
    // 20 steps past the gap. Both modes run rl+5, fl+10, f-2, u1, then
    // steer back (rl+5, rl+5, f-2) and u1 bounds on in its irregular
    // regime, 0.1-0.47 m/s fast at the apex (0.33 m/s at step 48); back
    // within 0.05 m/s from step 58 and 0.01 m/s from step 66 on (measured
    // to step 120).
    for mode in [PlanMode::Replan, PlanMode::OpenLoop] {
        let crossing = cross_gaps_for(
            SLOW_RETURN_STEPS,
            TABLE,
            NavigatorPolicy::default(),
            mode,
            &[(1.2, 0.4)],
        );
        // Back near the limit cycle's hip speed at the apex.
        let dvx = crossing.hip_speed_error;
        assert!(dvx.abs() < 0.05, "{mode:?}: hip speed {dvx} m/s off");
    }
}

#[test]
fn replanning_steers_back_to_a_goal_once_its_plan_has_run_out() {
    // 0.8 m / 0.1 m, found again on the tables meshed with the linkages
    // carried: the plan rl-5, fl+5, rl-5, u1 crosses and does not end at a
    // goal; steering back from the measured state (rl+5, fl+10, u1, fl+5,
    // f-2, three goal checks) is back within 0.01 m/s of the limit cycle's
    // apex speed from step 16 on. Run on with u1 from there (the rule
    // before), it bounds on in u1's irregular regime, 0.28 m/s fast at
    // step 48 and not back within 0.01 m/s by step 100. (1.3 m / 0.25 m,
    // the case on the table before, now returns under either rule.) On
    // these tables u1 after its plan falls in a few grid cases where
    // steering back crosses (1.05 m / 0.1 m: the front body on the ground;
    // 1.3 m / 0.6 m: the rear body pitched past 60 deg); this one guards
    // the return.
    let gaps = [(0.8, 0.1)];
    let plan = ["rl-5", "fl+5", "rl-5", "u1"];
    let steered = cross_gaps(PlanMode::Replan, &gaps);
    assert!(steered.stats.goal_checks > 1, "{:?}", steered.stats);
    assert_eq!(&steered.controllers[..4], plan);
    assert_ne!(steered.controllers[4], "u1");
    assert!(
        steered.hip_speed_error.abs() < 0.01,
        "steered back: {} m/s off",
        steered.hip_speed_error
    );
    let plan_then_u1 = NavigatorPolicy {
        recover_replan: ReplanRecovery::Off,
        ..NavigatorPolicy::default()
    };
    let u1 = cross_gaps_with(TABLE, plan_then_u1, PlanMode::Replan, &gaps);
    assert_eq!(&u1.controllers[..4], plan);
    assert!(
        u1.controllers[4..].iter().all(|&c| c == "u1"),
        "{:?}",
        u1.controllers
    );
    assert!(
        u1.hip_speed_error.abs() > 0.2,
        "u1 after the plan: {} m/s off",
        u1.hip_speed_error
    );
}

#[test]
fn replanning_checks_for_a_goal_once_after_a_plan_that_ends_at_one() {
    // 1.15 m / 0.4 m, found again on the tables meshed with the linkages
    // carried: replanning runs rl+5, fl+5, fl+5 (the last search, after
    // the second fl+5, a plan of one u1 step) and ends at a verified goal,
    // and the measured state is at one when the plan has run out: one goal
    // check, no search and no off-mesh step after the gap, u1 from there.
    // (On the table before, the plan here was rl+5, fl+10, fl+5; 1.2 m /
    // 0.4 m, the case before the linkage ramps, still ends its plan off a
    // goal and checks twice.)
    let plain = cross_gaps(PlanMode::Replan, &[(1.15, 0.4)]);
    assert_eq!(&plain.controllers[..3], ["rl+5", "fl+5", "fl+5"]);
    assert!(
        plain.controllers[3..].iter().all(|&c| c == "u1"),
        "{:?}",
        plain.controllers
    );
    let stats = plain.stats;
    assert_eq!(stats.goal_checks, 1, "{stats:?}");
    assert_eq!(stats.off_mesh_recoveries, 0, "{stats:?}");
}

#[test]
fn replanning_runs_on_its_plan_in_hand_when_no_search_finds_one() {
    // 0.65 m / 0.4 m, found again on the tables meshed with the linkages
    // carried (docs/planner.md, "Replanning keeps its plan where a new
    // search knows no more", measured at 0.75 m / 0.55 m on an older
    // table): after rl-5 and f-2, no search from the measured state finds
    // a plan. The plan in hand (fl+10, then rl+5) crosses; the paper's
    // rule, u1, puts the front toe in the gap at 1.570 m in the third
    // step. (1.0 m / 0.65 m, the case on the table before: every search
    // now finds a plan.)
    let gaps = [(0.65, 0.4)];
    let kept = cross_gaps(PlanMode::Replan, &gaps);
    assert!(kept.stats.kept_after_failed_search >= 1, "{:?}", kept.stats);
    assert_eq!(&kept.controllers[..3], ["rl-5", "f-2", "fl+10"]);
    let paper_rule = NavigatorPolicy {
        keep_plan_when_search_fails: false,
        ..NavigatorPolicy::default()
    };
    let mut cl = over_gaps(TABLE, paper_rule, PlanMode::Replan, &gaps);
    let fell = (0..STEPS).find_map(|_| cl.run_step().err());
    let why = fell
        .expect("u1 after the failed search lands in the gap")
        .to_string();
    assert!(why.contains("front toe touched down in a gap"), "{why}");
}

#[test]
fn replanning_runs_no_fl_minus_5_within_three_steps_after_fl_plus_10() {
    // The basin study's four-step sequences fall as often with fl+10
    // three steps before fl-5 as one or two. On an older table, 1.6 m /
    // 0.50 m with the rule's window at two steps ran rl-5, fl+10, f+2,
    // rl+5, fl-5 and the front body reached the ground after fl-5, past
    // the gap. On the tables meshed with the linkages carried, 1.25 m /
    // 0.3 m (found again; the off-grid two-gap case of the table before no
    // longer runs fl-5): with the window of two the first apex's plan is
    // fl+10, fl+5, fl+5, fl-5, which crosses all the same (as every grid
    // case that runs fl-5 three steps after fl+10 does); with the window
    // of three its fourth step is f+2.
    let gaps = [(1.25, 0.3)];
    let fl5_after_fl10 = |controllers: &[&str]| {
        (0..controllers.len()).find(|&i| {
            controllers[i] == "fl-5" && controllers[i.saturating_sub(3)..i].contains(&"fl+10")
        })
    };
    let crossing = cross_gaps(PlanMode::Replan, &gaps);
    let first_three = ["fl+10", "fl+5", "fl+5"];
    assert_eq!(&crossing.controllers[..3], first_three);
    assert_ne!(crossing.controllers[3], "fl-5");
    assert_eq!(
        fl5_after_fl10(&crossing.controllers),
        None,
        "{:?}",
        crossing.controllers
    );
    // The case exercises the rule: with the window of two, fl-5 comes
    // three steps after fl+10.
    let rule = Some(SequenceRule {
        within: 2,
        ..FL5_AFTER_FL10
    });
    let mut window_of_two = NavigatorPolicy::default();
    window_of_two.config.sequence_rule = rule;
    if let Some(fallback) = window_of_two.fallback.as_mut() {
        fallback.sequence_rule = rule;
    }
    let two = cross_gaps_with(TABLE, window_of_two, PlanMode::Replan, &gaps);
    assert_eq!(&two.controllers[..3], first_three);
    assert_eq!(
        fl5_after_fl10(&two.controllers),
        Some(3),
        "{:?}",
        two.controllers
    );
}

#[test]
fn replanning_completes_no_sequence_the_basin_study_saw_fall() {
    // An off-grid case (0.192 m gap 1.297 m ahead, 0.23 m 2.206 m
    // ahead): the plan ran rl-5, rl-5, fl+10, fl+10, which falls from the
    // limit cycle too, and the front body reached the ground in the next
    // step (fl+10 from the third apex falls in a fresh apex map; the
    // table's fl+10 from its node failed from none of its samples).
    let crossing = cross_gaps(PlanMode::Replan, &[(1.297, 0.192), (2.206, 0.23)]);
    assert!(
        !crossing
            .controllers
            .starts_with(&["rl-5", "rl-5", "fl+10", "fl+10"]),
        "{:?}",
        crossing.controllers
    );
}

#[test]
fn two_touching_gaps_are_crossed_as_the_one_hole_they_make() {
    // Given as two gaps, the hole used to be reported one half at a time:
    // the planner aimed at the ground the second half takes away.
    let (one, _) = cross(PlanMode::Replan, 1.2, 0.4);
    let two = cross_gaps(PlanMode::Replan, &[(1.2, 0.2), (1.4, 0.2)]).feet;
    assert_eq!(one, two);
}

#[test]
fn far_gaps_are_crossed_without_steps_whose_end_apex_wanders() {
    // Before the planner priced the hip-advance spread, these plans went
    // through steps whose end apex moves up to 0.2 m over their cell, and
    // both modes fell with the body on the ground after the gap.
    for (x_near, width) in [(2.25, 0.2), (2.3, 0.25)] {
        for mode in [PlanMode::Replan, PlanMode::OpenLoop] {
            cross(mode, x_near, width);
        }
    }
}

#[test]
fn the_fallback_planner_crosses_where_the_risk_aware_one_finds_no_way() {
    // With the paper's controllers, 0.3 m seen 0.5 m ahead: no risk-aware
    // plan from the start (u1 used to run into the gap); the paper's
    // planner, the fallback, finds one.
    for mode in [PlanMode::Replan, PlanMode::OpenLoop] {
        let stats =
            cross_gaps_with(PAPER_TABLE, NavigatorPolicy::default(), mode, &[(0.5, 0.3)]).stats;
        assert!(stats.fallback_plans >= 1, "{mode:?}: {stats:?}");
    }
}

#[test]
fn a_0_4_m_gap_seen_0_5_m_ahead_is_crossed_with_fl_plus_10() {
    // Beyond the paper's controllers: no sequence of theirs crosses it,
    // not even in exact simulation (`tests/reach.rs` in canid-mesh-tables).
    // With fl+10 in the table the front leg reaches over it on the first
    // steps.
    for mode in [PlanMode::Replan, PlanMode::OpenLoop] {
        let crossing = cross_gaps(mode, &[(0.5, 0.4)]);
        assert!(
            crossing.controllers[..3].contains(&"fl+10"),
            "{mode:?}: {:?}",
            crossing.controllers
        );
    }
}

#[test]
fn a_second_gap_a_step_or_two_behind_the_first_is_planned_for_with_it() {
    // Off-grid two-gap cases that fell in the second gap, in both modes,
    // while the terrain sensor reported the next gap only: the second was
    // seen once the rear hip had passed the first, too late. With
    // TerrainBeyond (protocol version 3) one plan crosses both. (The
    // second such case, 1.434 m / 0.095 m then 2.17 m / 0.242 m, crossed
    // on the Cholesky solver's table (2758 nodes) only: when the `L D L^T`
    // solver came in, on its committed table and four others of its family
    // (docs/sweep.md, "How much the figures depend on the table"), the
    // plan rl-5, rl-5, fl+10, fl+10, rl+5 put the front body on the ground
    // past the first gap, a draw of the table, not of the sensor.)
    for gaps in [[(0.66, 0.122), (1.803, 0.204)]] {
        for mode in [PlanMode::Replan, PlanMode::OpenLoop] {
            cross_gaps(mode, &gaps);
        }
    }
}

#[test]
fn open_loop_plans_again_for_a_third_gap_close_behind_the_second() {
    // The third comes into view when the first is passed, its far edge
    // nearer than the second's was an apex before: told apart by the
    // terrain sensor's gap numbers (an edge-jump rule missed it, and the
    // robot ran its two-gap plan into the third gap).
    // Without steering back after the gaps, every plan is one for a gap.
    let policy = NavigatorPolicy {
        recover_open_loop: false,
        ..NavigatorPolicy::default()
    };
    let stats = cross_gaps_with(
        TABLE,
        policy,
        PlanMode::OpenLoop,
        &[(0.66, 0.122), (1.803, 0.204), (2.5, 0.1)],
    )
    .stats;
    assert_eq!(stats.plans, 2, "{stats:?}");
}

#[test]
fn a_step_is_labelled_with_the_controller_that_ran_its_stance() {
    // Replanning 0.85 m ahead of a 0.65 m gap (u1, fl+10, f-2, rl+5,
    // fl+5, ...), found again on the tables meshed with the linkages
    // carried: in the third step the firmware's own apex (from quantized
    // sensors) comes about 13 ms before the simulator's, and the step's
    // last 13 ticks already run the next controller, rl+5, two of them
    // with a toe still on the ground. The label is the one that ran the
    // stance (f-2, 203 ticks): the controller of most ticks with a toe on
    // the ground. (1.05 m / 0.45 m, the case on the table before, now
    // ends no step early in its first ten.)
    let mut cl = over_gaps(
        TABLE,
        NavigatorPolicy::default(),
        PlanMode::Replan,
        &[(0.85, 0.65)],
    )
    .with_trajectory();
    let mut early_apexes = 0;
    for k in 0..10 {
        let step = cl.run_step().expect("bounds");
        let samples = cl.trajectory.as_ref().expect("recording");
        let mut in_step = samples
            .iter()
            .filter(|s| s.time > step.start_time && s.time <= step.end_time);
        let mut stance_ticks = std::collections::BTreeMap::new();
        for s in in_step.clone().filter(|s| s.contact.iter().any(|&c| c)) {
            *stance_ticks.entry(s.controller.name()).or_insert(0) += 1;
        }
        let ran = stance_ticks
            .iter()
            .max_by_key(|(_, &n)| n)
            .map(|(name, _)| *name)
            .expect("a stance");
        assert_eq!(
            step.controller.name(),
            ran,
            "step {}: {stance_ticks:?}",
            k + 1
        );
        let last = in_step.next_back().expect("ticks").controller;
        early_apexes += usize::from(last != step.controller);
    }
    // The case this guards: some step's last tick ran another controller.
    assert!(early_apexes >= 1, "no step ended on the next controller");
}
