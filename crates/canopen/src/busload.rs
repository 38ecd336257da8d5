//! Worst-case bus load of the octarm cycle on classic CAN with 11-bit identifiers.
//!
//! A standard data frame with `n` data bytes has `34 + 8n` bits from start of frame to the
//! end of the CRC that bit stuffing applies to (SOF 1, identifier 11, RTR 1, IDE 1, r0 1,
//! DLC 4, data 8n, CRC 15), then 13 fixed bits (CRC delimiter 1, ACK 2, EOF 7,
//! intermission 3): `47 + 8n` bits. Worst-case stuffing adds `⌊(34 + 8n − 1) / 4⌋` bits
//! (one stuff bit after every 4 bits once the first 5 are equal), so 8 data bytes take
//! at most 135 bits (135 µs at 1 Mbit/s, 270 µs at 500 kbit/s), an empty SYNC 55 bits.

/// Worst-case bits on the wire of a standard data frame with `data_len` (0..=8) bytes.
#[must_use]
pub const fn frame_bits_worst(data_len: u8) -> u32 {
    let n = if data_len > 8 { 8 } else { data_len } as u32;
    let stuffed = 34 + 8 * n;
    stuffed + 13 + (stuffed - 1) / 4
}

/// The frames of one bus and their rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BusBudget {
    /// Number of nodes.
    pub nodes: u32,
    /// SYNC rate (Hz); one round of PDOs per SYNC.
    pub sync_hz: f64,
    /// SYNC data bytes (0, or 1 with a counter).
    pub sync_bytes: u8,
    /// Data bytes of each RPDO a node receives per SYNC (up to 4 PDOs; 0 = unused).
    pub rpdo_bytes: [u8; 4],
    /// Data bytes of each TPDO a node sends per SYNC (up to 4 PDOs; 0 = unused).
    pub tpdo_bytes: [u8; 4],
    /// Heartbeat rate of each node (Hz).
    pub node_heartbeat_hz: f64,
    /// Heartbeat rate of the manager (Hz).
    pub manager_heartbeat_hz: f64,
}

impl BusBudget {
    /// Worst-case bits of one SYNC round (SYNC + every node's PDOs).
    #[must_use]
    pub fn bits_per_cycle(&self) -> u32 {
        let pdos: u32 = self
            .rpdo_bytes
            .iter()
            .chain(&self.tpdo_bytes)
            .filter(|&&b| b > 0)
            .map(|&b| frame_bits_worst(b))
            .sum();
        frame_bits_worst(self.sync_bytes) + self.nodes * pdos
    }

    /// Worst-case bits per second, heartbeats included.
    #[must_use]
    pub fn bits_per_s(&self) -> f64 {
        let hb = f64::from(frame_bits_worst(1));
        f64::from(self.bits_per_cycle()) * self.sync_hz
            + hb * (f64::from(self.nodes) * self.node_heartbeat_hz + self.manager_heartbeat_hz)
    }

    /// Worst-case load (fraction of the bus's bit time) at `bitrate` bit/s.
    #[must_use]
    pub fn load(&self, bitrate: u32) -> f64 {
        self.bits_per_s() / f64::from(bitrate.max(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_sizes() {
        assert_eq!(frame_bits_worst(8), 135);
        assert_eq!(frame_bits_worst(0), 55);
        assert_eq!(frame_bits_worst(1), 65);
        assert_eq!(frame_bits_worst(6), 115);
    }
}
