//! Meshing is deterministic, and the committed tables are sound.

use canid_firmware::FirmwareConfig;
use canid_host_sim::cycles;
use canid_mesh_tables::mesh::canid8::{reachable_scaling, table_contents, StepContext};
use canid_mesh_tables::mesh::samples::{sample_transitions, verify_goals, GoalCheck};
use canid_mesh_tables::mesh::{generate, SectionMap, MAX_NODES};
use canid_plant::{ApexState, Model, SimConfig};
use canid_shared::mesh_table::{encode, MeshTable, Successor};
use canid_shared::{ControllerId, ControllerSet, ModelParams};

fn ctx() -> StepContext {
    StepContext::new(
        Model::new(ModelParams::CANID),
        SimConfig::default(),
        FirmwareConfig::default(),
        ControllerSet::Paper,
    )
}

#[test]
fn two_mesh_runs_give_identical_bytes_and_know_their_error() {
    let seed = cycles::committed_u1().expect("committed limit cycle");
    let c = ctx();
    let (mean, sigma) = reachable_scaling(&c, &seed);
    let seed = seed.to_vector();
    let run = |c: &StepContext| {
        let mut mesh = generate(c, &seed, 3.0, mean, sigma, MAX_NODES, 3, &()).expect("meshes");
        sample_transitions(c, &mut mesh, 4).expect("samples");
        let check = GoalCheck {
            radius: 1.0,
            steps: 3,
            back_radius: 1.0,
            back_steps: 1,
        };
        let (candidates, goals) = verify_goals(c, &mut mesh, 4, &check).expect("goals");
        assert!(candidates >= 1 && goals <= candidates);
        assert!(mesh.goal[0], "the limit-cycle node is a goal");
        (encode(&table_contents(&mesh, 3)).expect("encodes"), mesh)
    };
    // The second run with a context that has taken no step: what the
    // first remembered (the walks' and its own steps' linkages) changes
    // nothing, as every state stepped from is remembered before.
    let ((a, mesh), (b, _)) = (run(&c), run(&ctx()));
    assert_eq!(a, b);
    let t = MeshTable::parse(&a).expect("parses");
    assert!(t.node_count() > 3, "{} nodes", t.node_count());
    assert_eq!(t.header().samples, 4);
    // Sampling measured something: some transition's footholds spread.
    assert!(
        mesh.transitions
            .iter()
            .any(|t| t.rear_spread > 0.0 || t.front_spread > 0.0),
        "no spread anywhere"
    );
}

#[test]
fn the_committed_tables_parse_hold_their_sets_and_start_on_the_limit_cycle() {
    for (file, set) in [
        ("canid8.mesh", ControllerSet::Extended),
        ("canid8-paper.mesh", ControllerSet::Paper),
    ] {
        let path = format!("{}/tables/{file}", env!("CARGO_MANIFEST_DIR"));
        let bytes = std::fs::read(&path).expect("committed table");
        assert!(
            bytes.len() <= 512 * 1024,
            "{file}: {} bytes over the 512 KiB budget",
            bytes.len()
        );
        let t = MeshTable::parse(&bytes).expect("parses");
        assert_eq!(t.controller_set(), set, "{file}");
        assert_eq!(t.controller_count(), set.len(), "{file}");
        let u1 = cycles::committed_u1()
            .expect("limit cycle")
            .to_vector()
            .map(|v| v as f32);
        let (node, distance) = t.nearest(&u1);
        assert_eq!(node, t.header().limit_cycle_node as usize, "{file}");
        assert!(distance < 0.01, "{file}: {distance}");
        // u1 from the limit-cycle node stays there.
        assert_eq!(
            t.transition(node, 0).successor,
            Successor::Node(node as u16),
            "{file}"
        );
    }
}

#[test]
fn the_extended_set_meshes_eight_transitions_a_node_with_the_paper_sets_sigma() {
    let seed = cycles::committed_u1().expect("committed limit cycle");
    let paper = ctx();
    let extended = StepContext {
        controllers: ControllerSet::Extended,
        ..ctx()
    };
    // One sigma for both tables (the walks draw from the paper's seven).
    let (mean, sigma) = reachable_scaling(&extended, &seed);
    assert_eq!((mean, sigma), reachable_scaling(&paper, &seed));
    let mesh = generate(
        &extended,
        &seed.to_vector(),
        3.0,
        mean,
        sigma,
        MAX_NODES,
        0,
        &(),
    )
    .expect("meshes");
    assert_eq!(mesh.controller_count, 8);
    assert_eq!(mesh.transitions.len(), 8 * mesh.nodes.len());
    // Goals are not verified here (that is the first test's); a table's
    // limit-cycle node must be one, so it is marked as verify_goals does.
    let mut mesh = mesh;
    mesh.goal[0] = true;
    let t = encode(&table_contents(&mesh, 3)).expect("encodes");
    let t = MeshTable::parse(&t).expect("parses");
    assert_eq!(t.controller_set(), ControllerSet::Extended);
}

#[test]
fn a_step_from_the_end_of_a_step_takes_that_steps_linkages() {
    let seed = cycles::committed_u1().expect("committed limit cycle");
    let c = StepContext {
        controllers: ControllerSet::Extended,
        ..ctx()
    };
    let plain = |start: &ApexState, u: ControllerId| {
        canid_host_sim::apex_map(&c.model, &c.config, &c.firmware, u, start)
    };
    let with = |start: &ApexState, u: ControllerId, l| {
        canid_host_sim::apex_map_with_linkages(&c.model, &c.config, &c.firmware, u, start, Some(l))
    };
    // From a start no step ended at: the apex map as it was, bit for bit.
    let mut moving = None;
    for u in ControllerSet::Extended.ids() {
        let step = c.step(&seed, u).expect("bounds");
        assert_eq!(Ok(&step), plain(&seed, u).as_ref());
        let end = step.end_apex();
        assert_eq!(c.linkages.get(&end.to_vector()), Some(step.end_linkages));
        // A ramp that began at the apex itself (a liftoff there) is the
        // one a restart on the toe's dent begins too: one that began
        // before it is what a restart that settles the linkages misses.
        let begun = |l: &canid_plant::Linkages| l.ramps.iter().flatten().any(|r| r.t0 < 0.0);
        if moving.is_none() && begun(&step.end_linkages) {
            moving = Some(step);
        }
    }
    // A ramp under way at the end of some step from the limit cycle.
    let step = moving.expect("a step that ends with a ramp under way");
    let (end, linkages) = (step.end_apex(), step.end_linkages);
    let u1 = ControllerId::PRIMARY;
    let next = c.step(&end, u1);
    assert_eq!(next, with(&end, u1, &linkages));
    assert_ne!(next, plain(&end, u1));
    // Through the section map, and for a start in the cell of that end
    // (no step ended there): with the end's linkages.
    let section = SectionMap::step(&c, &end.to_vector(), 0)
        .expect("a controller of the set")
        .expect("bounds");
    assert_eq!(section.end, next.expect("bounds").end_apex().to_vector());
    let mut moved = end.to_vector();
    moved[0] += 1e-4;
    let near = SectionMap::step_near(&c, &moved, &end.to_vector(), 0)
        .expect("a controller of the set")
        .expect("bounds");
    let expected = with(&ApexState::from_vector(&moved), u1, &linkages).expect("bounds");
    assert_eq!(near.end, expected.end_apex().to_vector());
}

#[test]
fn a_robust_mesh_steps_its_samples_on_its_plants() {
    // The same mesh sampled on the nominal robot and on one whose sensors
    // are 10 ms late (u1 falls there within a few steps, the maneuvers
    // sooner): the nodes and nominal transitions are the same, and the
    // late robot's samples fail where the nominal's do not.
    use canid_host_sim::effects::LoopEffects;
    use canid_mesh_tables::mesh::canid8::SamplePlant;
    let seed = cycles::committed_u1().expect("committed limit cycle");
    let c = ctx();
    let (mean, sigma) = reachable_scaling(&c, &seed);
    let seed = seed.to_vector();
    let mesh = generate(&c, &seed, 3.0, mean, sigma, MAX_NODES, 3, &()).expect("meshes");
    let (mut nominal, mut late) = (mesh.clone(), mesh);
    sample_transitions(&c, &mut nominal, 4).expect("samples");
    let robust = StepContext {
        sample_plants: vec![SamplePlant {
            model: c.model.clone(),
            config: c.config,
            effects: LoopEffects {
                sensor_latency_us: 10_000,
                ..LoopEffects::default()
            },
            firmware: FirmwareConfig::default(),
        }],
        ..ctx()
    };
    sample_transitions(&robust, &mut late, 4).expect("samples");
    assert_eq!(nominal.nodes, late.nodes);
    let failed = |m: &canid_mesh_tables::mesh::Mesh<15>| {
        m.transitions
            .iter()
            .filter(|t| matches!(t.successor, Successor::Node(_)))
            .map(|t| u32::from(t.failed_samples))
            .sum::<u32>()
    };
    assert!(
        failed(&late) > failed(&nominal),
        "late {} nominal {}",
        failed(&late),
        failed(&nominal)
    );
}
