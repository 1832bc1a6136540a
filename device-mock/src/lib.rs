//! The emulated C-867 box, M-663 stage and sensor nodes.
//!
//! - [`stage`]: the plant as the box's output stage drives it, each drive value taking effect at
//!   its own instant (lockstep delay, UART arrival); shared with the offline simulation.
//! - [`plant`]: the stage physics (slider, stick–slip friction, Bouc-Wen hysteresis, heat,
//!   encoder, membrane), plain numbers, no I/O, no clocks; used by the emulated box and directly
//!   by the bridge's offline simulation.
//!
//! ```
//! use pum_device_mock::plant::{Plant, PlantProfile};
//!
//! let mut plant = Plant::new(PlantProfile::m663());
//! for _ in 0..100 {
//!     plant.step(2.0); // 2 V for 100 ms: well past the 1 V breakaway
//! }
//! assert!(plant.encoder_counts() > 0);
//! ```

pub mod plant;
pub mod stage;
