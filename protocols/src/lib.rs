//! Wire formats of pum-bridge.
