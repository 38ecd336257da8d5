//! A [`ValveNode`] hosted by a std program (the `valve-node` emulator, the in-memory bus
//! of the tests): [`HostedNode`] keeps what the node sends in an outbox until the host
//! drains it, and lets the node's valve model integrate in time ([`ModelIo::advance`])
//! before the node's own tick, as a real board's valves move on their own.

use canopen::{Frame, NmtState, NodeId};
use valve_node::{AnalogIo, INPUTS, NodeFaults, OUTPUTS, ValveNode};

/// The I/O of an emulated node: the node's [`AnalogIo`] plus a model that moves with time.
pub trait ModelIo: AnalogIo {
    /// Lets `dt_s` pass in the model (valves and actuators).
    fn advance(&mut self, dt_s: f64);
}

/// A valve node with an outbox.
#[derive(Debug)]
pub struct HostedNode<IO> {
    node: ValveNode<IO>,
    outbox: Vec<Frame>,
}

impl<IO: ModelIo> HostedNode<IO> {
    /// Hosts `node`.
    #[must_use]
    pub fn new(node: ValveNode<IO>) -> Self {
        Self {
            node,
            outbox: Vec::new(),
        }
    }

    /// The node.
    #[must_use]
    pub fn node(&self) -> &ValveNode<IO> {
        &self.node
    }

    /// The node id.
    #[must_use]
    pub fn id(&self) -> NodeId {
        self.node.id()
    }

    /// The NMT state.
    #[must_use]
    pub fn state(&self) -> NmtState {
        self.node.state()
    }

    /// The applied outputs (6411h counts).
    #[must_use]
    pub fn outputs(&self) -> [i16; OUTPUTS] {
        self.node.outputs()
    }

    /// The inputs of the last sample (6401h counts).
    #[must_use]
    pub fn inputs(&self) -> [i16; INPUTS] {
        self.node.inputs()
    }

    /// The node's I/O (the emulated valves and sensors).
    #[must_use]
    pub fn io(&self) -> &IO {
        self.node.io()
    }

    /// The fault switches.
    #[must_use]
    pub fn faults(&self) -> NodeFaults {
        self.node.faults()
    }

    /// Sets the fault switches.
    pub fn set_faults(&mut self, f: NodeFaults) {
        let out = &mut self.outbox;
        self.node.set_faults(f, &mut |fr| out.push(fr));
    }

    /// Power cycle (boot-up message on the next tick).
    pub fn reboot(&mut self) {
        self.node.reboot();
    }

    /// Lets `dt_s` pass at `now_us`: the model first, then the node's tick (boot-up,
    /// heartbeat, heartbeat consumer).
    pub fn tick(&mut self, now_us: u64, dt_s: f64) {
        self.node.io_mut().advance(dt_s);
        let out = &mut self.outbox;
        self.node.tick(now_us, &mut |fr| out.push(fr));
    }

    /// Handles one received frame at `now_us`.
    pub fn receive(&mut self, now_us: u64, f: &Frame) {
        let out = &mut self.outbox;
        self.node.receive(now_us, f, &mut |fr| out.push(fr));
    }

    /// Frames the node sent since the last call.
    pub fn drain_outbox(&mut self) -> std::vec::Drain<'_, Frame> {
        self.outbox.drain(..)
    }
}
