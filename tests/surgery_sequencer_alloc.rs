//! The sequencer allocates nothing per cycle: `observe`, `reference_at`, an abort and the on_abort
//! retract run under a counting global allocator that must stay at zero. The sensor readings are
//! those of real offline runs (recorded first, outside the counted stretch).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use pum_bridge::control::SamplePeriod;
use pum_bridge::surgery::offline::{OfflineRig, run_offline};
use pum_bridge::surgery::{Procedure, SensorView, Sequencer, SequencerEvent};
use pum_device_mock::plant::MembraneParams;

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const DEFAULT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/vta-surgery.toml");

/// Replays `views` through a fresh sequencer, counting allocations from the first sample on;
/// begins the retract 200 ms after an abort. Returns (allocations, events seen).
fn replay(procedure: &Procedure, views: &[SensorView]) -> (usize, usize) {
    let mut sequencer = Sequencer::new(procedure.clone(), 9.0, SamplePeriod::DEFAULT).unwrap();
    let mut events = 0usize;
    let mut retract_at = None;
    let mut checksum = 0.0;
    ALLOCATIONS.store(0, Ordering::Relaxed);
    COUNTING.store(true, Ordering::Relaxed);
    for (k, view) in views.iter().enumerate() {
        let t_s = k as f64 * 1e-3;
        for event in sequencer.observe(k as u64, *view) {
            events += 1;
            if let SequencerEvent::Aborted { t_s, .. } = event {
                retract_at.get_or_insert(t_s + 0.2);
            }
        }
        if retract_at.is_some_and(|at| t_s >= at) {
            retract_at = None;
            sequencer.begin_retract(t_s).unwrap();
            events += 1;
        }
        checksum += sequencer.reference_at(t_s + 1e-3).position_mm;
    }
    COUNTING.store(false, Ordering::Relaxed);
    assert!(checksum.is_finite());
    (ALLOCATIONS.load(Ordering::Relaxed), events)
}

#[test]
fn no_allocation_in_a_nominal_run_nor_in_an_abort_and_retract() {
    let procedure = Procedure::from_path(DEFAULT).unwrap();
    let nominal = run_offline(&procedure, &OfflineRig::vta(), |_, _, _| {}).unwrap();
    let views: Vec<SensorView> = nominal.samples.iter().map(|s| s.view).collect();
    let (allocations, events) = replay(&procedure, &views);
    assert_eq!(allocations, 0, "allocations in the nominal run");
    // Phase starts, the contact, the recorded tear, completion.
    assert_eq!(events, nominal.events.len());
    assert!(events >= 7, "{events}");

    let rig = OfflineRig::vta().with_membrane(Some(MembraneParams::pe_film(1.0).tearing_at(0.02)));
    let torn = run_offline(&procedure, &rig, |_, _, _| {}).unwrap();
    let views: Vec<SensorView> = torn.samples.iter().map(|s| s.view).collect();
    let (allocations, events) = replay(&procedure, &views);
    assert_eq!(allocations, 0, "allocations in the abort and retract");
    assert!(
        torn.events
            .iter()
            .any(|e| matches!(e, SequencerEvent::RetractFinished { .. })),
        "the recorded run must include the retract"
    );
    assert_eq!(events, torn.events.len());
}
