//! The emulated C-867 box, M-663 stage and sensor nodes.
