//! The committed `results/4dof/controllers.json` says what the code does:
//! every fixed point it lists is one, with the step length it lists, and the
//! controllers it calls stable return to their fixed point when pushed off.

// A malformed results file is a test failure, with the reason.
#![allow(clippy::expect_used)]

use canid_mesh_tables::four_dof::control::Controller;
use canid_mesh_tables::four_dof::nominal::NOMINAL;
use canid_mesh_tables::four_dof::section::{Section, StepMap, SECTION_NAMES};
use serde_json::Value;

fn committed() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../results/4dof/controllers.json"
    );
    let text = std::fs::read_to_string(path).expect("results/4dof/controllers.json");
    serde_json::from_str(&text).expect("valid JSON")
}

/// A number of the file; a missing one reads as NaN, which fails every
/// comparison below.
fn number(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or(f64::NAN)
}

fn controller(v: &Value) -> Controller {
    let u = &v["u"];
    Controller {
        rear_touchdown: number(u, "rear_touchdown"),
        front_touchdown: number(u, "front_touchdown"),
        k1: number(u, "k1"),
        k2: number(u, "k2"),
        t_switch: number(u, "t_switch"),
        delta_theta: number(u, "delta_theta"),
    }
}

fn section(v: &Value) -> Section {
    core::array::from_fn(|k| number(&v["fixed_point"], SECTION_NAMES[k]))
}

#[test]
fn the_committed_controllers_do_what_the_file_says() {
    let file = committed();
    let map = StepMap::paper();
    assert_eq!(controller(&file["nominal"]), NOMINAL, "the nominal changed");
    let records: Vec<&Value> = std::iter::once(&file["nominal"])
        .chain(file["controllers"].as_array().expect("controllers").iter())
        .collect();
    assert_eq!(records.len(), 10);
    let (mut fixed, mut stable) = (0, 0);
    for r in records {
        let name = r["name"].as_str().unwrap_or("?");
        if r["fixed_point_converged"].as_bool() != Some(true) {
            continue;
        }
        fixed += 1;
        let u = controller(r);
        let s = section(r);
        let step = map.step(&s, &u).expect("the fixed point steps");
        let end = canid_mesh_tables::four_dof::section::to_section(&step.end);
        let residual = (0..s.len()).fold(0.0f64, |m, k| m.max((end[k] - s[k]).abs()));
        assert!(residual < 1e-7, "{name}: |P(s) - s| = {residual:e}");
        let length = step.step_length().expect("a step length");
        assert!(
            (length - number(r, "step_length_m")).abs() < 1e-9,
            "{name}: L {length} vs the file's"
        );
        if r["stable"].as_bool() == Some(true) {
            stable += 1;
            // Pushed 5 mm/s and 0.01 rad/s off, it is ten times closer after
            // 40 steps (|lambda|max < 0.9 gives 0.9^40 = 0.015).
            let mut x = s;
            x[3] += 5e-3;
            x[6] += 1e-2;
            let x = map
                .settle(&x, &u, 40)
                .expect("a stable bound keeps bounding");
            let off = (0..s.len()).fold(0.0f64, |m, k| m.max((x[k] - s[k]).abs()));
            assert!(off < 1e-3, "{name}: still {off:e} off after 40 steps");
        }
    }
    assert!(
        fixed >= 2 && stable >= 1,
        "{fixed} fixed points, {stable} stable"
    );
}
