//! Where a run record came from (report.json's `provenance`, report.md's first table): the
//! tool and its build, the exact command line, the host, and when the record started. The box,
//! the plant and the gains of the run are in the run's own entry, from the run as it ran.

use serde::Serialize;

use super::time_base::UnixTime;

/// The tool, its build, the command and the host.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub struct Provenance {
    /// `pum-bridge`.
    pub tool: &'static str,
    /// The crate's version.
    pub version: &'static str,
    /// `git rev-parse HEAD` at build time, `+dirty` if tracked files differed from it,
    /// `unknown` when built outside a checkout (build.rs).
    pub git_revision: &'static str,
    /// The process's arguments, program first, exactly as given.
    pub command_line: Vec<String>,
    /// The host's name (`gethostname`).
    pub host: String,
    /// When the record started (serial.log's origin), UTC.
    pub started: UnixTime,
}

impl Provenance {
    /// This process, its record started at `started`.
    pub fn of_this_process(started: UnixTime) -> Provenance {
        Provenance {
            tool: env!("CARGO_PKG_NAME"),
            version: env!("CARGO_PKG_VERSION"),
            git_revision: env!("PUM_GIT_REVISION"),
            command_line: std::env::args_os()
                .map(|a| a.to_string_lossy().into_owned())
                .collect(),
            host: host_name(),
            started,
        }
    }

    /// The command line as one shell line: arguments with spaces or quotes single-quoted.
    pub fn shell_line(&self) -> String {
        self.command_line
            .iter()
            .map(|a| {
                if !a.is_empty()
                    && a.bytes()
                        .all(|b| b.is_ascii_alphanumeric() || b"-_./:=,+@%".contains(&b))
                {
                    a.clone()
                } else {
                    format!("'{}'", a.replace('\'', r"'\''"))
                }
            })
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// The host's name, or `unknown` if the system does not say.
pub fn host_name() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: gethostname writes at most `buf.len()` bytes into `buf`, which we own.
    let rc = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    if rc != 0 {
        return "unknown".to_owned();
    }
    let len = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    match String::from_utf8_lossy(&buf[..len]).into_owned() {
        name if name.is_empty() => "unknown".to_owned(),
        name => name,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_is_described() {
        let p = Provenance::of_this_process(UnixTime::from_ns(0));
        assert_eq!(p.tool, "pum-bridge");
        assert!(!p.command_line.is_empty());
        assert!(!p.host.is_empty());
        let rev = p.git_revision;
        assert!(
            rev == "unknown" || rev.trim_end_matches("+dirty").len() == 40,
            "{rev}"
        );
        assert_eq!(p.started.utc, "1970-01-01T00:00:00.000000Z");
    }

    #[test]
    fn the_shell_line_quotes_what_a_shell_would_split() {
        let p = Provenance {
            command_line: vec![
                "pum-bridge".into(),
                "track".into(),
                "--out".into(),
                "my run".into(),
                "it's".into(),
            ],
            ..Provenance::of_this_process(UnixTime::from_ns(0))
        };
        assert_eq!(p.shell_line(), r"pum-bridge track --out 'my run' 'it'\''s'");
    }
}
