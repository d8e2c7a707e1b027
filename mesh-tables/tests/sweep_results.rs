//! The committed sweeps (`results/sweep*/sweep.json` and `offgrid.json`)
//! hold the figures the README's sweep table quotes: cases crossed, the
//! small gaps, the off-grid cases, the falls after the gap, and the
//! guaranteed widths, which are also what `guaranteed_width` gives from
//! the files' own cases.

// A malformed results file is a test failure, with the reason.
#![allow(clippy::expect_used)]

use canid_mesh_tables::sweep::{guaranteed_width, SweepCase, Verification};
use serde_json::Value;

fn committed(dir: &str, file: &str) -> Value {
    let path = format!("{}/../results/{dir}/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("a committed sweep");
    serde_json::from_str(&text).expect("valid JSON")
}

/// A run's verification as far as the figures need it (success).
fn verification(v: &Value) -> Option<Verification> {
    v.get("success").map(|s| Verification {
        success: s.as_bool() == Some(true),
        failure: None,
        min_clearance_m: None,
        steps: 0,
        fell_after_gap: None,
        controllers: None,
        back_on_limit_cycle: None,
    })
}

/// A case of the file, as far as the figures need it.
fn case(v: &Value) -> SweepCase {
    SweepCase {
        x_near: v["x_near"].as_f64().unwrap_or(f64::NAN),
        w_gap: v["w_gap"].as_f64().unwrap_or(f64::NAN),
        second_gap: v.get("second_gap").map(|_| [0.0; 2]),
        planned: v["planned"].as_bool() == Some(true),
        planned_by_fallback: v["planned_by_fallback"].as_bool() == Some(true),
        planned_first_gap_only: false,
        plan_length: 0,
        predicted_min_clearance_m: None,
        no_plan_reason: None,
        astar_s: 0.0,
        astar_expanded: 0,
        open_loop: verification(&v["open_loop"]),
        replan: verification(&v["replan"]),
    }
}

fn cases(file: &Value) -> Vec<SweepCase> {
    file["cases"]
        .as_array()
        .expect("cases")
        .iter()
        .map(case)
        .collect()
}

fn open_loop(c: &SweepCase) -> bool {
    c.open_loop.as_ref().is_some_and(|v| v.success)
}

fn replan(c: &SweepCase) -> bool {
    c.replan.as_ref().is_some_and(|v| v.success)
}

/// [open loop, replanning] crossings of the cases `which` picks, and how
/// many it picks.
fn crossed(cases: &[SweepCase], which: impl Fn(&SweepCase) -> bool) -> (usize, [usize; 2]) {
    let picked: Vec<_> = cases.iter().filter(|c| which(c)).collect();
    let ol = picked.iter().filter(|c| open_loop(c)).count();
    let rp = picked.iter().filter(|c| replan(c)).count();
    (picked.len(), [ol, rp])
}

/// The summary's guaranteed-width line `key`, as (lookahead, width).
fn summary_line(file: &Value, key: &str) -> Vec<(f64, f64)> {
    file["summary"][key]
        .as_array()
        .expect("a guaranteed-width line")
        .iter()
        .map(|p| {
            (
                p[0].as_f64().unwrap_or(f64::NAN),
                p[1].as_f64().unwrap_or(f64::NAN),
            )
        })
        .collect()
}

/// The width of `line` from lookahead `l`.
fn at(line: &[(f64, f64)], l: f64) -> f64 {
    line.iter()
        .find(|(x, _)| (x - l).abs() < 1e-9)
        .map_or(f64::NAN, |&(_, w)| w)
}

/// What the README's sweep table says of one committed sweep.
struct Readme {
    dir: &'static str,
    planned: usize,
    by_fallback: usize,
    /// [open loop, replanning] of all 798.
    crossed: [usize; 2],
    /// Of the 282 with w <= 0.30 m, x_near >= 0.5 m.
    small: [usize; 2],
    /// Of those, the 210 with x_near <= 2.2 m.
    small_near: [usize; 2],
    /// Off-grid: of 150 one-gap and 50 two-gap cases.
    one_gap: [usize; 2],
    two_gaps: [usize; 2],
    /// Falls once the rear hip was past the last far edge, grid.
    falls_after_gap: [u64; 2],
    /// Off-grid.
    falls_after_gap_off_grid: [u64; 2],
    /// Guaranteed width from 0.5, 1.0, 1.5 m, [open loop, replanning].
    widths: [[f64; 2]; 3],
    mean_plan_length: f64,
}

const README: [Readme; 3] = [
    Readme {
        dir: "sweep",
        planned: 710,
        by_fallback: 95,
        crossed: [672, 674],
        small: [282, 282],
        small_near: [210, 210],
        one_gap: [149, 150],
        two_gaps: [45, 48],
        falls_after_gap: [0, 0],
        falls_after_gap_off_grid: [0, 0],
        widths: [[0.30, 0.30], [0.30, 0.30], [0.30, 0.30]],
        mean_plan_length: 5.5,
    },
    Readme {
        dir: "sweep-paper-set",
        planned: 610,
        by_fallback: 179,
        crossed: [527, 524],
        small: [280, 280],
        small_near: [209, 209],
        one_gap: [148, 148],
        two_gaps: [47, 50],
        falls_after_gap: [0, 0],
        falls_after_gap_off_grid: [0, 0],
        widths: [[0.25, 0.25], [0.25, 0.25], [0.25, 0.25]],
        mean_plan_length: 5.3,
    },
    Readme {
        dir: "sweep-paper",
        planned: 610,
        by_fallback: 0,
        crossed: [482, 480],
        small: [249, 268],
        small_near: [191, 201],
        one_gap: [138, 143],
        two_gaps: [38, 42],
        falls_after_gap: [3, 4],
        falls_after_gap_off_grid: [0, 0],
        widths: [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]],
        mean_plan_length: 5.3,
    },
];

#[test]
fn the_committed_sweeps_hold_the_readmes_figures() {
    for r in &README {
        let dir = r.dir;
        let file = committed(dir, "sweep.json");
        let all = cases(&file);
        let summary = &file["summary"];
        let count = |key: &str| summary[key].as_u64().unwrap_or(u64::MAX);

        // The grid: 0..2.8 m by 0.05..0.7 m.
        assert_eq!((all.len(), count("cases")), (798, 798), "{dir}");
        let planned = all.iter().filter(|c| c.planned).count();
        let by_fallback = all.iter().filter(|c| c.planned_by_fallback).count();
        assert_eq!(
            (planned, by_fallback, count("planned")),
            (r.planned, r.by_fallback, r.planned as u64),
            "{dir}: planned"
        );
        let (_, both) = crossed(&all, |_| true);
        assert_eq!(both, r.crossed, "{dir}: crossed of 798");
        assert_eq!(
            [count("open_loop_success"), count("replan_success")],
            r.crossed.map(|n| n as u64),
            "{dir}: the summary's crossed"
        );
        let small = |c: &SweepCase| c.w_gap <= 0.30 + 1e-9 && c.x_near >= 0.5 - 1e-9;
        assert_eq!(crossed(&all, small), (282, r.small), "{dir}: small gaps");
        assert_eq!(
            crossed(&all, |c| small(c) && c.x_near <= 2.2 + 1e-9),
            (210, r.small_near),
            "{dir}: small gaps from 0.5 to 2.2 m"
        );
        assert_eq!(
            [
                count("open_loop_falls_after_gap"),
                count("replan_falls_after_gap")
            ],
            r.falls_after_gap,
            "{dir}: falls after the gap"
        );
        let mean = summary["mean_plan_length"].as_f64().unwrap_or(f64::NAN);
        assert!(
            (mean - r.mean_plan_length).abs() < 0.05,
            "{dir}: mean plan length {mean}"
        );

        // The guaranteed widths: the summary's lines are what
        // guaranteed_width gives from the cases, with the README's figures.
        let lines = [
            guaranteed_width(&all, open_loop),
            guaranteed_width(&all, replan),
        ];
        for (line, key) in lines
            .iter()
            .zip(["guaranteed_width_open_loop", "guaranteed_width_replan"])
        {
            assert_eq!(*line, summary_line(&file, key), "{dir}: {key}");
            assert_eq!(line.len(), 57, "{dir}: {key}: lookaheads 0..2.8 m");
        }
        for (l, want) in [0.5, 1.0, 1.5].into_iter().zip(r.widths) {
            let got = [at(&lines[0], l), at(&lines[1], l)];
            assert_eq!(got, want, "{dir}: guaranteed width from {l} m");
        }

        // Off grid: 150 cases with one gap, 50 with two.
        let file = committed(dir, "offgrid.json");
        let off = cases(&file);
        let one = |c: &SweepCase| c.second_gap.is_none();
        assert_eq!(crossed(&off, one), (150, r.one_gap), "{dir}: off-grid");
        assert_eq!(
            crossed(&off, |c| !one(c)),
            (50, r.two_gaps),
            "{dir}: off-grid, two gaps"
        );
        let summary = &file["summary"];
        let count = |key: &str| summary[key].as_u64().unwrap_or(u64::MAX);
        assert_eq!(
            [
                count("open_loop_falls_after_gap"),
                count("replan_falls_after_gap")
            ],
            r.falls_after_gap_off_grid,
            "{dir}: off-grid falls after the gap"
        );
    }
}
