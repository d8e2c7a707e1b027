//! The sequence check of one received message: its 4-bit rolling counter
//! read together with the message's period (protocol version 2).
//!
//! A sender advances a message's counter once per *period*: every periodic
//! frame carries the next counter. A frame sent between periodic frames (a
//! contact-event LegSensors frame, the command of a contact-event or timer
//! tick, a LegTargets change) is an *event* frame: it repeats the counter of
//! the period it is sent in. A receiver therefore takes
//!
//! * a frame whose counter advances by 1..=[`MAX_COUNTER_DELTA`] (frames
//!   lost in between) as the start of a new period, but only once a period
//!   (less where arrival times scatter) has passed since the last one
//!   began: a second periodic frame within one period cannot be live, and
//!   the first one stands ([`Verdict::Early`]);
//! * a frame with the period's own counter as an event update, if the
//!   message has events, if it is not the frame taken last
//!   ([`Verdict::Duplicate`]), if the period has room for it
//!   ([`MAX_FRAMES_PER_PERIOD`]) and if it says it is an event where the
//!   message has a flag for it (LegSensors' `contact_event`);
//! * anything else (a counter behind, too far ahead, an event flag on an
//!   advancing counter) as out of sequence.
//!
//! So a frame replayed among live ones is refused whatever its counter: with
//! an advancing counter it is a second frame in one period, with the
//! period's counter it is the frame just taken or an event the message does
//! not have, and otherwise its counter is behind. Two exceptions, both less
//! than a period old or a multiple of 16 periods old, are in
//! `docs/can-protocol.md` ("Limits"): an earlier event of the same period
//! sent again is taken (a contact that changed back gives the same bytes),
//! and so is a frame exactly 16 periods old sent as an event.

use super::frame::CanFrame;

/// The largest counter step taken as a new period: up to two frames may be
/// lost in between. A larger step (and a replayed frame, whose counter lies
/// behind) is refused until the message has gone stale, when the check
/// re-syncs.
pub const MAX_COUNTER_DELTA: u8 = 3;

/// Frames one period of a message may hold: its periodic frame and up to
/// seven events (the simulator's chattering bound is eight contact changes
/// at one instant). Further events in the period are refused.
pub const MAX_FRAMES_PER_PERIOD: usize = 8;

/// A sender's counter for one message: a periodic frame takes the next
/// value, an event frame repeats the value of the period it is sent in (an
/// event before any periodic frame starts the first period).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SendCounter {
    next: u8,
    started: bool,
}

impl SendCounter {
    /// The counter of the next periodic frame; the period moves on.
    pub fn periodic(&mut self) -> u8 {
        let c = self.next;
        self.next = (c + 1) & 0x0F;
        self.started = true;
        c
    }

    /// The counter of an event frame in the current period.
    pub fn event(&mut self) -> u8 {
        if self.started {
            self.next.wrapping_sub(1) & 0x0F
        } else {
            self.periodic()
        }
    }
}

/// What a frame is to the message's stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The first frame (after power-up or a re-sync): taken.
    Initial,
    /// The next period, after `lost` missing frames (0 = none): taken.
    NewPeriod {
        /// Frames missed in between.
        lost: u8,
    },
    /// An event frame of the current period: taken.
    Event,
    /// The frame taken last, byte for byte: refused.
    Duplicate,
    /// A second frame within one period (an advancing counter too soon, or
    /// the period's counter on a frame that is no event): refused, the
    /// period's first frame stands.
    Early,
    /// A counter behind, too far ahead, or an event flag on an advancing
    /// counter: refused.
    OutOfSequence,
}

impl Verdict {
    /// True when the frame is taken.
    pub fn is_taken(self) -> bool {
        matches!(
            self,
            Verdict::Initial | Verdict::NewPeriod { .. } | Verdict::Event
        )
    }
}

/// How a message's frames are sent, for the check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamRules {
    /// The shortest time between two periodic frames that can both be
    /// live, µs: the period where arrival times are exact, less where they
    /// scatter.
    pub min_spacing_us: u64,
    /// The message has event frames between its periodic ones.
    pub events: bool,
}

/// One message's stream state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StreamCheck {
    /// Counter of the current period, none before the first frame.
    counter: Option<u8>,
    /// When the current period's first frame arrived, µs.
    period_start_us: u64,
    /// The frame taken last.
    last: Option<CanFrame>,
    /// Frames taken in the current period.
    taken: u8,
}

impl StreamCheck {
    /// Classifies a frame whose CRC passed, with its `counter`, arriving at
    /// `now_us`; `event_flag` is what the frame says of itself where the
    /// message has such a flag. The state moves on only for taken frames.
    pub fn check(
        &mut self,
        frame: &CanFrame,
        counter: u8,
        event_flag: Option<bool>,
        now_us: u64,
        rules: StreamRules,
    ) -> Verdict {
        let counter = counter & 0x0F;
        let Some(current) = self.counter else {
            self.start_period(frame, counter, now_us);
            return Verdict::Initial;
        };
        let delta = counter.wrapping_sub(current) & 0x0F;
        if delta == 0 {
            if self.last.as_ref() == Some(frame) {
                return Verdict::Duplicate;
            }
            if !rules.events
                || event_flag == Some(false)
                || usize::from(self.taken) >= MAX_FRAMES_PER_PERIOD
            {
                return Verdict::Early;
            }
            self.last = Some(*frame);
            self.taken += 1;
            return Verdict::Event;
        }
        if delta > MAX_COUNTER_DELTA || event_flag == Some(true) {
            return Verdict::OutOfSequence;
        }
        if now_us < self.period_start_us.saturating_add(rules.min_spacing_us) {
            return Verdict::Early;
        }
        self.start_period(frame, counter, now_us);
        Verdict::NewPeriod { lost: delta - 1 }
    }

    fn start_period(&mut self, frame: &CanFrame, counter: u8, now_us: u64) {
        self.counter = Some(counter);
        self.period_start_us = now_us;
        self.last = Some(*frame);
        self.taken = 1;
    }

    /// Forgets the stream (after a timeout): the next frame is initial.
    pub fn reset(&mut self) {
        *self = StreamCheck::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RULES: StreamRules = StreamRules {
        min_spacing_us: 1000,
        events: false,
    };
    const WITH_EVENTS: StreamRules = StreamRules {
        min_spacing_us: 1000,
        events: true,
    };

    fn frame(counter: u8, content: u8) -> CanFrame {
        CanFrame::standard(0x110, &[0, counter, content]).unwrap()
    }

    #[test]
    fn periods_advance_losses_are_counted_and_old_counters_refused() {
        let mut s = StreamCheck::default();
        let at = |s: &mut StreamCheck, c: u8, t: u64| s.check(&frame(c, 0), c, None, t, RULES);
        assert_eq!(at(&mut s, 14, 0), Verdict::Initial);
        assert_eq!(at(&mut s, 15, 1000), Verdict::NewPeriod { lost: 0 });
        assert_eq!(at(&mut s, 1, 3000), Verdict::NewPeriod { lost: 1 }); // wraps
        assert_eq!(at(&mut s, 14, 4000), Verdict::OutOfSequence); // behind
        assert_eq!(at(&mut s, 6, 4000), Verdict::OutOfSequence); // too far
        assert_eq!(at(&mut s, 2, 4000), Verdict::NewPeriod { lost: 0 });
        s.reset();
        assert_eq!(at(&mut s, 9, 9000), Verdict::Initial);
    }

    #[test]
    fn a_second_frame_in_one_period_is_refused_whatever_its_counter() {
        let mut s = StreamCheck::default();
        assert_eq!(s.check(&frame(3, 0), 3, None, 0, RULES), Verdict::Initial);
        // 15 frames old: the counter one ahead, right after the live frame.
        assert_eq!(s.check(&frame(4, 9), 4, None, 0, RULES), Verdict::Early);
        assert_eq!(s.check(&frame(4, 9), 4, None, 999, RULES), Verdict::Early);
        // 16 frames old: the period's counter, other content, no events.
        assert_eq!(s.check(&frame(3, 9), 3, None, 500, RULES), Verdict::Early);
        assert_eq!(
            s.check(&frame(3, 0), 3, None, 500, RULES),
            Verdict::Duplicate
        );
        // The live stream goes on.
        assert_eq!(
            s.check(&frame(4, 1), 4, None, 1000, RULES),
            Verdict::NewPeriod { lost: 0 }
        );
    }

    #[test]
    fn events_repeat_their_period_counter_once_each() {
        let mut s = StreamCheck::default();
        let f = |c, x| frame(c, x);
        assert_eq!(
            s.check(&f(3, 0), 3, Some(false), 0, WITH_EVENTS),
            Verdict::Initial
        );
        assert_eq!(
            s.check(&f(3, 1), 3, Some(true), 300, WITH_EVENTS),
            Verdict::Event
        );
        assert_eq!(
            s.check(&f(3, 1), 3, Some(true), 300, WITH_EVENTS),
            Verdict::Duplicate
        );
        assert_eq!(
            s.check(&f(3, 2), 3, Some(true), 300, WITH_EVENTS),
            Verdict::Event
        );
        // The first event's bytes again: a contact that changed back (or a
        // replay less than a period old, which cannot be told from it).
        assert_eq!(
            s.check(&f(3, 1), 3, Some(true), 400, WITH_EVENTS),
            Verdict::Event
        );
        // A periodic frame with the period's counter is no event.
        assert_eq!(
            s.check(&f(3, 7), 3, Some(false), 400, WITH_EVENTS),
            Verdict::Early
        );
        // An event flag with an advancing counter: an old event frame.
        assert_eq!(
            s.check(&f(4, 1), 4, Some(true), 1000, WITH_EVENTS),
            Verdict::OutOfSequence
        );
        assert_eq!(
            s.check(&f(4, 0), 4, Some(false), 1000, WITH_EVENTS),
            Verdict::NewPeriod { lost: 0 }
        );
        // At most MAX_FRAMES_PER_PERIOD frames in a period.
        for k in 1..MAX_FRAMES_PER_PERIOD as u8 {
            assert_eq!(
                s.check(&f(4, 10 + k), 4, None, 1100, WITH_EVENTS),
                Verdict::Event
            );
        }
        assert_eq!(
            s.check(&f(4, 99), 4, None, 1100, WITH_EVENTS),
            Verdict::Early
        );
    }
}
