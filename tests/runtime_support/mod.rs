//! Helpers for the end-to-end tests of the runtime: the real binaries as separate processes
//! (`pum-mock` with symlinks in a temp dir, `pum-bridge track|surgery|demo`), and a reader that
//! checks a run folder file by file.
//!
//! `pum-mock` is the mock crate's binary: `env!("CARGO_BIN_EXE_pum-mock")` exists only inside
//! that crate, so it is looked up beside `pum-bridge` (`target/<profile>/`), where
//! `cargo nextest run --workspace` and `cargo test --workspace` build every workspace binary.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use pum_protocols::candump;

/// A test that should take seconds must not hang CI: this bounds every child process.
pub const CHILD_TIMEOUT: Duration = Duration::from_secs(240);

/// The `pum-bridge` binary.
pub fn bridge_exe() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_pum-bridge"))
}

/// The `pum-mock` binary beside it, or a panic naming the path and the build command.
pub fn mock_exe() -> PathBuf {
    let path = bridge_exe()
        .parent()
        .expect("the binary has a folder")
        .join("pum-mock");
    assert!(
        path.is_file(),
        "{} is missing: build every workspace binary first \
         (`cargo build --workspace --bins`, or run the tests with \
         `cargo nextest run --workspace` / `cargo test --workspace`, which do)",
        path.display()
    );
    path
}

/// A `pum-mock` process with its GCS and slcan symlinks in a temp dir.
pub struct MockProcess {
    pub child: Child,
    pub dir: tempfile::TempDir,
    pub serial: PathBuf,
    pub can: PathBuf,
    pub ready_line: String,
}

impl MockProcess {
    /// Starts `pum-mock --serial-link DIR/gcs --can slcan:DIR/can ARGS` and waits for its ready
    /// line.
    pub fn start(args: &[&str]) -> MockProcess {
        let dir = tempfile::tempdir().expect("temp dir");
        let serial = dir.path().join("gcs");
        let can = dir.path().join("can");
        let mut child = Command::new(mock_exe())
            .arg("--serial-link")
            .arg(&serial)
            .arg("--can")
            .arg(format!("slcan:{}", can.display()))
            .args(args)
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn pum-mock");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut lines = BufReader::new(stdout).lines();
            if let Some(Ok(line)) = lines.next() {
                let _ = tx.send(line);
            }
            // Keep draining so the mock never blocks on a full pipe.
            for _ in lines {}
        });
        let ready_line = rx
            .recv_timeout(Duration::from_secs(30))
            .expect("pum-mock printed no ready line in 30 s");
        assert!(ready_line.starts_with("pum-mock: serial"), "{ready_line}");
        MockProcess {
            child,
            dir,
            serial,
            can,
            ready_line,
        }
    }

    /// `--can` for the bridge.
    pub fn can_spec(&self) -> String {
        format!("slcan:{}", self.can.display())
    }
}

impl Drop for MockProcess {
    fn drop(&mut self) {
        // SIGINT: the mock removes its symlinks and exits.
        unsafe { libc::kill(self.child.id() as libc::pid_t, libc::SIGINT) };
        let until = Instant::now() + Duration::from_secs(5);
        while Instant::now() < until {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs `pum-bridge ARGS` to its end (killed after [`CHILD_TIMEOUT`]).
pub fn bridge(args: &[String]) -> Output {
    bridge_with_env(args, &[])
}

/// [`bridge`] with these environment variables set.
pub fn bridge_with_env(args: &[String], env: &[(&str, &str)]) -> Output {
    let child = Command::new(bridge_exe())
        .args(args)
        .env("RUST_LOG", "warn")
        .envs(env.iter().copied())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn pum-bridge");
    wait(child)
}

/// Waits for a child, killing it after [`CHILD_TIMEOUT`].
pub fn wait(mut child: Child) -> Output {
    let until = Instant::now() + CHILD_TIMEOUT;
    while child.try_wait().expect("try_wait").is_none() {
        if Instant::now() > until {
            let _ = child.kill();
            panic!("pum-bridge did not finish in {CHILD_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

/// stdout and stderr as text, for assertion messages.
pub fn texts(out: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Strings for `Command::args`.
pub fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

/// Where a test's mock is: the box's serial port and the CAN spec of its sensors' bus.
pub trait MockTarget {
    /// `--port`.
    fn port(&self) -> PathBuf;
    /// `--can`.
    fn can(&self) -> String;
}

impl MockTarget for MockProcess {
    fn port(&self) -> PathBuf {
        self.serial.clone()
    }
    fn can(&self) -> String {
        self.can_spec()
    }
}

impl MockTarget for pum_device_mock::MockHandle {
    fn port(&self) -> PathBuf {
        self.serial_path().to_owned()
    }
    fn can(&self) -> String {
        self.can_spec()
    }
}

/// The arguments of one `pum-bridge` command: the command, `--port`, `--can` and, against a mock,
/// `--link usb` (what the mock's pty emulates), then options added by name. The order of the
/// options is clap's business, not the test's.
///
/// ```ignore
/// BridgeArgs::new("track", &mock).opt("--duration", 2).out(&dir).run()
/// ```
#[derive(Debug, Clone)]
pub struct BridgeArgs(Vec<String>);

impl BridgeArgs {
    /// `COMMAND --port P --link usb --can C` against `mock`.
    pub fn new(command: &str, mock: &impl MockTarget) -> Self {
        Self::without_link(command, mock).opt("--link", "usb")
    }

    /// `COMMAND --port P --can C` against `mock`: the link left to the bridge to find (or given
    /// with `.opt("--link", …)`).
    pub fn without_link(command: &str, mock: &impl MockTarget) -> Self {
        Self::at(command, mock.port(), &mock.can())
    }

    /// `COMMAND --port PORT --can CAN` for a port and a bus that are no mock: peers of the
    /// test's own, or paths where nothing is (arguments refused before either is opened).
    pub fn at(command: &str, port: impl AsRef<Path>, can: &str) -> Self {
        BridgeArgs(vec![command.to_owned()])
            .opt("--port", port.as_ref().display())
            .opt("--can", can)
    }

    /// `--out DIR`.
    pub fn out(self, dir: &Path) -> Self {
        self.opt("--out", dir.display())
    }

    /// `NAME VALUE` (`name` with its dashes: `"--rate"`).
    pub fn opt(mut self, name: &str, value: impl ToString) -> Self {
        self.0.push(name.to_owned());
        self.0.push(value.to_string());
        self
    }

    /// `NAME`, an option without a value (`"--json"`).
    pub fn flag(mut self, name: &str) -> Self {
        self.0.push(name.to_owned());
        self
    }

    /// `args` as they are (a test's extra options).
    pub fn extend(mut self, args: &[&str]) -> Self {
        self.0.extend(args.iter().map(|a| a.to_string()));
        self
    }

    /// The arguments, for `Command::args` or a helper that takes them.
    pub fn args(&self) -> &[String] {
        &self.0
    }

    /// The arguments as a `Vec`.
    pub fn into_vec(self) -> Vec<String> {
        self.0
    }

    /// Runs `pum-bridge` with these arguments to its end ([`bridge`]).
    pub fn run(&self) -> Output {
        bridge(&self.0)
    }

    /// [`run`](Self::run) with these environment variables set.
    pub fn run_with_env(&self, env: &[(&str, &str)]) -> Output {
        bridge_with_env(&self.0, env)
    }
}

/// The settle of a completed run (src/runtime/cycle.rs): after the last planned cycle, 0 V is
/// written and watched for at least `SETTLE_SAMPLES` + 1 cycles (more if the zero's write stamp
/// is late, at most `MAX_SETTLE_CYCLES`), in phase `phase`. Returns how many cycles it took.
pub fn assert_settled(
    trace: &pum_bridge::record::TraceColumns,
    planned: usize,
    phase: &str,
) -> usize {
    use pum_bridge::runtime::cycle::{MAX_SETTLE_CYCLES, SETTLE_SAMPLES};
    let settle = trace.len() - planned;
    assert!(
        (SETTLE_SAMPLES as usize + 1..=MAX_SETTLE_CYCLES as usize).contains(&settle),
        "{settle} settle cycles after the {planned} planned"
    );
    for k in planned..trace.len() {
        assert_eq!(trace.smo[k], 0, "settle cycle {k} drives");
        assert_eq!(trace.phase[k], phase, "settle cycle {k}");
    }
    settle
}

/// A run folder, checked file by file.
pub struct Folder {
    pub dir: PathBuf,
    pub report: serde_json::Value,
    pub trace: pum_bridge::record::TraceColumns,
    pub can_lines: usize,
    pub serial_log: String,
    pub report_md: String,
}

impl Folder {
    /// Reads and checks every file: report.json parses, trace.csv parses (one row per cycle,
    /// cycles consecutive from 0), every can.log line parses as candump, serial.log has the
    /// setup commands, report.md exists, the plots exist as SVG and PNG.
    pub fn read(dir: &Path, plots: &[&str]) -> Folder {
        let json_text = std::fs::read_to_string(dir.join("report.json"))
            .unwrap_or_else(|e| panic!("{}/report.json: {e}", dir.display()));
        let report: serde_json::Value = serde_json::from_str(&json_text).expect("report.json");
        let trace = pum_bridge::record::read_trace(&dir.join("trace.csv")).expect("trace.csv");
        for (i, &c) in trace.cycle.iter().enumerate() {
            assert_eq!(
                c, i as u64,
                "trace.csv: cycle column not consecutive at row {i}"
            );
        }
        let can = std::fs::read_to_string(dir.join("can.log")).expect("can.log");
        let mut can_lines = 0;
        for (i, line) in can.lines().enumerate() {
            candump::parse(line.as_bytes())
                .unwrap_or_else(|e| panic!("can.log line {}: {line:?}: {e}", i + 1));
            can_lines += 1;
        }
        let serial_log = std::fs::read_to_string(dir.join("serial.log")).expect("serial.log");
        for setup in [
            "*IDN?", "CSV?", "SAI?", "TMN? 1", "TMX? 1", "SVO 1 0", "SMO 1 0", "ERR?",
        ] {
            assert!(
                serial_log.contains(&format!("-> {setup}<0x0A>")),
                "serial.log lacks {setup}"
            );
        }
        let report_md = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
        for p in plots {
            let svg = std::fs::read_to_string(dir.join(format!("{p}.svg")))
                .unwrap_or_else(|e| panic!("{p}.svg: {e}"));
            assert!(svg.contains("<svg"), "{p}.svg is not an SVG");
            let png = std::fs::read(dir.join(format!("{p}.png"))).expect("png");
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{p}.png is not a PNG");
            assert!(
                report_md.contains(&format!("{p}.svg")),
                "report.md does not show {p}"
            );
        }
        Folder {
            dir: dir.to_owned(),
            report,
            trace,
            can_lines,
            serial_log,
            report_md,
        }
    }

    /// The first (only) run of report.json.
    pub fn run(&self) -> &serde_json::Value {
        &self.report["runs"][0]
    }

    /// Drive lines (`SMO 1 n`) in serial.log.
    pub fn smo_lines(&self) -> usize {
        self.serial_log
            .lines()
            .filter(|l| l.contains("-> SMO 1 "))
            .count()
    }
}

/// One message of a run.mcap: its topic, log time and JSON body.
pub struct McapMessage {
    pub topic: String,
    pub log_time: u64,
    pub json: serde_json::Value,
}

/// Every message of `path` in file order, each checked against its channel's schema, and the
/// file's summary checked: every channel declared with its JSON Schema, the statistics' count
/// equal to the messages read.
pub fn read_mcap(path: &Path) -> Vec<McapMessage> {
    use pum_bridge::record::Topic;
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let summary = mcap::Summary::read(&bytes)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .expect("run.mcap has a summary (it was finished)");
    for topic in Topic::ALL {
        let channel = summary
            .channels
            .values()
            .find(|c| c.topic == topic.name())
            .unwrap_or_else(|| panic!("{} lacks {}", path.display(), topic.name()));
        let schema = channel.schema.as_ref().expect("a schema");
        assert_eq!(schema.name, topic.schema_name());
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(channel.message_encoding, "json");
    }
    let mut messages = Vec::new();
    for m in mcap::MessageStream::new(&bytes).expect("mcap stream") {
        let m = m.unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let json: serde_json::Value = serde_json::from_slice(&m.data).expect("a JSON message");
        let topic = Topic::ALL
            .into_iter()
            .find(|t| t.name() == m.channel.topic)
            .expect("a known topic");
        pum_bridge::record::channels::check_conforms(topic, &json)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        messages.push(McapMessage {
            topic: m.channel.topic.clone(),
            log_time: m.log_time,
            json,
        });
    }
    let stats = summary.stats.expect("statistics");
    assert_eq!(stats.message_count, messages.len() as u64);
    messages
}

/// Asserts that `cycles` (the `/cycle` messages, in order) equal the rows of `trace_csv` row for
/// row and column for column: the same integers and words, floats bit for bit (an empty field is
/// a null), and returns how many rows there were.
pub fn assert_cycles_equal_trace<'a>(
    cycles: impl IntoIterator<Item = &'a serde_json::Value>,
    trace_csv: &Path,
) -> usize {
    let mut reader = csv::Reader::from_path(trace_csv).expect("trace.csv");
    let header: Vec<String> = reader
        .headers()
        .expect("header")
        .iter()
        .map(str::to_owned)
        .collect();
    let mut cycles = cycles.into_iter();
    let mut rows = 0;
    for (i, row) in reader.records().enumerate() {
        let row = row.expect("a row");
        let message = cycles
            .next()
            .unwrap_or_else(|| panic!("no /cycle message for trace row {i}"));
        assert_row_equals_message(&header, &row, message, i);
        rows += 1;
    }
    assert!(cycles.next().is_none(), "more /cycle messages than rows");
    rows
}

/// One trace row against one `/cycle` message, column by column.
pub fn assert_row_equals_message(
    header: &[String],
    row: &csv::StringRecord,
    message: &serde_json::Value,
    i: usize,
) {
    for (column, field) in header.iter().zip(row.iter()) {
        let value = &message[column.as_str()];
        let same = match value {
            serde_json::Value::Null => field.is_empty() || field == "NaN",
            serde_json::Value::String(s) => s == field,
            serde_json::Value::Number(n) if n.is_f64() => {
                field.parse::<f64>().map(f64::to_bits) == Ok(n.as_f64().unwrap().to_bits())
            }
            serde_json::Value::Number(n) => n.to_string() == field,
            _ => false,
        };
        assert!(
            same,
            "row {i}, column {column}: trace.csv {field:?}, /cycle {value}"
        );
    }
}

/// `instance` (a JSON file the binaries wrote) follows `docs/schema/<schema>`, by Python's
/// `jsonschema` (the reference validator, Draft 2020-12 as schemars writes it); every error is
/// named in the panic.
#[allow(dead_code)]
pub fn assert_follows_schema(schema: &str, instance: &Path) {
    let schema_path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("docs/schema")
        .join(schema);
    let script = "import json, sys, jsonschema\n\
        schema = json.load(open(sys.argv[1]))\n\
        instance = json.load(open(sys.argv[2]))\n\
        cls = jsonschema.validators.validator_for(schema)\n\
        cls.check_schema(schema)\n\
        errors = sorted(cls(schema).iter_errors(instance), key=lambda e: list(e.absolute_path))\n\
        for e in errors[:20]:\n\
        \x20   print('/'.join(map(str, e.absolute_path)) or '(top)', ':', e.message[:300])\n\
        sys.exit(1 if errors else 0)\n";
    let out = std::process::Command::new(python_env())
        .arg("-c")
        .arg(script)
        .arg(&schema_path)
        .arg(instance)
        .output()
        .expect("the venv's python runs");
    assert!(
        out.status.success(),
        "{} does not follow {}:\n{}{}",
        instance.display(),
        schema_path.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The tests' Python interpreter: `PUM_PYTHON` if set, else the venv `scripts/python-env.sh`
/// makes under the target directory (PIPython, pyserial, canopen, python-can and mcap from PyPI,
/// pinned; `.ci/run` makes it before the tests). Without it the test fails and says why: a
/// check of another reader never passes without having run.
#[allow(dead_code)]
pub fn python_env() -> PathBuf {
    if let Some(p) = std::env::var_os("PUM_PYTHON") {
        return PathBuf::from(p);
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/python-env.sh");
    let dir = concat!(env!("CARGO_TARGET_TMPDIR"), "/python-env");
    let out = std::process::Command::new(script)
        .arg(dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {script}: {e}"));
    assert!(
        out.status.success(),
        "{script} could not make the tests' Python environment in {dir} (it needs python3 \
         with venv and PyPI; or set PUM_PYTHON to an interpreter with the packages):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
}
