//! Semihosting file input (the cortex-m-semihosting crate only writes):
//! open a host file for reading and read it in blocks.

use cortex_m_semihosting::{nr, syscall};

/// A host file open for reading.
pub struct HostFile {
    handle: usize,
}

/// `SYS_OPEN` mode "rb".
const MODE_READ_BINARY: usize = 1;

impl HostFile {
    /// Opens `name` (a NUL-terminated path, relative to QEMU's working
    /// directory) for reading.
    #[allow(unsafe_code)]
    pub fn open(name: &core::ffi::CStr) -> Option<HostFile> {
        let bytes = name.to_bytes();
        // SAFETY: SYS_OPEN reads `bytes.len()` bytes of the path, which
        // lives through the call.
        let handle = unsafe { syscall!(OPEN, bytes.as_ptr(), MODE_READ_BINARY, bytes.len()) };
        (handle != usize::MAX).then_some(HostFile { handle })
    }

    /// Reads up to `buf.len()` bytes; 0 at the end of the file (or on an
    /// error).
    #[allow(unsafe_code)]
    pub fn read(&mut self, buf: &mut [u8]) -> usize {
        // SAFETY: SYS_READ writes at most `buf.len()` bytes into `buf` and
        // returns how many it did not read.
        let not_read = unsafe { syscall!(READ, self.handle, buf.as_mut_ptr(), buf.len()) };
        buf.len().saturating_sub(not_read)
    }
}

impl Drop for HostFile {
    #[allow(unsafe_code)]
    fn drop(&mut self) {
        // SAFETY: closes the handle SYS_OPEN gave; nothing is passed by pointer.
        let _ = unsafe { syscall!(CLOSE, self.handle) };
    }
}

/// The semihosting call numbers used here exist.
const _: [usize; 3] = [nr::OPEN, nr::READ, nr::CLOSE];
