//! The files of one `bound` run. [`RunFiles`] creates them before the run
//! starts (so an unwritable directory is found first) and streams the
//! trajectory CSV and the bus log as the run goes (so their size is bounded
//! by the disk, not the memory).
//!
//! One run at a time writes a folder: [`RunFiles::create`] takes an
//! exclusive `flock(2)` on `bound.lock` in it before it creates or
//! truncates anything, and a second run on the folder is refused while the
//! first holds it ([`SimError::InUse`]). The OS releases the lock when the
//! process ends, however it ends (a crash, `kill -9`), so a lock is never
//! left behind; the empty file stays, and means nothing unlocked. (Writing
//! to temporary names and renaming at the end was the other way: two runs
//! would then both finish and the folder would hold a mix of the two
//! runs' files, which is the silent mix-up this prevents.)
//!
//! The two streams are formatted and written on a thread of their own: the
//! CSV's float formatting and the candump lines were a third of `bound`'s
//! wall time, and on a machine with a second core they now overlap the
//! simulation. The bytes are the same as formatted inline (one writer, in
//! the order the steps were handed over; `tests/run_files.rs`).

use crate::closed_loop::{LoggedFrame, TickSample};
use crate::output::{candump_lines, csv_rows, CSV_HEADER};
use crate::SimError;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, SyncSender};
use std::thread::JoinHandle;

/// Steps of logged ticks the writer may lag behind the simulation: about
/// 150 KB each, so memory stays small when the disk is slow.
const QUEUE_STEPS: usize = 8;

/// Creates (or truncates) the file at `path`.
fn create_empty(path: &Path) -> Result<(), SimError> {
    std::fs::File::create(path)
        .map(drop)
        .map_err(|source| SimError::Write {
            path: path.into(),
            source,
        })
}

/// The lock file of a run's folder.
pub const LOCK_FILE: &str = "bound.lock";

/// Takes the exclusive lock of `dir` (without waiting): held until the
/// returned value is dropped or the process ends.
fn lock(dir: &Path) -> Result<nix::fcntl::Flock<std::fs::File>, SimError> {
    use nix::fcntl::{Flock, FlockArg};
    let path = dir.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|source| SimError::Write {
            path: path.clone(),
            source,
        })?;
    Flock::lock(file, FlockArg::LockExclusiveNonblock).map_err(|(_, errno)| {
        if errno == nix::errno::Errno::EWOULDBLOCK {
            SimError::InUse {
                dir: dir.into(),
                lock: path,
            }
        } else {
            SimError::Write {
                path,
                source: std::io::Error::from_raw_os_error(errno as i32),
            }
        }
    })
}

/// One output file, written as the run goes.
#[derive(Debug)]
struct Stream {
    path: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
}

impl Stream {
    fn create(path: PathBuf) -> Result<Stream, SimError> {
        match std::fs::File::create(&path) {
            Ok(f) => Ok(Stream {
                path,
                file: std::io::BufWriter::new(f),
            }),
            Err(source) => Err(SimError::Write { path, source }),
        }
    }

    fn write(&mut self, text: &str) -> Result<(), SimError> {
        self.file
            .write_all(text.as_bytes())
            .map_err(|source| SimError::Write {
                path: self.path.clone(),
                source,
            })
    }

    fn finish(mut self) -> Result<PathBuf, SimError> {
        match self.file.flush() {
            Ok(()) => Ok(self.path),
            Err(source) => Err(SimError::Write {
                path: self.path,
                source,
            }),
        }
    }
}

/// What the writer thread is handed: one step's ticks and frames.
type Batch = (Vec<TickSample>, Vec<LoggedFrame>);

/// The streamed files' paths once written, or the first write error.
type Written = Result<(PathBuf, PathBuf), SimError>;

/// The files of one run in a directory: `trajectory.csv` and `bus.log`,
/// created at once and streamed by a writer thread, and `bound.png` (and
/// `bound.gif`, with [`RunFiles::with_animation`]), created at once (so
/// their paths are known to be writable) and drawn at the end.
#[derive(Debug)]
pub struct RunFiles {
    /// `None` once the streams are finished.
    sender: Option<SyncSender<Batch>>,
    /// `None` once joined.
    writer: Option<JoinHandle<Written>>,
    /// Where the plot goes.
    pub png: PathBuf,
    /// Where the animation goes, when there is one.
    pub gif: Option<PathBuf>,
    /// The folder's lock, held while the files are written.
    _lock: nix::fcntl::Flock<std::fs::File>,
}

impl RunFiles {
    /// Creates `dir` (and its parents), takes its lock (refused with
    /// [`SimError::InUse`] while another run holds it) and creates the
    /// three files; the CSV gets its header. `interface` names the bus in
    /// the log.
    pub fn create(dir: &Path, interface: &str) -> Result<RunFiles, SimError> {
        std::fs::create_dir_all(dir).map_err(|source| SimError::Write {
            path: dir.into(),
            source,
        })?;
        // Before anything is created or truncated: the other run's files
        // stay as they are.
        let lock = lock(dir)?;
        let mut csv = Stream::create(dir.join("trajectory.csv"))?;
        csv.write(CSV_HEADER)?;
        csv.write("\n")?;
        let log = Stream::create(dir.join("bus.log"))?;
        let png = dir.join("bound.png");
        create_empty(&png)?;
        let (sender, batches) = sync_channel::<Batch>(QUEUE_STEPS);
        let interface = interface.to_string();
        let writer = std::thread::Builder::new()
            .name("canid-run-files".into())
            .spawn(move || {
                let (mut csv, mut log) = (csv, log);
                let mut text = String::new();
                // Ends when the sender is dropped (the run is over) or at
                // the first failed write, which drops the receiver: the
                // next hand-over then fails and the run stops writing.
                for (samples, frames) in batches {
                    text.clear();
                    csv_rows(&mut text, &samples);
                    csv.write(&text)?;
                    text.clear();
                    candump_lines(&mut text, &frames, &interface);
                    log.write(&text)?;
                }
                Ok((csv.finish()?, log.finish()?))
            })
            .map_err(|source| SimError::Write {
                path: dir.into(),
                source,
            })?;
        Ok(RunFiles {
            sender: Some(sender),
            writer: Some(writer),
            png,
            gif: None,
            _lock: lock,
        })
    }

    /// Also creates `bound.gif` beside the plot, for the animation.
    pub fn with_animation(mut self) -> Result<RunFiles, SimError> {
        let gif = self.png.with_file_name("bound.gif");
        create_empty(&gif)?;
        self.gif = Some(gif);
        Ok(self)
    }

    /// Hands ticks (for the CSV) and frames (for the log) to the writer.
    /// Waits while the writer is `QUEUE_STEPS` steps behind. An error
    /// is the writer's first failed write, at this hand-over or an earlier
    /// one; after it, nothing more is written.
    pub fn append(
        &mut self,
        samples: Vec<TickSample>,
        frames: Vec<LoggedFrame>,
    ) -> Result<(), SimError> {
        match &self.sender {
            Some(sender) if sender.send((samples, frames)).is_ok() => Ok(()),
            // The writer has stopped at a failed write, or the streams
            // were finished: finish tells which.
            _ => self.finish_streams().map(drop),
        }
    }

    /// Waits for the writer to write everything handed to it and flush the
    /// CSV and the log: their paths, or the first write error. Once only:
    /// later calls (and hand-overs) are refused.
    pub fn finish_streams(&mut self) -> Result<(PathBuf, PathBuf), SimError> {
        self.sender = None;
        let csv = self.png.with_file_name("trajectory.csv");
        match self.writer.take() {
            Some(writer) => writer.join().unwrap_or_else(|_| {
                Err(SimError::Write {
                    path: csv,
                    source: std::io::Error::other("the writer thread panicked"),
                })
            }),
            None => Err(SimError::Write {
                path: csv,
                source: std::io::Error::other("the run's files are finished already"),
            }),
        }
    }
}

impl Drop for RunFiles {
    /// A run that ends early (an error before the files are finished)
    /// still leaves what was handed over written.
    fn drop(&mut self) {
        let _ = self.finish_streams();
    }
}
