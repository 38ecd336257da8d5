//! Linux SocketCAN glue (the `socketcan` crate): opening the interface non-blocking with
//! every error class reported, and telling its errors apart (bus-off, error-passive,
//! restart, overrun, full transmit queue). Everything else in the valve bus is
//! bus-neutral embedded-can.

use socketcan::errors::ControllerProblems;
use socketcan::{CanSocket, ErrorCause, Socket, SocketOptions};

use crate::fault::BusEvent;

/// Opens `interface` (e.g. `can0`, `vcan0`) non-blocking, with error frames enabled so
/// that bus-off and error-passive reach the plant.
pub fn open(interface: &str) -> std::io::Result<CanSocket> {
    let s = CanSocket::open(interface)?;
    s.set_nonblocking(true)?;
    s.set_error_filter_accept_all()?;
    Ok(s)
}

/// The classifier of `socketcan` errors.
pub fn classify(e: &socketcan::Error) -> BusEvent {
    match e {
        socketcan::Error::Can(c) => {
            let mut ev = BusEvent::Other;
            for cause in c.causes() {
                let this = match cause {
                    ErrorCause::BusOff => BusEvent::BusOff,
                    ErrorCause::Restarted => BusEvent::Active,
                    ErrorCause::Controller(p)
                        if p.intersects(
                            ControllerProblems::RX_PASSIVE | ControllerProblems::TX_PASSIVE,
                        ) =>
                    {
                        BusEvent::ErrorPassive
                    }
                    ErrorCause::Controller(p) if p.contains(ControllerProblems::ACTIVE) => {
                        BusEvent::Active
                    }
                    ErrorCause::Controller(p)
                        if p.intersects(
                            ControllerProblems::RX_OVERFLOW | ControllerProblems::TX_OVERFLOW,
                        ) =>
                    {
                        BusEvent::Overrun
                    }
                    _ => BusEvent::Other,
                };
                // The most serious cause wins.
                let rank = |e: BusEvent| match e {
                    BusEvent::BusOff => 5,
                    BusEvent::ErrorPassive => 4,
                    BusEvent::TxQueueFull => 3,
                    BusEvent::Overrun => 2,
                    BusEvent::Active => 1,
                    BusEvent::Other => 0,
                };
                if rank(this) > rank(ev) {
                    ev = this;
                }
            }
            ev
        }
        // ENOBUFS: the interface's transmit queue (qdisc) is full.
        socketcan::Error::Io(io) if io.raw_os_error() == Some(libc::ENOBUFS) => {
            BusEvent::TxQueueFull
        }
        _ => BusEvent::Other,
    }
}
