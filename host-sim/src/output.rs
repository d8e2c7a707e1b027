//! Run outputs: the per-tick trajectory CSV, the candump bus log and the
//! PNG plot ([`crate::run_files::RunFiles`] creates and streams them).
//!
//! The CSV prints every float with Rust's shortest round-trip formatting, so
//! the same run gives the same bytes and the values read back exactly.

use crate::closed_loop::{StepRecord, TickSample};
use crate::decimal::{push_display, DisplayFloat};
use crate::SimError;
use canid_plant::model::{split, Leg, Model};
use canid_plant::terrain::Terrain;
use canid_shared::kinematics::Pose;
use canid_shared::Coordinate;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// The CSV header.
pub const CSV_HEADER: &str = "time_s,th1_rad,th2_rad,th3_rad,th4_rad,r1_m,r4_m,x1_m,y1_m,\
th1_dot,th2_dot,th3_dot,th4_dot,r1_dot,r4_dot,x1_dot,y1_dot,\
tau_rear_hip_Nm,tau_front_hip_Nm,tau_spine_Nm,contact_rear,contact_front,\
ground_rear_x_N,ground_rear_y_N,ground_front_x_N,ground_front_y_N,controller,phase";

/// The trajectory as CSV text, one row per control tick.
pub fn trajectory_csv(samples: &[TickSample]) -> String {
    let mut out = String::with_capacity(samples.len() * 400);
    out.push_str(CSV_HEADER);
    out.push('\n');
    csv_rows(&mut out, samples);
    out
}

/// Appends one CSV row per sample to `out`.
pub fn csv_rows(out: &mut String, samples: &[TickSample]) {
    for s in samples {
        push_display(out, s.time);
        for v in s.x {
            field(out, v);
        }
        let c = s.command;
        for torque in [c.rear_hip_torque, c.front_hip_torque, c.spine_torque] {
            field(out, torque);
        }
        for contact in s.contact {
            out.push_str(if contact { ",1" } else { ",0" });
        }
        for f in s.ground_forces {
            field(out, f[0]);
            field(out, f[1]);
        }
        let _ = writeln!(out, ",{},{}", s.controller.name(), s.phase);
    }
}

/// A comma and the float as `{}` writes it (see `decimal`), at a fraction
/// of the cost.
fn field<F: DisplayFloat>(out: &mut String, v: F) {
    out.push(',');
    push_display(out, v);
}

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Registers the embedded DejaVu Sans as "sans-serif" for plotters, to
/// draw `image` with.
pub fn register_font(image: &Path) -> Result<(), SimError> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).map_err(|_| {
        SimError::Plot {
            path: image.into(),
            message: "the embedded font is not a valid TTF".into(),
        }
    })
}

type Series = Vec<(f64, f64)>;

/// One panel: title, unit, and its labelled, coloured lines.
type Panel<'a> = (&'a str, &'a str, Vec<(&'a str, &'a Series, RGBColor)>);

fn range(series: &[&Series]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for (_, y) in s.iter() {
            lo = lo.min(*y);
            hi = hi.max(*y);
        }
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    (lo - pad, hi + pad)
}

/// Draws body pitch, hip heights, leg angles and spine angle over time (with
/// touchdowns marked), and a side view of the hip paths over the footholds
/// and gaps. Writes a PNG.
pub fn plot_run(
    path: &Path,
    model: &Model,
    samples: &[TickSample],
    steps: &[StepRecord],
    terrain: &Terrain,
) -> Result<(), SimError> {
    register_font(path)?;
    let err = |e: &dyn std::fmt::Display| SimError::Plot {
        path: path.into(),
        message: e.to_string(),
    };
    let root = BitMapBackend::new(path, (1400, 1500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let panels = root.split_evenly((5, 1));
    let t_end = samples.last().map(|s| s.time).unwrap_or(1.0).max(1e-3);
    let deg = |v: f64| v.to_degrees();
    let col =
        |c: Coordinate| -> Series { samples.iter().map(|s| (s.time, s.x[c.index()])).collect() };
    let pitch_rear: Series = col(Coordinate::Th2)
        .into_iter()
        .map(|(t, v)| (t, deg(v)))
        .collect();
    let pitch_front: Series = col(Coordinate::Th3)
        .into_iter()
        .map(|(t, v)| (t, deg(v)))
        .collect();
    let hip_rear = col(Coordinate::Y1);
    let hip_front: Series = samples
        .iter()
        .map(|s| {
            (
                s.time,
                crate::closed_loop::hip_height(model, &s.x, Leg::Front),
            )
        })
        .collect();
    let leg_rear: Series = col(Coordinate::Th1)
        .into_iter()
        .map(|(t, v)| (t, deg(v)))
        .collect();
    let leg_front: Series = col(Coordinate::Th4)
        .into_iter()
        .map(|(t, v)| (t, deg(v)))
        .collect();
    let spine: Series = samples
        .iter()
        .map(|s| {
            (
                s.time,
                deg(s.x[Coordinate::Th3.index()] - s.x[Coordinate::Th2.index()]),
            )
        })
        .collect();
    let touchdowns: Vec<(f64, Leg)> = steps
        .iter()
        .flat_map(|s| s.footholds.iter().map(|f| (f.time, f.leg)))
        .collect();
    let leg_color = |leg: Leg| if leg == Leg::Rear { RED } else { BLUE };

    let time_panels: [Panel; 4] = [
        (
            "Body pitch",
            "deg",
            vec![
                ("rear th2", &pitch_rear, RED),
                ("front th3", &pitch_front, BLUE),
            ],
        ),
        (
            "Hip heights (touchdowns marked)",
            "m",
            vec![
                ("rear hip", &hip_rear, RED),
                ("front hip", &hip_front, BLUE),
            ],
        ),
        (
            "Leg angles",
            "deg",
            vec![
                ("rear th1", &leg_rear, RED),
                ("front th4", &leg_front, BLUE),
            ],
        ),
        (
            "Spine angle th3 - th2",
            "deg",
            vec![("spine", &spine, BLACK)],
        ),
    ];
    for (k, (title, unit, lines)) in time_panels.iter().enumerate() {
        let all: Vec<&Series> = lines.iter().map(|l| l.1).collect();
        let (lo, hi) = range(&all);
        let lo = if k == 1 { lo.min(0.0) } else { lo };
        let mut chart = ChartBuilder::on(&panels[k])
            .caption(*title, ("sans-serif", 22))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, lo..hi)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(*unit)
            .draw()
            .map_err(|e| err(&e))?;
        for (name, series, color) in lines {
            let c = *color;
            chart
                .draw_series(LineSeries::new(series.iter().copied(), c.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
        }
        if k == 1 {
            chart
                .draw_series(touchdowns.iter().map(|(t, leg)| {
                    TriangleMarker::new((*t, lo + 0.02 * (hi - lo)), 7, leg_color(*leg).filled())
                }))
                .map_err(|e| err(&e))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(&e))?;
    }

    // Side view: hip paths over x, footholds on the ground, gaps shaded.
    let x_of = |s: &TickSample| split(&s.x).0;
    let rear_path: Series = samples
        .iter()
        .map(|s| (x_of(s)[Coordinate::X1.index()], s.x[Coordinate::Y1.index()]))
        .collect();
    let front_path: Series = samples
        .iter()
        .map(|s| {
            let p = model.kinematics.hips[1].position(&Pose::new(&x_of(s)));
            (p[0], p[1])
        })
        .collect();
    let x_lo = rear_path.first().map(|p| p.0).unwrap_or(0.0) - 0.3;
    let x_hi = front_path.last().map(|p| p.0).unwrap_or(1.0) + 0.5;
    let mut chart = ChartBuilder::on(&panels[4])
        .caption(
            "Side view: hip paths, footholds (triangles), gaps (grey)",
            ("sans-serif", 22),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(x_lo..x_hi, -0.1..0.6)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("m")
        .draw()
        .map_err(|e| err(&e))?;
    chart
        .draw_series(terrain.gaps().iter().map(|g| {
            Rectangle::new(
                [(g.start, -0.1), (g.end(), 0.0)],
                RGBColor(160, 160, 160).filled(),
            )
        }))
        .map_err(|e| err(&e))?;
    chart
        .draw_series(LineSeries::new(vec![(x_lo, 0.0), (x_hi, 0.0)], BLACK))
        .map_err(|e| err(&e))?;
    for (series, color) in [(&rear_path, RED), (&front_path, BLUE)] {
        chart
            .draw_series(LineSeries::new(
                series.iter().copied(),
                color.stroke_width(2),
            ))
            .map_err(|e| err(&e))?;
    }
    chart
        .draw_series(steps.iter().flat_map(|s| {
            s.footholds
                .iter()
                .map(|f| TriangleMarker::new((f.position[0], 0.0), 7, leg_color(f.leg).filled()))
        }))
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The bus log in `candump -l` format: `(seconds.micros) iface ID#DATA`,
/// stamped with simulated time (so a lockstep log is the same every run).
pub fn candump_log(frames: &[crate::closed_loop::LoggedFrame], interface: &str) -> String {
    let mut out = String::with_capacity(frames.len() * 40);
    candump_lines(&mut out, frames, interface);
    out
}

/// Appends one `candump -l` line per frame to `out`.
pub fn candump_lines(
    out: &mut String,
    frames: &[crate::closed_loop::LoggedFrame],
    interface: &str,
) {
    for f in frames {
        // Writing to a String cannot fail.
        let _ = canid_shared::protocol::candump::write_line(out, f.time_us, interface, &f.frame);
        out.push('\n');
    }
}
