//! The closed-loop runs the physics and contact tests share: u1 alone,
//! maneuver plans followed by u1, random maneuver sequences, and gap runs
//! (the firmware planning with the committed mesh table).

// Each test file uses its own part of this module. Helpers outside #[test]
// functions may panic: that is a test failure.
#![allow(dead_code, clippy::expect_used)]

use canid_firmware::{FirmwareConfig, NavigatorPolicy};
use canid_firmware_host::arguments::parse_planner_nodes;
use canid_firmware_host::{configured_firmware, navigator_with, plan_mode, workspace_file};
use canid_host_sim::closed_loop::{ClosedLoop, StepRecord};
use canid_host_sim::files::load_table;
use canid_host_sim::link::InProcess;
use canid_plant::model::split;
use canid_plant::{Failure, Gap, Leg, Model, SimConfig, Terrain};
use canid_shared::{ControllerId, ModelParams};

/// One closed-loop run.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// For messages.
    pub name: String,
    /// Controllers for the first steps (u1 after).
    pub plan: Vec<ControllerId>,
    /// A gap `(x_near, width)` ahead of the front toe, the firmware
    /// planning across it with the committed table.
    pub gap: Option<(f64, f64)>,
    /// Apex-to-apex steps.
    pub steps: usize,
}

/// Controllers by name.
pub fn plan(names: &str) -> Vec<ControllerId> {
    names
        .split(',')
        .filter(|n| !n.is_empty())
        .map(|n| ControllerId::from_name(n).expect("a controller"))
        .collect()
}

/// u1 alone.
pub fn u1(steps: usize) -> Scenario {
    Scenario {
        name: "u1".into(),
        plan: Vec::new(),
        gap: None,
        steps,
    }
}

/// Maneuver plans that reach far from u1's cycle, each followed by u1.
pub fn maneuvers(steps: usize) -> Vec<Scenario> {
    [
        "fl+5,fl+5,fl+5,fl+5,fl+5",
        "fl+5,fl-5,rl+5",
        "rl+5,rl+5",
        "rl-5,rl-5",
        "f+2,f-2",
        "fl+10,u1,fl-5",
        "rl+5,fl-5,f+2",
    ]
    .iter()
    .map(|p| Scenario {
        name: (*p).into(),
        plan: plan(p),
        gap: None,
        steps,
    })
    .collect()
}

/// `count` random maneuver sequences of one to three controllers (a
/// fixed xorshift64 from `seed`), each run for its length and `tail` u1
/// steps.
pub fn random_sequences(seed: u64, count: usize, tail: usize) -> Vec<Scenario> {
    let mut state = seed;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    (0..count)
        .map(|_| {
            let len = 1 + (next() % 3) as usize;
            let plan: Vec<ControllerId> = (0..len)
                .filter_map(|_| ControllerId::new((next() % 7) as u8).ok())
                .collect();
            Scenario {
                name: plan.iter().map(|c| c.name()).collect::<Vec<_>>().join(","),
                steps: plan.len() + tail,
                plan,
                gap: None,
            }
        })
        .collect()
}

/// Every sequence of three controllers of the extended set (`fl+10`
/// too), each followed by `tail` u1 steps: the basin study's rows, which
/// reach the states furthest from u1's cycle.
pub fn triples(tail: usize) -> Vec<Scenario> {
    let all: Vec<ControllerId> = ControllerId::all().collect();
    let mut out = Vec::new();
    for a in &all {
        for b in &all {
            for c in &all {
                let plan = vec![*a, *b, *c];
                out.push(Scenario {
                    name: format!("{},{},{}", a.name(), b.name(), c.name()),
                    plan,
                    gap: None,
                    steps: 3 + tail,
                });
            }
        }
    }
    out
}

/// Gaps 0.5-2 m ahead, 0.1-0.4 m wide, crossed with the firmware planning.
pub fn gaps(steps: usize) -> Vec<Scenario> {
    let mut out = Vec::new();
    for x_near in [0.5, 1.0, 1.5, 2.0] {
        for width in [0.1, 0.2, 0.3, 0.4] {
            out.push(Scenario {
                name: format!("gap {x_near}:{width}"),
                plan: Vec::new(),
                gap: Some((x_near, width)),
                steps,
            });
        }
    }
    out
}

/// The closed loop of `scenario` from the committed u1 fixed point, as
/// `bound` builds it (fast integrator, firmware in-process).
pub fn closed_loop(scenario: &Scenario) -> ClosedLoop {
    closed_loop_with(scenario, SimConfig::default())
}

/// [`closed_loop`] with the simulation settings `config`.
pub fn closed_loop_with(scenario: &Scenario, config: SimConfig) -> ClosedLoop {
    let start = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
    let model = Model::new(ModelParams::CANID);
    let x = start.to_state(0.0);
    let front_toe_x = model.toe_position(Leg::Front, &split(&x).0)[0];
    let terrain = match scenario.gap {
        Some((x_near, width)) => Terrain::with_gaps(vec![Gap {
            start: front_toe_x + x_near,
            width,
        }]),
        None => Terrain::flat(),
    };
    let navigator = scenario.gap.map(|_| {
        let table = load_table(&workspace_file("mesh-tables/tables/canid8.mesh"))
            .expect("committed mesh table");
        navigator_with(
            table,
            NavigatorPolicy::default(),
            plan_mode(false),
            parse_planner_nodes("16384").expect("capacity"),
        )
    });
    let firmware = configured_firmware(&FirmwareConfig::default(), &scenario.plan, navigator)
        .expect("a plan that fits");
    ClosedLoop::with_link(
        model,
        terrain,
        config,
        &start,
        Box::new(InProcess::new(firmware)),
    )
}

/// Runs `scenario`, calling `each` after every step with the loop and the
/// step's outcome, until the steps are done or the robot falls.
pub fn run(
    mut cl: ClosedLoop,
    scenario: &Scenario,
    mut each: impl FnMut(&ClosedLoop, &Result<StepRecord, Failure>),
) {
    for _ in 0..scenario.steps {
        let step = cl.run_step();
        each(&cl, &step);
        if step.is_err() {
            break;
        }
    }
}
