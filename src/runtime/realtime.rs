//! Real-time settings for the whole chain where the system permits them: `SCHED_FIFO` for every
//! thread a cycle waits on, locked memory, minimal timer slack, the cycle pinned to a CPU. Each
//! one is tried on its own and reported per thread; a refusal is a note (and a one-line warning),
//! never an error — a lab PC without `CAP_SYS_NICE` or with a small `RLIMIT_MEMLOCK` still runs,
//! with more jitter.
//!
//! The chain and its priorities, highest first (N = `--rt-priority`, 80 by default):
//!
//! | thread | priority | why |
//! |---|---|---|
//! | the cycle (SYNC, law, drive hand-over) | N | the deadline is its own |
//! | `can-rx` (both samples, heartbeats, EMCY) | N − 1 | the cycle waits on it every period |
//! | `gcs-writer`, `gcs-reader` (the `SMO` bytes, `ERR?` polls) | N − 2 | the drive's way out |
//! | the recorder, the logger, reports | normal | never waited on; bounded channels between |
//!
//! The cycle sends the SYNC itself, so the SYNC path has the cycle's priority. Below the chain
//! nothing waits on anything above it (the recorder's channels are `try_send`), so a starved
//! recorder can only delay the files, never the motor. The same ordering is what ros2_control's
//! controller manager and EtherCAT masters use: the loop above its I/O threads, logging below.

use std::io;
use std::os::unix::thread::RawPthread;

use serde::Serialize;

/// The default `SCHED_FIFO` priority of the cycle in a live realtime run (the chain below it).
pub const DEFAULT_PRIORITY: i32 = 80;

/// What was asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RealtimeRequest {
    /// `SCHED_FIFO` priority (1–99) of the cycle, the chain below it; `None` leaves the
    /// scheduler alone.
    pub fifo_priority: Option<i32>,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`: no page faults in the cycle.
    pub lock_memory: bool,
    /// Pin the cycle thread to this CPU (for `isolcpus` users).
    pub cpu: Option<usize>,
}

impl RealtimeRequest {
    /// Nothing: the default scheduler, pageable memory.
    pub const NONE: RealtimeRequest = RealtimeRequest {
        fifo_priority: None,
        lock_memory: false,
        cpu: None,
    };

    /// What a live realtime run tries by default: the chain on `SCHED_FIFO` from
    /// [`DEFAULT_PRIORITY`] down, memory locked.
    pub const LIVE_DEFAULT: RealtimeRequest = RealtimeRequest {
        fifo_priority: Some(DEFAULT_PRIORITY),
        lock_memory: true,
        cpu: None,
    };
}

/// A thread of the chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ThreadRole {
    /// The cycle thread: SYNC, samples, law, drive.
    Cycle,
    /// The CAN receive thread.
    CanReceive,
    /// The serial writer (drive values, polls, `#24`).
    SerialWriter,
    /// The serial reader (poll answers).
    SerialReader,
}

impl ThreadRole {
    /// Its priority below the cycle's.
    pub fn offset(self) -> i32 {
        match self {
            ThreadRole::Cycle => 0,
            ThreadRole::CanReceive => 1,
            ThreadRole::SerialWriter | ThreadRole::SerialReader => 2,
        }
    }

    /// Its priority when the cycle has `base`.
    pub fn priority(self, base: i32) -> i32 {
        (base - self.offset()).max(1)
    }
}

/// What one thread was granted.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub struct ThreadGrant {
    /// The thread's name.
    pub thread: String,
    /// Its role.
    pub role: ThreadRole,
    /// The priority asked for.
    pub priority: i32,
    /// `SCHED_FIFO` is in effect.
    pub granted: bool,
    /// The CPU it is pinned to, if pinned.
    pub cpu: Option<usize>,
    /// What the system said, if it refused.
    pub refused: Option<String>,
}

/// What was granted, for the report.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, schemars::JsonSchema)]
pub struct RealtimeReport {
    /// One line per setting: granted, or refused and why.
    pub notes: Vec<String>,
    /// `SCHED_FIFO` is in effect for the cycle.
    pub fifo: bool,
    /// Memory is locked.
    pub memory_locked: bool,
    /// Per thread of the chain.
    pub threads: Vec<ThreadGrant>,
}

/// A thread of the chain to set: its name, role, and pthread handle.
#[derive(Debug, Clone, Copy)]
pub struct ChainThread {
    /// Its name (for the report).
    pub name: &'static str,
    /// Its role.
    pub role: ThreadRole,
    /// Its handle (`JoinHandleExt::as_pthread_t`).
    pub pthread: RawPthread,
}

/// Applies `request` to the calling thread (the cycle: priority, timer slack, CPU), to the
/// `chain` below it and to the process (memory lock). Refusals are notes and one warning line.
pub fn apply(request: RealtimeRequest, chain: &[ChainThread]) -> RealtimeReport {
    let mut report = RealtimeReport::default();
    // Timer slack: the kernel may wake a sleeper up to this late (50 µs by default).
    // SAFETY: PR_SET_TIMERSLACK takes one integer argument.
    if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) } == 0 {
        report.notes.push("timer slack 1 ns".to_string());
    } else {
        report.notes.push(format!(
            "timer slack unchanged: {}",
            io::Error::last_os_error()
        ));
    }
    if let Some(base) = request.fifo_priority {
        // SAFETY: pthread_self is always valid.
        let me = unsafe { libc::pthread_self() };
        let cycle = set_thread(
            "cycle",
            ThreadRole::Cycle,
            me as RawPthread,
            base,
            request.cpu,
        );
        report.fifo = cycle.granted;
        report.threads.push(cycle);
        for t in chain {
            report
                .threads
                .push(set_thread(t.name, t.role, t.pthread, base, None));
        }
        let granted = report.threads.iter().filter(|t| t.granted).count();
        report.notes.push(format!(
            "SCHED_FIFO: {granted} of {} threads of the chain (cycle {base}, CAN receive {}, \
             serial {})",
            report.threads.len(),
            ThreadRole::CanReceive.priority(base),
            ThreadRole::SerialWriter.priority(base)
        ));
        if let Some(refused) = report.threads.iter().find_map(|t| t.refused.clone()) {
            let line = format!(
                "SCHED_FIFO refused ({refused}): normal priority, expect more jitter (grant \
                 CAP_SYS_NICE or an rtprio limit in /etc/security/limits.conf; --no-rt silences \
                 this)"
            );
            log::warn!("{line}");
            report.notes.push(line);
        }
    } else if let Some(cpu) = request.cpu {
        // SAFETY: as above.
        let me = unsafe { libc::pthread_self() };
        match pin(me as RawPthread, cpu) {
            Ok(()) => report
                .notes
                .push(format!("cycle thread pinned to CPU {cpu}")),
            Err(e) => report
                .notes
                .push(format!("cycle thread not pinned to CPU {cpu}: {e}")),
        }
    }
    if request.lock_memory {
        // SAFETY: mlockall takes flags only.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            report.memory_locked = true;
            report.notes.push("memory locked (mlockall)".to_string());
        } else {
            let line = format!(
                "memory not locked ({}): page faults possible (raise RLIMIT_MEMLOCK, ulimit -l)",
                io::Error::last_os_error()
            );
            log::warn!("{line}");
            report.notes.push(line);
        }
    }
    report
}

fn set_thread(
    name: &str,
    role: ThreadRole,
    pthread: RawPthread,
    base: i32,
    cpu: Option<usize>,
) -> ThreadGrant {
    let priority = role.priority(base);
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: the handle is of a live thread of this process; param is initialised.
    let rc = unsafe {
        libc::pthread_setschedparam(pthread as libc::pthread_t, libc::SCHED_FIFO, &param)
    };
    let pinned = cpu.and_then(|c| pin(pthread, c).ok().map(|()| c));
    ThreadGrant {
        thread: name.to_owned(),
        role,
        priority,
        granted: rc == 0,
        cpu: pinned,
        refused: (rc != 0).then(|| io::Error::from_raw_os_error(rc).to_string()),
    }
}

fn pin(pthread: RawPthread, cpu: usize) -> io::Result<()> {
    // SAFETY: a zeroed cpu_set_t is empty; CPU_SET sets one bit within its size.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    if cpu >= 8 * std::mem::size_of::<libc::cpu_set_t>() {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, "no such CPU"));
    }
    unsafe { libc::CPU_SET(cpu, &mut set) };
    // SAFETY: the handle is of a live thread; the set is initialised.
    let rc = unsafe {
        libc::pthread_setaffinity_np(
            pthread as libc::pthread_t,
            std::mem::size_of::<libc::cpu_set_t>(),
            &set,
        )
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::from_raw_os_error(rc))
    }
}

/// Back to the default scheduler for the calling thread (after the cycle, before file work).
pub fn restore_normal_priority() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: as in `apply`.
    unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_OTHER, &param) };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_thread_of_the_chain_gets_a_grant_and_nothing_fails() {
        let worker =
            std::thread::spawn(|| std::thread::sleep(std::time::Duration::from_millis(200)));
        let pthread = std::os::unix::thread::JoinHandleExt::as_pthread_t(&worker);
        let report = std::thread::spawn(move || {
            let r = apply(
                RealtimeRequest {
                    fifo_priority: Some(10),
                    lock_memory: false,
                    cpu: None,
                },
                &[ChainThread {
                    name: "worker",
                    role: ThreadRole::CanReceive,
                    pthread,
                }],
            );
            restore_normal_priority();
            r
        })
        .join()
        .unwrap();
        worker.join().unwrap();
        assert_eq!(report.threads.len(), 2, "{report:?}");
        assert_eq!(report.threads[1].priority, 9);
        assert_eq!(report.fifo, report.threads[0].granted);
        assert!(
            report
                .threads
                .iter()
                .all(|t| t.granted == t.refused.is_none()),
            "{report:?}"
        );
    }

    #[test]
    fn the_chain_orders_below_the_cycle_and_never_below_1() {
        assert_eq!(ThreadRole::Cycle.priority(80), 80);
        assert_eq!(ThreadRole::CanReceive.priority(80), 79);
        assert_eq!(ThreadRole::SerialReader.priority(80), 78);
        assert_eq!(ThreadRole::SerialWriter.priority(2), 1);
    }
}
