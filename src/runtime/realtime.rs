//! Real-time settings for the cycle thread where the system permits them: `SCHED_FIFO`
//! priority, locked memory, minimal timer slack. Each one is tried on its own and reported; a
//! refusal is a note in the report, never an error (a lab PC without `CAP_SYS_NICE` or with a
//! small `RLIMIT_MEMLOCK` still runs, with more jitter).

use std::io;

/// What was asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RealtimeRequest {
    /// `SCHED_FIFO` priority (1–99) for the calling thread; `None` leaves the scheduler alone.
    pub fifo_priority: Option<i32>,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`: no page faults in the cycle.
    pub lock_memory: bool,
}

impl RealtimeRequest {
    /// Nothing: the default scheduler, pageable memory.
    pub const NONE: RealtimeRequest = RealtimeRequest {
        fifo_priority: None,
        lock_memory: false,
    };
}

/// What was granted, for the report.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct RealtimeReport {
    /// One line per setting: granted, or refused and why.
    pub notes: Vec<String>,
    /// `SCHED_FIFO` is in effect.
    pub fifo: bool,
    /// Memory is locked.
    pub memory_locked: bool,
}

/// Applies `request` to the calling thread (priority, timer slack) and the process (memory lock).
pub fn apply(request: RealtimeRequest) -> RealtimeReport {
    let mut notes = Vec::new();
    // Timer slack: the kernel may wake a sleeper up to this late (50 µs by default).
    // SAFETY: PR_SET_TIMERSLACK takes one integer argument.
    if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) } == 0 {
        notes.push("timer slack 1 ns".to_string());
    } else {
        notes.push(format!(
            "timer slack unchanged: {}",
            io::Error::last_os_error()
        ));
    }
    let mut fifo = false;
    if let Some(priority) = request.fifo_priority {
        let param = libc::sched_param {
            sched_priority: priority,
        };
        // SAFETY: pthread_self is always valid; param points to an initialised sched_param.
        let rc =
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        if rc == 0 {
            fifo = true;
            notes.push(format!("SCHED_FIFO priority {priority}"));
        } else {
            notes.push(format!(
                "SCHED_FIFO {priority} refused ({}): normal priority, expect more jitter \
                 (grant CAP_SYS_NICE or an rtprio limit to enable it)",
                io::Error::from_raw_os_error(rc)
            ));
        }
    }
    let mut memory_locked = false;
    if request.lock_memory {
        // SAFETY: mlockall takes flags only.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            memory_locked = true;
            notes.push("memory locked (mlockall)".to_string());
        } else {
            notes.push(format!(
                "memory not locked ({}): page faults possible (raise RLIMIT_MEMLOCK)",
                io::Error::last_os_error()
            ));
        }
    }
    RealtimeReport {
        notes,
        fifo,
        memory_locked,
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
    fn every_request_gets_a_note_and_nothing_fails() {
        let report = std::thread::spawn(|| {
            let r = apply(RealtimeRequest {
                fifo_priority: Some(10),
                lock_memory: false,
            });
            restore_normal_priority();
            r
        })
        .join()
        .unwrap();
        assert_eq!(report.notes.len(), 2, "{:?}", report.notes);
        assert!(report.notes[1].contains("SCHED_FIFO"), "{:?}", report.notes);
        assert_eq!(report.fifo, !report.notes[1].contains("refused"));
    }
}
