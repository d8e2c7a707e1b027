//! Drawing one frame of the animation with plotters: the ground and its
//! gaps, the footholds, the robot as a stick figure and the text lines.

use super::{Run, HEADER, HEIGHT, WIDTH};
use crate::closed_loop::{PlannerSnapshot, TickSample};
use canid_plant::model::{split, Leg, State};
use canid_plant::simulation::ContactEvent;
use canid_shared::kinematics::Pose;
use canid_shared::Coordinate;
use plotters::prelude::*;

/// Pixels per metre.
const SCALE: f64 = 400.0;
/// Metres of ground shown below y = 0.
const BELOW: f64 = 0.1;
/// Points are clamped to this many pixels off the frame.
const FAR_PX: f64 = 10_000.0;

/// The palette: everything the frames draw with, and blends for the text.
pub const PALETTE: [[u8; 3]; 24] = [
    [255, 255, 255], // background
    [0, 0, 0],       // text, front body
    [225, 210, 180], // ground
    [110, 80, 40],   // ground surface, gap walls
    [200, 30, 30],   // rear leg
    [30, 70, 200],   // front leg
    [240, 175, 175], // old rear footholds
    [175, 190, 240], // old front footholds
    [90, 90, 90],    // rear body
    [0, 120, 60],    // planner line
    [220, 120, 0],   // recovering
    [32, 32, 32],
    [64, 64, 64],
    [128, 128, 128],
    [160, 160, 160],
    [192, 192, 192],
    [224, 224, 224],
    [170, 155, 130], // text on the ground
    [115, 105, 90],
    [60, 55, 45],
    [128, 190, 158], // planner text edges
    [238, 188, 128], // recovering text edges
    [228, 143, 143], // rear, failure text edges
    [143, 163, 228], // front text edges
];

fn rgb(k: usize) -> RGBColor {
    let [r, g, b] = PALETTE[k];
    RGBColor(r, g, b)
}

/// A search of the navigator: when, and where the rear hip was.
#[derive(Debug, Clone, Copy)]
struct Search {
    time: f64,
    rear_hip_x: f64,
}

/// The run prepared for drawing frames.
pub(super) struct Scene<'a> {
    run: &'a Run<'a>,
    touchdowns: Vec<ContactEvent>,
    apexes: Vec<f64>,
    searches: Vec<Search>,
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

impl<'a> Scene<'a> {
    /// The run prepared for drawing.
    pub(super) fn new(run: &'a Run<'a>) -> Scene<'a> {
        let mut touchdowns: Vec<ContactEvent> = run
            .steps
            .iter()
            .flat_map(|s| s.footholds.iter().copied())
            .chain(run.unfinished_touchdowns.iter().copied())
            .filter(|e| e.touchdown)
            .collect();
        touchdowns.sort_by(|a, b| a.time.total_cmp(&b.time));
        // A search is a tick where the navigator's count of searches grew.
        let count = |s: &TickSample| {
            s.planner
                .and_then(|p| p.navigator)
                .map_or(0, |n| n.plans.saturating_add(n.no_plans))
        };
        let mut searches = Vec::new();
        let mut seen = 0;
        for s in run.samples {
            if count(s) > seen {
                seen = count(s);
                searches.push(Search {
                    time: s.time,
                    rear_hip_x: s.x[Coordinate::X1.index()],
                });
            }
        }
        Scene {
            run,
            touchdowns,
            apexes: run.steps.iter().map(|s| s.end_time).collect(),
            searches,
        }
    }

    /// The state shown at `t`: the last sample at or before it (the fall on
    /// the last frame of a fall).
    fn shown(&self, t: f64, last: bool) -> Option<(State, &TickSample)> {
        let samples = self.run.samples;
        let i = samples.partition_point(|s| s.time <= t + 1e-9);
        let sample = samples.get(i.saturating_sub(1))?;
        match self.run.fall {
            Some(f) if last => Some((f.state, sample)),
            _ => Some((sample.x, sample)),
        }
    }

    /// Draws the frame at `t` into `rgb`.
    pub(super) fn render(
        &self,
        rgb: &mut [u8],
        t: f64,
        last: bool,
        speed: f64,
    ) -> Result<(), String> {
        let root = BitMapBackend::with_buffer(rgb, (WIDTH, HEIGHT)).into_drawing_area();
        self.draw(&root, t, last, speed)
            .and_then(|_| root.present())
            .map_err(|e| e.to_string())
    }

    /// Draws the frame at `t` (`last`: the last frame) on `root`.
    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
        t: f64,
        last: bool,
        speed: f64,
    ) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let Some((x, sample)) = self.shown(t, last) else {
            return Ok(());
        };
        let model = self.run.model;
        let q = split(&x).0;
        let pose = Pose::new(&q);
        let kin = &model.kinematics;
        let com = kin.com_position(&q);
        // The camera: the COM at 40% of the width.
        let x_lo = com[0] - 0.4 * WIDTH as f64 / SCALE;
        let ground = HEIGHT as i32 - (BELOW * SCALE) as i32;
        // Clamped well off the frame, so offsets from a point cannot
        // overflow whatever the state.
        let clamp = |v: f64| v.round().clamp(-FAR_PX, FAR_PX) as i32;
        let px = |p: [f64; 2]| -> (i32, i32) {
            (clamp((p[0] - x_lo) * SCALE), ground - clamp(p[1] * SCALE))
        };
        let x_hi = x_lo + WIDTH as f64 / SCALE;
        self.draw_ground(root, x_lo, x_hi, &px)?;
        self.draw_footholds(root, t, last, sample, &px)?;

        // The robot: legs, then the body over them, then the toes.
        let hips = [kin.hips[0].position(&pose), kin.hips[1].position(&pose)];
        let toes = [kin.toes[0].position(&pose), kin.toes[1].position(&pose)];
        let spine = kin.body_points[1].position(&pose);
        let leg_colour = [rgb(4), rgb(5)];
        for leg in Leg::BOTH {
            let i = leg.index();
            root.draw(&PathElement::new(
                vec![px(hips[i]), px(toes[i])],
                leg_colour[i].stroke_width(3),
            ))?;
        }
        root.draw(&PathElement::new(
            vec![px(hips[0]), px(spine)],
            rgb(8).stroke_width(7),
        ))?;
        root.draw(&PathElement::new(
            vec![px(spine), px(hips[1])],
            BLACK.stroke_width(7),
        ))?;
        for (p, c) in [(hips[0], rgb(4)), (hips[1], rgb(5))] {
            root.draw(&Circle::new(px(p), 4, c.filled()))?;
        }
        root.draw(&Circle::new(px(spine), 6, WHITE.filled()))?;
        root.draw(&Circle::new(px(spine), 6, BLACK.stroke_width(2)))?;
        for leg in Leg::BOTH {
            let i = leg.index();
            let stance = sample.contact[i] && !(last && self.run.fall.is_some());
            if stance {
                root.draw(&Circle::new(px(toes[i]), 6, leg_colour[i].filled()))?;
            } else {
                root.draw(&Circle::new(px(toes[i]), 6, WHITE.filled()))?;
                root.draw(&Circle::new(px(toes[i]), 6, leg_colour[i].stroke_width(2)))?;
            }
        }
        self.draw_text(root, t, last, sample, speed)
    }

    fn draw_ground<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
        x_lo: f64,
        x_hi: f64,
        px: &impl Fn([f64; 2]) -> (i32, i32),
    ) -> DrawResult<DB> {
        let bottom = HEIGHT as i32;
        let (_, ground) = px([x_lo, 0.0]);
        root.draw(&Rectangle::new(
            [(0, ground), (WIDTH as i32, bottom)],
            rgb(2).filled(),
        ))?;
        root.draw(&Rectangle::new(
            [(0, ground), (WIDTH as i32, ground + 2)],
            rgb(3).filled(),
        ))?;
        for g in self.run.terrain.gaps() {
            if g.end() < x_lo || g.start > x_hi {
                continue;
            }
            let (a, _) = px([g.start, 0.0]);
            let (b, _) = px([g.end(), 0.0]);
            root.draw(&Rectangle::new([(a, ground), (b, bottom)], WHITE.filled()))?;
            for edge in [a - 2, b] {
                root.draw(&Rectangle::new(
                    [(edge, ground), (edge + 2, bottom)],
                    rgb(3).filled(),
                ))?;
            }
        }
        // A tick and a label every 0.5 m, so the ground is seen to move.
        let font = ("sans-serif", 13).into_font().color(&BLACK);
        // Counted, not stepped to x_hi: 0.5 m steps vanish far from 0.
        let first = (x_lo * 2.0).ceil() / 2.0;
        let marks = (WIDTH as f64 / SCALE * 2.0) as usize + 1;
        for mark in (0..marks).map(|k| first + 0.5 * k as f64) {
            if mark > x_hi {
                break;
            }
            let (mx, _) = px([mark, 0.0]);
            root.draw(&Rectangle::new(
                [(mx, ground + 2), (mx + 1, ground + 8)],
                rgb(3).filled(),
            ))?;
            if self.run.terrain.gap_at(mark).is_none() {
                root.draw(&Text::new(
                    format!("{mark:.1} m"),
                    (mx + 3, ground + 12),
                    &font,
                ))?;
            }
        }
        Ok(())
    }

    fn draw_footholds<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
        t: f64,
        last: bool,
        sample: &TickSample,
        px: &impl Fn([f64; 2]) -> (i32, i32),
    ) -> DrawResult<DB> {
        let shown = |e: &ContactEvent| e.time <= t + 1e-9 || last;
        for leg in Leg::BOTH {
            let i = leg.index();
            let mine: Vec<&ContactEvent> = self
                .touchdowns
                .iter()
                .filter(|e| e.leg == leg && shown(e))
                .collect();
            for (k, e) in mine.iter().enumerate() {
                let current = k + 1 == mine.len() && sample.contact[i];
                let (x, y) = px([e.position[0], 0.0]);
                let in_gap = self.run.terrain.gap_at(e.position[0]).is_some();
                let colour = if in_gap {
                    rgb(4)
                } else if current {
                    rgb(4 + i)
                } else {
                    rgb(6 + i)
                };
                let r = if current || in_gap { 7 } else { 5 };
                root.draw(&Polygon::new(
                    vec![(x, y + 2), (x - r, y + 2 + 2 * r), (x + r, y + 2 + 2 * r)],
                    colour.filled(),
                ))?;
            }
        }
        Ok(())
    }

    fn draw_text<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
        t: f64,
        last: bool,
        sample: &TickSample,
        speed: f64,
    ) -> DrawResult<DB> {
        let big = ("sans-serif", 17).into_font().color(&BLACK);
        let small = ("sans-serif", 13).into_font().color(&rgb(12));
        let step = self.apexes.partition_point(|a| *a <= t + 1e-9) + 1;
        let u = sample.controller.controller().as_degrees();
        let time = match self.run.fall {
            Some(f) if last => f.time,
            _ => t,
        };
        root.draw(&Text::new(
            format!(
                "t = {time:.3} s   step {step}   controller {} [{}, {}, {}] deg",
                sample.controller.name(),
                u[0],
                u[1],
                u[2]
            ),
            (10, 6),
            &big,
        ))?;
        let (line, colour) = self.planner_line(t, sample.planner);
        root.draw(&Text::new(line, (10, 28), big.color(&colour)))?;
        let bottom_line = match self.run.fall {
            Some(f) if last => (format!("FELL: {}", f.reason), rgb(4)),
            _ => (
                "filled toe: stance   triangles: footholds (bright: the current stance)".into(),
                rgb(12),
            ),
        };
        root.draw(&Text::new(
            bottom_line.0,
            (10, 48),
            small.color(&bottom_line.1),
        ))?;
        let speed_text = if speed == 1.0 {
            "real time".to_string()
        } else {
            format!("{speed}x real time")
        };
        let right = format!("{}   {speed_text}", self.run.title);
        let (w, _) = root.estimate_text_size(&right, &small)?;
        root.draw(&Text::new(
            right,
            (WIDTH as i32 - w as i32 - 10, HEADER + 2),
            &small,
        ))?;
        Ok(())
    }

    /// The planner's state at `t`, as a line and its colour.
    fn planner_line(&self, t: f64, snapshot: Option<PlannerSnapshot>) -> (String, RGBColor) {
        let Some(p) = snapshot else {
            return (
                "planner: in the firmware process (not visible here)".into(),
                rgb(12),
            );
        };
        let Some(nav) = p.navigator else {
            return if p.queued > 0 {
                (
                    format!("no planner: {} controllers of --plan queued", p.queued),
                    rgb(12),
                )
            } else {
                ("no planner: u1".into(), rgb(12))
            };
        };
        let last = self.searches.iter().rev().find(|s| s.time <= t + 1e-9);
        let Some(search) = last else {
            return ("planner: no search yet: u1".into(), rgb(12));
        };
        let when = format!(
            "(search {} at t = {:.3} s)",
            nav.plans + nav.no_plans,
            search.time
        );
        if let Some(e) = nav.last_failure {
            return (format!("planner: NO PLAN, {e}: u1 {when}"), rgb(4));
        }
        let recovering = self.run.terrain.next_gap(search.rear_hip_x).is_none();
        let what = if recovering {
            "steering back to a goal"
        } else {
            "planning across the gap"
        };
        (
            format!(
                "planner: {what}, plan of {} steps, {} more queued {when}",
                nav.last_plan_steps, p.queued
            ),
            if recovering { rgb(10) } else { rgb(9) },
        )
    }
}
