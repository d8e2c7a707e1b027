//! A cheap, deterministic GIF encoder for frames drawn with plotters: a
//! fixed palette (the colours the animation draws with, and blends of
//! them for anti-aliased text) looked up from a 15-bit colour table instead
//! of a colour quantizer per frame, and after the first frame only the
//! rectangle that changed, with the unchanged pixels in it transparent (so
//! the LZW coder sees long runs of one index); the indexed pixels are
//! LZW-coded and written by the `gif` crate (the encoder under plotters'
//! `bitmap_gif` backend).
//!
//! A frame's code depends only on it and the frame before, so
//! [`FrameCoder`]s can code parts of an animation in parallel and
//! [`GifWriter`] writes the coded frames in order: the bytes are the same
//! for any number of parts.
//!
//! plotters' own GIF backend (`BitMapBackend::gif`: NeuQuant on every
//! whole frame, one delay for all) is many times slower and its files
//! larger, and its delays cannot add up to 30 frames a second (ours are 3,
//! 4 and 3 cs). What each costs, measured by `examples/gif_encoders.rs`:
//! docs/performance.md.
//!
//! An own flat-table LZW coder was twice as fast as the gif crate's
//! (weezl), but saved only about a quarter of the time that drawing,
//! indexing and coding take: not worth a second LZW implementation to keep
//! correct (docs/performance.md, "Tried and not kept").

use crate::SimError;
use std::borrow::Cow;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Colours in the GIF's table: 31 for the palette and the last index for
/// "unchanged since the last frame". A small table keeps the LZW codes
/// short (at most 5 bits at first instead of 8: the gif crate sizes them
/// by the largest index in the frame).
const TABLE: usize = 32;
/// The transparent index.
const TRANSPARENT: u8 = TABLE as u8 - 1;

/// One frame, coded.
#[derive(Debug, Clone)]
pub struct CodedFrame(gif::Frame<'static>);

impl CodedFrame {
    /// An indexed frame ([`FrameCoder::index`]) LZW-coded by the `gif`
    /// crate.
    pub fn from_indexed(mut frame: gif::Frame<'static>) -> CodedFrame {
        frame.make_lzw_pre_encoded();
        CodedFrame(frame)
    }

    /// The LZW-coded image data, bytes.
    pub fn len(&self) -> usize {
        self.0.buffer.len()
    }

    /// Whether there is no image data (never, for a coded frame).
    pub fn is_empty(&self) -> bool {
        self.0.buffer.is_empty()
    }
}

/// Codes RGB frames of one size with one palette.
#[derive(Debug)]
pub struct FrameCoder {
    size: (u16, u16),
    /// RGB (5 bits each) to palette index.
    lookup: Vec<u8>,
}

/// The frame size, if a GIF can have it and `palette` fits the table.
fn checked_size(width: u32, height: u32, palette: &[[u8; 3]]) -> Result<(u16, u16), String> {
    match (u16::try_from(width), u16::try_from(height)) {
        (Ok(w), Ok(h)) if w > 0 && h > 0 && !palette.is_empty() && palette.len() < TABLE => {
            Ok((w, h))
        }
        _ => Err(format!(
            "a GIF of {width} x {height} pixels and {} colours (at most {}) cannot be written",
            palette.len(),
            TABLE - 1
        )),
    }
}

impl FrameCoder {
    /// A coder for frames of `width` x `height` pixels drawn with `palette`
    /// (at most 31 colours; other colours become the nearest of them).
    pub fn new(width: u32, height: u32, palette: &[[u8; 3]]) -> Result<FrameCoder, String> {
        Ok(FrameCoder {
            size: checked_size(width, height, palette)?,
            lookup: lookup_table(palette),
        })
    }

    /// Codes `rgb` (width x height x 3 bytes, row by row), shown for
    /// `delay_cs` hundredths of a second after `previous` (the frame before
    /// it, `None` for the first): [`FrameCoder::index`], then
    /// [`CodedFrame::from_indexed`].
    pub fn code(
        &self,
        previous: Option<&[u8]>,
        rgb: &[u8],
        delay_cs: u16,
    ) -> Result<CodedFrame, String> {
        Ok(CodedFrame::from_indexed(
            self.index(previous, rgb, delay_cs)?,
        ))
    }

    /// The frame `rgb` as palette indices, not yet LZW-coded: the whole
    /// frame when `previous` is `None`, else the rectangle that changed
    /// since `previous` (1 x 1 when nothing did), its unchanged pixels
    /// transparent.
    pub fn index(
        &self,
        previous: Option<&[u8]>,
        rgb: &[u8],
        delay_cs: u16,
    ) -> Result<gif::Frame<'static>, String> {
        let (w, h) = (self.size.0 as usize, self.size.1 as usize);
        let bytes = w * h * 3;
        if rgb.len() != bytes || previous.is_some_and(|p| p.len() != bytes) {
            return Err(format!("a frame of {} bytes, expected {bytes}", rgb.len()));
        }
        let mut frame = gif::Frame {
            delay: delay_cs,
            dispose: gif::DisposalMethod::Keep,
            ..gif::Frame::default()
        };
        let lookup = &self.lookup;
        let index = |p: &[u8]| {
            let key = (p[0] as usize >> 3) << 10 | (p[1] as usize >> 3) << 5 | p[2] as usize >> 3;
            lookup[key & 0x7fff]
        };
        let mut pixels = Vec::new();
        match previous {
            None => {
                frame.width = self.size.0;
                frame.height = self.size.1;
                pixels.extend(rgb.chunks_exact(3).map(index));
            }
            Some(last) => {
                // Compared in RGB, so only the changed pixels are looked up.
                let (x0, y0, x1, y1) = changed_box(last, rgb, 3 * w)
                    .map_or((0, 0, 0, 0), |(a, y0, b, y1)| (a / 3, y0, b / 3, y1));
                pixels.reserve((x1 - x0 + 1) * (y1 - y0 + 1));
                for y in y0..=y1 {
                    let (a, b) = (3 * (y * w + x0), 3 * (y * w + x1 + 1));
                    let (old, new) = (&last[a..b], &rgb[a..b]);
                    if old == new {
                        // Most rows of the box: one comparison of the row.
                        pixels.resize(pixels.len() + (x1 - x0 + 1), TRANSPARENT);
                        continue;
                    }
                    let pairs = old.chunks_exact(3).zip(new.chunks_exact(3));
                    pixels.extend(pairs.map(|(o, n)| {
                        if o[0] == n[0] && o[1] == n[1] && o[2] == n[2] {
                            TRANSPARENT
                        } else {
                            index(n)
                        }
                    }));
                }
                // The box lies within the frame, whose sides fit in u16.
                frame.left = x0 as u16;
                frame.top = y0 as u16;
                frame.width = (x1 - x0 + 1) as u16;
                frame.height = (y1 - y0 + 1) as u16;
                frame.transparent = Some(TRANSPARENT);
            }
        }
        frame.buffer = Cow::Owned(pixels);
        Ok(frame)
    }
}

/// Writes coded frames into a GIF file that loops for ever.
pub struct GifWriter {
    path: PathBuf,
    encoder: gif::Encoder<std::io::BufWriter<std::fs::File>>,
}

impl std::fmt::Debug for GifWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GifWriter")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

impl GifWriter {
    /// Creates `path` for frames of `width` x `height` pixels coded with
    /// `palette` (as the [`FrameCoder`]s that code them).
    pub fn create(
        path: &Path,
        width: u32,
        height: u32,
        palette: &[[u8; 3]],
    ) -> Result<GifWriter, SimError> {
        let size = checked_size(width, height, palette).map_err(|message| SimError::Plot {
            path: path.into(),
            message,
        })?;
        let file = std::fs::File::create(path).map_err(|source| SimError::Write {
            path: path.into(),
            source,
        })?;
        // The global table: the palette padded to TABLE entries, the last
        // one transparent.
        let mut table = vec![0u8; TABLE * 3];
        for (k, c) in palette.iter().enumerate() {
            table[3 * k..3 * k + 3].copy_from_slice(c);
        }
        let err = |e| encoding_error(path, e);
        let mut encoder = gif::Encoder::new(std::io::BufWriter::new(file), size.0, size.1, &table)
            .map_err(err)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(err)?;
        Ok(GifWriter {
            path: path.into(),
            encoder,
        })
    }

    /// Appends a frame.
    pub fn write(&mut self, frame: &CodedFrame) -> Result<(), SimError> {
        self.encoder
            .write_lzw_pre_encoded_frame(&frame.0)
            .map_err(|e| encoding_error(&self.path, e))
    }

    /// Writes the trailer and flushes the file.
    pub fn finish(self) -> Result<(), SimError> {
        let path = self.path;
        let mut file = self
            .encoder
            .into_inner()
            .map_err(|source| SimError::Write {
                path: path.clone(),
                source,
            })?;
        file.flush()
            .map_err(|source| SimError::Write { path, source })
    }
}

/// Reads the GIF at `path` back frame by frame: `each(index, delay_cs,
/// canvas)` with the canvas (RGB, the GIF's size) composed up to that frame
/// (every frame drawn over the last, transparent pixels kept). Returns the
/// size. For the tests and the frame tool (`examples/gif_frame.rs`).
pub fn read_gif(
    path: &Path,
    mut each: impl FnMut(usize, u16, &[u8]),
) -> Result<(u16, u16), SimError> {
    let err = |message: String| SimError::Format {
        path: path.into(),
        message,
    };
    let file = std::fs::File::open(path).map_err(|source| SimError::Read {
        path: path.into(),
        source,
        hint: "",
    })?;
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::io::BufReader::new(file))
        .map_err(|e| err(e.to_string()))?;
    let (w, h) = (decoder.width(), decoder.height());
    let mut canvas = vec![0u8; w as usize * h as usize * 3];
    let mut index = 0;
    while let Some(frame) = decoder.read_next_frame().map_err(|e| err(e.to_string()))? {
        let (left, top) = (frame.left as usize, frame.top as usize);
        let fw = frame.width as usize;
        for (k, p) in frame.buffer.chunks_exact(4).enumerate() {
            let (x, y) = (left + k % fw, top + k / fw);
            if p[3] != 0 && x < w as usize && y < h as usize {
                let at = 3 * (y * w as usize + x);
                canvas[at..at + 3].copy_from_slice(&p[..3]);
            }
        }
        each(index, frame.delay, &canvas);
        index += 1;
    }
    Ok((w, h))
}

fn encoding_error(path: &Path, e: gif::EncodingError) -> SimError {
    match e {
        gif::EncodingError::Io(source) => SimError::Write {
            path: path.into(),
            source,
        },
        gif::EncodingError::Format(f) => SimError::Plot {
            path: path.into(),
            message: f.to_string(),
        },
    }
}

/// The smallest box `(x0, y0, x1, y1)` (inclusive) holding every pixel that
/// differs, if any does.
fn changed_box(a: &[u8], b: &[u8], width: usize) -> Option<(usize, usize, usize, usize)> {
    let rows = a.chunks_exact(width).zip(b.chunks_exact(width));
    let mut found: Option<(usize, usize, usize, usize)> = None;
    for (y, (ra, rb)) in rows.enumerate() {
        if ra == rb {
            continue;
        }
        let first = ra.iter().zip(rb).position(|(p, q)| p != q).unwrap_or(0);
        let last = width
            - 1
            - ra.iter()
                .zip(rb)
                .rev()
                .position(|(p, q)| p != q)
                .unwrap_or(0);
        found = Some(match found {
            None => (first, y, last, y),
            Some((x0, y0, x1, _)) => (x0.min(first), y0, x1.max(last), y),
        });
    }
    found
}

/// For every colour of 5 bits per channel, the nearest palette entry.
fn lookup_table(palette: &[[u8; 3]]) -> Vec<u8> {
    let mut table = vec![0u8; 1 << 15];
    for (key, entry) in table.iter_mut().enumerate() {
        // The centre of the 8 x 8 x 8 cell.
        let c = [(key >> 10) & 31, (key >> 5) & 31, key & 31].map(|v| (v << 3 | 4) as i32);
        let mut best = (i32::MAX, 0u8);
        for (k, p) in palette.iter().enumerate() {
            let d: i32 = (0..3).map(|i| (c[i] - p[i] as i32).pow(2)).sum();
            if d < best.0 {
                best = (d, k as u8);
            }
        }
        *entry = best.1;
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small generator (the tests' inputs are the same every run).
    struct Lcg(u32);

    impl Lcg {
        fn next(&mut self) -> u32 {
            self.0 = self.0.wrapping_mul(1_103_515_245).wrapping_add(12345);
            self.0 >> 16
        }
    }

    /// Frames of palette colours: random noise (the LZW dictionary fills
    /// and is cleared many times in one frame), runs of random lengths, a
    /// frame equal to the one before, one changed pixel, and random
    /// rectangles over the last frame.
    fn frames(palette: &[[u8; 3]], w: usize, h: usize) -> Vec<Vec<u8>> {
        let mut g = Lcg(7);
        let pick = |g: &mut Lcg| palette[g.next() as usize % palette.len()];
        let noise: Vec<u8> = (0..w * h).flat_map(|_| pick(&mut g)).collect();
        let mut runs = Vec::new();
        while runs.len() < 3 * w * h {
            let (c, n) = (pick(&mut g), 1 + g.next() as usize % 60);
            for _ in 0..n {
                runs.extend_from_slice(&c);
            }
        }
        runs.truncate(3 * w * h);
        let mut out = vec![noise, runs.clone(), runs.clone()];
        let mut one = runs;
        one[3 * (w * (h / 2) + w / 3)..][..3].copy_from_slice(&pick(&mut g));
        out.push(one.clone());
        let mut last = one;
        for _ in 0..6 {
            let (x0, y0) = (g.next() as usize % w, g.next() as usize % h);
            let (x1, y1) = (
                x0 + g.next() as usize % (w - x0),
                y0 + g.next() as usize % (h - y0),
            );
            let c = pick(&mut g);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    if g.next() % 3 < 2 {
                        last[3 * (y * w + x)..][..3].copy_from_slice(&c);
                    }
                }
            }
            out.push(last.clone());
        }
        out
    }

    #[test]
    fn frames_decode_with_the_gif_crate_to_the_pixels_drawn() {
        let palette: Vec<[u8; 3]> = (0..TABLE - 1)
            .map(|k| [(k * 8) as u8, (255 - k * 5) as u8, (k * 37 % 256) as u8])
            .collect();
        let (w, h) = (320, 200);
        let drawn = frames(&palette, w, h);
        let dir = std::env::temp_dir().join(format!("canid-gif-writer-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("round-trip.gif");
        let coder = FrameCoder::new(w as u32, h as u32, &palette).expect("coder");
        let mut writer = GifWriter::create(&path, w as u32, h as u32, &palette).expect("created");
        for (k, rgb) in drawn.iter().enumerate() {
            let previous = k.checked_sub(1).map(|p| drawn[p].as_slice());
            let frame = coder.code(previous, rgb, 3 + k as u16).expect("coded");
            writer.write(&frame).expect("written");
        }
        writer.finish().expect("finished");
        let mut decoded = Vec::new();
        let size = read_gif(&path, |k, delay, canvas| {
            decoded.push((k, delay, canvas.to_vec()));
        })
        .expect("decodes");
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(size, (w as u16, h as u16));
        assert_eq!(decoded.len(), drawn.len());
        for ((k, delay, canvas), rgb) in decoded.iter().zip(&drawn) {
            assert_eq!(*delay, 3 + *k as u16);
            assert!(canvas == rgb, "frame {k} decodes to other pixels");
        }
    }

    #[test]
    fn a_frame_of_the_wrong_size_or_an_unfit_palette_is_an_error() {
        let palette = [[0, 0, 0], [255, 255, 255]];
        let coder = FrameCoder::new(4, 2, &palette).expect("coder");
        assert!(coder.code(None, &[0; 5], 3).is_err());
        assert!(coder.code(Some(&[0; 3]), &[0; 24], 3).is_err());
        assert!(FrameCoder::new(0, 2, &palette).is_err());
        assert!(FrameCoder::new(70_000, 2, &palette).is_err());
        assert!(FrameCoder::new(4, 2, &[[0, 0, 0]; TABLE]).is_err());
        assert!(FrameCoder::new(4, 2, &[]).is_err());
    }

    #[test]
    fn the_changed_box_bounds_every_difference() {
        let a = vec![0u8; 5 * 4];
        let mut b = a.clone();
        assert_eq!(changed_box(&a, &b, 5), None);
        b[5 + 3] = 1;
        b[2 * 5 + 1] = 2;
        assert_eq!(changed_box(&a, &b, 5), Some((1, 1, 3, 2)));
    }

    #[test]
    fn palette_colours_map_to_themselves() {
        let palette = [[255, 255, 255], [0, 0, 0], [200, 30, 30], [30, 70, 200]];
        let table = lookup_table(&palette);
        for (k, p) in palette.iter().enumerate() {
            let key = (p[0] as usize >> 3) << 10 | (p[1] as usize >> 3) << 5 | p[2] as usize >> 3;
            assert_eq!(table[key] as usize, k);
        }
    }
}
