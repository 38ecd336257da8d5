//! When a datagram *arrived*, on the RCS's monotonic clock: the kernel's receive timestamp
//! (`SO_TIMESTAMPNS` / `SCM_TIMESTAMPNS` on Linux) converted from the wall clock it is
//! taken on, or the read time where the kernel gives none. The delay gate, the floor of
//! `docs/protocol.md` §7 and the command log use this time, never a time taken before the
//! read: a datagram that waited in the socket while the RCS thread was stalled keeps the
//! time it really arrived.
//!
//! * **Why convert.** Linux stamps received datagrams with `CLOCK_REALTIME` only (there is
//!   no socket option for `CLOCK_MONOTONIC`). At each read the RCS samples both clocks and
//!   takes the datagram's *age* on the wall clock: `arrival = mono_read − (real_read −
//!   kernel_stamp)`. An age is a few ms; slewing of the wall clock (NTP, ≤ 500 ppm) changes
//!   it by microseconds.
//! * **Bounds.** A datagram cannot have arrived after it was read, nor before the socket
//!   was last seen empty (the time read just before the receive call that said "nothing
//!   waiting"). A stamp outside `[last_empty, read]` means the wall clock was stepped
//!   between arrival and read: the arrival is clamped into the interval and counted
//!   ([`ArrivalStamps::clamped`]).
//! * **Fallback.** No stamp (another OS, the option refused, a truncated control buffer):
//!   the read time, counted ([`ArrivalStamps::read_time`]). Read time is never earlier than
//!   the arrival, so a stall can only make a command look *later*, never make the floor
//!   too low (the defect of issue 20).
//!
//! [`ArrivalStamps`] is the pure conversion (times in, times out; tested with made-up
//! clocks); [`recv_stamped`] is the system call.

use std::io;
use std::net::{SocketAddr, UdpSocket};

/// Where an arrival time came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StampSource {
    /// The kernel's receive timestamp, converted.
    Kernel,
    /// The kernel's timestamp fell outside `[last_empty, read]` and was clamped into it.
    Clamped,
    /// No kernel timestamp: the read time.
    ReadTime,
}

/// The pure conversion of kernel wall-clock stamps to the RCS's monotonic clock, with the
/// bounds above and counters of how often each source was used.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ArrivalStamps {
    last_empty_ns: u64,
    kernel: u64,
    clamped: u64,
    read_time: u64,
}

impl ArrivalStamps {
    /// No datagram seen yet; the socket counts as empty since `bound_at_ns` (monotonic).
    #[must_use]
    pub const fn new(bound_at_ns: u64) -> Self {
        Self {
            last_empty_ns: bound_at_ns,
            kernel: 0,
            clamped: 0,
            read_time: 0,
        }
    }

    /// The socket was found empty by a receive call that started after `mono_ns`.
    pub fn empty_since(&mut self, mono_ns: u64) {
        self.last_empty_ns = self.last_empty_ns.max(mono_ns);
    }

    /// The arrival time (monotonic ns) of a datagram read at `read_mono_ns` (monotonic) and
    /// `read_real_ns` (wall clock, sampled right after the read), with the kernel's
    /// wall-clock stamp `kernel_real_ns` if there is one.
    pub fn arrival(
        &mut self,
        kernel_real_ns: Option<u64>,
        read_real_ns: u64,
        read_mono_ns: u64,
    ) -> (u64, StampSource) {
        let Some(stamp) = kernel_real_ns else {
            self.read_time = self.read_time.saturating_add(1);
            return (read_mono_ns, StampSource::ReadTime);
        };
        let lo = self.last_empty_ns.min(read_mono_ns);
        // A stamp after the read (age < 0) or older than `last_empty`: the wall clock moved.
        let age_ns = i128::from(read_real_ns) - i128::from(stamp);
        let t = i128::from(read_mono_ns) - age_ns;
        if t < i128::from(lo) || t > i128::from(read_mono_ns) {
            self.clamped = self.clamped.saturating_add(1);
            let t = t.clamp(i128::from(lo), i128::from(read_mono_ns));
            return (u64::try_from(t).unwrap_or(lo), StampSource::Clamped);
        }
        self.kernel = self.kernel.saturating_add(1);
        (u64::try_from(t).unwrap_or(lo), StampSource::Kernel)
    }

    /// Datagrams stamped with the kernel's time.
    #[must_use]
    pub const fn kernel(&self) -> u64 {
        self.kernel
    }

    /// Datagrams whose kernel stamp had to be clamped (wall clock stepped).
    #[must_use]
    pub const fn clamped(&self) -> u64 {
        self.clamped
    }

    /// Datagrams without a kernel stamp (stamped with the read time).
    #[must_use]
    pub const fn read_time(&self) -> u64 {
        self.read_time
    }
}

/// One received datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Received {
    /// Bytes written into the buffer.
    pub len: usize,
    /// The datagram was longer than the buffer (the kernel cut it).
    pub truncated: bool,
    /// Its source.
    pub from: SocketAddr,
    /// The kernel's receive time on the wall clock (ns since the Unix epoch), if given.
    pub kernel_real_ns: Option<u64>,
}

/// Asks the kernel to stamp every datagram `socket` receives (`SO_TIMESTAMPNS`). Returns
/// whether it agreed; without it every arrival is the read time.
pub fn enable_kernel_stamps(socket: &UdpSocket) -> bool {
    #[cfg(target_os = "linux")]
    {
        use nix::sys::socket::{setsockopt, sockopt::ReceiveTimestampns};
        setsockopt(socket, ReceiveTimestampns, &true).is_ok()
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = socket;
        false
    }
}

/// The wall clock now (ns since the Unix epoch), for [`ArrivalStamps::arrival`].
#[must_use]
pub fn real_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// Control-message space for one `struct timespec` (with headroom).
const CMSG_LEN: usize = 64;

/// Receives one datagram into `buf` (non-blocking if the socket is), with the kernel's
/// receive timestamp if one came along. No allocation.
#[cfg(target_os = "linux")]
pub fn recv_stamped(socket: &UdpSocket, buf: &mut [u8]) -> io::Result<Received> {
    use nix::sys::socket::{ControlMessageOwned, MsgFlags, SockaddrStorage, recvmsg};
    use std::io::IoSliceMut;
    use std::os::fd::AsRawFd;

    let mut cmsg = [0u8; CMSG_LEN];
    let mut iov = [IoSliceMut::new(buf)];
    let msg = recvmsg::<SockaddrStorage>(
        socket.as_raw_fd(),
        &mut iov,
        Some(&mut cmsg),
        MsgFlags::empty(),
    )
    .map_err(io::Error::from)?;
    let mut kernel_real_ns = None;
    if let Ok(cmsgs) = msg.cmsgs() {
        for c in cmsgs {
            if let ControlMessageOwned::ScmTimestampns(ts) = c {
                let (s, ns) = (ts.tv_sec(), ts.tv_nsec());
                kernel_real_ns = u64::try_from(s)
                    .ok()
                    .and_then(|s| s.checked_mul(1_000_000_000))
                    .and_then(|s| s.checked_add(u64::try_from(ns).ok()?));
            }
        }
    }
    let from = msg
        .address
        .as_ref()
        .and_then(|a| {
            a.as_sockaddr_in()
                .map(|v4| SocketAddr::from(*v4))
                .or_else(|| a.as_sockaddr_in6().map(|v6| SocketAddr::from(*v6)))
        })
        .ok_or_else(|| io::Error::other("datagram without an IP source address"))?;
    Ok(Received {
        len: msg.bytes,
        truncated: msg.flags.contains(MsgFlags::MSG_TRUNC),
        from,
        kernel_real_ns,
    })
}

/// Receives one datagram into `buf`; no kernel timestamps on this OS.
#[cfg(not(target_os = "linux"))]
pub fn recv_stamped(socket: &UdpSocket, buf: &mut [u8]) -> io::Result<Received> {
    let (len, from) = socket.recv_from(buf)?;
    Ok(Received {
        len,
        truncated: false,
        from,
        kernel_real_ns: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn a_kernel_stamp_becomes_the_monotonic_arrival() {
        // Wall clock = monotonic + 1e18 ns; read at 500 ms, the datagram arrived at 350 ms.
        let real = |mono: u64| mono + 1_000_000_000_000_000_000;
        let mut s = ArrivalStamps::new(100 * MS);
        let (t, src) = s.arrival(Some(real(350 * MS)), real(500 * MS), 500 * MS);
        assert_eq!((t, src), (350 * MS, StampSource::Kernel));
        assert_eq!((s.kernel(), s.clamped(), s.read_time()), (1, 0, 0));
    }

    #[test]
    fn without_a_stamp_the_read_time_is_used_and_counted() {
        let mut s = ArrivalStamps::new(0);
        assert_eq!(
            s.arrival(None, 7, 42 * MS),
            (42 * MS, StampSource::ReadTime)
        );
        assert_eq!(s.read_time(), 1);
    }

    #[test]
    fn a_stepped_wall_clock_is_clamped_into_empty_to_read() {
        let mut s = ArrivalStamps::new(0);
        s.empty_since(400 * MS);
        // Wall clock stepped forward by 10 s between arrival and read: the age looks
        // huge, but the socket was empty at 400 ms.
        let (t, src) = s.arrival(Some(1_000 * MS), 11_450 * MS, 450 * MS);
        assert_eq!((t, src), (400 * MS, StampSource::Clamped));
        // Stepped back: a stamp "after" the read is the read time.
        let (t, src) = s.arrival(Some(2_000 * MS), 1_000 * MS, 460 * MS);
        assert_eq!((t, src), (460 * MS, StampSource::Clamped));
        assert_eq!(s.clamped(), 2);
        // `empty_since` never moves the bound back.
        s.empty_since(10 * MS);
        let (t, _) = s.arrival(Some(0), 1_000 * MS, 470 * MS);
        assert_eq!(t, 400 * MS);
    }

    #[test]
    fn loopback_datagrams_carry_a_kernel_stamp_between_send_and_read() {
        let rx = UdpSocket::bind("127.0.0.1:0").expect("bind");
        let on = enable_kernel_stamps(&rx);
        let tx = UdpSocket::bind("127.0.0.1:0").expect("bind");
        let before = real_now_ns();
        tx.send_to(b"x", rx.local_addr().expect("addr"))
            .expect("send");
        let mut b = [0u8; 8];
        let r = recv_stamped(&rx, &mut b).expect("recv");
        let after = real_now_ns();
        assert_eq!(
            (r.len, r.truncated, r.from),
            (1, false, tx.local_addr().expect("addr"))
        );
        if cfg!(target_os = "linux") {
            assert!(on, "SO_TIMESTAMPNS refused");
            let k = r.kernel_real_ns.expect("a kernel stamp");
            // Behaviour, not timing: the stamp lies between sending and reading.
            assert!((before..=after).contains(&k), "{before} {k} {after}");
        }
        // A datagram longer than the buffer is reported as truncated.
        tx.send_to(&[0u8; 32], rx.local_addr().expect("addr"))
            .expect("send");
        let r = recv_stamped(&rx, &mut b).expect("recv");
        assert!(r.truncated && r.len == 8, "{r:?}");
    }
}
