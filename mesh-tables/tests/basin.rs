//! The primary gait's basin (`basin`): what u1 carries through 20 steps,
//! with and without the step-to-step apex feedback.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use canid_firmware::FirmwareConfig;
use canid_mesh_tables::apex_feedback::{design, design_sigma};
use canid_mesh_tables::basin::{measure, Basin, DIRECTIONS};
use canid_shared::mesh_table::MeshTable;
use canid_shared::ControllerSet;

const TABLE: &[u8] = include_bytes!("../tables/canid8.mesh");

fn fallen(outcomes: &[canid_mesh_tables::basin::Outcome]) -> Vec<String> {
    outcomes
        .iter()
        .filter(|o| o.valid_start && !o.stood)
        .map(|o| o.start.clone())
        .collect()
}

#[test]
fn u1_carries_every_perturbation_and_every_pair_but_fl10_then_fl5_back() {
    let table = MeshTable::parse(TABLE).expect("committed table");
    let fixed_point = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
    let plain = measure(
        &FirmwareConfig::default(),
        &table,
        &fixed_point,
        ControllerSet::Extended,
        2,
    );
    // Every valid perturbed start stands, to the largest amount tried
    // where every start is one.
    assert_eq!(fallen(&plain.perturbations), Vec::<String>::new());
    for d in &DIRECTIONS {
        let all_valid = plain.in_direction(d.name).iter().all(|o| o.valid_start);
        let largest = plain.largest_stood(d);
        if all_valid {
            assert_eq!(Some(&largest), d.amounts.last(), "{}", d.name);
        } else {
            assert!(largest < d.amounts[d.amounts.len() - 1], "{}", d.name);
        }
    }
    // Some starts are no starts (a toe below the ground: height -4 cm,
    // pitch -0.1 rad and beyond), and are said so.
    let not_run: Vec<_> = plain
        .perturbations
        .iter()
        .filter(|o| !o.valid_start)
        .map(|o| o.start.as_str())
        .collect();
    assert_eq!(not_run.len(), 4, "{not_run:?}");
    // The one pair that falls: the front touchdown angle 10 deg forward,
    // then 5 deg back (15 deg in one step); the body lands on the ground.
    assert_eq!(fallen(&plain.of_length(2)), ["fl+10,fl-5"]);
    assert_eq!(fallen(&plain.of_length(1)), Vec::<String>::new());

    // Under the LQR feedback the designed closed loop is stable (what LQR
    // guarantees on the model it is designed on; whether its slowest mode
    // is faster than the open loop's depends on the rough finite-difference
    // Jacobians through the quantized map, and has gone either way with a
    // change of the fixed point: docs/basin.md, "The apex feedback"), more
    // of the pairs end within d_thr of the fixed point, and the same pair
    // falls.
    let law = design(&fixed_point, &design_sigma(&fixed_point), 1.0, 5.0).expect("designs");
    assert!(
        law.closed_loop_eigenvalue_abs[0] < 1.0,
        "{:?} against {:?}",
        law.closed_loop_eigenvalue_abs,
        law.open_loop_eigenvalue_abs
    );
    let with_feedback = measure(
        &FirmwareConfig {
            feedback: Some(law.law(&fixed_point)),
            ..FirmwareConfig::default()
        },
        &table,
        &fixed_point,
        ControllerSet::Extended,
        2,
    );
    let (stood, back) = Basin::counts(&with_feedback.of_length(2));
    let (plain_stood, plain_back) = Basin::counts(&plain.of_length(2));
    assert_eq!(stood, plain_stood);
    assert!(back > plain_back, "{back} against {plain_back}");
    assert_eq!(fallen(&with_feedback.of_length(2)), ["fl+10,fl-5"]);
}

/// The planner's `BASIN_FALLS` is a copy of what the basin study finds
/// (example `basin_sequences`): every listed sequence falls from the limit
/// cycle under u1, and none of its shorter first or last steps does. A
/// change to the simulator or the controllers that moves these outcomes
/// fails here, and the list is to be printed again with the example.
#[test]
fn the_planners_basin_falls_fall_and_their_shorter_parts_stand() {
    use canid_mesh_tables::basin::run;
    use canid_shared::ControllerId;
    let table = MeshTable::parse(TABLE).expect("committed table");
    let fixed_point = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
    let firmware = FirmwareConfig::default();
    let stands = |indices: &[u8]| {
        let sequence: Vec<ControllerId> = indices
            .iter()
            .map(|&i| ControllerId::new(i).expect("a mesh-table index"))
            .collect();
        run(
            &firmware,
            &table,
            &fixed_point,
            &fixed_point,
            &sequence,
            format!("{indices:?}"),
        )
        .stood
    };
    let falls = canid_firmware::planner::BASIN_FALLS;
    assert!(!falls.is_empty());
    for s in falls {
        assert!(!stands(s), "{s:?} stands: print BASIN_FALLS again");
        for k in 2..s.len() {
            assert!(
                stands(&s[..k]),
                "{:?}, the first steps of {s:?}, falls",
                &s[..k]
            );
        }
        for k in 1..s.len() - 1 {
            assert!(
                stands(&s[k..]),
                "{:?}, the last steps of {s:?}, falls",
                &s[k..]
            );
        }
    }
}
