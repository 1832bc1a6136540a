//! The whole sensor input in one call: open the bus, start the rx thread, start the nodes.

use crossbeam_channel::Sender;

use super::bus::{BusInfo, BusStats, CanBus};
use super::{CanError, CanLogEntry, CanMaster, CanSpec, SensorRx, SensorRxConfig, SensorRxStats};
use std::sync::Arc;

/// An open bus with its master (for the cycle thread) and its rx thread.
#[derive(Debug)]
pub struct SensorInput {
    /// NMT and SYNC, for the cycle thread.
    pub master: CanMaster,
    /// The rx thread and its events.
    pub rx: SensorRx,
    /// What the bus is.
    pub info: BusInfo,
    counters: Arc<super::bus::BusCounters>,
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
        let log: Option<Sender<CanLogEntry>> = config.log.clone();
        let rx = SensorRx::spawn(bus.receiver, config)?;
        let mut master = CanMaster::new(bus.sender);
        master.set_log(log);
        master.start_all_nodes()?;
        Ok(SensorInput {
            master,
            rx,
            info: bus.info,
            counters: bus.counters,
        })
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
