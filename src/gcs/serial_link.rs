//! Which physical link carries GCS to the box: RS-232 at a baud, or the C-867.160's USB port.

use std::fmt;
use std::str::FromStr;

/// The link to the box. It decides the byte budget and the delay the loop sees
/// ([`LinkBudget`](super::LinkBudget)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum SerialLink {
    /// The USB port (a ttyUSB/ttyACM device, USB 0x1a72:0x1009): no UART byte time, but answers
    /// and commands move in 1 ms USB full-speed frames.
    Usb,
    /// RS-232 at `baud`, 8N1: each byte takes 10 bit times on the wire.
    Rs232 {
        /// Bits per second, as set on the box (115200 in every PI example).
        baud: u32,
    },
}

/// The baud of every PI example, and the default.
pub const DEFAULT_BAUD: u32 = 115_200;

impl SerialLink {
    /// RS-232 at the default 115200 baud.
    pub const DEFAULT: SerialLink = SerialLink::Rs232 { baud: DEFAULT_BAUD };

    /// The baud to set on the tty. A USB-serial device ignores it; 115200 is set anyway so
    /// a bridge chip that does use it matches the box's default.
    pub fn tty_baud(self) -> u32 {
        match self {
            SerialLink::Usb => DEFAULT_BAUD,
            SerialLink::Rs232 { baud } => baud,
        }
    }
}

impl Default for SerialLink {
    fn default() -> Self {
        SerialLink::DEFAULT
    }
}

impl fmt::Display for SerialLink {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SerialLink::Usb => f.write_str("usb"),
            SerialLink::Rs232 { baud } => write!(f, "rs232:{baud}"),
        }
    }
}

/// A link given on the command line is not `usb` or `rs232:BAUD`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SerialLinkError {
    /// Neither `usb` nor `rs232:…`.
    #[error("unknown link {text:?}: expected usb or rs232:BAUD (e.g. rs232:115200)")]
    UnknownKind { text: String },
    /// The baud is not a positive integer.
    #[error("bad baud {text:?} in the link: expected a positive integer such as 115200")]
    BadBaud { text: String },
}

impl FromStr for SerialLink {
    type Err = SerialLinkError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "usb" {
            return Ok(SerialLink::Usb);
        }
        let Some(baud) = s.strip_prefix("rs232:") else {
            return Err(SerialLinkError::UnknownKind { text: s.to_owned() });
        };
        match baud.parse::<u32>() {
            Ok(baud) if baud > 0 => Ok(SerialLink::Rs232 { baud }),
            _ => Err(SerialLinkError::BadBaud {
                text: baud.to_owned(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_prints_both_links() {
        assert_eq!("usb".parse(), Ok(SerialLink::Usb));
        assert_eq!(
            "rs232:230400".parse(),
            Ok(SerialLink::Rs232 { baud: 230_400 })
        );
        assert_eq!(SerialLink::Rs232 { baud: 9600 }.to_string(), "rs232:9600");
        assert_eq!(SerialLink::Usb.tty_baud(), 115_200);
        assert!(matches!(
            "rs232:0".parse::<SerialLink>(),
            Err(SerialLinkError::BadBaud { .. })
        ));
        assert!(matches!(
            "rs485".parse::<SerialLink>(),
            Err(SerialLinkError::UnknownKind { .. })
        ));
    }
}
