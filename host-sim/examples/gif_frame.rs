//! Writes one frame of an animation as a PNG (the README's picture,
//! docs/animation-frame.png):
//!
//!     cargo run --release -p canid-host-sim --example gif_frame -- GIF FRAME PNG

use canid_host_sim::gif_writer::read_gif;
use plotters::prelude::*;
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [gif, frame, png] = args.as_slice() else {
        eprintln!("usage: gif_frame GIF FRAME PNG");
        return ExitCode::from(2);
    };
    let Ok(wanted) = frame.parse::<usize>() else {
        eprintln!("'{frame}': FRAME is a frame number from 0");
        return ExitCode::from(2);
    };
    let mut picked = None;
    let size = read_gif(&PathBuf::from(gif), |k, _, canvas| {
        if k == wanted {
            picked = Some(canvas.to_vec());
        }
    });
    let result = size.map_err(|e| e.to_string()).and_then(|(w, h)| {
        let rgb = picked.ok_or(format!("{gif} has no frame {wanted}"))?;
        let mut image = BitMapBackend::new(png, (w as u32, h as u32));
        image
            .blit_bitmap((0, 0), (w as u32, h as u32), &rgb)
            .and_then(|_| image.present())
            .map_err(|e| e.to_string())
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
