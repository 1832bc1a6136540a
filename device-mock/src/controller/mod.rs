//! The emulated C-867 box: its registers, parameters, command dispatch, its own servo and
//! reference moves, what it says about itself, and the server that puts it on a pty.
//! (`box` is a keyword, hence the name.)

pub(crate) mod dispatch;
pub(crate) mod identity;
pub(crate) mod motion_profile;
pub(crate) mod parameters;
pub(crate) mod referencing;
pub(crate) mod server;
pub(crate) mod servo;
pub(crate) mod state;
