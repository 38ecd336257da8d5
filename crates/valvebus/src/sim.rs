//! An in-memory CAN bus with the arm's valve nodes on it and seeded fault injection, for
//! host tests of the manager under a mock clock: the manager's end implements
//! [`embedded_can::nb::Can`] ([`SimCan`]), the nodes are [`HostedNode`]s over any
//! [`ModelIo`] (the RCS puts its emulated valves there), and [`SimNet::step`] lets time
//! pass (the test hands the same dt to the manager).
//!
//! Faults ([`SimFaults`]): frames dropped in either direction with a probability, extra
//! delay and random jitter (which reorders frames) on the way to the manager, a silent
//! node, a frozen TPDO (the bus repeats a node's first TPDO bytes after `freeze`), a
//! node reboot ([`SimNet::reboot`]), bus errors handed to the manager's next `receive`
//! ([`SimNet::inject_error`]) and a transmit queue of bounded depth.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;

use canopen::{Frame, Message};
use embedded_can::{ErrorKind, Id, StandardId};

use valve_node::NodeFaults;

use crate::fault::BusEvent;
use crate::hosted::{HostedNode, ModelIo};

/// A classic CAN frame as the in-memory bus carries it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimFrame(pub Frame);

impl embedded_can::Frame for SimFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        match id.into() {
            Id::Standard(s) => Frame::new(s.as_raw(), data).map(Self),
            Id::Extended(_) => None,
        }
    }
    fn new_remote(_id: impl Into<Id>, _dlc: usize) -> Option<Self> {
        None
    }
    fn is_extended(&self) -> bool {
        false
    }
    fn is_remote_frame(&self) -> bool {
        false
    }
    fn id(&self) -> Id {
        Id::Standard(StandardId::new(self.0.id()).unwrap_or(StandardId::ZERO))
    }
    fn dlc(&self) -> usize {
        self.0.len()
    }
    fn data(&self) -> &[u8] {
        self.0.data()
    }
}

/// A bus error the in-memory bus hands to the manager.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimError {
    /// The controller went bus-off.
    BusOff,
    /// The controller is error-passive.
    ErrorPassive,
    /// The controller restarted (error-active again).
    Restarted,
    /// Receive overrun.
    Overrun,
    /// No acknowledge.
    Ack,
}

impl embedded_can::Error for SimError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Overrun => ErrorKind::Overrun,
            Self::Ack => ErrorKind::Acknowledge,
            _ => ErrorKind::Other,
        }
    }
}

/// The classifier of [`SimError`].
pub fn classify(e: &SimError) -> BusEvent {
    match e {
        SimError::BusOff => BusEvent::BusOff,
        SimError::ErrorPassive => BusEvent::ErrorPassive,
        SimError::Restarted => BusEvent::Active,
        SimError::Overrun => BusEvent::Overrun,
        SimError::Ack => BusEvent::Other,
    }
}

/// Fault injection of the bus.
#[derive(Debug, Clone, Default)]
pub struct SimFaults {
    /// Probability that a frame to the manager is lost.
    pub drop_to_manager: f64,
    /// Probability that a frame from the manager is lost.
    pub drop_to_nodes: f64,
    /// Extra delay (µs) of every frame to the manager.
    pub delay_us: u64,
    /// Random extra delay in `[0, jitter_us]` per frame to the manager (reorders).
    pub jitter_us: u64,
    /// Nodes whose frames never reach the bus.
    pub silent: Vec<u8>,
    /// Nodes whose TPDOs are frozen: the bus repeats the bytes of their TPDOs as they
    /// were when frozen.
    pub frozen_tpdo: Vec<u8>,
    /// Frames the manager can queue per step before `transmit` says `WouldBlock`
    /// (0 = unbounded).
    pub tx_capacity: usize,
}

/// SplitMix64 (Steele, Lea & Flood 2014), the generator of the RCS's emulated sensor
/// noise, for the seeded fault injection: deterministic for a seed.
#[derive(Debug, Clone)]
struct SplitMix64(u64);

impl SplitMix64 {
    /// Uniform in `[0, 1)`.
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

#[derive(Debug)]
struct Net<IO> {
    now_us: u64,
    seq: u64,
    to_manager: Vec<(u64, u64, Frame)>,
    to_nodes: Vec<Frame>,
    errors: VecDeque<SimError>,
    nodes: Vec<HostedNode<IO>>,
    faults: SimFaults,
    frozen: Vec<(u16, Frame)>,
    rng: SplitMix64,
    trace: Vec<(u64, bool, Frame)>,
    keep_trace: bool,
}

/// The bus with its nodes. Clone handles share the bus.
#[derive(Debug)]
pub struct SimNet<IO>(Rc<RefCell<Net<IO>>>);

impl<IO> Clone for SimNet<IO> {
    fn clone(&self) -> Self {
        Self(Rc::clone(&self.0))
    }
}

/// The manager's end of the bus.
#[derive(Debug)]
pub struct SimCan<IO>(Rc<RefCell<Net<IO>>>);

impl<IO> Clone for SimCan<IO> {
    fn clone(&self) -> Self {
        Self(Rc::clone(&self.0))
    }
}

impl<IO: ModelIo> SimNet<IO> {
    /// A bus with `nodes` on it; `seed` drives the fault injection.
    #[must_use]
    pub fn new(nodes: Vec<HostedNode<IO>>, seed: u64) -> Self {
        Self(Rc::new(RefCell::new(Net {
            now_us: 0,
            seq: 0,
            to_manager: Vec::new(),
            to_nodes: Vec::new(),
            errors: VecDeque::new(),
            nodes,
            faults: SimFaults::default(),
            frozen: Vec::new(),
            rng: SplitMix64(seed),
            trace: Vec::new(),
            keep_trace: false,
        })))
    }

    /// The manager's end.
    #[must_use]
    pub fn manager(&self) -> SimCan<IO> {
        SimCan(Rc::clone(&self.0))
    }

    /// Sets the bus's fault injection.
    pub fn set_faults(&self, f: SimFaults) {
        let mut n = self.0.borrow_mut();
        n.frozen
            .retain(|(cob, _)| f.frozen_tpdo.contains(&((cob & 0x7F) as u8)));
        n.faults = f;
    }

    /// Sets a node's own fault switches.
    pub fn set_node_faults(&self, node: u8, f: NodeFaults) {
        if let Some(v) = self
            .0
            .borrow_mut()
            .nodes
            .iter_mut()
            .find(|v| v.id().raw() == node)
        {
            v.set_faults(f);
        }
    }

    /// Power-cycles a node (it sends its boot-up message on the next step).
    pub fn reboot(&self, node: u8) {
        if let Some(v) = self
            .0
            .borrow_mut()
            .nodes
            .iter_mut()
            .find(|v| v.id().raw() == node)
        {
            v.reboot();
        }
    }

    /// Hands `e` to the manager's next `receive`.
    pub fn inject_error(&self, e: SimError) {
        self.0.borrow_mut().errors.push_back(e);
    }

    /// Records every frame from now on (see [`SimNet::trace`]).
    pub fn keep_trace(&self) {
        self.0.borrow_mut().keep_trace = true;
    }

    /// The frames seen so far: (time µs, from the manager, frame).
    #[must_use]
    pub fn trace(&self) -> Vec<(u64, bool, Frame)> {
        self.0.borrow().trace.clone()
    }

    /// Bus time (µs).
    #[must_use]
    pub fn now_us(&self) -> u64 {
        self.0.borrow().now_us
    }

    /// Runs `f` on the node with id `node`.
    pub fn with_node<R>(&self, node: u8, f: impl FnOnce(&HostedNode<IO>) -> R) -> Option<R> {
        self.0
            .borrow()
            .nodes
            .iter()
            .find(|v| v.id().raw() == node)
            .map(f)
    }

    /// Lets `dt_s` pass: delivers the manager's frames to the nodes, integrates the
    /// nodes, and queues what they sent for the manager (with the injected faults).
    pub fn step(&self, dt_s: f64) {
        let mut guard = self.0.borrow_mut();
        let n = &mut *guard;
        n.now_us += (dt_s * 1e6).round() as u64;
        let now = n.now_us;
        let frames: Vec<Frame> = n.to_nodes.drain(..).collect();
        for f in &frames {
            if n.faults.drop_to_nodes > 0.0 && n.rng.uniform() < n.faults.drop_to_nodes {
                continue;
            }
            for v in &mut n.nodes {
                v.receive(now, f);
            }
        }
        let mut out = Vec::new();
        for v in &mut n.nodes {
            v.tick(now, dt_s);
            let id = v.id().raw();
            for f in v.drain_outbox() {
                out.push((id, f));
            }
        }
        for (id, mut f) in out {
            if n.faults.silent.contains(&id) {
                continue;
            }
            if n.faults.frozen_tpdo.contains(&id)
                && matches!(Message::parse(&f), Ok(Message::Tpdo { .. }))
            {
                match n.frozen.iter().find(|(cob, _)| *cob == f.id()) {
                    Some((_, old)) => f = *old,
                    None => n.frozen.push((f.id(), f)),
                }
            }
            if n.faults.drop_to_manager > 0.0 && n.rng.uniform() < n.faults.drop_to_manager {
                continue;
            }
            let jitter = if n.faults.jitter_us > 0 {
                (n.rng.uniform() * n.faults.jitter_us as f64) as u64
            } else {
                0
            };
            n.seq += 1;
            let at = now + n.faults.delay_us + jitter;
            n.to_manager.push((at, n.seq, f));
            if n.keep_trace {
                n.trace.push((now, false, f));
            }
        }
        n.to_manager.sort_by_key(|&(at, seq, _)| (at, seq));
    }
}

impl<IO> embedded_can::nb::Can for SimCan<IO> {
    type Frame = SimFrame;
    type Error = SimError;

    fn transmit(&mut self, frame: &SimFrame) -> nb::Result<Option<SimFrame>, SimError> {
        let mut n = self.0.borrow_mut();
        if n.faults.tx_capacity > 0 && n.to_nodes.len() >= n.faults.tx_capacity {
            return Err(nb::Error::WouldBlock);
        }
        n.to_nodes.push(frame.0);
        if n.keep_trace {
            let now = n.now_us;
            n.trace.push((now, true, frame.0));
        }
        Ok(None)
    }

    fn receive(&mut self) -> nb::Result<SimFrame, SimError> {
        let mut n = self.0.borrow_mut();
        if let Some(e) = n.errors.pop_front() {
            return Err(nb::Error::Other(e));
        }
        let now = n.now_us;
        match n.to_manager.first() {
            Some(&(at, _, f)) if at <= now => {
                n.to_manager.remove(0);
                Ok(SimFrame(f))
            }
            _ => Err(nb::Error::WouldBlock),
        }
    }
}
