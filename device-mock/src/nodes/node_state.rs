//! A node's NMT state machine and the frames every node sends the same way (heartbeat, EMCY).

use pum_protocols::can::catalogue::{self, Emcy, Heartbeat, Message};
use pum_protocols::can::{CanFrame, NmtCommand, NmtState, Node};

/// CiA 301 emergency error code of a sensor fault (73xx: sensor).
pub(crate) const EMCY_SENSOR_FAULT: u16 = 0x7300;
/// CiA 301 error register bit 0: generic error.
pub(crate) const ERROR_REGISTER_GENERIC: u8 = 0x01;

/// One node's NMT state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct NodeState {
    pub node: Node,
    /// Its NMT state (never `BootUp` for longer than the boot-up message).
    pub state: NmtState,
}

impl NodeState {
    /// A node that has just sent its boot-up message: pre-operational.
    pub(crate) fn booted(node: Node) -> Self {
        NodeState {
            node,
            state: NmtState::PreOperational,
        }
    }

    /// Applies an NMT command addressed to `target` (0: all); true if the node reset and must
    /// send a boot-up message.
    pub(crate) fn on_nmt(&mut self, command: NmtCommand, target: u8) -> bool {
        if target != 0 && target != self.node.id() {
            return false;
        }
        match command {
            NmtCommand::Start => self.state = NmtState::Operational,
            NmtCommand::Stop => self.state = NmtState::Stopped,
            NmtCommand::PreOperational => self.state = NmtState::PreOperational,
            NmtCommand::ResetNode | NmtCommand::ResetCommunication => {
                self.state = NmtState::PreOperational;
                return true;
            }
        }
        false
    }

    /// PDOs allowed.
    pub(crate) fn operational(&self) -> bool {
        self.state == NmtState::Operational
    }

    /// EMCY allowed (pre-operational or operational).
    pub(crate) fn may_send_emcy(&self) -> bool {
        matches!(self.state, NmtState::Operational | NmtState::PreOperational)
    }

    /// The heartbeat of the present state.
    pub(crate) fn heartbeat(&self) -> CanFrame {
        heartbeat(self.node, self.state)
    }

    /// The boot-up message.
    pub(crate) fn boot_up(&self) -> CanFrame {
        heartbeat(self.node, NmtState::BootUp)
    }

    /// The EMCY announcing that a sensor fault started (`true`) or ended.
    pub(crate) fn emcy(&self, fault_on: bool) -> CanFrame {
        let emcy = if fault_on {
            Emcy {
                node: self.node,
                error_code: EMCY_SENSOR_FAULT,
                error_register: ERROR_REGISTER_GENERIC,
                vendor: [1, 0, 0, 0, 0],
            }
        } else {
            Emcy {
                node: self.node,
                error_code: 0,
                error_register: 0,
                vendor: [0; 5],
            }
        };
        frame(&Message::Emcy(emcy))
    }
}

fn heartbeat(node: Node, state: NmtState) -> CanFrame {
    frame(&Message::Heartbeat(Heartbeat { node, state }))
}

/// Encodes a catalogue message the nodes send. Cannot fail for these messages: every field is
/// in range by construction (the catalogue refuses only NMT node ids above 127).
pub(crate) fn frame(message: &Message) -> CanFrame {
    catalogue::to_frame(message)
        .unwrap_or_else(|e| unreachable!("catalogue message {message:?}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use pum_protocols::embedded_can::Frame as _;

    #[test]
    fn nmt_addresses_all_or_one() {
        let mut n = NodeState::booted(Node::ForceSensor);
        assert!(!n.operational());
        assert!(!n.on_nmt(NmtCommand::Start, 1));
        assert!(!n.operational());
        n.on_nmt(NmtCommand::Start, 2);
        assert!(n.operational());
        n.on_nmt(NmtCommand::Stop, 0);
        assert_eq!(n.state, NmtState::Stopped);
        assert!(!n.may_send_emcy());
        assert!(n.on_nmt(NmtCommand::ResetNode, 0));
        assert_eq!(n.state, NmtState::PreOperational);
        assert_eq!(n.boot_up().data(), &[0x00]);
        assert_eq!(n.heartbeat().data(), &[0x7f]);
    }
}
