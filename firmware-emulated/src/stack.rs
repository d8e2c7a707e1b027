//! How much RAM the program used: the static part from the linker's
//! symbols, the stack's high-water mark from cortex-m-rt's `paint-stack`
//! (everything between the statics and the top of RAM is painted with
//! 0xCCCCCCCC before `main`; the deepest word no longer painted is the
//! deepest the stack went).

const PAINT: u32 = 0xCCCC_CCCC;

/// The start of RAM (memory.x).
const RAM_START: usize = 0x2000_0000;

extern "C" {
    static _stack_start: u32;
    static _stack_end: u32;
}

/// RAM use, bytes.
#[derive(Debug, Clone, Copy)]
pub struct RamUse {
    /// `.data`, `.bss` and `.uninit`: the statics.
    pub statics: usize,
    /// The deepest the stack has gone.
    pub stack_used: usize,
    /// The room the stack has (from the statics to the top of RAM).
    pub stack_room: usize,
}

/// RAM use so far.
#[allow(unsafe_code)]
pub fn ram_use() -> RamUse {
    // Only the addresses of the linker's symbols are taken.
    let (top, bottom) = (
        core::ptr::addr_of!(_stack_start) as usize,
        core::ptr::addr_of!(_stack_end) as usize,
    );
    let mut deepest = top;
    let mut p = bottom;
    while p < top {
        // SAFETY: `p` is a word-aligned address between the end of the
        // statics and the top of RAM, memory the stack owns; a volatile read
        // of it does not disturb the stack above the current pointer.
        let word = unsafe { core::ptr::read_volatile(p as *const u32) };
        if word != PAINT {
            deepest = p;
            break;
        }
        p += 4;
    }
    RamUse {
        statics: bottom.saturating_sub(RAM_START),
        stack_used: top.saturating_sub(deepest),
        stack_room: top.saturating_sub(bottom),
    }
}
