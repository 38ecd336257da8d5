//! The valve nodes' I/O loop body, apart from the socket and the clock: what the
//! `valve-node` program does each time it wakes, over any [`embedded_can::nb::Can`] bus,
//! with the time read through a function so tests drive it with a fake clock.
//!
//! Each wake: [`NodeRunner::receive`] reads every waiting frame and hands it to the nodes
//! stamped with the time **it was read** (the clock is read per frame, so a long drain
//! under load does not make a heartbeat look older than it is);
//! [`NodeRunner::step_if_due`] integrates the valves every `step_us`;
//! [`NodeRunner::collect`] moves what the nodes sent to a transmit queue (in order);
//! [`NodeRunner::flush`] sends from it until the bus refuses. The queue is bounded: what
//! does not fit is dropped and counted ([`RunnerCounters::tx_dropped`]), never lost
//! silently. Requests are answered in the order read, however many arrive at once.

use std::collections::VecDeque;

use canopen::Frame;
use embedded_can::{Frame as _, Id, StandardId};

use crate::hosted::{HostedNode, ModelIo};

/// What the runner did, for the program's summary line and the tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunnerCounters {
    /// Frames read from the bus.
    pub rx_frames: u64,
    /// Frames read that are not classic 11-bit data frames (ignored).
    pub rx_ignored: u64,
    /// Receive errors the bus reported (error frames, overruns).
    pub rx_errors: u64,
    /// Frames handed to the bus.
    pub tx_frames: u64,
    /// Frames dropped because the transmit queue was full (`max_pending`).
    pub tx_dropped: u64,
    /// Frames the bus refused with an error other than "full" (dropped).
    pub tx_errors: u64,
    /// The deepest the transmit queue has been.
    pub max_pending: usize,
    /// Physics steps run.
    pub steps: u64,
}

/// The nodes and their transmit queue.
#[derive(Debug)]
pub struct NodeRunner<IO> {
    nodes: Vec<HostedNode<IO>>,
    step_us: u64,
    next_step_us: u64,
    pending: VecDeque<Frame>,
    max_pending: usize,
    counters: RunnerCounters,
}

impl<IO: ModelIo> NodeRunner<IO> {
    /// `nodes` stepped every `step_us` from `start_us`; at most `max_pending` frames wait
    /// for the bus.
    #[must_use]
    pub fn new(
        nodes: Vec<HostedNode<IO>>,
        start_us: u64,
        step_us: u64,
        max_pending: usize,
    ) -> Self {
        let step_us = step_us.max(1);
        Self {
            nodes,
            step_us,
            next_step_us: start_us + step_us,
            pending: VecDeque::new(),
            max_pending: max_pending.max(1),
            counters: RunnerCounters::default(),
        }
    }

    /// The nodes.
    #[must_use]
    pub fn nodes(&self) -> &[HostedNode<IO>] {
        &self.nodes
    }

    /// The nodes, mutably (fault switches).
    pub fn nodes_mut(&mut self) -> &mut [HostedNode<IO>] {
        &mut self.nodes
    }

    /// The counters.
    #[must_use]
    pub fn counters(&self) -> RunnerCounters {
        self.counters
    }

    /// When the next physics step is due (µs).
    #[must_use]
    pub fn next_step_us(&self) -> u64 {
        self.next_step_us
    }

    /// Frames waiting for the bus.
    #[must_use]
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// Reads every frame waiting on `bus` (at most `max` this call), each handed to every
    /// node at `now_us()` read right after the frame. Returns how many were read.
    pub fn receive<B: embedded_can::nb::Can>(
        &mut self,
        bus: &mut B,
        now_us: &mut impl FnMut() -> u64,
        max: usize,
    ) -> usize {
        let mut n = 0;
        while n < max {
            match bus.receive() {
                Ok(f) => {
                    n += 1;
                    let t = now_us();
                    self.counters.rx_frames += 1;
                    let fr = match f.id() {
                        Id::Standard(s) if !f.is_remote_frame() => Frame::new(s.as_raw(), f.data()),
                        _ => None,
                    };
                    let Some(fr) = fr else {
                        self.counters.rx_ignored += 1;
                        continue;
                    };
                    for node in &mut self.nodes {
                        node.receive(t, &fr);
                    }
                }
                Err(nb::Error::WouldBlock) => break,
                Err(nb::Error::Other(_)) => {
                    n += 1;
                    self.counters.rx_errors += 1;
                }
            }
        }
        n
    }

    /// Runs one physics step of every node if one is due at `now_us` (a runner more than
    /// a step behind starts again from now: no burst of catch-up steps). Returns whether
    /// it stepped.
    pub fn step_if_due(&mut self, now_us: u64) -> bool {
        if now_us < self.next_step_us {
            return false;
        }
        let dt_s = self.step_us as f64 * 1e-6;
        for node in &mut self.nodes {
            node.tick(now_us, dt_s);
        }
        self.counters.steps += 1;
        self.next_step_us += self.step_us;
        if self.next_step_us <= now_us {
            self.next_step_us = now_us + self.step_us;
        }
        true
    }

    /// Moves every node's sent frames to the transmit queue in order, showing each to
    /// `seen(node index, frame)` first; frames beyond `max_pending` are dropped (counted).
    pub fn collect(&mut self, mut seen: impl FnMut(usize, &Frame)) {
        for (i, node) in self.nodes.iter_mut().enumerate() {
            for f in node.drain_outbox() {
                seen(i, &f);
                if self.pending.len() >= self.max_pending {
                    self.counters.tx_dropped += 1;
                } else {
                    self.pending.push_back(f);
                }
            }
        }
        self.counters.max_pending = self.counters.max_pending.max(self.pending.len());
    }

    /// Sends queued frames in order until the bus says it is full (`WouldBlock`, or an
    /// error `is_full` says is a full queue); other errors drop that frame (counted).
    /// Returns how many were sent.
    pub fn flush<B: embedded_can::nb::Can>(
        &mut self,
        bus: &mut B,
        is_full: impl Fn(&B::Error) -> bool,
    ) -> usize {
        let mut sent = 0;
        while let Some(f) = self.pending.front() {
            let Some(frame) = StandardId::new(f.id()).and_then(|id| B::Frame::new(id, f.data()))
            else {
                self.pending.pop_front();
                self.counters.tx_errors += 1;
                continue;
            };
            match bus.transmit(&frame) {
                Ok(_) => {
                    self.pending.pop_front();
                    self.counters.tx_frames += 1;
                    sent += 1;
                }
                Err(nb::Error::WouldBlock) => break,
                Err(nb::Error::Other(e)) if is_full(&e) => break,
                Err(nb::Error::Other(_)) => {
                    self.pending.pop_front();
                    self.counters.tx_errors += 1;
                }
            }
        }
        sent
    }
}
