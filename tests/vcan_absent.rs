//! On a kernel without CAN, opening `vcan0` fails with the errno the bridge's message keys on.
//!
//! The build machines here have no CAN in the kernel (../shared/reference/can-slcan.md): the
//! bridge must turn that into a clear message, and `io::ErrorKind` is `Uncategorized` for both
//! causes, so it matches on `raw_os_error()`: EAFNOSUPPORT (97) when `socket(AF_CAN)` fails,
//! ENODEV (19) when the interface does not exist. This pins those numbers. On a kernel with CAN
//! it has nothing to check and says so.

use socketcan::{CanSocket, Socket};

const EAFNOSUPPORT: i32 = 97;
const ENODEV: i32 = 19;

#[test]
fn opening_vcan0_without_kernel_can_fails_with_eafnosupport_or_enodev() {
    // Interface index 0 binds to every CAN interface: this only asks whether the kernel has
    // AF_CAN at all, with or without any interface.
    match CanSocket::open_iface(0) {
        Ok(_) => {
            println!("skipped: this kernel has CAN (an AF_CAN socket opens); nothing to check");
            return;
        }
        Err(e) if e.raw_os_error() != Some(EAFNOSUPPORT) => {
            println!(
                "skipped: AF_CAN socket failed with {e} ({:?}), not EAFNOSUPPORT",
                e.raw_os_error()
            );
            return;
        }
        Err(_) => {}
    }
    let err = CanSocket::open("vcan0").expect_err("vcan0 opened on a kernel without AF_CAN");
    let errno = err.raw_os_error();
    assert!(
        matches!(errno, Some(EAFNOSUPPORT | ENODEV)),
        "expected os error {EAFNOSUPPORT} or {ENODEV}, got {err} ({errno:?})"
    );
}
