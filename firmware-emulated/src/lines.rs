//! A host file's lines, read in blocks into a fixed buffer: a line longer
//! than the buffer is an error, not a truncation.

use crate::semihosting::HostFile;

/// The longest line, bytes (the host's `replay` takes 256 too).
pub const MAX_LINE: usize = 256;

const BUFFER: usize = 4096;

/// Lines of a host file.
pub struct Lines {
    file: HostFile,
    buf: [u8; BUFFER],
    start: usize,
    end: usize,
    eof: bool,
}

/// Why no line came.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineError {
    /// A line longer than [`MAX_LINE`].
    TooLong,
    /// Bytes that are not UTF-8.
    NotText,
}

impl Lines {
    /// The lines of `file`.
    pub fn new(file: HostFile) -> Lines {
        Lines {
            file,
            buf: [0; BUFFER],
            start: 0,
            end: 0,
            eof: false,
        }
    }

    /// The next line without its line end, `None` at the end of the file.
    pub fn next_line(&mut self) -> Option<Result<&str, LineError>> {
        loop {
            if let Some(i) = self.buf[self.start..self.end]
                .iter()
                .position(|b| *b == b'\n')
            {
                let (s, e) = (self.start, self.start + i);
                self.start = e + 1;
                return Some(Self::text(&self.buf[s..e]));
            }
            if self.end - self.start > MAX_LINE {
                self.start = self.end;
                return Some(Err(LineError::TooLong));
            }
            if self.eof {
                if self.start == self.end {
                    return None;
                }
                let (s, e) = (self.start, self.end);
                self.start = self.end;
                return Some(Self::text(&self.buf[s..e]));
            }
            self.buf.copy_within(self.start..self.end, 0);
            self.end -= self.start;
            self.start = 0;
            let n = self.file.read(&mut self.buf[self.end..]);
            if n == 0 {
                self.eof = true;
            }
            self.end += n;
        }
    }

    fn text(bytes: &[u8]) -> Result<&str, LineError> {
        if bytes.len() > MAX_LINE {
            return Err(LineError::TooLong);
        }
        core::str::from_utf8(bytes)
            .map(|s| s.trim_end_matches('\r'))
            .map_err(|_| LineError::NotText)
    }
}
