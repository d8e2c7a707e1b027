//! The sweep's figures: maps like paper Fig. 9 (success coloured by the
//! least foothold clearance, failed in simulation, no plan) and the
//! guaranteed gap width against lookahead (Fig. 10's black line).

use crate::sweep::{SweepCase, Verification};
use crate::MeshToolError;
use plotters::prelude::*;
use std::path::Path;

fn err(path: &Path, e: impl std::fmt::Display) -> MeshToolError {
    MeshToolError::Plot {
        path: path.into(),
        message: e.to_string(),
    }
}

/// A Fig. 9 map for one verification mode.
pub fn feasibility_map(
    path: &Path,
    title: &str,
    cases: &[SweepCase],
    pick: impl Fn(&SweepCase) -> Option<&Verification>,
) -> Result<(), MeshToolError> {
    canid_host_sim::output::register_font(path)?;
    let root = BitMapBackend::new(path, (1100, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let (area, legend) = root.split_vertically(520);
    let mut chart = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.05..2.85, -0.02..0.75)
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("x_near: gap ahead of the front toe at the start (m)")
        .y_desc("w_gap (m)")
        .draw()
        .map_err(|e| err(path, e))?;
    // Clearance colour scale: 0 m yellow to 0.25 m and more dark green.
    let colour = |c: f64| {
        let t = (c / 0.25).clamp(0.0, 1.0);
        RGBColor(
            (230.0 * (1.0 - t)) as u8,
            (200.0 - 80.0 * t) as u8,
            (40.0 * (1.0 - t)) as u8,
        )
    };
    for c in cases {
        let p = (c.x_near, c.w_gap);
        match pick(c) {
            Some(v) if v.success => {
                let fill = colour(v.min_clearance_m.unwrap_or(0.0));
                chart
                    .draw_series(std::iter::once(Circle::new(p, 5, fill.filled())))
                    .map_err(|e| err(path, e))?;
            }
            Some(_) => {
                chart
                    .draw_series(std::iter::once(TriangleMarker::new(p, 5, BLACK.filled())))
                    .map_err(|e| err(path, e))?;
            }
            None => {
                chart
                    .draw_series(std::iter::once(Cross::new(p, 3, RGBColor(190, 190, 190))))
                    .map_err(|e| err(path, e))?;
            }
        }
    }
    legend
        .titled(
            "circles: crossed (yellow 0 m .. green >= 0.25 m foothold clearance); black triangles: failed in simulation; grey x: no plan",
            ("sans-serif", 15),
        )
        .map_err(|e| err(path, e))?;
    root.present().map_err(|e| err(path, e))
}

/// One labelled, coloured line of (lookahead, width) points.
pub type WidthLine<'a> = (&'a str, &'a [(f64, f64)], RGBColor);

/// Fig. 10's line for both modes.
pub fn guaranteed_width_plot(path: &Path, lines: &[WidthLine]) -> Result<(), MeshToolError> {
    canid_host_sim::output::register_font(path)?;
    let root = BitMapBackend::new(path, (900, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Largest gap guaranteed crossed from a lookahead",
            ("sans-serif", 22),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..2.85, 0.0..0.75)
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("lookahead x_near (m)")
        .y_desc("guaranteed w_gap (m)")
        .draw()
        .map_err(|e| err(path, e))?;
    for (name, line, colour) in lines {
        let c = *colour;
        // A staircase: the guarantee holds from each lookahead on.
        let mut pts = Vec::new();
        for w in line.windows(2) {
            pts.push(w[0]);
            pts.push((w[1].0, w[0].1));
        }
        if let Some(last) = line.last() {
            pts.push(*last);
        }
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(3)))
            .map_err(|e| err(path, e))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(path, e))?;
    root.present().map_err(|e| err(path, e))
}

/// A Fig. 10 line with its style: dashed or solid.
pub type StyledLine<'a> = (&'a str, &'a [(f64, f64)], RGBColor, bool);

/// Fig. 10 as the paper draws it: the feasible cases of the 4-DOF sweep
/// (green dots) and the guaranteed-width lines, each a staircase (the
/// guarantee holds from each lookahead on), dashed where asked.
pub fn feasible_set_plot(
    path: &Path,
    feasible: &[(f64, f64)],
    lines: &[StyledLine],
) -> Result<(), MeshToolError> {
    canid_host_sim::output::register_font(path)?;
    let root = BitMapBackend::new(path, (900, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Feasible cases (4-DOF) and the guaranteed gap width",
            ("sans-serif", 22),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..2.85, 0.0..0.75)
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("lookahead x_near (m)")
        .y_desc("w_gap (m)")
        .draw()
        .map_err(|e| err(path, e))?;
    let green = RGBColor(40, 160, 60);
    chart
        .draw_series(feasible.iter().map(|&p| Circle::new(p, 3, green.filled())))
        .map_err(|e| err(path, e))?
        .label("4-DOF: crossed in simulation")
        .legend(move |(x, y)| Circle::new((x + 10, y), 3, green.filled()));
    for (name, line, colour, dashed) in lines {
        let c = *colour;
        let mut pts = Vec::new();
        for w in line.windows(2) {
            pts.push(w[0]);
            pts.push((w[1].0, w[0].1));
        }
        if let Some(last) = line.last() {
            pts.push(*last);
        }
        let style = c.stroke_width(3);
        let drawn = if *dashed {
            chart.draw_series(DashedLineSeries::new(pts, 10, 6, style))
        } else {
            chart.draw_series(LineSeries::new(pts, style))
        };
        drawn
            .map_err(|e| err(path, e))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(path, e))?;
    root.present().map_err(|e| err(path, e))
}
