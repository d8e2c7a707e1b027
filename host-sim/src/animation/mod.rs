//! The animated side view of a run (`bound.gif`): the robot as a stick
//! figure (both body segments and the spine joint, both legs at their
//! actual lengths, so the swing retraction shows, both toes, filled in
//! stance), the ground with its gaps, each touchdown's foothold, and on
//! every frame the time, the step, the active controller and the planner's
//! state. The camera follows the centre of mass.
//!
//! Frames are drawn with plotters (`scene.rs`) from the run's tick samples
//! (the rows of `trajectory.csv`, the source of `bound.png` too; the
//! planner's state is the samples'
//! [`PlannerSnapshot`](crate::closed_loop::PlannerSnapshot)) and coded by
//! [`FrameCoder`]s on a few threads, in contiguous parts. Frame `k` shows
//! the last tick at or before simulated time `k * speed / 30`; a fall adds
//! a frame at the fall. Frames play at 30 per second (delays of 3, 4 and 3
//! centiseconds), and the last frame is held for [`END_HOLD_CS`]. Same
//! inputs, same bytes.

mod scene;

pub use scene::PALETTE;

use crate::closed_loop::{ClosedLoop, StepRecord, TickSample};
use crate::gif_writer::{CodedFrame, FrameCoder, GifWriter};
use crate::SimError;
use canid_plant::model::{Model, State};
use canid_plant::simulation::ContactEvent;
use canid_plant::terrain::Terrain;
use plotters::prelude::{DrawingArea, DrawingBackend};
use scene::Scene;
use std::path::Path;

/// Frames per second of playback.
pub const FPS: u32 = 30;
/// Frame width, px.
pub const WIDTH: u32 = 800;
/// Frame height, px.
pub const HEIGHT: u32 = 300;
/// At most this many frames (60 s of playback); a longer run shows its start.
pub const MAX_FRAMES: usize = 1800;
/// How long the last frame is held before the loop starts again, cs.
pub const END_HOLD_CS: u16 = 100;
/// Height of the text band at the top, px.
const HEADER: i32 = 64;

/// How a run ended early.
#[derive(Debug, Clone, PartialEq)]
pub struct Fall {
    /// When, s.
    pub time: f64,
    /// The state at the fall.
    pub state: State,
    /// Why (the failure, printed on the last frame).
    pub reason: String,
}

impl Fall {
    /// The fall `reason` that has just ended the step `cl` was running.
    pub fn of(cl: &ClosedLoop, reason: &impl std::fmt::Display) -> Fall {
        Fall {
            time: cl.sim.state.time,
            state: cl.sim.state.x,
            reason: reason.to_string(),
        }
    }
}

/// The touchdowns of the step `cl` fell in (a completed step's are in its
/// [`StepRecord`]).
pub fn unfinished_touchdowns(cl: &ClosedLoop) -> Vec<ContactEvent> {
    let log = cl.sim.contact_log.iter();
    log.filter(|e| e.touchdown).copied().collect()
}

/// Parses a playback speed, as `--animation-speed` takes it: 1 is real
/// time, 0.25 four times slower; 0.01 to 100.
pub fn parse_speed(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}': not a number"))?;
    if v.is_finite() && (MIN_SPEED..=MAX_SPEED).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "'{s}': the animation speed must be between {MIN_SPEED} and {MAX_SPEED}"
        ))
    }
}

/// The slowest playback speed.
pub const MIN_SPEED: f64 = 0.01;
/// The fastest playback speed.
pub const MAX_SPEED: f64 = 100.0;

/// What the animation is drawn from.
#[derive(Debug, Clone, Copy)]
pub struct Run<'a> {
    /// The model (its geometry).
    pub model: &'a Model,
    /// The tick samples, in time order.
    pub samples: &'a [TickSample],
    /// The completed steps (their apexes and touchdowns).
    pub steps: &'a [StepRecord],
    /// Touchdowns of the step that did not complete, if any.
    pub unfinished_touchdowns: &'a [ContactEvent],
    /// The ground.
    pub terrain: &'a Terrain,
    /// The fall, if the run ended with one.
    pub fall: Option<&'a Fall>,
    /// A line naming the run (top right of every frame).
    pub title: &'a str,
}

/// What was written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Written {
    /// Frames in the file.
    pub frames: usize,
    /// Playback time of one loop, s.
    pub duration_s: f64,
    /// Simulated time shown, s.
    pub simulated_s: f64,
}

/// The simulated times of the frames for a run ending at `end` played at
/// `speed` (1 = real time): `k * speed / FPS` up to `end`, then `end` if it
/// falls between two frames and `fall_frame` is set; at most [`MAX_FRAMES`].
pub fn frame_times(end: f64, speed: f64, fall_frame: bool) -> Vec<f64> {
    let dt = speed / FPS as f64;
    let mut times: Vec<f64> = (0..MAX_FRAMES)
        .map(|k| k as f64 * dt)
        .take_while(|t| *t <= end + 1e-9)
        .collect();
    if fall_frame && times.len() < MAX_FRAMES && times.last().is_some_and(|t| *t < end - 1e-9) {
        times.push(end);
    }
    times
}

/// The delay of each of `frames` frames, cs: 30 per second (the delays of
/// frames `0..k` add up to `round(100 k / 30)`), the last held [`END_HOLD_CS`].
pub fn frame_delays(frames: usize) -> Vec<u16> {
    let at = |k: usize| (100 * k as u64 + FPS as u64 / 2) / FPS as u64;
    (0..frames)
        .map(|k| {
            if k + 1 == frames {
                END_HOLD_CS
            } else {
                (at(k + 1) - at(k)) as u16
            }
        })
        .collect()
}

/// The frames of a run's animation: their times and delays, drawn on
/// demand.
pub struct Frames<'a> {
    scene: Scene<'a>,
    times: Vec<f64>,
    delays: Vec<u16>,
    speed: f64,
}

impl std::fmt::Debug for Frames<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Frames")
            .field("frames", &self.times.len())
            .field("speed", &self.speed)
            .finish_non_exhaustive()
    }
}

impl<'a> Frames<'a> {
    /// The frames of `run` played at `speed` (1 = real time, above 0).
    pub fn new(run: &'a Run<'a>, speed: f64) -> Result<Frames<'a>, String> {
        if !(speed.is_finite() && speed > 0.0) {
            return Err(format!("animation speed {speed}: must be above 0"));
        }
        let end = match (run.fall, run.samples.last()) {
            (Some(f), _) => f.time,
            (None, Some(s)) => s.time,
            (None, None) => 0.0,
        };
        let times = frame_times(end, speed, run.fall.is_some());
        let delays = frame_delays(times.len());
        Ok(Frames {
            scene: Scene::new(run),
            times,
            delays,
            speed,
        })
    }

    /// How many frames.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether there are none (never: a run has at least its first frame).
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// The delays of the frames, cs ([`frame_delays`]).
    pub fn delays(&self) -> &[u16] {
        &self.delays
    }

    /// Draws frame `k` into `rgb` (`WIDTH x HEIGHT x 3` bytes).
    pub fn render(&self, k: usize, rgb: &mut [u8]) -> Result<(), String> {
        let t = *self.times.get(k).ok_or(format!("no frame {k}"))?;
        self.scene
            .render(rgb, t, k + 1 == self.times.len(), self.speed)
    }

    /// Draws frame `k` on any plotters backend of `WIDTH x HEIGHT` pixels.
    pub fn draw<DB: DrawingBackend>(
        &self,
        k: usize,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String> {
        let t = *self.times.get(k).ok_or(format!("no frame {k}"))?;
        self.scene
            .draw(root, t, k + 1 == self.times.len(), self.speed)
            .map_err(|e| e.to_string())
    }
}

/// At most this many threads draw and code frames.
pub const MAX_THREADS: usize = 4;

/// Writes the animation of `run` to `path` at `speed` (1 = real time),
/// drawing and coding its frames on up to [`MAX_THREADS`] threads (the
/// bytes do not depend on how many).
pub fn write_animation(path: &Path, run: &Run, speed: f64) -> Result<Written, SimError> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    write_animation_on(path, run, speed, threads.clamp(1, MAX_THREADS))
}

/// [`write_animation`] on `threads` threads.
pub fn write_animation_on(
    path: &Path,
    run: &Run,
    speed: f64,
    threads: usize,
) -> Result<Written, SimError> {
    crate::output::register_font(path)?;
    let plot_error = |message: String| SimError::Plot {
        path: path.into(),
        message,
    };
    let frames = Frames::new(run, speed).map_err(plot_error)?;
    let mut writer = GifWriter::create(path, WIDTH, HEIGHT, &PALETTE)?;
    // Contiguous parts of at least 8 frames, one per thread.
    let n = frames.len();
    let parts = threads.clamp(1, (n / 8).max(1));
    let bounds: Vec<usize> = (0..=parts).map(|i| i * n / parts).collect();
    let coded = std::thread::scope(|s| {
        let handles: Vec<_> = bounds
            .windows(2)
            .map(|w| {
                let (frames, range) = (&frames, w[0]..w[1]);
                s.spawn(move || code_part(frames, range))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err("a drawing thread failed".into()))
            })
            .collect::<Result<Vec<Vec<CodedFrame>>, String>>()
    })
    .map_err(plot_error)?;
    for frame in coded.iter().flatten() {
        writer.write(frame)?;
    }
    writer.finish()?;
    let delays = frames.delays();
    Ok(Written {
        frames: n,
        duration_s: delays.iter().map(|&d| d as f64 / 100.0).sum(),
        simulated_s: frames.times.last().copied().unwrap_or(0.0),
    })
}

/// Draws and codes the frames `range` (after drawing the one before it,
/// which its first frame is coded against).
fn code_part(frames: &Frames, range: std::ops::Range<usize>) -> Result<Vec<CodedFrame>, String> {
    let coder = FrameCoder::new(WIDTH, HEIGHT, &PALETTE)?;
    let mut current = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    let mut previous = None;
    if let Some(k) = range.start.checked_sub(1) {
        frames.render(k, &mut current)?;
        previous = Some(current.clone());
    }
    let mut coded = Vec::with_capacity(range.len());
    for k in range {
        frames.render(k, &mut current)?;
        coded.push(coder.code(previous.as_deref(), &current, frames.delays[k])?);
        match &mut previous {
            Some(p) => std::mem::swap(p, &mut current),
            None => previous = Some(current.clone()),
        }
    }
    Ok(coded)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gif_writer::read_gif;
    use crate::ClosedLoop;
    use canid_firmware::FirmwareConfig;
    use canid_plant::SimConfig;
    use canid_shared::{ControllerId, ModelParams};

    #[test]
    fn the_bytes_do_not_depend_on_the_threads_and_the_frames_play_in_real_time() {
        let model = Model::new(ModelParams::CANID);
        let start = crate::cycles::committed_u1().expect("committed limit cycle");
        let terrain = Terrain::with_gaps(vec![canid_plant::Gap {
            start: 1.5,
            width: 0.2,
        }]);
        let mut cl = ClosedLoop::new(
            model.clone(),
            terrain.clone(),
            SimConfig::default(),
            &FirmwareConfig::default(),
            &start,
            ControllerId::PRIMARY,
        )
        .with_trajectory();
        let steps: Vec<StepRecord> = (0..2).map(|_| cl.run_step().expect("bounds")).collect();
        let samples = cl.trajectory.take().expect("logged");
        let run = Run {
            model: &model,
            samples: &samples,
            steps: &steps,
            unfinished_touchdowns: &[],
            terrain: &terrain,
            fall: None,
            title: "test",
        };
        let dir = std::env::temp_dir().join(format!("canid-animation-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let mut files = Vec::new();
        for threads in [1, 3] {
            let path = dir.join(format!("{threads}.gif"));
            let w = write_animation_on(&path, &run, 0.5, threads).expect("written");
            // 0.5 s at half speed: 60 frames and the last one, 2 s of
            // playback and the hold.
            let end = samples.last().expect("ticks").time;
            let expected = (end * 2.0 * 30.0 + 1e-9).floor() as usize + 1;
            assert_eq!(w.frames, expected);
            let mut delays = Vec::new();
            let size = read_gif(&path, |_, d, _| delays.push(d)).expect("decodes");
            assert_eq!(size, (WIDTH as u16, HEIGHT as u16));
            assert_eq!(delays.len(), expected);
            let cs: u32 = delays.iter().map(|&d| d as u32).sum();
            let playback = (expected - 1) as f64 / 30.0 + END_HOLD_CS as f64 / 100.0;
            assert!((cs as f64 / 100.0 - playback).abs() < 0.006, "{cs} cs");
            files.push(std::fs::read(&path).expect("read back"));
        }
        assert!(files[0] == files[1], "1 and 3 threads gave different bytes");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn frames_come_at_30_per_second_of_playback() {
        // 0.5 s at real time: frames at 0, 1/30, ..., 15/30 s.
        let times = frame_times(0.5, 1.0, false);
        assert_eq!(times.len(), 16);
        // A fall between two frames gets its own frame.
        assert_eq!(frame_times(0.51, 1.0, true).len(), 17);
        // Quarter speed: four times the frames.
        assert_eq!(frame_times(0.5, 0.25, false).len(), 61);
        let delays = frame_delays(31);
        assert_eq!(delays[..3], [3, 4, 3]);
        let loop_cs: u32 = delays.iter().map(|&d| d as u32).sum();
        assert_eq!(loop_cs, 100 + END_HOLD_CS as u32);
        assert_eq!(frame_times(1e6, 1.0, true).len(), MAX_FRAMES);
    }
}
