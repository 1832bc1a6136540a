//! The mock as a host sees it, over the real ptys:
//! - `lockstep_cycle`: one bridge cycle in lockstep — SYNC over slcan, both TPDOs back, `SMO`
//!   over GCS (1 / this time = lockstep cycles per wall second);
//! - `realtime_sync_to_tpdos`: SYNC written → both TPDO lines read, in real time;
//! - `gcs_pos_query`: `POS? 1` written → its answer read (USB link, no pacing).
//!
//! `cargo bench -p pum-device-mock --bench mock_cycle`

use std::io::{Read, Write};
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use pum_device_mock::{MockConfig, MockHandle, Mode};
use pum_protocols::can::catalogue::{self, Message};
use pum_protocols::can::{CanFrame, Nmt, NmtCommand, Sync, SyncCounter};
use pum_protocols::gcs::{Axis, SMO_LINE_CAPACITY, encode_smo};
use pum_protocols::slcan::{LineSplitter, MAX_FRAME_LINE, Reply, encode_frame};
use serialport::TTYPort;

fn open(path: &str) -> TTYPort {
    serialport::new(path, 115_200)
        .timeout(Duration::from_secs(2))
        .open_native()
        .expect("open the pty")
}

fn line(message: &Message) -> Vec<u8> {
    let frame: CanFrame = catalogue::to_frame(message).unwrap();
    let mut buf = [0u8; MAX_FRAME_LINE];
    encode_frame(&frame, None, &mut buf).unwrap().to_vec()
}

struct Host {
    _mock: MockHandle,
    gcs: TTYPort,
    can: TTYPort,
    splitter: LineSplitter,
    counter: SyncCounter,
    syncs: Vec<Vec<u8>>,
}

impl Host {
    fn new(mode: Mode) -> Host {
        let mock = pum_device_mock::start(MockConfig {
            mode,
            ..MockConfig::default()
        })
        .unwrap();
        let gcs = open(&mock.serial_path().to_string_lossy());
        let mut can = open(mock.can_spec().trim_start_matches("slcan:"));
        can.write_all(b"C\rS8\rO\r").unwrap();
        can.write_all(&line(&Message::Nmt(Nmt {
            command: NmtCommand::Start,
            node: 0,
        })))
        .unwrap();
        let syncs = (1..=240)
            .map(|c| {
                line(&Message::Sync(Sync {
                    counter: SyncCounter::new(c),
                }))
            })
            .collect();
        Host {
            _mock: mock,
            gcs,
            can,
            splitter: LineSplitter::new(),
            counter: SyncCounter::FIRST,
            syncs,
        }
    }

    /// SYNC, then read until both TPDOs answering it are in.
    fn sync(&mut self) -> i32 {
        let c = self.counter;
        self.can
            .write_all(&self.syncs[usize::from(c.get()) - 1])
            .unwrap();
        let (mut position, mut got) = (0, 0);
        let mut buf = [0u8; 256];
        while got < 2 {
            let n = self.can.read(&mut buf).expect("TPDOs");
            let mut input = &buf[..n];
            while let Some(l) = self.splitter.feed(&mut input) {
                let l = l.unwrap();
                if let Ok(Reply::Frame { frame, .. }) = Reply::parse(l.text, l.terminator) {
                    match catalogue::from_frame(&frame) {
                        Ok(Message::EncoderSample(s)) if s.sync_counter == Some(c) => {
                            position = s.counts;
                            got += 1;
                        }
                        Ok(Message::ForceSample(s)) if s.sync_counter == Some(c) => got += 1,
                        _ => {}
                    }
                }
            }
        }
        self.counter = c.next();
        position
    }
}

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("mock");
    let mut lockstep = Host::new(Mode::default());
    let mut smo = [0u8; SMO_LINE_CAPACITY];
    let mut k = 0u32;
    g.bench_function("lockstep_cycle", |b| {
        b.iter(|| {
            let y = lockstep.sync();
            // A small alternating drive: the slider stays put, every cycle waits for it.
            let v = if k.is_multiple_of(2) { 100 } else { -100 } + (y - 90_000).signum();
            k += 1;
            lockstep
                .gcs
                .write_all(encode_smo(Axis::ONE, v, &mut smo))
                .unwrap();
        })
    });
    let mut realtime = Host::new(Mode::Realtime);
    g.bench_function("realtime_sync_to_tpdos", |b| b.iter(|| realtime.sync()));
    let mut buf = [0u8; 64];
    g.bench_function("gcs_pos_query", |b| {
        b.iter(|| {
            realtime.gcs.write_all(b"POS? 1\n").unwrap();
            let mut n = 0;
            while n == 0 || buf[n - 1] != b'\n' {
                n += realtime.gcs.read(&mut buf[n..]).unwrap();
            }
        })
    });
    g.finish();
}

criterion_group! {
    name = mock_benches;
    config = Criterion::default().measurement_time(Duration::from_secs(3));
    targets = benches
}
criterion_main!(mock_benches);
