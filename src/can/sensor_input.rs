//! The whole sensor input in one call: open the bus, start the rx thread, configure the nodes
//! of a sensor profile over SDO (`sensor_startup.rs`), start the nodes. Then, per SYNC, the one
//! way every user of the bus (the cycle, the setup's first samples, `probe`) sends it and
//! gathers its samples: [`SensorInput::sync`] and [`SampleWait`].

use std::time::{Duration, Instant};

use crossbeam_channel::{RecvTimeoutError, Sender};

use super::bus::{BusInfo, BusStats, CanBus};
use super::master::SyncSent;
use super::profile_decoder::ProfileDecoder;
use super::sensor_profile::{NodeIds, PairingMode, SensorProfile};
use super::sensor_startup::{self, SensorSetup};
use super::{
    CanError, CanLogEntry, CanMaster, CanSpec, SamplePairing, SensorEvent, SensorRx,
    SensorRxConfig, SensorRxStats,
};
use std::sync::Arc;

/// An open bus with its master (for the cycle thread) and its rx thread.
#[derive(Debug)]
pub struct SensorInput {
    /// NMT and SYNC, for the cycle thread.
    pub master: CanMaster,
    /// The rx thread and its events.
    pub rx: SensorRx,
    /// What the bus is (and, in `info.sensors`, how the sensors are read).
    pub info: BusInfo,
    counters: Arc<super::bus::BusCounters>,
    pairing: PairingMode,
    node_ids: NodeIds,
}

impl SensorInput {
    /// Opens `spec`, starts the rx thread (with `config`; its log hook also gets the frames the
    /// master sends), then sends NMT start all (`01 00`).
    pub fn connect(spec: &CanSpec, config: SensorRxConfig) -> Result<SensorInput, CanError> {
        let bus = CanBus::open(spec)?;
        Self::start(bus, config)
    }

    /// As [`connect`](Self::connect), on a bus opened already.
    pub fn start(bus: CanBus, config: SensorRxConfig) -> Result<SensorInput, CanError> {
        Self::start_with(bus, config, None)
    }

    /// Opens `spec` and reads the sensors as `profile` says (the catalogue when `None`): the
    /// rx thread decodes by the profile, the nodes with an SDO server are configured (each
    /// write read back) before NMT start all. A node that refuses fails it, nothing started.
    pub fn connect_with(
        spec: &CanSpec,
        config: SensorRxConfig,
        profile: Option<&SensorProfile>,
    ) -> Result<SensorInput, CanError> {
        let bus = CanBus::open(spec)?;
        Self::start_with(bus, config, profile)
    }

    /// As [`connect_with`](Self::connect_with), on a bus opened already.
    pub fn start_with(
        bus: CanBus,
        config: SensorRxConfig,
        profile: Option<&SensorProfile>,
    ) -> Result<SensorInput, CanError> {
        let mut input = Self::open_with(bus, config, profile)?;
        if let Err(e) = input.configure_and_start(profile) {
            // NMT stop all, the rx thread, slcan `C`: the bus as it was before.
            let _ = input.shutdown();
            return Err(e);
        }
        Ok(input)
    }

    /// The bus with the rx thread decoding by `profile`; the nodes are left as they are (not
    /// configured, not started): for `probe`, which reads them as found first.
    pub fn open_with(
        bus: CanBus,
        mut config: SensorRxConfig,
        profile: Option<&SensorProfile>,
    ) -> Result<SensorInput, CanError> {
        if let Some(p) = profile {
            config.profile = Some(ProfileDecoder::new(p));
            config.heartbeat_timeout = p.heartbeat_timeout();
        }
        let log: Option<Sender<CanLogEntry>> = config.log.clone();
        let rx = SensorRx::spawn(bus.receiver, config)?;
        let mut master = CanMaster::new(bus.sender);
        master.set_log(log);
        Ok(SensorInput {
            master,
            rx,
            info: bus.info,
            counters: bus.counters,
            pairing: profile.map_or(PairingMode::SyncCounter, |p| p.pairing),
            node_ids: NodeIds::of(profile),
        })
    }

    /// Configures the nodes of `profile` over SDO (`sensor_startup.rs`), then NMT start all.
    pub fn configure_and_start(&mut self, profile: Option<&SensorProfile>) -> Result<(), CanError> {
        let setup = match profile {
            Some(p) => sensor_startup::configure(&mut self.master, self.rx.sdo_answers(), p)?,
            None => SensorSetup::catalogue(),
        };
        self.master.start_all_nodes()?;
        self.pairing = setup.pairing;
        self.info.sensors = Some(setup);
        Ok(())
    }

    /// The sensors' node ids (for messages that name a node).
    pub fn node_ids(&self) -> NodeIds {
        self.node_ids
    }

    /// A sample pairing for this input (by SYNC counter, or by time for nodes that echo none).
    pub fn pairing(&self) -> SamplePairing {
        SamplePairing::with_mode(self.pairing)
    }

    /// Sends the next SYNC and opens `pairing` on it: its samples are gathered with a
    /// [`SampleWait`] until the caller closes the pairing.
    #[inline]
    pub fn sync(&mut self, pairing: &mut SamplePairing) -> Result<SyncSent, CanError> {
        let sent = self.master.send_sync()?;
        pairing.begin_at(sent.counter, sent.started);
        Ok(sent)
    }

    /// The transport's counters (frames, slcan bytes and replies).
    pub fn bus_stats(&self) -> BusStats {
        self.counters.snapshot()
    }

    /// NMT stop all (`02 00`), stops the rx thread, leaves the bus (slcan `C`). The first
    /// failure is returned after every step was tried.
    pub fn shutdown(self) -> Result<(SensorRxStats, BusStats), CanError> {
        let SensorInput {
            mut master,
            rx,
            counters,
            ..
        } = self;
        let stopped = master.stop_all_nodes().map(drop);
        let rx_stats = rx.stop();
        let closed = master.close();
        stopped?;
        let rx_stats = rx_stats?;
        closed?;
        Ok((rx_stats, counters.snapshot()))
    }
}

/// What [`SampleWait::next`] gives back.
#[derive(Debug)]
pub enum Gathered {
    /// An event of the rx thread; `taken`: it was a sample of the open SYNC, and the pairing
    /// took it (a late sample or any other event is not taken).
    Event {
        event: SensorEvent,
        /// The pairing took it.
        taken: bool,
    },
    /// Both samples of the open SYNC are in.
    Complete,
    /// The wait ended with a sample missing.
    TimedOut,
    /// The rx thread is gone.
    Disconnected,
}

/// How long one SYNC's samples are waited for: until `deadline`, and once one sample is in,
/// at most `partner_wait` more for the other. Steps through the rx thread's events one at a
/// time ([`next`](Self::next)), so the caller handles each event with its own state between
/// two steps; nothing is allocated.
#[derive(Debug, Clone, Copy)]
pub struct SampleWait {
    deadline: Instant,
    partner_wait: Option<Duration>,
}

impl SampleWait {
    /// Waits until `deadline`; after the first sample, at most `partner_wait` more.
    pub fn new(deadline: Instant, partner_wait: Option<Duration>) -> SampleWait {
        SampleWait {
            deadline,
            partner_wait,
        }
    }

    /// The next event, offered to `pairing` first, or the end of the wait.
    #[inline]
    pub fn next(&mut self, input: &SensorInput, pairing: &mut SamplePairing) -> Gathered {
        if pairing.is_complete() {
            return Gathered::Complete;
        }
        match input.rx.events().recv_deadline(self.deadline) {
            Ok(event) => {
                let taken = pairing.offer(&event);
                if taken && let Some(wait) = self.partner_wait {
                    self.deadline = self.deadline.min(Instant::now() + wait);
                }
                Gathered::Event { event, taken }
            }
            Err(RecvTimeoutError::Timeout) => Gathered::TimedOut,
            Err(RecvTimeoutError::Disconnected) => Gathered::Disconnected,
        }
    }
}
