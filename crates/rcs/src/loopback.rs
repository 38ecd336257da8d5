//! A scripted operator on loopback, for the measuring commands, the benchmarks and the
//! tests: the OCU's side of the link (Hello, Welcome, signed commands, telemetry) over a
//! real UDP socket, without the OCU's input devices or display. Also synthetic arms of
//! any section count (1..=16) for scaling measurements.

use std::io;
use std::net::{SocketAddr, UdpSocket};

use link::{Command, CommandFlags, Key, MAX_DATAGRAM_LEN, Mode, TelemetryReceiver};

/// The OCU end of a loopback link.
#[derive(Debug)]
pub struct LoopbackOcu {
    socket: UdpSocket,
    rcs: SocketAddr,
    link: TelemetryReceiver,
    buf: [u8; MAX_DATAGRAM_LEN],
    telemetry: u64,
}

impl LoopbackOcu {
    /// A non-blocking socket on an ephemeral loopback port, talking to `rcs` with `key`.
    pub fn new(key: &Key, rcs: SocketAddr) -> io::Result<Self> {
        let socket = UdpSocket::bind("127.0.0.1:0")?;
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            rcs,
            link: TelemetryReceiver::new(key),
            buf: [0; MAX_DATAGRAM_LEN],
            telemetry: 0,
        })
    }

    /// Sends a Hello (`nonce` must differ between calls).
    pub fn send_hello(&mut self, nonce: [u8; 16], now_us: u64) -> io::Result<()> {
        let n = self
            .link
            .hello(nonce, now_us, &mut self.buf)
            .map_err(|e| io::Error::other(format!("{e:?}")))?;
        self.socket.send_to(&self.buf[..n], self.rcs).map(|_| ())
    }

    /// Reads every waiting datagram: a Welcome establishes the session, telemetry is
    /// counted. Returns whether a session is established.
    pub fn poll(&mut self) -> bool {
        while let Ok((n, _)) = self.socket.recv_from(&mut self.buf) {
            match self.link.handle(&self.buf[..n]) {
                Ok(link::Outbound::Telemetry(_)) => self.telemetry += 1,
                Ok(link::Outbound::Welcome(_)) | Err(_) => {}
            }
        }
        self.link.session().is_some()
    }

    /// Stamps, signs and sends `cmd` (session and sequence are set here). Returns the
    /// sequence sent.
    pub fn send(&mut self, cmd: &mut Command) -> io::Result<u64> {
        let n = self
            .link
            .emit_command(cmd, &mut self.buf)
            .map_err(|e| io::Error::other(format!("{e:?}")))?;
        self.socket.send_to(&self.buf[..n], self.rcs)?;
        Ok(cmd.sequence)
    }

    /// Signs `cmd` into `out` without sending it (for benchmarks of the receiving side).
    pub fn sign(&mut self, cmd: &mut Command, out: &mut [u8]) -> io::Result<usize> {
        self.link
            .emit_command(cmd, out)
            .map_err(|e| io::Error::other(format!("{e:?}")))
    }

    /// Sends raw bytes to the RCS.
    pub fn send_bytes(&self, bytes: &[u8]) -> io::Result<()> {
        self.socket.send_to(bytes, self.rcs).map(|_| ())
    }

    /// Telemetry datagrams received so far.
    #[must_use]
    pub fn telemetry_received(&self) -> u64 {
        self.telemetry
    }
}

/// A command that moves every section of an `n`-section arm (curling reach, full stick,
/// deadman held): the busiest path of the synergy.
#[must_use]
pub fn moving_command(n: usize, enable: bool) -> Command {
    Command {
        mode: Mode::CurlingReach,
        stick_x: -1.0,
        stick_y: 0.5,
        active_sections: if n >= 32 { u32::MAX } else { (1u32 << n) - 1 },
        max_curvature_rate_per_m_s: 2.0,
        max_length_rate_m_s: 0.05,
        alpha: 1.0,
        flags: CommandFlags {
            enable,
            ..CommandFlags::default()
        },
        ..Command::default()
    }
}

/// The text of an arm file of `n` sections, tapering from base to tip like
/// `config/octarm-v.toml` (for `n = 3`: the same radii and length limits; curvature caps
/// and full-stroke pressures interpolated linearly between its base and tip values).
#[must_use]
pub fn synthetic_arm_toml(n: usize) -> String {
    let mut s = format!("name = \"synthetic {n}-section arm\"\nsupply_pressure_kpa = 450.0\n");
    for i in 0..n {
        let f = if n > 1 {
            i as f64 / (n - 1) as f64
        } else {
            0.0
        };
        let min = 0.30 - 0.10 * f;
        let max = 0.40 - 0.12 * f;
        s.push_str(&format!(
            "\n[[section]]\nname = \"s{i}\"\nactuator_radius_m = {:.4}\nlength_min_m = {min:.4}\nlength_max_m = {max:.4}\ncurvature_cap_per_m = {:.3}\nfull_stroke_pressure_kpa = {:.1}\n",
            0.030 - 0.010 * f,
            4.0 + 2.5 * f,
            400.0 - 50.0 * f,
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ArmConfig;

    #[test]
    fn synthetic_arms_parse_for_every_section_count() {
        for n in 1..=16 {
            let a = ArmConfig::parse("synthetic.toml".as_ref(), &synthetic_arm_toml(n))
                .unwrap_or_else(|e| panic!("{n}: {e}"));
            assert_eq!(a.section_count(), n);
        }
    }
}
