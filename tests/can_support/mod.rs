//! An slcan adapter with the two sensor nodes behind it, on the master side of a real pty,
//! written with `pum_protocols::slcan` and the catalogue: what a USB-CAN adapter on a bus with
//! the encoder and force nodes looks like to the bridge.
//!
//! The nodes follow the catalogue: no PDO before NMT start; then a heartbeat every 100 ms and
//! one TPDO per SYNC echoing its counter. Switches make the adapter answer CR, `z` or nothing,
//! refuse `O`, drop samples, silence a node's heartbeat, inject lines, or vanish.

#![allow(dead_code)]

use std::io::{Read, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use pum_protocols::can::{
    CanFrame, EncoderSample, EncoderStatus, ForceSample, ForceStatus, Heartbeat, Message,
    NmtCommand, NmtState, Node, catalogue,
};
use pum_protocols::slcan::{self, Command, LineSplitter, MAX_FRAME_LINE, Reply};
use serialport::{SerialPort, TTYPort};

/// How the adapter acknowledges.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Acks {
    /// CR to commands, nothing to transmits (the common case).
    Cr,
    /// CR to commands, `z` CR to transmits.
    Z,
    /// Nothing at all (stock CANable firmware).
    Silent,
    /// BEL to `O`.
    RefuseOpen,
}

/// Switches, flipped by the tests while the peer runs.
#[derive(Debug, Default)]
pub struct Switches {
    /// Drop the encoder's TPDO for SYNCs whose counter is a multiple of this (0 = never).
    pub drop_encoder_every: AtomicU64,
    /// The force node sends no heartbeat.
    pub mute_force_heartbeat: AtomicBool,
    /// The force node answers no SYNC.
    pub mute_force_samples: AtomicBool,
    /// Close the pty (the adapter vanishes).
    pub vanish: AtomicBool,
}

/// The adapter and its nodes.
pub struct SlcanPeer {
    /// The slave path the bridge opens.
    pub path: PathBuf,
    /// Every host line received (without CR), in order.
    pub lines: Arc<Mutex<Vec<String>>>,
    /// Switches.
    pub switches: Arc<Switches>,
    /// Raw bytes to write to the host at the next tick.
    pub inject: Arc<Mutex<Vec<u8>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    _slave: TTYPort,
}

/// Encoder counts the node reports for the SYNC with running number `k` (0-based).
pub fn encoder_counts(k: u64) -> i32 {
    90_000 + k as i32
}

/// Force (µN) the node reports for the SYNC with running number `k`.
pub fn force_micronewtons(k: u64) -> i32 {
    -(k as i32) * 10
}

impl SlcanPeer {
    /// Starts the peer.
    pub fn start(acks: Acks) -> SlcanPeer {
        let (mut master, slave) = TTYPort::pair().expect("pty pair");
        let path = PathBuf::from(slave.name().unwrap());
        let lines = Arc::new(Mutex::new(Vec::new()));
        let switches = Arc::new(Switches::default());
        let inject = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (lines, switches, inject, stop) = (
                Arc::clone(&lines),
                Arc::clone(&switches),
                Arc::clone(&inject),
                Arc::clone(&stop),
            );
            std::thread::spawn(move || {
                master.set_timeout(Duration::from_millis(2)).unwrap();
                let mut splitter = LineSplitter::new();
                let mut open = false;
                let mut operational = false;
                let mut syncs = 0u64;
                let mut last_heartbeat = Instant::now();
                let mut buf = [0u8; 512];
                while !stop.load(Ordering::Relaxed) {
                    if switches.vanish.load(Ordering::Relaxed) {
                        return;
                    }
                    let mut out: Vec<u8> = std::mem::take(&mut *inject.lock().unwrap());
                    if let Ok(n) = master.read(&mut buf) {
                        let mut input = &buf[..n];
                        while let Some(Ok(line)) = splitter.feed(&mut input) {
                            lines
                                .lock()
                                .unwrap()
                                .push(String::from_utf8_lossy(line.text).into_owned());
                            let Ok(command) = Command::parse(line.text) else {
                                reply(&mut out, Reply::Error);
                                continue;
                            };
                            match command {
                                Command::Open if acks == Acks::RefuseOpen => {
                                    reply(&mut out, Reply::Error)
                                }
                                Command::Open => {
                                    open = true;
                                    if acks != Acks::Silent {
                                        reply(&mut out, Reply::Ok);
                                    }
                                }
                                Command::Close => {
                                    open = false;
                                    if acks != Acks::Silent {
                                        reply(&mut out, Reply::Ok);
                                    }
                                }
                                Command::Transmit(frame) if open => {
                                    if acks == Acks::Z {
                                        reply(&mut out, Reply::TransmitAck { extended: false });
                                    }
                                    match catalogue::from_frame(&frame) {
                                        Ok(Message::Nmt(nmt)) => {
                                            operational = nmt.command == NmtCommand::Start;
                                        }
                                        Ok(Message::Sync(sync)) if operational => {
                                            let k = syncs;
                                            syncs += 1;
                                            let every =
                                                switches.drop_encoder_every.load(Ordering::Relaxed);
                                            let counter = sync.counter;
                                            let drop_it = every > 0
                                                && counter.is_some_and(|c| {
                                                    u64::from(c.get()) % every == 0
                                                });
                                            if !drop_it {
                                                send(
                                                    &mut out,
                                                    Message::EncoderSample(EncoderSample {
                                                        counts: encoder_counts(k),
                                                        status: EncoderStatus::empty(),
                                                        sync_counter: counter,
                                                    }),
                                                );
                                            }
                                            if !switches.mute_force_samples.load(Ordering::Relaxed)
                                            {
                                                send(
                                                    &mut out,
                                                    Message::ForceSample(ForceSample {
                                                        micronewtons: force_micronewtons(k),
                                                        status: ForceStatus::empty(),
                                                        sync_counter: counter,
                                                    }),
                                                );
                                            }
                                        }
                                        _ => {}
                                    }
                                }
                                Command::Transmit(_) => reply(&mut out, Reply::Error),
                                _ => {
                                    if acks != Acks::Silent {
                                        reply(&mut out, Reply::Ok);
                                    }
                                }
                            }
                        }
                    }
                    if open && last_heartbeat.elapsed() >= Duration::from_millis(100) {
                        last_heartbeat = Instant::now();
                        let state = if operational {
                            NmtState::Operational
                        } else {
                            NmtState::PreOperational
                        };
                        send(
                            &mut out,
                            Message::Heartbeat(Heartbeat {
                                node: Node::Encoder,
                                state,
                            }),
                        );
                        if !switches.mute_force_heartbeat.load(Ordering::Relaxed) {
                            send(
                                &mut out,
                                Message::Heartbeat(Heartbeat {
                                    node: Node::ForceSensor,
                                    state,
                                }),
                            );
                        }
                    }
                    if !out.is_empty() && master.write_all(&out).is_err() {
                        return;
                    }
                }
            })
        };
        SlcanPeer {
            path,
            lines,
            switches,
            inject,
            stop,
            thread: Some(thread),
            _slave: slave,
        }
    }

    /// `slcan:PATH`.
    pub fn spec(&self) -> String {
        format!("slcan:{}", self.path.display())
    }

    /// The host lines so far.
    pub fn lines(&self) -> Vec<String> {
        self.lines.lock().unwrap().clone()
    }

    /// Stops the peer.
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn reply(out: &mut Vec<u8>, reply: Reply) {
    let mut buf = [0u8; MAX_FRAME_LINE];
    out.extend_from_slice(reply.encode(&mut buf).unwrap());
}

fn send(out: &mut Vec<u8>, message: Message) {
    let frame: CanFrame = catalogue::to_frame(&message).unwrap();
    let mut buf = [0u8; MAX_FRAME_LINE];
    out.extend_from_slice(slcan::encode_frame(&frame, None, &mut buf).unwrap());
}
