//! The operator's panel on the board: an emergency-stop input and a status
//! LED, through embedded-hal's digital pin traits only, so that a board's
//! GPIO and a host's mock pins drive the same code.
//!
//! * [`EmergencyStop`]: while the input is asserted, every control tick
//!   commands the safe state ([`crate::controller::SAFE_COMMAND`]: zero
//!   torque); a pin that cannot be read counts as asserted.
//! * [`StatusLed`]: a heartbeat while the firmware controls, a fast blink
//!   in the safe state, steady light while the emergency stop holds it
//!   ([`Indication`]).
//! * [`Panel`]: both, around a [`FirmwareNode`]: [`Panel::before_tick`]
//!   before every received frame and timer tick, [`Panel::show`] after it
//!   (and from any periodic interrupt, so the LED blinks when no frame
//!   comes).

use crate::bus::FirmwareNode;
use crate::controller::FirmwareStatus;
use crate::navigator::ApexPlanner;
use embedded_hal::digital::{InputPin, OutputPin, PinState};

/// An emergency-stop input and the level at which it stops the robot.
#[derive(Debug)]
pub struct EmergencyStop<P> {
    pin: P,
    asserted: PinState,
}

impl<P: InputPin> EmergencyStop<P> {
    /// An input that stops the robot while high (a push button to the
    /// supply, as the STM32F4DISCOVERY's user button).
    pub fn active_high(pin: P) -> Self {
        EmergencyStop {
            pin,
            asserted: PinState::High,
        }
    }

    /// An input that stops the robot while low: a normally closed stop
    /// switch to ground with a pull-up, so that a broken wire stops it too
    /// (the wiring a robot should have).
    pub fn active_low(pin: P) -> Self {
        EmergencyStop {
            pin,
            asserted: PinState::Low,
        }
    }

    /// The pin.
    pub fn pin_mut(&mut self) -> &mut P {
        &mut self.pin
    }

    /// True while the stop is asserted, or when its pin cannot be read.
    pub fn is_asserted(&mut self) -> bool {
        match self.pin.is_high() {
            Ok(high) => PinState::from(high) == self.asserted,
            Err(_) => true,
        }
    }
}

/// What the status LED shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Indication {
    /// The firmware controls the robot: a heartbeat, 100 ms on each second.
    Running,
    /// The safe state for stale or refused data: 5 Hz, half on.
    SafeState,
    /// The emergency stop holds the safe state: on.
    EmergencyStop,
}

impl Indication {
    /// What `status` calls for.
    pub fn of(status: &FirmwareStatus) -> Indication {
        if status.emergency_stop {
            Indication::EmergencyStop
        } else if status.safe_state {
            Indication::SafeState
        } else {
            Indication::Running
        }
    }

    /// Whether the LED is lit at `now_us`.
    pub fn lit_at(self, now_us: u64) -> bool {
        match self {
            Indication::Running => now_us % 1_000_000 < 100_000,
            Indication::SafeState => now_us % 200_000 < 100_000,
            Indication::EmergencyStop => true,
        }
    }
}

/// A status LED on an output pin (lit when the pin is high).
#[derive(Debug)]
pub struct StatusLed<P> {
    pin: P,
    lit: Option<bool>,
}

impl<P: OutputPin> StatusLed<P> {
    /// The LED on `pin`, not yet driven.
    pub fn new(pin: P) -> Self {
        StatusLed { pin, lit: None }
    }

    /// Shows `indication` at `now_us`; the pin is written only when its
    /// level changes. A failed write is tried again at the next call.
    pub fn show(&mut self, indication: Indication, now_us: u64) {
        let lit = indication.lit_at(now_us);
        if self.lit != Some(lit) {
            let written = self.pin.set_state(PinState::from(lit));
            self.lit = written.ok().map(|()| lit);
        }
    }

    /// Whether the LED was last set lit (`None` before the first write).
    pub fn is_lit(&self) -> Option<bool> {
        self.lit
    }

    /// The pin.
    pub fn pin(&self) -> &P {
        &self.pin
    }

    /// The pin, to change.
    pub fn pin_mut(&mut self) -> &mut P {
        &mut self.pin
    }
}

/// The emergency stop and the status LED of a board.
#[derive(Debug)]
pub struct Panel<E, L> {
    /// The emergency-stop input.
    pub emergency_stop: EmergencyStop<E>,
    /// The status LED.
    pub led: StatusLed<L>,
}

impl<E: InputPin, L: OutputPin> Panel<E, L> {
    /// The panel of `emergency_stop` and `led`.
    pub fn new(emergency_stop: EmergencyStop<E>, led: StatusLed<L>) -> Self {
        Panel {
            emergency_stop,
            led,
        }
    }

    /// Reads the emergency stop into `node`'s firmware: call it before
    /// every received frame and every timer tick, so the next tick sees it.
    pub fn before_tick<P: ApexPlanner>(&mut self, node: &mut FirmwareNode<P>) {
        let asserted = self.emergency_stop.is_asserted();
        node.firmware.set_emergency_stop(asserted);
    }

    /// Shows `node`'s state on the LED at `now_us`.
    pub fn show<P: ApexPlanner>(&mut self, node: &FirmwareNode<P>, now_us: u64) {
        let status = node.firmware.status();
        self.led.show(Indication::of(&status), now_us);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::convert::Infallible;
    use embedded_hal::digital::ErrorType;

    /// A pin whose level the test sets; reading it may fail.
    struct TestInput {
        high: bool,
        broken: bool,
    }

    impl ErrorType for TestInput {
        type Error = embedded_hal::digital::ErrorKind;
    }

    impl InputPin for TestInput {
        fn is_high(&mut self) -> Result<bool, Self::Error> {
            if self.broken {
                Err(embedded_hal::digital::ErrorKind::Other)
            } else {
                Ok(self.high)
            }
        }
        fn is_low(&mut self) -> Result<bool, Self::Error> {
            self.is_high().map(|h| !h)
        }
    }

    /// An output that counts its writes.
    #[derive(Default)]
    struct TestOutput {
        high: bool,
        writes: u32,
    }

    impl ErrorType for TestOutput {
        type Error = Infallible;
    }

    impl OutputPin for TestOutput {
        fn set_low(&mut self) -> Result<(), Infallible> {
            self.high = false;
            self.writes += 1;
            Ok(())
        }
        fn set_high(&mut self) -> Result<(), Infallible> {
            self.high = true;
            self.writes += 1;
            Ok(())
        }
    }

    #[test]
    fn the_stop_follows_its_level_and_a_pin_that_cannot_be_read_stops() {
        let mut high = EmergencyStop::active_high(TestInput {
            high: true,
            broken: false,
        });
        assert!(high.is_asserted());
        high.pin.high = false;
        assert!(!high.is_asserted());
        let mut low = EmergencyStop::active_low(TestInput {
            high: true,
            broken: false,
        });
        assert!(!low.is_asserted());
        low.pin.high = false;
        assert!(low.is_asserted());
        low.pin.high = true;
        low.pin.broken = true;
        assert!(low.is_asserted(), "an unreadable stop input must stop");
    }

    #[test]
    fn each_indication_has_its_own_pattern() {
        let lit_ms = |i: Indication, period_ms: u64| {
            (0..period_ms).filter(|ms| i.lit_at(ms * 1000)).count() as u64
        };
        assert_eq!(lit_ms(Indication::Running, 1000), 100);
        assert_eq!(lit_ms(Indication::SafeState, 1000), 500);
        assert_eq!(lit_ms(Indication::EmergencyStop, 1000), 1000);
        // The safe state blinks five times a second, the heartbeat once.
        let rises = |i: Indication| {
            (1..1000u64)
                .filter(|ms| i.lit_at(ms * 1000) && !i.lit_at((ms - 1) * 1000))
                .count()
        };
        assert_eq!(rises(Indication::Running), 0); // lit from t = 0
        assert_eq!(rises(Indication::SafeState), 4);
    }

    #[test]
    fn the_led_is_written_only_when_it_changes() {
        let mut led = StatusLed::new(TestOutput::default());
        for ms in 0..2000u64 {
            led.show(Indication::Running, ms * 1000);
        }
        // On at 0, off at 100 ms, on at 1 s, off at 1.1 s.
        assert_eq!(led.pin().writes, 4);
        assert_eq!(led.is_lit(), Some(false));
        led.show(Indication::EmergencyStop, 2_000_000);
        assert!(led.pin().high);
    }
}
