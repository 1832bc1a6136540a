//! Ctrl-C (SIGINT) and SIGTERM (ctrlc's `termination` feature: a CI timeout or a service manager
//! stopping the bridge must stop the motor the same way): the handler only counts it (the brief's "AtomicBool the cycle reads", as a
//! counter so that a second Ctrl-C can cut an on_abort retract short); the cycle reads it every
//! cycle and stops the motor the safe way (output 0, `#24`, the run folder written), so the
//! process never dies mid-write.

use std::sync::Once;
use std::sync::atomic::{AtomicU32, Ordering};

/// Signals received: the first stops the run the safe way (for surgery: on_abort, with its
/// retract); a second one during the retract stops at once.
static INTERRUPTS: AtomicU32 = AtomicU32::new(0);
static INSTALL: Once = Once::new();

/// Installs the SIGINT/SIGTERM handler once per process (later calls do nothing). If another
/// handler is installed already the flag is never set by a signal; the error says so.
pub fn install_handler() -> Result<(), String> {
    let mut result = Ok(());
    INSTALL.call_once(|| {
        if let Err(e) = ctrlc::set_handler(|| {
            INTERRUPTS.fetch_add(1, Ordering::SeqCst);
        }) {
            result = Err(format!("cannot install the Ctrl-C handler: {e}"));
        }
    });
    result
}

/// How many times Ctrl-C (SIGINT) came (0: never).
#[inline]
pub fn interrupts() -> u32 {
    INTERRUPTS.load(Ordering::Relaxed)
}

/// Forgets the signals received so far (tests that interrupt a run and then start another).
pub fn clear() {
    INTERRUPTS.store(0, Ordering::SeqCst);
}
