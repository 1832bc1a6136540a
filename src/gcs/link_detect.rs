//! Which link the port is, when `--link` does not say: read from what the kernel knows of the
//! port (Linux sysfs), so that the link budget and the expected delay are the port's.
//!
//! | the port | the link | why |
//! |---|---|---|
//! | a USB device of PI (vendor 0x1a72; the C-867 is 0x1a72:0x1009, Linux `ftdi_sio_ids.h`) | `usb` | the box's own USB port |
//! | a pty (`/dev/pts/N`, or a symlink to one) | `usb` | what `pum-mock` emulates unless its `--link` says otherwise |
//! | any other USB-serial device (FTDI, Prolific, CH340 adapter) | `rs232:115200` | an adapter on the box's RS-232 port, at the factory baud |
//! | a serial port with no USB behind it (`ttyS`, `ttyAMA`) | `rs232:115200` | the box's RS-232 port |
//! | none of these (not Linux, no sysfs entry) | `rs232:115200` | the slower link: its budget refuses a rate too high rather than allow it |

use std::fmt;
use std::path::{Path, PathBuf};

use super::SerialLink;
use super::serial_link::DEFAULT_BAUD;

/// PI's USB vendor id (Physik Instrumente; Linux `drivers/usb/serial/ftdi_sio_ids.h`).
pub const PI_USB_VENDOR: u16 = 0x1a72;

/// What the port was found to be.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PortKind {
    /// A USB device of PI's (vendor, product).
    PiUsb { product: u16 },
    /// A pseudo-terminal.
    Pty,
    /// A USB-serial device of another vendor.
    UsbSerialAdapter { vendor: u16, product: u16 },
    /// A serial port with a sysfs entry and no USB device behind it.
    SerialPort { name: String },
    /// Nothing known of it.
    Unknown,
}

/// The link for a port, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DetectedLink {
    /// The link assumed.
    pub link: SerialLink,
    /// What the port was found to be.
    pub kind: PortKind,
}

impl fmt::Display for DetectedLink {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (", self.link)?;
        match &self.kind {
            PortKind::PiUsb { product } => {
                write!(
                    f,
                    "the port is PI's USB device {PI_USB_VENDOR:04x}:{product:04x}"
                )
            }
            PortKind::Pty => f.write_str("the port is a pty, as pum-mock's, which emulates usb"),
            PortKind::UsbSerialAdapter { vendor, product } => write!(
                f,
                "the port is a USB-serial adapter {vendor:04x}:{product:04x}, not PI's: the box's \
                 RS-232 at the factory baud"
            ),
            PortKind::SerialPort { name } => {
                write!(
                    f,
                    "{name} is a serial port: the box's RS-232 at the factory baud"
                )
            }
            PortKind::Unknown => f.write_str(
                "nothing is known of the port: the slower link, whose budget refuses a rate \
                 too high",
            ),
        }?;
        f.write_str("; --link says otherwise)")
    }
}

/// The link of `port`, from `/sys`.
pub fn detect(port: &Path) -> DetectedLink {
    detect_in(port, Path::new("/sys"))
}

/// [`detect`] with another sysfs root (for tests).
pub fn detect_in(port: &Path, sys: &Path) -> DetectedLink {
    let kind = port_kind(port, sys);
    let link = match kind {
        PortKind::PiUsb { .. } | PortKind::Pty => SerialLink::Usb,
        _ => SerialLink::Rs232 { baud: DEFAULT_BAUD },
    };
    DetectedLink { link, kind }
}

fn port_kind(port: &Path, sys: &Path) -> PortKind {
    let real = std::fs::canonicalize(port).unwrap_or_else(|_| port.to_path_buf());
    if real.starts_with("/dev/pts") || real == Path::new("/dev/ptmx") {
        return PortKind::Pty;
    }
    let Some(name) = real.file_name().and_then(|n| n.to_str()) else {
        return PortKind::Unknown;
    };
    let device = sys.join("class/tty").join(name).join("device");
    let Ok(device) = std::fs::canonicalize(&device) else {
        return PortKind::Unknown;
    };
    match usb_ids_above(&device) {
        Some((PI_USB_VENDOR, product)) => PortKind::PiUsb { product },
        Some((vendor, product)) => PortKind::UsbSerialAdapter { vendor, product },
        None => PortKind::SerialPort {
            name: name.to_owned(),
        },
    }
}

/// The (idVendor, idProduct) of the first USB device at or above `dir`.
fn usb_ids_above(dir: &Path) -> Option<(u16, u16)> {
    let mut at: Option<PathBuf> = Some(dir.to_path_buf());
    while let Some(d) = at {
        let read = |file: &str| {
            std::fs::read_to_string(d.join(file))
                .ok()
                .and_then(|s| u16::from_str_radix(s.trim(), 16).ok())
        };
        if let (Some(vendor), Some(product)) = (read("idVendor"), read("idProduct")) {
            return Some((vendor, product));
        }
        at = d.parent().map(Path::to_path_buf);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sysfs tree with `tty` under a device at `device_dir` (relative to the root), whose
    /// USB ancestor (if any) has the ids.
    fn fake_sys(tty: &str, usb: Option<(&str, &str)>) -> tempfile::TempDir {
        let root = tempfile::tempdir().unwrap();
        let usb_dev = root.path().join("devices/pci0000:00/usb1/1-1");
        let iface = usb_dev.join("1-1:1.0").join(tty);
        std::fs::create_dir_all(&iface).unwrap();
        if let Some((vendor, product)) = usb {
            std::fs::write(usb_dev.join("idVendor"), format!("{vendor}\n")).unwrap();
            std::fs::write(usb_dev.join("idProduct"), format!("{product}\n")).unwrap();
        }
        let class = root.path().join("class/tty").join(tty);
        std::fs::create_dir_all(&class).unwrap();
        std::os::unix::fs::symlink(&iface, class.join("device")).unwrap();
        root
    }

    #[test]
    fn pi_usb_is_usb_and_another_adapter_is_rs232() {
        let sys = fake_sys("ttyUSB7", Some(("1a72", "1009")));
        let got = detect_in(Path::new("/dev/ttyUSB7"), sys.path());
        assert_eq!(got.link, SerialLink::Usb);
        assert_eq!(got.kind, PortKind::PiUsb { product: 0x1009 });
        assert!(got.to_string().contains("1a72:1009"), "{got}");

        let sys = fake_sys("ttyUSB7", Some(("0403", "6001")));
        let got = detect_in(Path::new("/dev/ttyUSB7"), sys.path());
        assert_eq!(got.link, SerialLink::Rs232 { baud: 115_200 });
        assert_eq!(
            got.kind,
            PortKind::UsbSerialAdapter {
                vendor: 0x0403,
                product: 0x6001
            }
        );
    }

    #[test]
    fn a_serial_port_without_usb_is_rs232_and_an_unknown_port_too() {
        let sys = fake_sys("ttyS9", None);
        let got = detect_in(Path::new("/dev/ttyS9"), sys.path());
        assert_eq!(got.link, SerialLink::Rs232 { baud: 115_200 });
        assert_eq!(
            got.kind,
            PortKind::SerialPort {
                name: "ttyS9".into()
            }
        );
        let got = detect_in(Path::new("/dev/ttyNOPE3"), sys.path());
        assert_eq!(got.kind, PortKind::Unknown);
        assert_eq!(got.link, SerialLink::Rs232 { baud: 115_200 });
    }

    #[test]
    fn a_pty_and_a_symlink_to_one_are_usb_as_the_mock_emulates() {
        use serialport::SerialPort as _;
        let (_master, slave) = serialport::TTYPort::pair().expect("pty");
        let name = slave.name().expect("pty name");
        let got = detect(Path::new(&name));
        assert_eq!(
            (got.link, got.kind.clone()),
            (SerialLink::Usb, PortKind::Pty)
        );
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("ttyUSB0");
        std::os::unix::fs::symlink(&name, &link).unwrap();
        assert_eq!(detect(&link).kind, PortKind::Pty);
    }
}
