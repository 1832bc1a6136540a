//! Where the kernel has no CAN (this project's build machines: socket(AF_CAN) fails with errno
//! 97) or the interface does not exist (errno 19), starting the nodes on SocketCAN fails with
//! a message that says what to do instead — never a bare "os error 97".

use pum_device_mock::{CanTransport, MockConfig, MockError};

#[test]
fn socketcan_without_kernel_can_or_interface_says_what_to_do() {
    let result = pum_device_mock::start(MockConfig {
        can: CanTransport::SocketCan {
            iface: "pumnone0".to_owned(),
        },
        ..MockConfig::default()
    });
    match result {
        Err(e @ MockError::NoKernelCan { .. }) => {
            let text = e.to_string();
            assert!(text.contains("errno 97"), "{text}");
            assert!(text.contains("--can slcan:PATH"), "{text}");
            assert!(text.contains("scripts/vcan-vm.sh"), "{text}");
        }
        Err(e @ MockError::NoCanInterface { .. }) => {
            let text = e.to_string();
            assert!(
                text.contains("errno 19") && text.contains("pumnone0"),
                "{text}"
            );
            assert!(
                text.contains("ip link add dev pumnone0 type vcan"),
                "{text}"
            );
        }
        Err(other) => panic!("an unclear error: {other}"),
        Ok(_) => panic!("an interface named pumnone0 exists?"),
    }
}
