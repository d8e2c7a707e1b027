//! The board's operator panel in the closed loop: an emergency-stop input
//! pressed during given windows of simulated time, and a status LED whose
//! levels are recorded, as embedded-hal pins for the firmware's
//! [`Panel`].

use canid_firmware::panel::{EmergencyStop, Panel, StatusLed};
use core::convert::Infallible;
use embedded_hal::digital::{ErrorType, InputPin, OutputPin};

/// An emergency-stop input that is high during its windows
/// `[start, start + duration)` of simulated time, µs.
#[derive(Debug, Clone, Default)]
pub struct PressedDuring {
    windows: Vec<(u64, u64)>,
    now_us: u64,
}

impl PressedDuring {
    /// Pressed during each `(start_us, duration_us)`.
    pub fn new(windows: Vec<(u64, u64)>) -> Self {
        PressedDuring { windows, now_us: 0 }
    }

    /// The simulated time the next read is at.
    pub fn set_time(&mut self, now_us: u64) {
        self.now_us = now_us;
    }
}

impl ErrorType for PressedDuring {
    type Error = Infallible;
}

impl InputPin for PressedDuring {
    fn is_high(&mut self) -> Result<bool, Infallible> {
        let t = self.now_us;
        Ok(self
            .windows
            .iter()
            .any(|&(start, duration)| t >= start && t - start < duration))
    }

    fn is_low(&mut self) -> Result<bool, Infallible> {
        self.is_high().map(|high| !high)
    }
}

/// An output pin that records each level it is set to, with the simulated
/// time of the write.
#[derive(Debug, Clone, Default)]
pub struct RecordedLevels {
    /// `(time_us, high)` for each write, in order.
    pub levels: Vec<(u64, bool)>,
    now_us: u64,
}

impl RecordedLevels {
    /// The simulated time of the next write.
    pub fn set_time(&mut self, now_us: u64) {
        self.now_us = now_us;
    }
}

impl ErrorType for RecordedLevels {
    type Error = Infallible;
}

impl OutputPin for RecordedLevels {
    fn set_low(&mut self) -> Result<(), Infallible> {
        self.levels.push((self.now_us, false));
        Ok(())
    }

    fn set_high(&mut self) -> Result<(), Infallible> {
        self.levels.push((self.now_us, true));
        Ok(())
    }
}

/// The panel of a simulated board.
pub type HostPanel = Panel<PressedDuring, RecordedLevels>;

/// A panel whose (active-high) emergency stop is pressed during
/// `windows` (`(start_us, duration_us)`), with a recorded LED.
pub fn host_panel(windows: Vec<(u64, u64)>) -> HostPanel {
    Panel::new(
        EmergencyStop::active_high(PressedDuring::new(windows)),
        StatusLed::new(RecordedLevels::default()),
    )
}

/// Sets the panel's pins to `now_us`.
pub fn set_time(panel: &mut HostPanel, now_us: u64) {
    panel.emergency_stop.pin_mut().set_time(now_us);
    panel.led.pin_mut().set_time(now_us);
}
