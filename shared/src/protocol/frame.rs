//! [`CanFrame`]: a classic CAN data frame with an 11-bit id, the one frame
//! type the codec produces. It implements [`embedded_can::Frame`], so any
//! transport (the loopback bus, SocketCAN, a board's controller) can carry it.

use embedded_can::{Frame, Id, StandardId};

/// A classic CAN data frame: 11-bit id, 0..=8 data bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CanFrame {
    id: u16,
    len: u8,
    data: [u8; 8],
}

impl CanFrame {
    /// A data frame with an 11-bit `id` (<= 0x7FF) and up to 8 bytes.
    pub fn standard(id: u16, data: &[u8]) -> Option<CanFrame> {
        if id > 0x7FF || data.len() > 8 {
            return None;
        }
        let mut bytes = [0u8; 8];
        bytes[..data.len()].copy_from_slice(data);
        Some(CanFrame {
            id,
            len: data.len() as u8,
            data: bytes,
        })
    }

    /// An empty frame on id 0x7FF, which canid does not define: what a
    /// transport hands on for a frame that is not a classic data frame, so
    /// the receiver counts it.
    pub const FOREIGN: CanFrame = CanFrame {
        id: 0x7FF,
        len: 0,
        data: [0; 8],
    };

    /// A frame from a table entry (id and length checked by the table's test).
    pub(crate) const fn from_parts(id: u16, len: u8, data: [u8; 8]) -> CanFrame {
        CanFrame {
            id: id & 0x7FF,
            len: if len > 8 { 8 } else { len },
            data,
        }
    }

    /// The 11-bit id.
    pub fn standard_id(&self) -> u16 {
        self.id
    }

    /// The data bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.data[..self.len as usize]
    }

    /// The same frame as another [`Frame`] type (e.g. a SocketCAN frame).
    pub fn to_frame<F: Frame>(&self) -> Option<F> {
        let id = StandardId::new(self.id)?;
        F::new(id, self.bytes())
    }

    /// A received frame of any [`Frame`] type; `None` for extended-id and
    /// remote frames, which canid never sends (the receiver counts them).
    pub fn from_frame<F: Frame>(frame: &F) -> Option<CanFrame> {
        if frame.is_remote_frame() {
            return None;
        }
        match frame.id() {
            Id::Standard(id) => CanFrame::standard(id.as_raw(), frame.data()),
            Id::Extended(_) => None,
        }
    }
}

impl Frame for CanFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        match id.into() {
            Id::Standard(id) => CanFrame::standard(id.as_raw(), data),
            Id::Extended(_) => None,
        }
    }

    fn new_remote(_id: impl Into<Id>, _dlc: usize) -> Option<Self> {
        None
    }

    fn is_extended(&self) -> bool {
        false
    }

    fn is_remote_frame(&self) -> bool {
        false
    }

    fn id(&self) -> Id {
        // The constructor only admits ids <= 0x7FF.
        Id::Standard(StandardId::new(self.id).unwrap_or(StandardId::ZERO))
    }

    fn dlc(&self) -> usize {
        self.len as usize
    }

    fn data(&self) -> &[u8] {
        self.bytes()
    }
}

/// The worst-case length on the wire of a classic data frame with an 11-bit
/// id and `data_len` bytes, in bits, bit stuffing included (Davis, Burns,
/// Bril, Lukkien 2007, eq. 4): 47 fixed bits (with the 3-bit intermission)
/// + 8 per byte + one stuff bit per 4 of the 34 + 8n stuffable bits.
pub const fn worst_case_bits(data_len: usize) -> u32 {
    let n = data_len as u32;
    8 * n + 47 + (34 + 8 * n - 1) / 4
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worst_case_lengths_match_the_published_table() {
        // Davis et al. 2007: 55 bits for 0 bytes, 135 bits for 8 bytes.
        assert_eq!(worst_case_bits(0), 55);
        assert_eq!(worst_case_bits(8), 135);
        assert_eq!(worst_case_bits(5), 105);
    }

    #[test]
    fn refuses_long_ids_and_payloads() {
        assert!(CanFrame::standard(0x800, &[]).is_none());
        assert!(CanFrame::standard(0x7FF, &[0; 9]).is_none());
        let f = CanFrame::standard(0x123, &[1, 2, 3]).unwrap();
        assert_eq!(f.dlc(), 3);
        assert_eq!(f.data(), &[1, 2, 3]);
        assert_eq!(CanFrame::from_frame(&f), Some(f));
    }
}
