//! `--can socketcan:IFACE` or `--can slcan:PATH[@BAUD]`: the same syntax everywhere in the CLI
//! (and what the mock's `MockHandle::can_spec` prints).

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use super::CanError;

/// Longest Linux interface name (`IFNAMSIZ` − 1).
const MAX_IFACE_LEN: usize = 15;

/// Where the sensor nodes are.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum CanSpec {
    /// A kernel CAN interface (`can0`, `vcan0`).
    SocketCan {
        /// The interface name.
        iface: String,
    },
    /// An slcan (Lawicel) adapter on a serial line.
    Slcan {
        /// The serial device (`/dev/ttyACM0`, a pty, a symlink).
        path: PathBuf,
        /// The serial baud for UART adapters; `None` sets 115200, which USB-CDC adapters
        /// ignore. A UART adapter needs ≥ 460800 for 1 kHz (44 bytes per cycle, can-slcan.md).
        baud: Option<u32>,
    },
}

impl CanSpec {
    /// The interface name for candump lines: the kernel name, or `slcan0` for an adapter.
    pub fn candump_iface(&self) -> &str {
        match self {
            CanSpec::SocketCan { iface } => iface,
            CanSpec::Slcan { .. } => "slcan0",
        }
    }
}

impl fmt::Display for CanSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CanSpec::SocketCan { iface } => write!(f, "socketcan:{iface}"),
            CanSpec::Slcan { path, baud: None } => write!(f, "slcan:{}", path.display()),
            CanSpec::Slcan {
                path,
                baud: Some(baud),
            } => write!(f, "slcan:{}@{baud}", path.display()),
        }
    }
}

impl FromStr for CanSpec {
    type Err = CanError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |reason: String| CanError::BadSpec {
            spec: s.to_owned(),
            reason,
        };
        let Some((kind, rest)) = s.split_once(':') else {
            return Err(bad(
                "expected socketcan:IFACE or slcan:PATH[@BAUD] (e.g. socketcan:can0, slcan:/dev/ttyACM0)"
                    .into(),
            ));
        };
        match kind {
            "socketcan" => {
                if rest.is_empty() {
                    return Err(bad(
                        "the interface name is empty (e.g. socketcan:can0)".into()
                    ));
                }
                if rest.len() > MAX_IFACE_LEN {
                    return Err(bad(format!(
                        "interface name {rest:?} is {} bytes, Linux allows {MAX_IFACE_LEN}",
                        rest.len()
                    )));
                }
                if rest
                    .chars()
                    .any(|c| c == '/' || c.is_whitespace() || c.is_control())
                {
                    return Err(bad(format!(
                        "interface name {rest:?} contains a '/' or whitespace"
                    )));
                }
                Ok(CanSpec::SocketCan {
                    iface: rest.to_owned(),
                })
            }
            "slcan" => {
                // A trailing @digits is the baud; an '@' elsewhere belongs to the path.
                let (path, baud) = match rest.rsplit_once('@') {
                    Some((path, digits))
                        if !digits.is_empty() && digits.chars().all(|c| c.is_ascii_digit()) =>
                    {
                        let baud =
                            digits
                                .parse::<u32>()
                                .ok()
                                .filter(|&b| b > 0)
                                .ok_or_else(|| {
                                    bad(format!("baud {digits:?} is not a positive integer"))
                                })?;
                        (path, Some(baud))
                    }
                    Some((_, "")) => {
                        return Err(bad("nothing after '@': give a baud, e.g. @460800".into()));
                    }
                    _ => (rest, None),
                };
                if path.is_empty() {
                    return Err(bad(
                        "the serial path is empty (e.g. slcan:/dev/ttyACM0)".into()
                    ));
                }
                Ok(CanSpec::Slcan {
                    path: PathBuf::from(path),
                    baud,
                })
            }
            other => Err(bad(format!(
                "unknown transport {other:?}: expected socketcan or slcan"
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<CanSpec, String> {
        s.parse::<CanSpec>().map_err(|e| e.to_string())
    }

    #[test]
    fn both_transports_parse_and_print_back() {
        for text in [
            "socketcan:vcan0",
            "socketcan:can0",
            "slcan:/dev/ttyACM0",
            "slcan:/dev/pts/7@460800",
            "slcan:/tmp/a@b/slcan",
        ] {
            let spec = parse(text).unwrap();
            assert_eq!(spec.to_string(), text);
        }
        assert_eq!(
            parse("slcan:/dev/ttyUSB1@1000000").unwrap(),
            CanSpec::Slcan {
                path: "/dev/ttyUSB1".into(),
                baud: Some(1_000_000)
            }
        );
        assert_eq!(parse("slcan:/x").unwrap().candump_iface(), "slcan0");
        assert_eq!(parse("socketcan:can1").unwrap().candump_iface(), "can1");
    }

    #[test]
    fn bad_specs_say_what_is_wrong() {
        for (text, says) in [
            ("vcan0", "expected socketcan:IFACE or slcan:PATH"),
            ("can:vcan0", "unknown transport \"can\""),
            ("socketcan:", "interface name is empty"),
            ("socketcan:averyveryverylongname", "Linux allows 15"),
            ("socketcan:a/b", "contains a '/'"),
            ("slcan:", "serial path is empty"),
            ("slcan:@115200", "serial path is empty"),
            ("slcan:/dev/ttyACM0@", "nothing after '@'"),
            ("slcan:/dev/ttyACM0@0", "not a positive integer"),
            ("slcan:/dev/ttyACM0@99999999999", "not a positive integer"),
        ] {
            let err = parse(text).unwrap_err();
            assert!(err.contains(says), "{text}: {err}");
            assert!(err.contains(text), "{text}: {err}");
        }
    }
}
