//! Times the ways of coding the animation of the main job (`bound`, 20
//! steps, real time) in one run, on one thread, and prints the figures
//! quoted in `src/gif_writer.rs`:
//!
//!     cargo run --release -p canid-host-sim --example gif_encoders [-- STEPS]
//!
//! * drawing the frames with plotters into RGB buffers;
//! * indexing them ([`FrameCoder::index`]: the fixed palette, the changed
//!   rectangle, unchanged pixels transparent);
//! * LZW-coding the indexed frames with the `gif` crate (weezl), and the
//!   file size (commit 82e5321 also timed an own LZW coder here);
//! * plotters' own GIF backend (`BitMapBackend::gif`: drawing, NeuQuant
//!   per frame, the `gif` crate's coder), with its file size;
//! * the whole of `write_animation`, on one thread and on the threads
//!   `bound` uses here.

use canid_firmware::FirmwareConfig;
use canid_host_sim::animation::{
    write_animation_on, Frames, Run, HEIGHT, MAX_THREADS, PALETTE, WIDTH,
};
use canid_host_sim::gif_writer::{CodedFrame, FrameCoder, GifWriter};
use canid_host_sim::{cycles, ClosedLoop};
use canid_plant::{Model, SimConfig, Terrain};
use canid_shared::{ControllerId, ModelParams};
use plotters::prelude::*;
use std::process::ExitCode;
use std::time::Instant;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let steps: usize = match std::env::args().nth(1) {
        None => 20,
        Some(s) => s.parse().map_err(|_| format!("'{s}': STEPS is a count"))?,
    };
    let model = Model::new(ModelParams::CANID);
    let start = cycles::committed_u1().map_err(|e| e.to_string())?;
    let terrain = Terrain::flat();
    let mut cl = ClosedLoop::new(
        model.clone(),
        terrain.clone(),
        SimConfig::default(),
        &FirmwareConfig::default(),
        &start,
        ControllerId::PRIMARY,
    )
    .with_trajectory();
    let mut records = Vec::new();
    for _ in 0..steps {
        records.push(cl.run_step().map_err(|e| e.to_string())?);
    }
    let samples = cl.trajectory.take().unwrap_or_default();
    let run = Run {
        model: &model,
        samples: &samples,
        steps: &records,
        unfinished_touchdowns: &[],
        terrain: &terrain,
        fall: None,
        title: "canid bound",
    };
    let dir = std::env::temp_dir().join(format!("canid-gif-encoders-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    canid_host_sim::output::register_font(&dir).map_err(|e| e.to_string())?;
    let frames = Frames::new(&run, 1.0)?;
    let n = frames.len();

    let t = Instant::now();
    let mut rgb = Vec::with_capacity(n);
    for k in 0..n {
        let mut buffer = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
        frames.render(k, &mut buffer)?;
        rgb.push(buffer);
    }
    let draw_s = t.elapsed().as_secs_f64();

    let coder = FrameCoder::new(WIDTH, HEIGHT, &PALETTE)?;
    let t = Instant::now();
    let mut indexed = Vec::with_capacity(n);
    for k in 0..n {
        let previous = k.checked_sub(1).map(|p| rgb[p].as_slice());
        indexed.push(coder.index(previous, &rgb[k], frames.delays()[k])?);
    }
    let index_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let coded: Vec<CodedFrame> = indexed.into_iter().map(CodedFrame::from_indexed).collect();
    let lzw_s = t.elapsed().as_secs_f64();

    let write = |name: &str, coded: &[CodedFrame]| -> Result<u64, String> {
        let path = dir.join(name);
        let mut w = GifWriter::create(&path, WIDTH, HEIGHT, &PALETTE).map_err(|e| e.to_string())?;
        for f in coded {
            w.write(f).map_err(|e| e.to_string())?;
        }
        w.finish().map_err(|e| e.to_string())?;
        std::fs::metadata(&path)
            .map(|m| m.len())
            .map_err(|e| e.to_string())
    };
    let bytes = write("indexed.gif", &coded)?;

    // The whole of bound's animation as it runs: on one thread, and on
    // as many as it takes here.
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = threads.clamp(1, MAX_THREADS);
    let mut whole = Vec::new();
    for on in [1, threads] {
        let t = Instant::now();
        write_animation_on(&dir.join("bound.gif"), &run, 1.0, on).map_err(|e| e.to_string())?;
        whole.push((on, t.elapsed().as_secs_f64()));
    }

    let path = dir.join("plotters.gif");
    let t = Instant::now();
    {
        let root = BitMapBackend::gif(&path, (WIDTH, HEIGHT), 33)
            .map_err(|e| e.to_string())?
            .into_drawing_area();
        for k in 0..n {
            frames.draw(k, &root)?;
            root.present().map_err(|e| e.to_string())?;
        }
    }
    let plotters_s = t.elapsed().as_secs_f64();
    let plotters_bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
    let _ = std::fs::remove_dir_all(&dir);

    let ms = |s: f64| s * 1e3;
    println!("{steps} steps, {n} frames of {WIDTH} x {HEIGHT}, one thread");
    println!("drawing (plotters, RGB):            {:8.1} ms", ms(draw_s));
    println!("indexing (palette, changed boxes):  {:8.1} ms", ms(index_s));
    println!(
        "LZW, gif crate (weezl):             {:8.1} ms  -> {:7} bytes",
        ms(lzw_s),
        bytes
    );
    println!(
        "plotters' gif backend (draw+code):  {:8.1} ms  -> {:7} bytes",
        ms(plotters_s),
        plotters_bytes
    );
    for (on, s) in whole {
        println!("write_animation on {on} thread(s):     {:8.1} ms", ms(s));
    }
    Ok(())
}
