//! The receiving side of the protocol: every frame is checked (id, length,
//! CRC, code values, then its counter against the message's period, see
//! [`super::stream`]) before its content is kept, and the newest accepted
//! content of each message is held with its arrival time so a reader can ask
//! for it only while it is fresh.

use super::codec::{Message, Received};
use super::frame::CanFrame;
use super::messages::{MessageKind, Node, Transmission, MESSAGES};
use super::stream::{StreamCheck, StreamRules, Verdict};
use crate::SharedError;

pub use super::stream::MAX_COUNTER_DELTA;

/// What the receiver refused or noticed, by reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LinkStats {
    /// Frames accepted.
    pub accepted: u32,
    /// Frames with an id canid does not define.
    pub unknown_id: u32,
    /// Extended-id or remote frames.
    pub foreign_format: u32,
    /// Frames of a defined id with the wrong length.
    pub bad_length: u32,
    /// Frames whose CRC failed.
    pub bad_crc: u32,
    /// Frames with a code value the protocol does not define (none of
    /// protocol v4's codes leaves a value undefined; kept for the codes a
    /// later version may add).
    pub bad_value: u32,
    /// Frames already taken in their period, byte for byte (duplicates).
    pub repeated: u32,
    /// Second frames within one period (a replayed frame among live ones,
    /// late frames catching up), refused: the period's first frame stands.
    pub early: u32,
    /// Frames whose counter went backwards or jumped too far (replays,
    /// late frames), or an event flag on an advancing counter.
    pub out_of_sequence: u32,
    /// Frames the counters say were lost in between accepted ones.
    pub lost: u32,
    /// Counter re-syncs after a message went stale.
    pub resyncs: u32,
}

impl LinkStats {
    /// Frames refused, all reasons together.
    pub fn rejected(&self) -> u32 {
        [
            self.unknown_id,
            self.foreign_format,
            self.bad_length,
            self.bad_crc,
            self.bad_value,
            self.repeated,
            self.early,
            self.out_of_sequence,
        ]
        .iter()
        .fold(0u32, |sum, n| sum.saturating_add(*n))
    }
}

/// Why a frame was not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Not a classic 11-bit data frame.
    ForeignFormat,
    /// Length, CRC or id error.
    Invalid(SharedError),
    /// A valid message this receiver does not listen to (not an error).
    NotForUs,
    /// The counter and the period say duplicate, early or out of sequence.
    Sequence(Verdict),
}

/// The newest accepted content of every message a node listens to.
#[derive(Debug, Clone)]
pub struct Inbox {
    listens: [bool; MESSAGES.len()],
    streams: [StreamCheck; MESSAGES.len()],
    latest: [Option<(Message, u64)>; MESSAGES.len()],
    /// The shortest spacing of two periodic frames taken, µs (none: the
    /// message's period).
    min_spacing_us: Option<u32>,
    /// What was accepted and refused.
    pub stats: LinkStats,
}

impl Inbox {
    /// An inbox for the messages any of `nodes` receives.
    pub fn for_receivers(nodes: &[Node]) -> Inbox {
        let mut listens = [false; MESSAGES.len()];
        for (i, m) in MESSAGES.iter().enumerate() {
            listens[i] = m.receivers.iter().any(|r| nodes.contains(r));
        }
        Inbox {
            listens,
            streams: [StreamCheck::default(); MESSAGES.len()],
            latest: [None; MESSAGES.len()],
            min_spacing_us: None,
            stats: LinkStats::default(),
        }
    }

    /// The same inbox for arrival times that scatter around the senders'
    /// periods (a wall clock, a loaded bus): a periodic frame is taken from
    /// `min_spacing_us` after the previous one of its message instead of a
    /// full period after it (the default, for exact arrival times such as
    /// the simulated clock's). A frame sent right after a live one is still
    /// refused; a replayed one arriving later in the period, with the next
    /// counter, is not (see `docs/can-protocol.md`, "Limits").
    pub fn with_min_spacing(mut self, min_spacing_us: u32) -> Inbox {
        self.min_spacing_us = Some(min_spacing_us);
        self
    }

    /// Checks a frame received at `now_us` and keeps its content if it is
    /// valid, for us, and fresh by its counter.
    pub fn accept<F: embedded_can::Frame>(
        &mut self,
        frame: &F,
        now_us: u64,
    ) -> Result<Received, Refusal> {
        let Some(frame) = CanFrame::from_frame(frame) else {
            self.stats.foreign_format = self.stats.foreign_format.saturating_add(1);
            return Err(Refusal::ForeignFormat);
        };
        self.accept_frame(&frame, now_us)
    }

    /// [`Inbox::accept`] for a [`CanFrame`].
    pub fn accept_frame(&mut self, frame: &CanFrame, now_us: u64) -> Result<Received, Refusal> {
        let received = match Message::decode(frame) {
            Ok(r) => r,
            Err(e) => {
                match e {
                    SharedError::UnknownMessage(_) => {
                        self.stats.unknown_id = self.stats.unknown_id.saturating_add(1)
                    }
                    SharedError::UndefinedValue { .. } => {
                        self.stats.bad_value = self.stats.bad_value.saturating_add(1)
                    }
                    SharedError::MessageLength { .. } => {
                        self.stats.bad_length = self.stats.bad_length.saturating_add(1)
                    }
                    _ => self.stats.bad_crc = self.stats.bad_crc.saturating_add(1),
                }
                return Err(Refusal::Invalid(e));
            }
        };
        let kind = received.message.kind();
        let i = kind.index();
        if !self.listens[i] {
            return Err(Refusal::NotForUs);
        }
        if self
            .age_us(kind, now_us)
            .is_some_and(|age| age > kind.spec().max_age_us as u64)
        {
            // Stale: whatever the counter did meanwhile, start over.
            self.streams[i].reset();
            self.stats.resyncs = self.stats.resyncs.saturating_add(1);
        }
        let spec = kind.spec();
        let rules = StreamRules {
            min_spacing_us: u64::from(
                self.min_spacing_us
                    .unwrap_or(spec.transmission.period_us())
                    .min(spec.transmission.period_us()),
            ),
            events: matches!(spec.transmission, Transmission::PeriodicAndEvent { .. }),
        };
        let verdict = self.streams[i].check(
            frame,
            received.counter,
            received.message.event_flag(),
            now_us,
            rules,
        );
        let count = match verdict {
            Verdict::NewPeriod { lost } => {
                self.stats.lost = self.stats.lost.saturating_add(u32::from(lost));
                None
            }
            Verdict::Initial | Verdict::Event => None,
            Verdict::Duplicate => Some(&mut self.stats.repeated),
            Verdict::Early => Some(&mut self.stats.early),
            Verdict::OutOfSequence => Some(&mut self.stats.out_of_sequence),
        };
        if let Some(count) = count {
            *count = count.saturating_add(1);
            return Err(Refusal::Sequence(verdict));
        }
        self.stats.accepted = self.stats.accepted.saturating_add(1);
        self.latest[i] = Some((received.message, now_us));
        Ok(received)
    }

    /// How long ago the newest accepted frame of `kind` arrived, µs.
    pub fn age_us(&self, kind: MessageKind, now_us: u64) -> Option<u64> {
        self.latest[kind.index()].map(|(_, at)| now_us.saturating_sub(at))
    }

    /// The newest accepted content of `kind` if it is no older than the
    /// message's `max_age_us`.
    pub fn fresh(&self, kind: MessageKind, now_us: u64) -> Option<&Message> {
        let (message, at) = self.latest[kind.index()].as_ref()?;
        (now_us.saturating_sub(*at) <= kind.spec().max_age_us as u64).then_some(message)
    }

    /// The newest accepted content of `kind`, however old.
    pub fn latest(&self, kind: MessageKind) -> Option<&Message> {
        self.latest[kind.index()].as_ref().map(|(m, _)| m)
    }
}
