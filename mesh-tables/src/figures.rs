//! The sweep's figures: maps like paper Fig. 9 (success coloured by the
//! least foothold clearance, failed in simulation, no plan, with the
//! guaranteed-width lines over them) and the guaranteed gap width against
//! lookahead (Fig. 10's lines). Every legend sits in a strip of its own
//! under the chart, so it never covers data; the grid is light, so the
//! markers read over it.

use crate::sweep::{SweepCase, Verification};
use crate::MeshToolError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

fn err(path: &Path, e: impl std::fmt::Display) -> MeshToolError {
    MeshToolError::Plot {
        path: path.into(),
        message: e.to_string(),
    }
}

/// The grid's lines: light enough for markers and lines to read over it.
const GRID_FINE: RGBColor = RGBColor(242, 242, 242);
const GRID_BOLD: RGBColor = RGBColor(218, 218, 218);

/// A Fig. 10 line with its style: dashed or solid.
pub type StyledLine<'a> = (&'a str, &'a [(f64, f64)], RGBColor, bool);

/// How a legend entry's key is drawn.
enum Key {
    /// A line, dashed or solid.
    Line(RGBColor, bool),
    /// A filled dot.
    Dot(RGBColor),
}

/// Draws `entries` in rows of `columns` into `area` (a strip under the
/// chart).
fn draw_legend(
    path: &Path,
    area: &DrawingArea<BitMapBackend, Shift>,
    entries: &[(&str, Key)],
    columns: usize,
) -> Result<(), MeshToolError> {
    let (width, _) = area.dim_in_pixel();
    let column_width = (width as i32 - 40) / columns.max(1) as i32;
    for (k, (label, key)) in entries.iter().enumerate() {
        let x = 30 + (k % columns) as i32 * column_width;
        let y = 12 + (k / columns) as i32 * 20;
        match key {
            Key::Line(c, dashed) => {
                let style = c.stroke_width(3);
                if *dashed {
                    for dash in 0..3 {
                        let x0 = x + dash * 10;
                        area.draw(&PathElement::new(vec![(x0, y), (x0 + 6, y)], style))
                            .map_err(|e| err(path, e))?;
                    }
                } else {
                    area.draw(&PathElement::new(vec![(x, y), (x + 26, y)], style))
                        .map_err(|e| err(path, e))?;
                }
            }
            Key::Dot(c) => {
                area.draw(&Circle::new((x + 13, y), 4, c.filled()))
                    .map_err(|e| err(path, e))?;
            }
        }
        area.draw(&Text::new(
            label.to_string(),
            (x + 34, y - 7),
            ("sans-serif", 14),
        ))
        .map_err(|e| err(path, e))?;
    }
    Ok(())
}

/// The points of `line` as a staircase: the guarantee holds from each
/// lookahead on, up to the next.
fn staircase(line: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut pts = Vec::new();
    for w in line.windows(2) {
        pts.push(w[0]);
        pts.push((w[1].0, w[0].1));
    }
    if let Some(last) = line.last() {
        pts.push(*last);
    }
    pts
}

/// Draws `lines` as staircases on `chart`.
fn draw_lines<DB: DrawingBackend>(
    path: &Path,
    chart: &mut ChartContext<
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    lines: &[StyledLine],
) -> Result<(), MeshToolError>
where
    DB::ErrorType: 'static,
{
    for (_, line, colour, dashed) in lines {
        let style = colour.stroke_width(3);
        let pts = staircase(line);
        if *dashed {
            chart
                .draw_series(DashedLineSeries::new(pts, 10, 6, style))
                .map_err(|e| err(path, e))?;
        } else {
            chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(|e| err(path, e))?;
        }
    }
    Ok(())
}

/// The legend entries of `lines`.
fn line_keys<'a>(lines: &[StyledLine<'a>]) -> Vec<(&'a str, Key)> {
    lines
        .iter()
        .map(|(name, _, colour, dashed)| (*name, Key::Line(*colour, *dashed)))
        .collect()
}

/// Rows a legend of `entries` entries in `columns` columns takes, px.
fn legend_height(entries: usize, columns: usize) -> u32 {
    (entries.div_ceil(columns.max(1)) as u32) * 20 + 8
}

/// A Fig. 9 map for one verification mode, with `lines` (the guaranteed
/// widths: Fig. 9's black line, "the largest gap w_gap that can be
/// reliably crossed given a lookahead distance of x_near") over it.
pub fn feasibility_map(
    path: &Path,
    title: &str,
    cases: &[SweepCase],
    pick: impl Fn(&SweepCase) -> Option<&Verification>,
    lines: &[StyledLine],
) -> Result<(), MeshToolError> {
    canid_host_sim::output::register_font(path)?;
    let keys = line_keys(lines);
    let key_height = legend_height(keys.len(), 2);
    let height = 540 + key_height;
    let root = BitMapBackend::new(path, (1100, height)).into_drawing_area();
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
        .light_line_style(GRID_FINE)
        .bold_line_style(GRID_BOLD)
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
    draw_lines(path, &mut chart, lines)?;
    let (markers, line_legend) = legend.split_vertically(20);
    markers
        .titled(
            "circles: crossed (yellow 0 m .. green >= 0.25 m foothold clearance); black triangles: failed in simulation; grey x: no plan",
            ("sans-serif", 15),
        )
        .map_err(|e| err(path, e))?;
    draw_legend(path, &line_legend, &keys, 2)?;
    root.present().map_err(|e| err(path, e))
}

/// One labelled, coloured line of (lookahead, width) points.
pub type WidthLine<'a> = (&'a str, &'a [(f64, f64)], RGBColor);

/// Fig. 10's line for both modes.
pub fn guaranteed_width_plot(path: &Path, lines: &[WidthLine]) -> Result<(), MeshToolError> {
    let styled: Vec<StyledLine> = lines
        .iter()
        .map(|(name, line, colour)| (*name, *line, *colour, false))
        .collect();
    lines_plot(
        path,
        "Largest gap guaranteed crossed from a lookahead",
        "guaranteed w_gap (m)",
        &[],
        &styled,
    )
}

/// Fig. 10 as the paper draws it: the feasible cases of the 4-DOF sweep
/// (green dots) and the guaranteed-width lines, each a staircase (the
/// guarantee holds from each lookahead on), dashed where asked.
pub fn feasible_set_plot(
    path: &Path,
    feasible: &[(f64, f64)],
    lines: &[StyledLine],
) -> Result<(), MeshToolError> {
    lines_plot(
        path,
        "Feasible cases (4-DOF) and the guaranteed gap width",
        "w_gap (m)",
        feasible,
        lines,
    )
}

/// Width lines against lookahead over the `feasible` cases (green dots,
/// when any). The w axis starts below 0, so a line at 0 m shows above
/// the axis instead of under it.
fn lines_plot(
    path: &Path,
    title: &str,
    y_desc: &str,
    feasible: &[(f64, f64)],
    lines: &[StyledLine],
) -> Result<(), MeshToolError> {
    canid_host_sim::output::register_font(path)?;
    let green = RGBColor(40, 160, 60);
    let mut keys = Vec::new();
    if !feasible.is_empty() {
        keys.push(("4-DOF: crossed in simulation", Key::Dot(green)));
    }
    keys.extend(line_keys(lines));
    let key_height = legend_height(keys.len(), 2);
    let root = BitMapBackend::new(path, (900, 480 + key_height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let (area, legend) = root.split_vertically(480);
    let mut chart = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.02..2.85, -0.03..0.75)
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .light_line_style(GRID_FINE)
        .bold_line_style(GRID_BOLD)
        .x_desc("lookahead x_near (m)")
        .y_desc(y_desc)
        .draw()
        .map_err(|e| err(path, e))?;
    chart
        .draw_series(feasible.iter().map(|&p| Circle::new(p, 3, green.filled())))
        .map_err(|e| err(path, e))?;
    draw_lines(path, &mut chart, lines)?;
    draw_legend(path, &legend, &keys, 2)?;
    root.present().map_err(|e| err(path, e))
}

/// One panel of the robustness figure: success against one drawn value,
/// per bin (bin centre, successes, draws) for replanning and open loop.
pub struct SuccessPanel<'a> {
    /// What the x axis is (`latency (ms)`, `k1 factor`).
    pub x_desc: &'a str,
    /// The value's range.
    pub range: [f64; 2],
    /// Replanning's bins.
    pub replan: &'a [(f64, usize, usize)],
    /// Open loop's bins.
    pub open_loop: &'a [(f64, usize, usize)],
}

/// The robustness figure: success (share crossed, %) against each drawn
/// value, one panel each, in rows of `columns`, both modes, with
/// `title` over them. A bin's point is its share of the draws in it.
pub fn success_panels(
    path: &Path,
    title: &str,
    panels: &[SuccessPanel],
    columns: usize,
) -> Result<(), MeshToolError> {
    canid_host_sim::output::register_font(path)?;
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns).max(1);
    let (panel_w, panel_h) = (300u32, 220u32);
    let replan_colour = RGBColor(30, 100, 200);
    let open_colour = RGBColor(220, 110, 20);
    let keys = [
        ("replanning", Key::Line(replan_colour, false)),
        ("open loop", Key::Line(open_colour, true)),
    ];
    let key_height = legend_height(keys.len(), 2);
    let width = panel_w * columns as u32;
    let height = 40 + panel_h * rows as u32;
    let root = BitMapBackend::new(path, (width, height + key_height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let (body, legend) = root.split_vertically(height);
    let (caption, grid) = body.split_vertically(40);
    caption
        .titled(title, ("sans-serif", 22))
        .map_err(|e| err(path, e))?;
    let cells = grid.split_evenly((rows, columns));
    for (panel, cell) in panels.iter().zip(cells.iter()) {
        let [low, high] = panel.range;
        let pad = ((high - low) * 0.05).max(1e-3);
        let mut chart = ChartBuilder::on(cell)
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(40)
            .build_cartesian_2d((low - pad)..(high + pad), 0.0..105.0)
            .map_err(|e| err(path, e))?;
        chart
            .configure_mesh()
            .light_line_style(GRID_FINE)
            .bold_line_style(GRID_BOLD)
            .x_desc(panel.x_desc)
            .y_desc("crossed (%)")
            .x_labels(5)
            .y_labels(6)
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(|e| err(path, e))?;
        for (bins, colour, dashed) in [
            (panel.replan, replan_colour, false),
            (panel.open_loop, open_colour, true),
        ] {
            let points: Vec<(f64, f64)> = bins
                .iter()
                .map(|&(x, s, n)| (x, 100.0 * s as f64 / n.max(1) as f64))
                .collect();
            let style = colour.stroke_width(2);
            if dashed {
                chart
                    .draw_series(DashedLineSeries::new(points.clone(), 8, 5, style))
                    .map_err(|e| err(path, e))?;
            } else {
                chart
                    .draw_series(LineSeries::new(points.clone(), style))
                    .map_err(|e| err(path, e))?;
            }
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(|e| err(path, e))?;
        }
    }
    draw_legend(path, &legend, &keys, 2)?;
    root.present().map_err(|e| err(path, e))
}
