//! Opening a SocketCAN interface, with advice that fits the failure.

use socketcan::{CanSocket, Socket};

/// Opens the raw CAN socket on `interface`. The error says what to do
/// about the failure it reports: create a vcan interface that does not
/// exist, load CAN into a kernel that has none, or name a CAN interface
/// instead of another kind (`lo`, `eth0`).
pub fn open_can(interface: &str) -> Result<CanSocket, String> {
    CanSocket::open(interface).map_err(|e| {
        format!(
            "cannot open CAN interface {interface}: {e} ({})",
            advice(interface, &e)
        )
    })
}

/// What to do when opening `interface` failed with `e`.
fn advice(interface: &str, e: &std::io::Error) -> String {
    // The errno values of Linux: ENODEV, EAFNOSUPPORT.
    const NO_SUCH_DEVICE: i32 = 19;
    const NO_ADDRESS_FAMILY: i32 = 97;
    match e.raw_os_error() {
        Some(NO_SUCH_DEVICE) => format!(
            "there is no interface {interface}; for a virtual bus: modprobe vcan; ip link add dev {interface} type vcan; ip link set up {interface}"
        ),
        Some(NO_ADDRESS_FAMILY) => {
            "this kernel has no CAN support (modprobe can can-raw vcan, or run the tests in the VM of scripts/vm-test)".into()
        }
        _ => format!(
            "is {interface} a CAN interface, and up? `ip -details link show {interface}` says its kind"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_advice_fits_the_failure() {
        let missing = std::io::Error::from_raw_os_error(19);
        assert!(advice("vcan9", &missing).contains("ip link add dev vcan9 type vcan"));
        let no_can = std::io::Error::from_raw_os_error(97);
        assert!(advice("vcan0", &no_can).contains("no CAN support"));
        // An interface that exists but is not CAN (`lo`) is not told to be
        // created as a vcan.
        let other = std::io::Error::from_raw_os_error(22);
        let a = advice("lo", &other);
        assert!(!a.contains("ip link add"), "{a}");
        assert!(a.contains("ip -details link show lo"), "{a}");
    }
}
