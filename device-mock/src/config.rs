//! What a mock is started with: [`MockConfig`] and its parts.
//!
//! The CLI (`pum-mock`) builds one from its flags with the `FromStr` impls here, so the library
//! and the binary accept exactly the same spellings (`rs232:115200`, `slcan:/tmp/can`,
//! `socketcan:vcan0`).

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use crate::error::MockError;
use crate::fault::Fault;
use crate::plant::PlantProfile;
use crate::scenario::Scenario;
use crate::stage::MAX_PENDING;

/// How stage time relates to wall time (see [`crate::clock`] for the precise rules).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// The plant advances exactly one period per SYNC; a drive value of cycle n takes effect at
    /// t_n + `apply_delay_samples`·period. Deterministic: two runs give identical traces.
    Lockstep {
        /// Sub-period (or longer) delay between the sample instant and the drive taking effect,
        /// in periods; 0 = at the sample instant, as the offline simulation does by default.
        apply_delay_samples: f64,
    },
    /// The plant advances with the wall clock; a drive value takes effect when the last byte of
    /// its `SMO` command has crossed the emulated link.
    Realtime,
}

impl Default for Mode {
    fn default() -> Self {
        Mode::Lockstep {
            apply_delay_samples: 0.0,
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Mode::Lockstep {
                apply_delay_samples,
            } if *apply_delay_samples == 0.0 => f.write_str("lockstep"),
            Mode::Lockstep {
                apply_delay_samples,
            } => write!(f, "lockstep (apply delay {apply_delay_samples} samples)"),
            Mode::Realtime => f.write_str("realtime"),
        }
    }
}

/// The serial link between host and box.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Link {
    /// USB (the C-867.160's ttyUSB/ttyACM) as a pty: no pacing; bytes take effect when the
    /// mock reads them (`usb`).
    #[default]
    Usb,
    /// USB full speed with its 1 ms frame (`usb:frame`): bytes cross at the next frame start,
    /// 64 to a frame either way (`link.rs`).
    UsbFramed,
    /// RS-232 8N1 at `baud`: every byte takes 10 bit times in either direction.
    Rs232 {
        /// Bits per second (115200 is what every PI example uses).
        baud: u32,
    },
}

impl fmt::Display for Link {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Link::Usb => f.write_str("usb"),
            Link::UsbFramed => f.write_str("usb:frame"),
            Link::Rs232 { baud } => write!(f, "rs232:{baud}"),
        }
    }
}

impl FromStr for Link {
    type Err = ConfigParseError;

    /// `usb`, `usb:frame` or `rs232:BAUD`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "usb" => return Ok(Link::Usb),
            "usb:frame" => return Ok(Link::UsbFramed),
            _ => {}
        }
        let Some(baud) = s.strip_prefix("rs232:") else {
            return Err(ConfigParseError::UnknownLink { text: s.to_owned() });
        };
        match baud.parse::<u32>() {
            Ok(baud) if baud > 0 => Ok(Link::Rs232 { baud }),
            _ => Err(ConfigParseError::BadBaud {
                text: baud.to_owned(),
            }),
        }
    }
}

/// Where the two sensor nodes live.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CanTransport {
    /// An emulated slcan USB-CAN adapter on its own pty; `link`: a symlink to create for it.
    Slcan {
        /// Symlink to create at this path for the adapter's pty (None: no symlink).
        link: Option<PathBuf>,
    },
    /// The nodes on a kernel CAN interface (`vcan0`, or a real bus through an adapter).
    SocketCan {
        /// Interface name.
        iface: String,
    },
}

impl Default for CanTransport {
    fn default() -> Self {
        CanTransport::Slcan { link: None }
    }
}

impl FromStr for CanTransport {
    type Err = ConfigParseError;

    /// `slcan` (no symlink), `slcan:PATH` (a symlink at PATH) or `socketcan:IFACE`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "slcan" {
            return Ok(CanTransport::Slcan { link: None });
        }
        if let Some(path) = s.strip_prefix("slcan:") {
            if path.is_empty() {
                return Err(ConfigParseError::EmptyCanTarget { text: s.to_owned() });
            }
            return Ok(CanTransport::Slcan {
                link: Some(PathBuf::from(path)),
            });
        }
        if let Some(iface) = s.strip_prefix("socketcan:") {
            // Linux interface names: 1..=15 bytes (IFNAMSIZ − 1), no '/', no whitespace.
            if iface.is_empty()
                || iface.len() > 15
                || iface.contains(|c: char| c == '/' || c.is_whitespace())
            {
                return Err(ConfigParseError::BadInterface {
                    text: iface.to_owned(),
                });
            }
            return Ok(CanTransport::SocketCan {
                iface: iface.to_owned(),
            });
        }
        Err(ConfigParseError::UnknownCan { text: s.to_owned() })
    }
}

/// Which sensor nodes sit on the bus.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SensorProfile {
    /// The bridge's own catalogue (`docs/reference/can-slcan.md`): TPDOs with a status byte
    /// and the SYNC counter echoed, heartbeats every 100 ms, no SDO.
    #[default]
    Catalogue,
    /// Off-the-shelf devices: a CiA 406 linear encoder and a CiA 401 analog-input module with
    /// object dictionaries, SDO servers, heartbeat producers (off from the shelf) and
    /// event-driven TPDOs until a host configures them (`device-mock/eds/`).
    Cia,
}

impl fmt::Display for SensorProfile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SensorProfile::Catalogue => "catalogue",
            SensorProfile::Cia => "cia",
        })
    }
}

impl FromStr for SensorProfile {
    type Err = ConfigParseError;

    /// `catalogue` or `cia`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "catalogue" => Ok(SensorProfile::Catalogue),
            "cia" => Ok(SensorProfile::Cia),
            _ => Err(ConfigParseError::UnknownSensorProfile { text: s.to_owned() }),
        }
    }
}

/// Everything a mock is started with. Build with `..Default::default()` and change what the
/// test needs; [`crate::start`] checks every value.
#[derive(Clone, Debug)]
pub struct MockConfig {
    /// Lockstep (default, zero apply delay) or real time.
    pub mode: Mode,
    /// Lockstep period, s (default 1e-3). It must equal the plant profile's sample period for
    /// the mock and the offline simulation to agree bit for bit; other values work but then
    /// a period is split into whole RK4 substeps plus a remainder.
    pub period_s: f64,
    /// USB (default) or RS-232 at a baud rate.
    pub link: Link,
    /// Symlink to create at this path for the GCS pty (None: no symlink).
    pub serial_link: Option<PathBuf>,
    /// slcan adapter (default, no symlink) or SocketCAN.
    pub can: CanTransport,
    /// Free travel (default) or a membrane in front of the tool.
    pub scenario: Scenario,
    /// Stage physics (default [`PlantProfile::m663`]).
    pub profile: PlantProfile,
    /// Faults on demand.
    pub faults: Vec<Fault>,
    /// Start with the axis referenced (a real box is unreferenced after power-on: default false).
    pub start_referenced: bool,
    /// Where the slider stands at power-on, stage coordinates, mm (default 9.0: mid travel of
    /// the M-663.465, TMN 0, TMX 18; also where its reference switch is).
    pub start_position_mm: f64,
    /// Standard deviation of Gaussian noise on the force reading, N (default 0: none).
    pub force_noise_n: f64,
    /// Seed of every random choice (force noise, garbage bytes); same seed, same run.
    pub seed: u64,
    /// The slcan adapter acknowledges each transmitted frame with `z` CR (default false: no
    /// acknowledgement, as the stock CANable firmware).
    pub slcan_transmit_ack: bool,
    /// Most ground-truth samples kept (one per SYNC); later ones are counted, not kept.
    /// Default 3 600 000: one hour at 1 kHz, about 200 MB.
    pub truth_capacity: usize,
    /// `SCHED_FIFO` priority (1–99) of every thread of the mock — the emulated hardware must not
    /// be starved by the host it runs on; refused priorities are noted, not fatal. `None`: the
    /// default scheduler.
    pub rt_priority: Option<i32>,
    /// The catalogue's nodes (default) or CiA devices.
    pub sensor_profile: SensorProfile,
    /// Node ids of the CiA encoder and analog-input module (default 1 and 2); the catalogue's
    /// nodes are always 1 and 2.
    pub cia_node_ids: [u8; 2],
}

impl MockConfig {
    /// Default lockstep period, s.
    pub const DEFAULT_PERIOD_S: f64 = 1e-3;
    /// Default start position, stage coordinates, mm: mid travel of the M-663.465.
    pub const DEFAULT_START_POSITION_MM: f64 = 9.0;
    /// Default seed.
    pub const DEFAULT_SEED: u64 = 0x5eed_c867_0663_0001;
    /// Default truth capacity.
    pub const DEFAULT_TRUTH_CAPACITY: usize = 3_600_000;
}

impl Default for MockConfig {
    fn default() -> Self {
        MockConfig {
            mode: Mode::default(),
            period_s: Self::DEFAULT_PERIOD_S,
            link: Link::Usb,
            serial_link: None,
            can: CanTransport::default(),
            scenario: Scenario::Free,
            profile: PlantProfile::m663(),
            faults: Vec::new(),
            start_referenced: false,
            start_position_mm: Self::DEFAULT_START_POSITION_MM,
            force_noise_n: 0.0,
            seed: Self::DEFAULT_SEED,
            slcan_transmit_ack: false,
            truth_capacity: Self::DEFAULT_TRUTH_CAPACITY,
            rt_priority: None,
            sensor_profile: SensorProfile::Catalogue,
            cia_node_ids: [1, 2],
        }
    }
}

impl MockConfig {
    /// Checks every value [`crate::start`] depends on; the error names the field.
    pub fn validate(&self) -> Result<(), MockError> {
        let bad = |field: &'static str, value: String, requirement: &'static str| {
            Err(MockError::InvalidConfig {
                field,
                value,
                requirement,
            })
        };
        if !(self.period_s.is_finite() && self.period_s > 0.0 && self.period_s <= 1.0) {
            return bad("period_s", self.period_s.to_string(), "must be in (0, 1] s");
        }
        if let Mode::Lockstep {
            apply_delay_samples,
        } = self.mode
        {
            // A delay of d samples keeps ⌈d⌉ + 1 drive values waiting; the stage holds 64.
            let max = (MAX_PENDING - 2) as f64;
            if !(apply_delay_samples.is_finite() && (0.0..=max).contains(&apply_delay_samples)) {
                return bad(
                    "apply_delay_samples",
                    apply_delay_samples.to_string(),
                    "must be between 0 and 62 samples",
                );
            }
        }
        if let Link::Rs232 { baud } = self.link
            && !(50..=10_000_000).contains(&baud)
        {
            return bad(
                "link baud",
                baud.to_string(),
                "must be between 50 and 10000000",
            );
        }
        // The slider must start between the hard stops of the M-663.465.
        if !(self.start_position_mm.is_finite() && (-1.0..=19.0).contains(&self.start_position_mm))
        {
            return bad(
                "start_position_mm",
                self.start_position_mm.to_string(),
                "must be between the hard stops, -1 and 19 mm",
            );
        }
        if !(self.force_noise_n.is_finite() && self.force_noise_n >= 0.0) {
            return bad(
                "force_noise_n",
                self.force_noise_n.to_string(),
                "must be 0 or a positive number of newtons",
            );
        }
        let [e, f] = self.cia_node_ids;
        if !(1..=127).contains(&e) || !(1..=127).contains(&f) || e == f {
            return bad(
                "cia_node_ids",
                format!("{e},{f}"),
                "must be two different node ids in 1..=127",
            );
        }
        self.profile.validate()?;
        if let Scenario::Membrane(m) = &self.scenario {
            m.validate().map_err(MockError::Membrane)?;
        }
        Ok(())
    }
}

/// A `--link` or `--can` value could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ConfigParseError {
    /// Not `usb` nor `rs232:BAUD`.
    #[error("unknown link `{text}`: expected `usb` or `rs232:BAUD` (e.g. rs232:115200)")]
    UnknownLink {
        /// What was given.
        text: String,
    },
    /// The baud rate of `rs232:BAUD` is not a positive integer.
    #[error("baud rate `{text}` is not a positive integer")]
    BadBaud {
        /// What was given after `rs232:`.
        text: String,
    },
    /// Not `slcan`, `slcan:PATH` nor `socketcan:IFACE`.
    #[error("unknown CAN transport `{text}`: expected `slcan:PATH` or `socketcan:IFACE`")]
    UnknownCan {
        /// What was given.
        text: String,
    },
    /// `slcan:` with nothing after it.
    #[error("`{text}`: the path after `slcan:` is empty")]
    EmptyCanTarget {
        /// What was given.
        text: String,
    },
    /// Not `catalogue` nor `cia`.
    #[error("unknown sensor profile `{text}`: expected `catalogue` or `cia`")]
    UnknownSensorProfile {
        /// What was given.
        text: String,
    },
    /// Not a Linux interface name.
    #[error("`{text}` is not a CAN interface name (1 to 15 characters, no `/` or spaces)")]
    BadInterface {
        /// What was given after `socketcan:`.
        text: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_and_transports_parse_as_the_cli_spells_them() {
        assert_eq!("usb".parse::<Link>(), Ok(Link::Usb));
        assert_eq!("usb:frame".parse::<Link>(), Ok(Link::UsbFramed));
        assert_eq!(Link::UsbFramed.to_string(), "usb:frame");
        assert!("usb:frames".parse::<Link>().is_err());
        assert_eq!(
            "rs232:115200".parse::<Link>(),
            Ok(Link::Rs232 { baud: 115_200 })
        );
        assert!(matches!(
            "rs232:0".parse::<Link>(),
            Err(ConfigParseError::BadBaud { .. })
        ));
        assert!(matches!(
            "serial".parse::<Link>(),
            Err(ConfigParseError::UnknownLink { .. })
        ));
        assert_eq!(
            "slcan:/tmp/can".parse::<CanTransport>(),
            Ok(CanTransport::Slcan {
                link: Some("/tmp/can".into())
            })
        );
        assert_eq!(
            "socketcan:vcan0".parse::<CanTransport>(),
            Ok(CanTransport::SocketCan {
                iface: "vcan0".into()
            })
        );
        assert!("socketcan:a/b".parse::<CanTransport>().is_err());
        assert!("slcan:".parse::<CanTransport>().is_err());
        assert!("can0".parse::<CanTransport>().is_err());
        assert_eq!(Link::Rs232 { baud: 9600 }.to_string(), "rs232:9600");
    }
}
