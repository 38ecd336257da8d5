//! The node on any `embedded-can` bus: conversions between the codec's
//! [`canopen::Frame`] and any [`embedded_can::Frame`], and [`ValveNode::poll`], one
//! non-blocking service round over an [`embedded_can::nb::Can`] peripheral (what a
//! firmware's main loop or CAN interrupt calls).
//!
//! Rules: an extended-id or remote frame is not of the subset and is ignored; a frame the
//! peripheral cannot take now (`WouldBlock`) is dropped and counted, never waited for
//! (the manager's timeouts notice a node that cannot send).

use canopen::Frame;
use embedded_can::{Id, StandardId};

use crate::io::AnalogIo;
use crate::node::ValveNode;

/// The codec frame of a classic 11-bit data frame; `None` for extended-id or remote
/// frames.
pub fn from_frame<F: embedded_can::Frame>(f: &F) -> Option<Frame> {
    match f.id() {
        Id::Standard(s) if !f.is_remote_frame() => Frame::new(s.as_raw(), f.data()),
        _ => None,
    }
}

/// `f` as a frame of the bus's type `F`.
pub fn to_frame<F: embedded_can::Frame>(f: &Frame) -> Option<F> {
    StandardId::new(f.id()).and_then(|id| F::new(id, f.data()))
}

/// What one [`ValveNode::poll`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PollCounters {
    /// Frames read from the bus.
    pub rx_frames: u32,
    /// Frames read that are not classic 11-bit data frames (ignored).
    pub rx_ignored: u32,
    /// Receive errors the peripheral reported (e.g. overrun).
    pub rx_errors: u32,
    /// Frames handed to the peripheral.
    pub tx_frames: u32,
    /// Frames dropped: the peripheral's mailboxes were full, or it refused them.
    pub tx_dropped: u32,
}

impl<IO: AnalogIo> ValveNode<IO> {
    /// Handles a frame of any `embedded-can` type at `now_us` (ignored unless it is a
    /// classic 11-bit data frame); answers go out through `tx`.
    pub fn receive_frame<F: embedded_can::Frame>(
        &mut self,
        now_us: u64,
        f: &F,
        tx: &mut impl FnMut(Frame),
    ) -> bool {
        match from_frame(f) {
            Some(fr) => {
                self.receive(now_us, &fr, tx);
                true
            }
            None => false,
        }
    }

    /// One non-blocking round on `can` at `now_us`: reads at most `max_rx` waiting frames
    /// and handles each, then runs [`ValveNode::tick`]; every frame the node sends is
    /// handed to `can.transmit` at once (dropped and counted when the mailboxes are full).
    pub fn poll<C: embedded_can::nb::Can>(
        &mut self,
        can: &mut C,
        now_us: u64,
        max_rx: u32,
    ) -> PollCounters {
        let mut c = PollCounters::default();
        // Frames to send are buffered per received frame (a node answers one request
        // with at most a few frames), so the peripheral is not borrowed twice.
        let mut out = Outbox::default();
        for _ in 0..max_rx {
            let r = can.receive();
            match r {
                Ok(f) => {
                    c.rx_frames += 1;
                    if !self.receive_frame(now_us, &f, &mut |fr| out.push(fr)) {
                        c.rx_ignored += 1;
                    }
                }
                Err(nb::Error::WouldBlock) => break,
                Err(nb::Error::Other(_)) => c.rx_errors += 1,
            }
            c.tx_dropped += out.lost;
            for f in out.take() {
                transmit(can, &f, &mut c);
            }
        }
        self.tick(now_us, &mut |fr| out.push(fr));
        c.tx_dropped += out.lost;
        for f in out.take() {
            transmit(can, &f, &mut c);
        }
        c
    }
}

/// Hands `f` to `can` now, or counts it as dropped.
fn transmit<C: embedded_can::nb::Can>(can: &mut C, f: &Frame, c: &mut PollCounters) {
    match to_frame::<C::Frame>(f).map(|fr| can.transmit(&fr)) {
        Some(Ok(_)) => c.tx_frames += 1,
        _ => c.tx_dropped += 1,
    }
}

/// Room for the frames one event makes the node send: a SYNC's three TPDOs, an EMCY and a
/// heartbeat fit with room to spare.
const OUTBOX: usize = 8;

/// A fixed-size queue of frames (no allocation); frames beyond [`OUTBOX`] are counted
/// in `lost`.
#[derive(Debug, Default)]
struct Outbox {
    frames: [Option<Frame>; OUTBOX],
    len: usize,
    lost: u32,
}

impl Outbox {
    fn push(&mut self, f: Frame) {
        if self.len < OUTBOX {
            self.frames[self.len] = Some(f);
            self.len += 1;
        } else {
            self.lost += 1;
        }
    }

    /// The queued frames in order; the queue is empty afterwards.
    fn take(&mut self) -> impl Iterator<Item = Frame> {
        let frames = core::mem::take(&mut self.frames);
        let n = self.len;
        self.len = 0;
        self.lost = 0;
        frames.into_iter().take(n).flatten()
    }
}
