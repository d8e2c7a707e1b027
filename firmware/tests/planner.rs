//! The A* planner against an independent search (the `pathfinding` crate's
//! Dijkstra) on small hand-made meshes: with an admissible, consistent
//! heuristic (beta = 0, mu_dx = the largest advance) both find the same
//! optimal cost, for the paper's planner and for the risk-aware one (worst-
//! case foothold intervals, risk cost and pruning, the hip-spread cost,
//! verified goals).
//! Advances and footholds are multiples of 1/8 m, exact in the table's
//! millimetres and in f32, so both searches see the same states.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used, clippy::panic)]

use canid_firmware::planner::{Gap, GapTask, Goal, NoPlan, Planner, PlannerConfig, MARGIN};
use canid_shared::mesh_table::{
    encode, FailureCode, MeshTable, Successor, TableContents, Transition, STATE_DIM,
};

struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick(&mut self, n: usize) -> usize {
        ((self.next() * n as f64) as usize).min(n - 1)
    }
}

/// Controllers the random meshes use; their tables have seven (the paper's
/// set), the rest of each node's transitions fail.
const CONTROLLERS: usize = 3;
const EIGHTH: f32 = 0.125;

fn random_mesh(seed: u64, nodes: usize) -> TableContents {
    let mut r = Lcg(seed);
    let states: Vec<[f64; STATE_DIM]> = (0..nodes)
        .map(|i| core::array::from_fn(|_| if i == 0 { 0.0 } else { (r.next() - 0.5) * 4.0 }))
        .collect();
    let mut transitions = Vec::new();
    for _ in 0..nodes {
        for _ in 0..CONTROLLERS {
            let successor = if r.next() < 0.15 {
                Successor::Failed(FailureCode::PitchLimit)
            } else {
                Successor::Node(r.pick(nodes) as u16)
            };
            transitions.push(Transition {
                successor,
                hip_advance: EIGHTH * (2 + r.pick(4)) as f32,
                rear_foothold: Some(EIGHTH * (1 + r.pick(2)) as f32),
                front_foothold: Some(EIGHTH * (3 + r.pick(3)) as f32),
                // Some steps touch down twice with the front toe.
                rear_last_foothold: None,
                front_last_foothold: (r.pick(3) == 0).then(|| EIGHTH * (5 + r.pick(2)) as f32),
                failed_samples: r.pick(3) as u8,
                rear_spread: 0.001 * (10 * r.pick(4)) as f32,
                front_spread: 0.001 * (10 * r.pick(4)) as f32,
                // Not drawn from `r`: the meshes' other draws stay as they were.
                hip_spread: 0.02 * ((transitions.len() * 7) % 5) as f32,
            });
        }
        for _ in CONTROLLERS..7 {
            transitions.push(Transition {
                successor: Successor::Failed(FailureCode::NoApex),
                hip_advance: 0.0,
                rear_foothold: None,
                front_foothold: None,
                rear_last_foothold: None,
                front_last_foothold: None,
                failed_samples: 4,
                rear_spread: 0.0,
                front_spread: 0.0,
                hip_spread: 0.0,
            });
        }
    }
    TableContents {
        nodes: states,
        transitions,
        controller_count: 7,
        limit_cycle_node: 0,
        distance_threshold: 0.5,
        mean_hip_advance: 0.45,
        state_mean: [0.0; STATE_DIM],
        sigma: [1.0; STATE_DIM],
        goal: (0..nodes).map(|i| i == 0 || r.next() < 0.3).collect(),
        samples: 4,
        goal_steps: 20,
    }
}

/// The same problem searched by pathfinding's Dijkstra over (node, hip in
/// eighths), costs in integer micro-units, with the planner's rules written
/// out again: each foothold the interval `x +- (spread + margin)`, pruned if
/// it meets the gap, `dx` that interval's distance to the nearer edge, the
/// risk share priced and capped, the hip-advance spread priced.
fn reference_cost(t: &MeshTable<'_>, gap: &GapTask, config: &PlannerConfig) -> Option<f64> {
    let goal_z = t.scaled_state(0);
    let is_goal = |&(node, hip8, _): &(u16, i32, u8)| {
        let z = t.scaled_state(node as usize);
        let d2: f32 = z.iter().zip(goal_z).map(|(a, b)| (a - b) * (a - b)).sum();
        let at_goal = match config.goal {
            Goal::NearLimitCycle => d2 <= 0.25,
            Goal::Verified => t.is_goal(node as usize),
            Goal::Crossed => panic!("the reference search has no foothold goal"),
        };
        hip8 as f32 * EIGHTH >= gap.far_edge() && at_goal
    };
    let successors = |&(node, hip8, steps): &(u16, i32, u8)| {
        let mut out = Vec::new();
        // The planner's step limit bounds this search too.
        if steps >= 32 {
            return out;
        }
        let hip = hip8 as f64 / 8.0;
        for u in 0..t.controller_count() {
            let tr = t.transition(node as usize, u);
            let Successor::Node(next) = tr.successor else {
                continue;
            };
            let risk = tr.failed_samples as f64 / 4.0;
            if risk > config.max_risk as f64 {
                continue;
            }
            let spread = |s: f32| if config.use_spread { s as f64 } else { 0.0 };
            // Each toe is the hull of its first and last touchdown, as
            // (centre, half width).
            let feet: Vec<(f64, f64)> = [
                (tr.rear_foothold, tr.rear_last_foothold, tr.rear_spread),
                (tr.front_foothold, tr.front_last_foothold, tr.front_spread),
            ]
            .iter()
            .filter_map(|&(first, last, s)| {
                let first = first? as f64;
                let last = last.map_or(first, |l| l as f64);
                Some((
                    hip + 0.5 * (first + last),
                    0.5 * (last - first).abs() + spread(s) + config.margin as f64,
                ))
            })
            .collect();
            let edges: Vec<(f64, f64)> = gap
                .gaps()
                .iter()
                .map(|g| (g.near_edge as f64, g.far_edge as f64))
                .collect();
            let meets = |&(x, w): &(f64, f64)| {
                edges
                    .iter()
                    .any(|&(near, far)| x + w >= near && x - w < far)
            };
            if feet.iter().any(meets) {
                continue;
            }
            let dx = feet
                .iter()
                .flat_map(|&(x, w)| {
                    edges.iter().map(move |&(near, far)| {
                        if x + w <= near {
                            near - (x + w)
                        } else {
                            (x - w) - far
                        }
                    })
                })
                .fold(f64::INFINITY, f64::min)
                .max(1e-3);
            let cost = 1.0
                + config.alpha as f64 / dx
                + config.risk_weight as f64 * risk
                + config.hip_spread_weight as f64 * tr.hip_spread as f64;
            let adv8 = (tr.hip_advance as f64 * 8.0).round() as i32;
            out.push(((next, hip8 + adv8, steps + 1), (cost * 1e6).round() as u64));
        }
        out
    };
    pathfinding::prelude::dijkstra(&(0u16, 0i32, 0u8), successors, is_goal)
        .map(|(_, c)| c as f64 / 1e6)
}

/// A* and the reference over 40 random meshes under `config` (with an
/// admissible heuristic), each with one gap and again with a second gap
/// behind it; returns the feasible cases compared (one-gap, two-gap).
fn compare_with_dijkstra(config: PlannerConfig) -> (usize, usize) {
    let mut planner: Box<Planner<16384>> = Box::new(Planner::new());
    let mut compared = [0, 0];
    let mut infeasible = 0;
    for (seed, gaps) in (1..=40u64).flat_map(|seed| [(seed, 1), (seed, 2)]) {
        let bytes = encode(&random_mesh(seed, 12)).expect("encodes");
        let table = MeshTable::parse(&bytes).expect("parses");
        let mut r = Lcg(seed * 977);
        let near = 0.5 + 1.5 * r.next() as f32;
        // An odd number of sixteenths: never on the 1/8 grid of the footholds.
        let near = (2.0 * (near * 8.0).floor() + 1.0) / 16.0;
        let width = EIGHTH * (1 + r.pick(4)) as f32;
        let mut gap = GapTask::new(near, near + width);
        if gaps == 2 {
            // 0.25..1 m of ground, then an eighth or a quarter of gap.
            let start = near + width + EIGHTH * (2 + r.pick(7)) as f32;
            gap = gap.then(Gap {
                near_edge: start,
                far_edge: start + EIGHTH * (1 + r.pick(2)) as f32,
            });
            assert_eq!(gap.gaps().len(), 2);
        }
        let ours = planner.plan(&table, 0, &gap, &config);
        let theirs = reference_cost(&table, &gap, &config);
        match (ours, theirs) {
            (Ok(plan), Some(cost)) => {
                assert!(
                    (plan.cost as f64 - cost).abs() < 1e-3 * cost,
                    "seed {seed}: {} vs {cost}",
                    plan.cost
                );
                // The plan is consistent with the table: replay it.
                let mut hip = 0.0;
                let mut node = 0usize;
                for s in &plan.steps {
                    let t = table.transition(node, s.controller.index());
                    let Successor::Node(next) = t.successor else {
                        panic!("plan through a failure")
                    };
                    assert!(table.risk(&t) <= config.max_risk);
                    hip += t.hip_advance;
                    node = next as usize;
                    assert_eq!(s.hip_after, hip);
                }
                assert!(hip >= gap.far_edge() && plan.min_clearance > 0.0);
                if config.goal == Goal::Verified {
                    assert!(table.is_goal(node));
                }
                compared[gaps - 1] += 1;
            }
            (Err(NoPlan::Infeasible), None) => infeasible += 1,
            (o, t) => panic!("seed {seed}: planner {o:?}, reference {t:?}"),
        }
    }
    assert!(
        compared[0] >= 15 && compared[1] >= 10,
        "only {compared:?} feasible cases ({infeasible} infeasible)"
    );
    (compared[0], compared[1])
}

#[test]
fn a_star_finds_the_same_optimum_as_an_independent_dijkstra() {
    compare_with_dijkstra(PlannerConfig {
        beta: 0.0,
        mean_advance: Some(0.625),
        max_steps: 32,
        goal_radius: Some(0.5),
        ..PlannerConfig::paper()
    });
}

#[test]
fn the_risk_aware_planner_finds_the_same_optimum_as_an_independent_dijkstra() {
    compare_with_dijkstra(PlannerConfig {
        beta: 0.0,
        mean_advance: Some(0.625),
        max_steps: 32,
        max_risk: 0.3,
        ..PlannerConfig::default()
    });
}

/// One node whose one step (u = 0) advances 0.5 m with its front toe
/// down 0.5 m ahead, spread by `front_spread`; its other steps fail.
fn one_step_mesh(front_spread: f32) -> Vec<u8> {
    encode(&one_step_contents(front_spread)).expect("encodes")
}

/// [`one_step_mesh`]'s contents.
fn one_step_contents(front_spread: f32) -> TableContents {
    let mut c = random_mesh(3, 1);
    for (u, t) in c.transitions.iter_mut().enumerate() {
        *t = Transition {
            successor: if u == 0 {
                Successor::Node(0)
            } else {
                Successor::Failed(FailureCode::NoApex)
            },
            hip_advance: 0.5,
            rear_foothold: Some(0.25),
            front_foothold: Some(0.5),
            rear_last_foothold: None,
            front_last_foothold: None,
            failed_samples: if u == 0 { 0 } else { 4 },
            rear_spread: 0.0,
            front_spread,
            hip_spread: 0.0,
        };
    }
    c
}

#[test]
fn a_toe_that_touches_down_again_may_touch_down_anywhere_between() {
    // The table keeps a toe's first and last touchdown of a step; a third
    // one between them is not in it. A gap between the two must prune
    // the step, in the paper's planner as in the risk-aware one.
    let gap = GapTask::new(0.6, 0.7);
    let mut planner: Box<Planner<1024>> = Box::new(Planner::new());
    let once = one_step_mesh(0.0);
    let table = MeshTable::parse(&once).expect("parses");
    let plan = planner
        .plan(&table, 0, &gap, &PlannerConfig::paper())
        .expect("one front touchdown at 0.5 m clears the gap");
    assert!(
        (plan.min_clearance - 0.05).abs() < 1e-6,
        "{}",
        plan.min_clearance
    );
    let mut c = one_step_contents(0.0);
    c.transitions[0].front_last_foothold = Some(0.9);
    let twice = encode(&c).expect("encodes");
    let table = MeshTable::parse(&twice).expect("parses");
    for config in [PlannerConfig::paper(), PlannerConfig::default()] {
        assert_eq!(
            planner.plan(&table, 0, &gap, &config).err(),
            Some(NoPlan::Infeasible)
        );
    }
}

#[test]
fn worst_case_footholds_keep_their_margin_from_the_gap() {
    // A step whose nominal front foothold clears the gap's near edge by
    // 2 cm, with a 3 cm spread: the paper's planner takes it, the
    // risk-aware one refuses it.
    let bytes = one_step_mesh(0.03);
    let table = MeshTable::parse(&bytes).expect("parses");
    let gap = GapTask::new(0.52, 0.62);
    let mut planner: Box<Planner<1024>> = Box::new(Planner::new());
    let paper = planner
        .plan(&table, 0, &gap, &PlannerConfig::paper())
        .expect("the nominal clears the gap");
    assert!((paper.min_clearance - 0.02).abs() < 1e-6);
    assert_eq!(
        planner
            .plan(&table, 0, &gap, &PlannerConfig::default())
            .err(),
        Some(NoPlan::Infeasible)
    );

    // With a 1 cm spread the spread alone leaves 1 cm; the 2 cm margin
    // on top of it refuses the step.
    let bytes = one_step_mesh(0.01);
    let table = MeshTable::parse(&bytes).expect("parses");
    let no_margin = PlannerConfig {
        margin: 0.0,
        ..PlannerConfig::default()
    };
    let spread_only = planner
        .plan(&table, 0, &gap, &no_margin)
        .expect("the spread alone clears the gap");
    assert!((spread_only.min_clearance - 0.01).abs() < 1e-6);
    assert_eq!(MARGIN, 0.02);
    assert_eq!(
        planner
            .plan(&table, 0, &gap, &PlannerConfig::default())
            .map(|p| p.min_clearance),
        Err(NoPlan::Infeasible),
        "the margin did not widen the foothold"
    );
    // 6 cm from the edge it clears, by 6 cm less the spread and the
    // margin (and by 6 less the margin for the paper's planner with one).
    let gap = GapTask::new(0.56, 0.66);
    let risk_aware = planner
        .plan(&table, 0, &gap, &PlannerConfig::default())
        .expect("clears by 3 cm");
    assert!(
        (risk_aware.min_clearance - 0.03).abs() < 1e-6,
        "{}",
        risk_aware.min_clearance
    );
    let with_margin = PlannerConfig {
        margin: MARGIN,
        ..PlannerConfig::paper()
    };
    let paper = planner
        .plan(&table, 0, &gap, &with_margin)
        .expect("clears by 4 cm");
    assert!(
        (paper.min_clearance - 0.04).abs() < 1e-6,
        "{}",
        paper.min_clearance
    );
}

#[test]
fn bounded_memory_runs_out_cleanly() {
    let bytes = encode(&random_mesh(7, 24)).expect("encodes");
    let table = MeshTable::parse(&bytes).expect("parses");
    let gap = GapTask::new(1.0625, 1.5);
    let mut tiny: Planner<4> = Planner::new();
    assert_eq!(
        tiny.plan(&table, 0, &gap, &PlannerConfig::default()).err(),
        Some(NoPlan::SearchMemoryExhausted)
    );
    assert_eq!(
        tiny.plan(&table, 99, &gap, &PlannerConfig::default()).err(),
        Some(NoPlan::BadStart)
    );
}

/// The committed extended table (eight controllers: fl-5 is 4, fl+10 is 7).
const COMMITTED: &[u8] = include_bytes!("../../mesh-tables/tables/canid8.mesh");

/// Whether `controllers` (with the three that ran before it, the last
/// first) put fl-5 within three steps after fl+10.
fn fl5_soon_after_fl10(recent: [u8; 3], controllers: &[u8]) -> bool {
    let mut history = vec![recent[2], recent[1], recent[0]];
    history.extend_from_slice(controllers);
    (3..history.len()).any(|i| history[i] == 4 && history[i - 3..i].contains(&7))
}

#[test]
fn the_sequence_rule_keeps_fl5_out_of_the_three_steps_after_fl10() {
    use canid_firmware::planner::{SequenceRule, FL5_AFTER_FL10};
    // The rule itself: the later controller only, within its reach only.
    let rule = SequenceRule {
        after: 7,
        then: 4,
        within: 3,
    };
    assert_eq!(rule, FL5_AFTER_FL10);
    assert!(rule.forbids(4, &[7, 0, 0]));
    assert!(rule.forbids(4, &[0, 7, 0]));
    assert!(rule.forbids(4, &[0, 0, 7]));
    assert!(!rule.forbids(4, &[0, 0, 0]));
    assert!(!rule.forbids(3, &[7, 7, 7]));
    assert!(!SequenceRule { within: 2, ..rule }.forbids(4, &[0, 0, 7]));
    assert!(!SequenceRule { within: 1, ..rule }.forbids(4, &[0, 7, 0]));

    // On the committed table, from every 97th node after each history
    // the navigator can hand over, across a grid of gaps: with the rule no
    // plan has fl-5 within three steps after fl+10, counting the steps
    // before the search (fl+10 three steps back forbids fl-5 in the
    // plan's first step only: the planner must carry the history through
    // its own path); without it some do (so the rule decides plans here,
    // and the check above can fail).
    let table = MeshTable::parse(COMMITTED).expect("committed table");
    let with_rule = PlannerConfig::default();
    let without = PlannerConfig {
        sequence_rule: None,
        ..PlannerConfig::default()
    };
    let histories = [
        [u8::MAX; 3],
        [7, 0, 0],
        [0, 7, 0],
        [0, 0, 7],
        [7, 7, u8::MAX],
    ];
    let (planned, violations_without) = plans_keep(
        &table,
        &with_rule,
        &without,
        &histories,
        fl5_soon_after_fl10,
    );
    assert!(planned >= 300, "{planned} plans");
    assert!(violations_without > 0, "the rule changed no plan");
}

/// Plans on `table` from every 97th node after each of `histories` (the
/// last step first), across a grid of gaps, with `with` and with
/// `without`: asserts that no plan of `with` `breaks` the rule, counting
/// the history, and returns how many plans `with` made and how many of
/// `without`'s break it.
fn plans_keep(
    table: &MeshTable<'_>,
    with: &PlannerConfig,
    without: &PlannerConfig,
    histories: &[[u8; 3]],
    breaks: impl Fn([u8; 3], &[u8]) -> bool,
) -> (usize, usize) {
    let mut planner: Box<Planner<16384>> = Box::default();
    let (mut planned, mut broken_without) = (0, 0);
    for start in (0..table.node_count()).step_by(97) {
        for &recent in histories {
            planner.set_recent_controllers(recent);
            for near in [0.3f32, 0.6, 0.9, 1.2, 1.5] {
                for width in [0.2f32, 0.3, 0.4, 0.5] {
                    let gap = GapTask::new(near, near + width);
                    let mut steps = |config: &PlannerConfig| {
                        planner.plan(table, start, &gap, config).ok().map(|p| {
                            p.steps
                                .iter()
                                .map(|s| s.controller.index() as u8)
                                .collect::<Vec<u8>>()
                        })
                    };
                    if let Some(plan) = steps(with) {
                        planned += 1;
                        assert!(
                            !breaks(recent, &plan),
                            "node {start}: {recent:?} then {plan:?} at {near} m / {width} m"
                        );
                    }
                    if let Some(plan) = steps(without) {
                        broken_without += usize::from(breaks(recent, &plan));
                    }
                }
            }
        }
    }
    (planned, broken_without)
}

/// Whether `controllers` (with the three that ran before it, the last
/// first) complete one of the basin study's falling sequences.
fn completes_a_basin_fall(recent: [u8; 3], controllers: &[u8]) -> bool {
    use canid_firmware::planner::BASIN_FALLS;
    let mut history = vec![recent[2], recent[1], recent[0]];
    history.extend_from_slice(controllers);
    (3..history.len()).any(|i| {
        BASIN_FALLS
            .iter()
            .any(|s| s.len() <= i + 1 && history[i + 1 - s.len()..=i] == **s)
    })
}

#[test]
fn the_default_planner_completes_no_sequence_the_basin_study_saw_fall() {
    use canid_firmware::planner::BASIN_FALLS;
    // The list: the one falling pair, and sequences of at most four steps.
    assert_eq!(BASIN_FALLS[0], &[7, 4]);
    assert!(BASIN_FALLS.iter().all(|s| (2..=4).contains(&s.len())));
    // On the committed table, from every 97th node after histories that
    // begin one of the listed sequences, across a grid of gaps: with the
    // list no plan completes one, counting the steps before the search;
    // without it some do.
    let table = MeshTable::parse(COMMITTED).expect("committed table");
    let with_list = PlannerConfig::default();
    let without = PlannerConfig {
        forbidden_sequences: &[],
        ..PlannerConfig::default()
    };
    // rl-5, rl-5 (then fl+10, fl+10 falls); f-2, rl+5, fl+5 (then fl+10);
    // rl+5, fl+10 (then f-2 or u1, fl-5).
    let histories = [[u8::MAX; 3], [2, 2, u8::MAX], [3, 1, 6], [7, 1, u8::MAX]];
    let (planned, completed_without) = plans_keep(
        &table,
        &with_list,
        &without,
        &histories,
        completes_a_basin_fall,
    );
    assert!(planned >= 300, "{planned} plans");
    assert!(completed_without > 0, "the list changed no plan");
}
