//! `--live` end to end: `pum-bridge track --live` (the real binary) against `pum-mock` (the real
//! binary) over real ptys, and a Foxglove WebSocket client (tungstenite, subprotocol
//! `foxglove.sdk.v1`) over loopback TCP.
//!
//! - A client that subscribes to `/cycle`, `/events` and `/run` receives `/cycle` messages whose
//!   values equal the trace.csv rows of the same cycles (every column, floats bit for bit),
//!   `/run` conforming to its schema, and the `/events` lines of the run — and run.mcap in the
//!   same folder holds the same `/cycle` messages as trace.csv, row for row.
//! - A client that connects, subscribes to everything and then reads nothing until the run is
//!   over (12 s of motion: its socket's buffers and the server's queue for it overflow) does
//!   not change a lockstep run: its
//!   trace equals the trace of the same run without `--live`, value for value (the timing
//!   columns are wall-clock stamps and differ between any two runs; they are not compared),
//!   nothing of the run's own record is dropped, and the client got only a small part of what
//!   was published (the server dropped the rest rather than wait for it).

mod runtime_support;

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use runtime_support::{
    BridgeArgs, CHILD_TIMEOUT, MockProcess, assert_cycles_equal_trace, assert_row_equals_message,
    bridge, bridge_exe, read_mcap, texts, wait,
};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

type Socket = WebSocket<MaybeTlsStream<TcpStream>>;

/// `track` against `mock`, lockstep, `duration` s of a 5 Hz sine, into `out`.
fn track_args(mock: &MockProcess, out: &Path, duration: &str) -> Vec<String> {
    BridgeArgs::new("track", mock)
        .opt("--pace", "free")
        .opt("--duration", duration)
        .out(out)
        .into_vec()
}

/// Starts `pum-bridge ARGS --live 127.0.0.1:0` and returns it with the URL from its first line.
/// The setup pauses after the box is found (a test seam), so the client is subscribed before
/// the first SYNC.
fn start_live(
    args: Vec<String>,
    rust_log: &str,
) -> (Child, String, std::thread::JoinHandle<String>) {
    let mut child = Command::new(bridge_exe())
        .args(args)
        .args(["--live", "127.0.0.1:0"])
        .env("RUST_LOG", rust_log)
        .env("PUM_BRIDGE_PAUSE_AFTER", "heartbeats")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn pum-bridge");
    let mut stdout = BufReader::new(child.stdout.take().expect("stdout"));
    let mut first = String::new();
    stdout.read_line(&mut first).expect("the first line");
    let url = first
        .strip_prefix("live view: ")
        .and_then(|rest| rest.split_whitespace().next())
        .unwrap_or_else(|| panic!("no live view line: {first:?}"))
        .to_owned();
    // The rest of stdout and stderr, drained so the bridge never blocks on a pipe.
    let rest = std::thread::spawn(move || {
        let mut rest = String::new();
        for line in stdout.lines().map_while(Result::ok) {
            rest.push_str(&line);
            rest.push('\n');
        }
        rest
    });
    let mut stderr = child.stderr.take().expect("stderr");
    let errors = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = std::io::Read::read_to_string(&mut stderr, &mut text);
        format!("{text}\nstdout:\n{}", rest.join().unwrap_or_default())
    });
    (child, url, errors)
}

/// Connects with the Foxglove WebSocket subprotocol.
fn connect(url: &str) -> Socket {
    let mut request = url.into_client_request().expect("a request");
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.sdk.v1".parse().expect("a header"),
    );
    let stream = TcpStream::connect(url.trim_start_matches("ws://")).expect("connect");
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .expect("timeout");
    let (socket, response) =
        tungstenite::client::client(request, MaybeTlsStream::Plain(stream)).expect("handshake");
    assert_eq!(
        response.headers()["sec-websocket-protocol"],
        "foxglove.sdk.v1"
    );
    socket
}

/// Reads until the server has advertised every channel; returns topic → (channel id, schema name).
fn advertised(socket: &mut Socket) -> HashMap<String, (u64, String)> {
    let mut channels = HashMap::new();
    let until = Instant::now() + Duration::from_secs(20);
    while channels.len() < 5 {
        assert!(Instant::now() < until, "advertised only {channels:?}");
        let Message::Text(text) = socket.read().expect("a message") else {
            continue;
        };
        let v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
        if v["op"] == "advertise" {
            for c in v["channels"].as_array().expect("channels") {
                assert_eq!(c["encoding"], "json");
                assert_eq!(c["schemaEncoding"], "jsonschema");
                channels.insert(
                    c["topic"].as_str().unwrap().to_owned(),
                    (
                        c["id"].as_u64().unwrap(),
                        c["schemaName"].as_str().unwrap().to_owned(),
                    ),
                );
            }
        }
    }
    channels
}

/// Subscribes to `topics`; subscription i+1 is `topics[i]`.
fn subscribe(socket: &mut Socket, channels: &HashMap<String, (u64, String)>, topics: &[&str]) {
    let subscriptions: Vec<serde_json::Value> = topics
        .iter()
        .enumerate()
        .map(|(i, t)| serde_json::json!({"id": i + 1, "channelId": channels[*t].0}))
        .collect();
    let message = serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
    socket
        .send(Message::Text(message.to_string().into()))
        .expect("subscribe");
}

#[test]
fn a_foxglove_client_sees_the_trace_rows_live() {
    let mock = MockProcess::start(&[]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let (child, url, errors) = start_live(track_args(&mock, &out, "2"), "warn");
    let mut socket = connect(&url);
    let channels = advertised(&mut socket);
    assert_eq!(channels["/cycle"].1, "pum_bridge.Cycle");
    assert_eq!(channels["/events"].1, "foxglove.Log");
    assert_eq!(channels["/run"].1, "pum_bridge.Run");
    let topics = ["/cycle", "/events", "/run"];
    subscribe(&mut socket, &channels, &topics);
    // Binary MessageData: opcode 1, subscription id (u32 LE), log time (u64 LE), the JSON.
    let mut received: HashMap<&str, Vec<(u64, serde_json::Value)>> = HashMap::new();
    loop {
        match socket.read() {
            Ok(Message::Binary(data)) => {
                assert_eq!(data[0], 0x01, "MessageData");
                let sub = u32::from_le_bytes(data[1..5].try_into().unwrap()) as usize;
                let log_time = u64::from_le_bytes(data[5..13].try_into().unwrap());
                let json: serde_json::Value = serde_json::from_slice(&data[13..]).expect("JSON");
                received
                    .entry(topics[sub - 1])
                    .or_default()
                    .push((log_time, json));
            }
            Ok(_) => {}
            // The bridge stops its server when the run is over.
            Err(_) => break,
        }
    }
    let output = wait(child);
    let stderr = errors.join().unwrap();
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}\n{stderr}",
        texts(&output)
    );

    // /cycle: every message the client got equals the trace row of its cycle.
    let cycles = &received["/cycle"];
    let mut reader = csv::Reader::from_path(out.join("trace.csv")).unwrap();
    let header: Vec<String> = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_owned)
        .collect();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert!(
        cycles.len() >= rows.len() * 9 / 10,
        "{} of {} cycles live",
        cycles.len(),
        rows.len()
    );
    let mut last = None;
    for (log_time, message) in cycles {
        let k = message["cycle"].as_u64().unwrap() as usize;
        assert!(last < Some(k), "cycle {k} after {last:?}: in order, once");
        last = Some(k);
        assert_row_equals_message(&header, &rows[k], message, k);
        assert!(*log_time > 1_600_000_000_000_000_000, "Unix ns: {log_time}");
        pum_bridge::record::channels::check_conforms(pum_bridge::record::Topic::Cycle, message)
            .unwrap();
    }
    assert_eq!(
        last,
        Some(rows.len() - 1),
        "the last cycle went out live too"
    );

    // /run: once, the settings of this run.
    let run = &received["/run"];
    assert_eq!(run.len(), 1, "{run:?}");
    let run = &run[0].1;
    pum_bridge::record::channels::check_conforms(pum_bridge::record::Topic::Run, run).unwrap();
    assert_eq!(run["motion"]["kind"], "track");
    assert_eq!(run["motion"]["wave"], "sine");
    assert_eq!(run["law"], "itsmaibc");
    assert_eq!(run["pace"], "free");
    assert_eq!(
        run["phases"],
        serde_json::json!(["track", "stopped", "end", "settle"])
    );
    assert!(
        run["box"]["firmware"]
            .as_str()
            .unwrap()
            .contains("pum-mock")
    );

    // /events: the phases in order, and the end.
    let events: Vec<(&str, &str)> = received["/events"]
        .iter()
        .map(|(_, e)| (e["name"].as_str().unwrap(), e["message"].as_str().unwrap()))
        .collect();
    let phases: Vec<&str> = events
        .iter()
        .filter(|(n, _)| *n == "phase")
        .map(|(_, m)| *m)
        .collect();
    assert_eq!(phases.len(), 3, "{events:?}");
    assert!(
        phases[0].contains("the motion begins in phase `track`"),
        "{events:?}"
    );
    assert!(phases[1].contains("phase `end`") && phases[2].contains("phase `settle`"));
    let (name, last_line) = events.last().unwrap();
    assert_eq!(*name, "end", "{events:?}");
    assert!(last_line.starts_with("the run completed"), "{last_line}");

    // run.mcap holds the whole run: /cycle row for row, /can and /gcs line for line.
    let messages = read_mcap(&out.join("run.mcap"));
    let of = |topic: &'static str| messages.iter().filter(move |m| m.topic == topic);
    let rows_checked =
        assert_cycles_equal_trace(of("/cycle").map(|m| &m.json), &out.join("trace.csv"));
    assert_eq!(rows_checked, rows.len());
    let can_log = std::fs::read_to_string(out.join("can.log")).unwrap();
    assert_eq!(of("/can").count(), can_log.lines().count());
    let serial_log = std::fs::read_to_string(out.join("serial.log")).unwrap();
    assert_eq!(of("/gcs").count(), serial_log.lines().count());
    assert_eq!(of("/run").count(), 1);
    let mcap_events: Vec<&str> = of("/events")
        .map(|m| m.json["message"].as_str().unwrap())
        .collect();
    let live_events: Vec<&str> = events.iter().map(|(_, m)| *m).collect();
    assert_eq!(
        mcap_events, live_events,
        "the same lines live and in the file"
    );
}

/// Long enough that what the run publishes (≈ 5.5 messages, 1.1 kB per cycle) is several
/// times what the kernel's socket buffers and the server's queue can hold for a client.
const STALL_RUN_S: &str = "12";

#[test]
fn a_stalled_client_does_not_change_a_lockstep_run() {
    let tmp = tempfile::tempdir().unwrap();
    // Without --live.
    let plain = tmp.path().join("plain");
    let mock = MockProcess::start(&[]);
    let output = bridge(&track_args(&mock, &plain, STALL_RUN_S));
    assert_eq!(output.status.code(), Some(0), "{}", texts(&output));
    drop(mock);

    // With --live and a client that subscribes to everything, then reads nothing.
    let stalled = tmp.path().join("stalled");
    let mock = MockProcess::start(&[]);
    let (child, url, errors) = start_live(track_args(&mock, &stalled, STALL_RUN_S), "warn");
    let mut socket = connect(&url);
    let channels = advertised(&mut socket);
    subscribe(
        &mut socket,
        &channels,
        &["/cycle", "/events", "/run", "/can", "/gcs"],
    );
    let until = Instant::now() + CHILD_TIMEOUT;
    let mut child = child;
    while child.try_wait().unwrap().is_none() {
        assert!(Instant::now() < until, "the bridge did not finish");
        std::thread::sleep(Duration::from_millis(20));
    }
    let status = child.wait().unwrap();
    let stderr = errors.join().unwrap();
    assert_eq!(status.code(), Some(0), "{stderr}");
    // Now read what reached the client: what the kernel's buffers held when the server gave up
    // on it — far less than the run published (the rest was dropped, never waited for).
    let mut received = 0usize;
    while let Ok(message) = socket.read() {
        if message.is_binary() {
            received += 1;
        }
    }
    let published = read_mcap(&stalled.join("run.mcap")).len();
    assert!(
        received * 2 < published,
        "the stalled client got {received} of the {published} messages published"
    );
    println!("the stalled client got {received} of the {published} messages published");

    // The same run, value for value, nothing dropped.
    let a = pum_bridge::record::read_trace(&plain.join("trace.csv")).unwrap();
    let b = pum_bridge::record::read_trace(&stalled.join("trace.csv")).unwrap();
    assert_eq!(a.len(), b.len());
    assert!(a.len() > 12_000);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(a.cycle, b.cycle);
    assert_eq!(bits(&a.t_s), bits(&b.t_s));
    assert_eq!(bits(&a.reference_mm), bits(&b.reference_mm));
    assert_eq!(bits(&a.position_mm), bits(&b.position_mm));
    assert_eq!(bits(&a.force_n), bits(&b.force_n));
    assert_eq!(bits(&a.error_mm), bits(&b.error_mm));
    assert_eq!(bits(&a.u_volts), bits(&b.u_volts));
    assert_eq!(a.smo, b.smo);
    assert_eq!(a.phase, b.phase);
    assert_eq!(a.encoder_status, b.encoder_status);
    assert_eq!(a.force_status, b.force_status);
    for dir in [&plain, &stalled] {
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap())
                .unwrap();
        assert_eq!(
            report["runs"][0]["recorder_dropped"],
            0,
            "{}",
            dir.display()
        );
        assert_eq!(
            report["runs"][0]["log_entries_dropped"],
            0,
            "{}",
            dir.display()
        );
        let messages = read_mcap(&dir.join("run.mcap"));
        let rows = assert_cycles_equal_trace(
            messages
                .iter()
                .filter(|m| m.topic == "/cycle")
                .map(|m| &m.json),
            &dir.join("trace.csv"),
        );
        assert_eq!(rows, a.len());
    }
}
