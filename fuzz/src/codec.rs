//! The frame codec and the checked receiving side.

use crate::input::Bytes;
use canid_shared::protocol::{Inbox, Message, MessageKind, Node, MESSAGES};

/// Decodes every frame the bytes give and feeds it to a firmware's and the
/// drivers' inboxes, at times the bytes give. Checks: a decoded message
/// re-encodes to the same raw signal values; its numbers are finite or
/// NaN ("not available"); an inbox never holds fresh data older than the
/// message's bound and never takes more frames than it is given.
pub fn codec(data: &[u8]) {
    let mut input = Bytes(data);
    let mut inboxes = [
        Inbox::for_receivers(&[Node::Firmware]),
        Inbox::for_receivers(&[Node::RearHipDriver, Node::FrontHipDriver, Node::SpineDriver]),
    ];
    let mut now_us = 0u64;
    let mut frames = 0u32;
    while let Some(frame) = input.any_frame() {
        now_us += u64::from(input.byte().unwrap_or(0)) * 25;
        frames += 1;
        if let Ok(received) = Message::decode(&frame) {
            let spec = received.message.kind().spec();
            let again = received.message.encode(received.counter);
            // Without a gap in view a terrain message carries nothing
            // but its flag.
            let carried = match received.message {
                Message::TerrainAhead(None) | Message::TerrainBeyond(None) => &spec.signals[..1],
                _ => spec.signals,
            };
            for s in carried {
                assert_eq!(
                    s.read_raw(again.bytes()),
                    s.read_raw(frame.bytes()),
                    "{} {}: {:02X?} re-encodes as {:02X?}",
                    spec.name,
                    s.name,
                    frame.bytes(),
                    again.bytes()
                );
                assert!(
                    !s.read(frame.bytes()).is_infinite(),
                    "{} {} infinite",
                    spec.name,
                    s.name
                );
            }
        }
        for inbox in &mut inboxes {
            let _ = inbox.accept_frame(&frame, now_us);
            assert!(inbox.stats.accepted.saturating_add(inbox.stats.rejected()) <= frames);
            for m in &MESSAGES {
                let kind: MessageKind = m.kind;
                if inbox.fresh(kind, now_us).is_some() {
                    let age = inbox.age_us(kind, now_us).unwrap_or(u64::MAX);
                    assert!(age <= u64::from(m.max_age_us), "{} {age} us old", m.name);
                }
            }
        }
    }
}
