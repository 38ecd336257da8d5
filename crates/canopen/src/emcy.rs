//! Emergency objects (CiA 301 §7.2.7): COB-ID 0x080 + node, 8 bytes: the emergency error
//! code (u16, little-endian), the error register (1001h), 5 manufacturer-specific bytes.
//! Error code 0x0000 ("error reset or no error") tells that the node's errors cleared.

/// An emergency message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Emergency {
    /// Emergency error code (CiA 301 table 21, profile codes of CiA 401).
    pub code: u16,
    /// The node's error register (1001h) at the time.
    pub register: u8,
    /// Manufacturer-specific bytes (the octarm node puts the channel number in byte 0).
    pub vendor: [u8; 5],
}

impl Emergency {
    /// The error code in words, see [`emcy_code_text`].
    #[must_use]
    pub fn text(&self) -> &'static str {
        emcy_code_text(self.code)
    }

    /// `true` for the "error reset / no error" message (code 0x0000).
    #[must_use]
    pub const fn is_reset(&self) -> bool {
        self.code == 0
    }
}

/// Error codes the octarm node sends (also in the general table below).
pub mod codes {
    /// No error / error reset.
    pub const NO_ERROR: u16 = 0x0000;
    /// Generic error.
    pub const GENERIC: u16 = 0x1000;
    /// Pressure (supply) out of range: "monitoring", device-specific subgroup.
    pub const DEVICE_HARDWARE: u16 = 0x5000;
    /// An output stage does not follow its command (stuck valve).
    pub const OUTPUT_STAGE: u16 = 0x2300;
    /// A sensor input stopped changing or is out of range.
    pub const INPUT_SENSOR: u16 = 0x5030;
    /// CAN overrun (objects lost).
    pub const CAN_OVERRUN: u16 = 0x8110;
    /// CAN in error passive mode.
    pub const CAN_ERROR_PASSIVE: u16 = 0x8120;
    /// Life guard or heartbeat error (the node's heartbeat consumer timed out).
    pub const HEARTBEAT: u16 = 0x8130;
    /// Recovered from bus off.
    pub const BUS_OFF_RECOVERED: u16 = 0x8140;
    /// PDO not processed due to length error.
    pub const PDO_LENGTH: u16 = 0x8210;
    /// RPDO timeout.
    pub const RPDO_TIMEOUT: u16 = 0x8250;
}

/// The emergency error code in words (CiA 301 table 21): the most specific entry known,
/// falling back to the code's group (high byte, then high nibble).
#[must_use]
pub fn emcy_code_text(code: u16) -> &'static str {
    match code {
        0x0000 => "error reset or no error",
        0x1000 => "generic error",
        0x2000 => "current",
        0x2100 => "current, device input side",
        0x2200 => "current inside the device",
        0x2300 => "current, device output side (output stage)",
        0x3000 => "voltage",
        0x3100 => "mains voltage",
        0x3200 => "voltage inside the device",
        0x3300 => "output voltage",
        0x4000 => "temperature",
        0x4100 => "ambient temperature",
        0x4200 => "device temperature",
        0x5000 => "device hardware",
        0x5030 => "device hardware: sensor input",
        0x6000 => "device software",
        0x6100 => "internal software",
        0x6200 => "user software",
        0x6300 => "data set",
        0x7000 => "additional modules",
        0x8000 => "monitoring",
        0x8100 => "communication",
        0x8110 => "CAN overrun (objects lost)",
        0x8120 => "CAN in error passive mode",
        0x8130 => "life guard error or heartbeat error",
        0x8140 => "recovered from bus off",
        0x8150 => "CAN-ID collision",
        0x8200 => "protocol error",
        0x8210 => "PDO not processed due to length error",
        0x8220 => "PDO length exceeded",
        0x8230 => "DAM MPDO not processed, destination object not available",
        0x8240 => "unexpected SYNC data length",
        0x8250 => "RPDO timeout",
        0x9000 => "external error",
        0xF000 => "additional functions",
        0xFF00 => "device specific",
        c if c & 0xFF00 != c => emcy_code_text(c & 0xFF00),
        c if c & 0xF000 != c => emcy_code_text(c & 0xF000),
        _ => "unknown error code",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_fall_back_to_the_group() {
        assert_eq!(
            emcy_code_text(0x8130),
            "life guard error or heartbeat error"
        );
        assert_eq!(emcy_code_text(0x8131), "communication");
        assert_eq!(
            emcy_code_text(0x2311),
            "current, device output side (output stage)"
        );
        assert_eq!(emcy_code_text(0x4321), "temperature");
        assert_eq!(emcy_code_text(0xA000), "unknown error code");
        assert_eq!(emcy_code_text(0xFF42), "device specific");
    }
}
