//! `Telemetry` (RCS → OCU): the robot's state, sent at 20–50 Hz to the address of the last
//! accepted command.
//!
//! | offset | size | field | type / unit |
//! |---|---|---|---|
//! | 6 | 16 | session | [`SessionId`] |
//! | 22 | 8 | sequence | u64, strictly increasing per RCS run |
//! | 30 | 8 | rcs_time_us | u64, µs, RCS monotonic clock |
//! | 38 | 8 | last_applied_command | u64, sequence of the last command applied |
//! | 46 | 8 | echo_sent_at_us | u64, that command's `sent_at_us` |
//! | 54 | 1 | state | [`RcsState`] code |
//! | 55 | 1 | fault | [`FaultReason`] code |
//! | 56 | 1 | mode | [`Mode`] code (in force) |
//! | 57 | 1 | direct_section | u8 |
//! | 58 | 4 | active_sections | u32 mask |
//! | 62 | 4 | tuned_sections | u32 mask |
//! | 66 | 4 | wrapping_sections | u32 mask |
//! | 70 | 4 | alpha | f32 |
//! | 74 | 4 | max_curvature_rate_per_m_s | f32, after the RCS's clamp |
//! | 78 | 4 | max_length_rate_m_s | f32, after the RCS's clamp |
//! | 82 | 4 | period_p50_us | u32 |
//! | 86 | 4 | period_p99_us | u32 |
//! | 90 | 4 | period_max_us | u32 |
//! | 94 | 4 | overruns | u32 |
//! | 98 | 4 | wake_latency_p99_us | u32 |
//! | 102 | 4 | rejected | u32, datagrams rejected so far (sum of `reject_counts`) |
//! | 106 | 1 | link_flags | bit 0: `commands_late`; bit 1: `sweep_right` in force; bit 2: `estop_vents`; other bits reserved (0) |
//! | 107 | 4 | delayed | u32, authentic commands dropped as late so far |
//! | 111 | 4 | last_excess_delay_us | u32, µs, lateness of the newest authentic command |
//! | 115 | 4 | valve_write_failures | u32, valve writes the plant refused so far |
//! | 119 | 4 | sensor_read_failures | u32, sensor reads the plant refused so far |
//! | 123 | 4 | bus_rx_frames | u32, frames the plant received from its bus (0: no bus) |
//! | 127 | 4 | bus_tx_frames | u32, frames the plant sent |
//! | 131 | 4 | bus_timeouts | u32, node timeouts on the bus |
//! | 135 | 4 | bus_errors | u32, node and bus errors |
//! | 139 | 68 | reject_counts | 17 × u32, per [`RejectReason`] in index order |
//! | 207 | 4 | loop_rate_hz | f32, Hz, ticks per second of RCS time in the last statistics window |
//! | 211 | 4 | hellos_answered | u32, Welcomes sent so far |
//! | 215 | 4 | hellos_superseded | u32, valid Hellos left unanswered for a later one of the same tick |
//! | 219 | 8 | sensor_invalid | u64 actuator mask, bit 3·i+j: no valid reading this tick |
//! | 227 | 12 | tip_m | 3 × f32, m, base frame |
//! | 239 | 1 | section_count n | u8, 1..=16 |
//! | 240 | 1 | disc_count d | u8, 0..=8 |
//! | 241 | 44·n | sections | n × [`SectionTelemetry`], base first |
//! | 241+44n | 28·d | discs | d × [`DiscTelemetry`], in arm-file order |
//! | 241+44n+28d | 16 | tag | |
//!
//! A section record (44 bytes, 11 × f32): `length_m`, `signed_curvature_per_m`,
//! `actuator_lengths_m[0..3]`, `pressures_kpa[0..3]`, `valve_commands[0..3]`.
//! Section and state floats are not range-checked (NaN means "not available"); enum codes,
//! `link_flags`, `sensor_invalid` (no bit at or beyond 3·n) and the disc records are: see
//! [`DiscTelemetry`] (its masks have no bit at or beyond n).

use crate::auth::Authenticator;
use crate::command::Mode;
use crate::error::{EmitError, RejectReason};
use crate::handshake::SessionId;
use crate::wire::{
    self, DISC_RECORD_LEN, MAX_DISCS, MAX_SECTIONS, MessageType, Reader, SECTION_RECORD_LEN,
    TELEMETRY_DISC_COUNT_OFFSET, TELEMETRY_SECTION_COUNT_OFFSET, Writer, check, telemetry_len,
};

/// What the RCS is doing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum RcsState {
    /// Not armed: valves closed/neutral, waiting for an operator.
    #[default]
    Idle = 0,
    /// Armed, enable not held: holding shape, ready to move.
    Armed = 1,
    /// Following operator commands.
    Moving = 2,
    /// Commands went stale: holding the last shape.
    Holding = 3,
    /// Stopped after a fault; needs a re-arm request.
    Fault = 4,
}

impl RcsState {
    /// Every state, in code order.
    pub const ALL: [RcsState; 5] = [
        RcsState::Idle,
        RcsState::Armed,
        RcsState::Moving,
        RcsState::Holding,
        RcsState::Fault,
    ];

    /// Decode a state code.
    pub const fn from_code(code: u8) -> Result<Self, RejectReason> {
        match code {
            0 => Ok(RcsState::Idle),
            1 => Ok(RcsState::Armed),
            2 => Ok(RcsState::Moving),
            3 => Ok(RcsState::Holding),
            4 => Ok(RcsState::Fault),
            _ => Err(RejectReason::UnknownState),
        }
    }

    /// The wire code.
    #[must_use]
    pub const fn code(self) -> u8 {
        self as u8
    }
}

/// Why the RCS is (or last was) in [`RcsState::Fault`]. Codes 7..=255 are reserved for
/// future versions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum FaultReason {
    /// No fault.
    #[default]
    None = 0,
    /// No fresh command for longer than the fault timeout (500 ms by default).
    LinkLost = 1,
    /// The plant (valves, sensors, bus) reported an error.
    PlantFault = 2,
    /// The operator pressed e-stop.
    EStop = 3,
    /// A measured shape or pressure left its limits.
    LimitViolation = 4,
    /// The OCU and RCS disagree about the arm (e.g. section count).
    ConfigMismatch = 5,
    /// Authentic commands keep arriving later than the RCS's delay bound (network delay
    /// grew, or the OCU's clock jumped): the OCU should start a new session.
    CommandsLate = 6,
    /// One actuator's sensor reading was invalid for too long or too often (missing,
    /// implausible, or disagreeing with the RCS's model); the RCS's status line and log
    /// name the actuator and the reason.
    SensorFault = 7,
    /// Not every actuator delivered a valid reading within the RCS's start-up timeout:
    /// the RCS never built a shape setpoint and left the valves untouched.
    SensorsAbsent = 8,
    /// The RCS's own clock or tick step broke its contract (went back, or a step longer
    /// than its bound).
    TimeStep = 9,
}

impl FaultReason {
    /// Every reason, in code order.
    pub const ALL: [FaultReason; 10] = [
        FaultReason::None,
        FaultReason::LinkLost,
        FaultReason::PlantFault,
        FaultReason::EStop,
        FaultReason::LimitViolation,
        FaultReason::ConfigMismatch,
        FaultReason::CommandsLate,
        FaultReason::SensorFault,
        FaultReason::SensorsAbsent,
        FaultReason::TimeStep,
    ];

    /// Decode a fault code.
    pub const fn from_code(code: u8) -> Result<Self, RejectReason> {
        match code {
            0 => Ok(FaultReason::None),
            1 => Ok(FaultReason::LinkLost),
            2 => Ok(FaultReason::PlantFault),
            3 => Ok(FaultReason::EStop),
            4 => Ok(FaultReason::LimitViolation),
            5 => Ok(FaultReason::ConfigMismatch),
            6 => Ok(FaultReason::CommandsLate),
            7 => Ok(FaultReason::SensorFault),
            8 => Ok(FaultReason::SensorsAbsent),
            9 => Ok(FaultReason::TimeStep),
            _ => Err(RejectReason::UnknownFault),
        }
    }

    /// The wire code.
    #[must_use]
    pub const fn code(self) -> u8 {
        self as u8
    }
}

/// One section's state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SectionTelemetry {
    /// Arc length s of the section, m.
    pub length_m: f32,
    /// Planar signed curvature, 1/m (> 0 bends right, toward +x).
    pub signed_curvature_per_m: f32,
    /// The three actuator lengths, m.
    pub actuator_lengths_m: [f32; 3],
    /// The three chamber pressures, kPa (NaN if not measured).
    pub pressures_kpa: [f32; 3],
    /// The three valve commands, 0..1.
    pub valve_commands: [f32; 3],
}

impl SectionTelemetry {
    /// The 11 floats in wire order.
    fn to_array(self) -> [f32; 11] {
        let [a0, a1, a2] = self.actuator_lengths_m;
        let [p0, p1, p2] = self.pressures_kpa;
        let [v0, v1, v2] = self.valve_commands;
        [
            self.length_m,
            self.signed_curvature_per_m,
            a0,
            a1,
            a2,
            p0,
            p1,
            p2,
            v0,
            v1,
            v2,
        ]
    }

    fn write(&self, w: &mut Writer<'_>) {
        // One fixed-size record, so the per-float work has no bounds checks.
        let mut rec = [0u8; SECTION_RECORD_LEN];
        for (dst, v) in rec.chunks_exact_mut(4).zip(self.to_array()) {
            dst.copy_from_slice(&v.to_le_bytes());
        }
        w.bytes(&rec);
    }

    fn read(r: &mut Reader<'_>) -> Result<Self, RejectReason> {
        let rec: [u8; SECTION_RECORD_LEN] = r.array()?;
        let mut v = [0f32; 11];
        for (dst, src) in v.iter_mut().zip(rec.chunks_exact(4)) {
            *dst = f32::from_le_bytes([src[0], src[1], src[2], src[3]]);
        }
        Ok(Self {
            length_m: v[0],
            signed_curvature_per_m: v[1],
            actuator_lengths_m: [v[2], v[3], v[4]],
            pressures_kpa: [v[5], v[6], v[7]],
            valve_commands: [v[8], v[9], v[10]],
        })
    }
}

/// One disc in the arm's bend plane and the measured shape's contact with it
/// (`docs/grasp.md`). Wire record, 28 bytes in this order:
///
/// | offset | size | field | type / unit, valid range |
/// |---|---|---|---|
/// | 0 | 4 | `centre_x_m` | f32, m, finite |
/// | 4 | 4 | `centre_z_m` | f32, m, finite |
/// | 8 | 4 | `radius_m` | f32, m, finite, > 0 |
/// | 12 | 4 | `touching` | u32 section mask, no bit at or beyond the section count n |
/// | 16 | 4 | `penetrating` | u32 section mask, no bit at or beyond n, a subset of `touching` |
/// | 20 | 4 | `min_clearance_m` | f32, m, finite (< 0: penetrating that deep) |
/// | 24 | 4 | `wrap_rad` | f32, rad, finite, signed |
///
/// A record breaking a rule is rejected (`NonFinite` for a NaN or infinity, `OutOfRange`
/// otherwise), on parse and on emit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DiscTelemetry {
    /// Disc centre x, m (+x is the arm's right).
    pub centre_x_m: f32,
    /// Disc centre z, m (+z is along the straight arm).
    pub centre_z_m: f32,
    /// Disc radius, m.
    pub radius_m: f32,
    /// Bit `i`: section `i` touches the disc (clearance within the RCS's tolerance).
    pub touching: u32,
    /// Bit `i`: section `i` penetrates the disc (deeper than the tolerance).
    pub penetrating: u32,
    /// The smallest clearance of any section to the disc's rim, m.
    pub min_clearance_m: f32,
    /// The signed angle of backbone wrapped around the disc, rad.
    pub wrap_rad: f32,
}

impl DiscTelemetry {
    /// Checks the record's rules (the table above) for an arm of `section_count`
    /// sections: no mask bit at or beyond it.
    pub fn check(&self, section_count: u8) -> Result<(), RejectReason> {
        check::finite(self.centre_x_m)?;
        check::finite(self.centre_z_m)?;
        check::positive(self.radius_m)?;
        check::section_mask_of(self.touching, section_count)?;
        check::section_mask_of(self.penetrating, section_count)?;
        if self.penetrating & !self.touching != 0 {
            return Err(RejectReason::OutOfRange);
        }
        check::finite(self.min_clearance_m)?;
        check::finite(self.wrap_rad)?;
        Ok(())
    }

    fn write(&self, w: &mut Writer<'_>) {
        w.f32(self.centre_x_m);
        w.f32(self.centre_z_m);
        w.f32(self.radius_m);
        w.u32(self.touching);
        w.u32(self.penetrating);
        w.f32(self.min_clearance_m);
        w.f32(self.wrap_rad);
    }

    fn read(r: &mut Reader<'_>, section_count: u8) -> Result<Self, RejectReason> {
        let d = Self {
            centre_x_m: r.f32()?,
            centre_z_m: r.f32()?,
            radius_m: r.f32()?,
            touching: r.u32()?,
            penetrating: r.u32()?,
            min_clearance_m: r.f32()?,
            wrap_rad: r.f32()?,
        };
        d.check(section_count)?;
        Ok(d)
    }
}

// The record table above and the length constant must agree.
const _: () = assert!(DISC_RECORD_LEN == 7 * 4);

/// The RCS control loop's timing statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct LoopStats {
    /// Median loop period, µs.
    pub period_p50_us: u32,
    /// 99th percentile loop period, µs.
    pub period_p99_us: u32,
    /// Longest loop period, µs.
    pub period_max_us: u32,
    /// Loop iterations that missed their deadline.
    pub overruns: u32,
    /// 99th percentile wake-up latency, µs.
    pub wake_latency_p99_us: u32,
}

/// The state of the command stream as the RCS sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct LinkStatus {
    /// The newest authentic command of the current session arrived later than the RCS's
    /// delay bound and was not used (the OCU should start a new session).
    pub commands_late: bool,
    /// Authentic commands dropped as late so far (not in `rejected`).
    pub delayed: u32,
    /// How much later than the session's best one-way delay the newest authentic command
    /// arrived, µs (saturating).
    pub last_excess_delay_us: u32,
    /// Welcomes the RCS sent so far (one per answered Hello).
    pub hellos_answered: u32,
    /// Valid Hellos the RCS did not answer because a later valid Hello was read in the same
    /// tick and replaced the pending session they would have been offered.
    pub hellos_superseded: u32,
}

/// Plant input/output failures the RCS counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct PlantIo {
    /// Valve writes the plant refused so far.
    pub valve_write_failures: u32,
    /// Sensor reads the plant refused so far.
    pub sensor_read_failures: u32,
    /// Frames the plant received from its bus so far (0 for a plant without one).
    pub bus_rx_frames: u32,
    /// Frames the plant sent on its bus so far.
    pub bus_tx_frames: u32,
    /// Node timeouts on the bus so far (heartbeat or sensor data missing).
    pub bus_timeouts: u32,
    /// Node and bus errors so far (emergencies, restarts, bus-off, error-passive, …).
    pub bus_errors: u32,
}

/// Bit of `link_flags`: [`LinkStatus::commands_late`].
const LINK_FLAG_COMMANDS_LATE: u8 = 0x01;
/// Bit of `link_flags`: [`Telemetry::sweep_right`].
const LINK_FLAG_SWEEP_RIGHT: u8 = 0x02;
/// Bit of `link_flags`: [`Telemetry::estop_vents`].
const LINK_FLAG_ESTOP_VENTS: u8 = 0x04;
/// Every defined bit of `link_flags`.
const LINK_FLAGS_DEFINED: u8 =
    LINK_FLAG_COMMANDS_LATE | LINK_FLAG_SWEEP_RIGHT | LINK_FLAG_ESTOP_VENTS;

/// One telemetry message.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Telemetry {
    /// The session of the OCU this is sent to.
    pub session: SessionId,
    /// Strictly increasing.
    pub sequence: u64,
    /// The RCS clock, µs.
    pub rcs_time_us: u64,
    /// Sequence of the last command the loop applied.
    pub last_applied_command: u64,
    /// `sent_at_us` of that command (the OCU subtracts it from its own clock for RTT).
    pub echo_sent_at_us: u64,
    /// RCS state.
    pub state: RcsState,
    /// Fault reason (`None` unless in or recovering from fault).
    pub fault: FaultReason,
    /// Mode in force.
    pub mode: Mode,
    /// Active-section mask in force.
    pub active_sections: u32,
    /// Tuned-section mask in force.
    pub tuned_sections: u32,
    /// Wrapping-section mask in force.
    pub wrapping_sections: u32,
    /// Direct-mode section in force.
    pub direct_section: u8,
    /// Alpha in force.
    pub alpha: f32,
    /// Curvature rate limit in force (after clamping to the RCS cap), 1/(m·s).
    pub max_curvature_rate_per_m_s: f32,
    /// Length rate limit in force (after clamping to the RCS cap), m/s.
    pub max_length_rate_m_s: f32,
    /// Loop timing.
    pub loop_stats: LoopStats,
    /// Total datagrams the RCS rejected (all reasons; = sum of `reject_counts`).
    pub rejected: u32,
    /// The command stream as the RCS sees it.
    pub link_status: LinkStatus,
    /// Plant I/O failures.
    pub plant_io: PlantIo,
    /// Rejected datagrams per reason, indexed by [`RejectReason::index`].
    pub reject_counts: [u32; RejectReason::COUNT],
    /// The tuned sweep curves right (in force; the default, left, is `false`).
    pub sweep_right: bool,
    /// The RCS's configured e-stop action is `vent` (every valve 0 while in Fault/EStop);
    /// `false`: `hold` (the shape stays under control).
    pub estop_vents: bool,
    /// Ticks the control loop ran per second of RCS time over its last statistics window
    /// (NaN: not available yet).
    pub loop_rate_hz: f32,
    /// Bit `3·i + j`: actuator `j` of section `i` has no valid reading this tick (a refused
    /// read or a dropout; the RCS holds its last valid value). No bit at or beyond `3·n`.
    pub sensor_invalid: u64,
    /// Tip position in the base frame, m.
    pub tip_m: [f32; 3],
    /// Number of valid entries in `sections` (1..=16); only those go on the wire.
    pub section_count: u8,
    /// Per-section state, base first; entries at and beyond `section_count` are ignored on
    /// emit and zero after parse.
    pub sections: [SectionTelemetry; MAX_SECTIONS],
    /// Number of valid entries in `discs` (0..=8); only those go on the wire.
    pub disc_count: u8,
    /// The arm's discs and the contact with each, in arm-file order; entries at and beyond
    /// `disc_count` are ignored on emit and zero after parse.
    pub discs: [DiscTelemetry; MAX_DISCS],
}

impl Telemetry {
    /// The valid sections, `&sections[..section_count]` (empty if the count is invalid).
    #[must_use]
    pub fn active_section_slice(&self) -> &[SectionTelemetry] {
        self.sections
            .get(..usize::from(self.section_count))
            .unwrap_or(&[])
    }

    /// The valid discs, `&discs[..disc_count]` (empty if the count is invalid).
    #[must_use]
    pub fn active_disc_slice(&self) -> &[DiscTelemetry] {
        self.discs
            .get(..usize::from(self.disc_count))
            .unwrap_or(&[])
    }

    /// Datagram length for this message.
    #[must_use]
    pub fn wire_len(&self) -> usize {
        telemetry_len(
            usize::from(self.section_count),
            usize::from(self.disc_count),
        )
    }

    /// Sign and write into `out`; returns the length
    /// (`telemetry_len(section_count, disc_count)`).
    pub fn emit(&self, auth: &Authenticator, out: &mut [u8]) -> Result<usize, EmitError> {
        check::section_count(self.section_count).map_err(EmitError::InvalidField)?;
        check::disc_count(self.disc_count).map_err(EmitError::InvalidField)?;
        let sections = self.active_section_slice();
        let discs = self.active_disc_slice();
        check::actuator_mask_of(self.sensor_invalid, self.section_count)
            .map_err(EmitError::InvalidField)?;
        for d in discs {
            d.check(self.section_count)
                .map_err(EmitError::InvalidField)?;
        }
        wire::seal(out, self.wire_len(), MessageType::Telemetry, auth, |w| {
            w.bytes(&self.session.0);
            w.u64(self.sequence);
            w.u64(self.rcs_time_us);
            w.u64(self.last_applied_command);
            w.u64(self.echo_sent_at_us);
            w.u8(self.state.code());
            w.u8(self.fault.code());
            w.u8(self.mode.code());
            w.u8(self.direct_section);
            w.u32(self.active_sections);
            w.u32(self.tuned_sections);
            w.u32(self.wrapping_sections);
            w.f32(self.alpha);
            w.f32(self.max_curvature_rate_per_m_s);
            w.f32(self.max_length_rate_m_s);
            let s = &self.loop_stats;
            w.u32(s.period_p50_us);
            w.u32(s.period_p99_us);
            w.u32(s.period_max_us);
            w.u32(s.overruns);
            w.u32(s.wake_latency_p99_us);
            w.u32(self.rejected);
            let l = &self.link_status;
            let late = if l.commands_late {
                LINK_FLAG_COMMANDS_LATE
            } else {
                0
            };
            let right = if self.sweep_right {
                LINK_FLAG_SWEEP_RIGHT
            } else {
                0
            };
            let vents = if self.estop_vents {
                LINK_FLAG_ESTOP_VENTS
            } else {
                0
            };
            w.u8(late | right | vents);
            w.u32(l.delayed);
            w.u32(l.last_excess_delay_us);
            w.u32(self.plant_io.valve_write_failures);
            w.u32(self.plant_io.sensor_read_failures);
            w.u32(self.plant_io.bus_rx_frames);
            w.u32(self.plant_io.bus_tx_frames);
            w.u32(self.plant_io.bus_timeouts);
            w.u32(self.plant_io.bus_errors);
            for c in self.reject_counts {
                w.u32(c);
            }
            w.f32(self.loop_rate_hz);
            w.u32(l.hellos_answered);
            w.u32(l.hellos_superseded);
            w.u64(self.sensor_invalid);
            for v in self.tip_m {
                w.f32(v);
            }
            w.u8(self.section_count);
            w.u8(self.disc_count);
            for s in sections {
                s.write(w);
            }
            for d in discs {
                d.write(w);
            }
        })
    }

    /// Check length (against the section and disc count bytes), header and tag, then
    /// decode. Does not check session or sequence: that is
    /// [`crate::session::TelemetryReceiver`]'s job.
    pub fn parse(datagram: &[u8], auth: &Authenticator) -> Result<Self, RejectReason> {
        let expected = |d: &[u8]| {
            let n = check::section_count(*d.get(TELEMETRY_SECTION_COUNT_OFFSET)?).ok()?;
            let k = check::disc_count(*d.get(TELEMETRY_DISC_COUNT_OFFSET)?).ok()?;
            Some(telemetry_len(usize::from(n), usize::from(k)))
        };
        let mut r = wire::open(datagram, MessageType::Telemetry, expected, auth)?;
        let flags_byte;
        let t_hellos;
        let mut t = Telemetry {
            session: SessionId(r.array()?),
            sequence: r.u64()?,
            rcs_time_us: r.u64()?,
            last_applied_command: r.u64()?,
            echo_sent_at_us: r.u64()?,
            state: RcsState::from_code(r.u8()?)?,
            fault: FaultReason::from_code(r.u8()?)?,
            mode: Mode::from_code(r.u8()?)?,
            direct_section: r.u8()?,
            active_sections: r.u32()?,
            tuned_sections: r.u32()?,
            wrapping_sections: r.u32()?,
            alpha: r.f32()?,
            max_curvature_rate_per_m_s: r.f32()?,
            max_length_rate_m_s: r.f32()?,
            loop_stats: LoopStats {
                period_p50_us: r.u32()?,
                period_p99_us: r.u32()?,
                period_max_us: r.u32()?,
                overruns: r.u32()?,
                wake_latency_p99_us: r.u32()?,
            },
            rejected: r.u32()?,
            link_status: {
                let flags = r.u8()?;
                if flags & !LINK_FLAGS_DEFINED != 0 {
                    return Err(RejectReason::ReservedBits);
                }
                flags_byte = flags;
                LinkStatus {
                    commands_late: flags & LINK_FLAG_COMMANDS_LATE != 0,
                    delayed: r.u32()?,
                    last_excess_delay_us: r.u32()?,
                    // Read after the reject counts, below.
                    hellos_answered: 0,
                    hellos_superseded: 0,
                }
            },
            plant_io: PlantIo {
                valve_write_failures: r.u32()?,
                sensor_read_failures: r.u32()?,
                bus_rx_frames: r.u32()?,
                bus_tx_frames: r.u32()?,
                bus_timeouts: r.u32()?,
                bus_errors: r.u32()?,
            },
            reject_counts: {
                let mut c = [0u32; RejectReason::COUNT];
                for slot in &mut c {
                    *slot = r.u32()?;
                }
                c
            },
            loop_rate_hz: r.f32()?,
            sensor_invalid: {
                t_hellos = [r.u32()?, r.u32()?];
                r.u64()?
            },
            tip_m: [r.f32()?, r.f32()?, r.f32()?],
            section_count: check::section_count(r.u8()?)?,
            disc_count: check::disc_count(r.u8()?)?,
            sections: [SectionTelemetry::default(); MAX_SECTIONS],
            discs: [DiscTelemetry::default(); MAX_DISCS],
            sweep_right: flags_byte & LINK_FLAG_SWEEP_RIGHT != 0,
            estop_vents: flags_byte & LINK_FLAG_ESTOP_VENTS != 0,
        };
        [
            t.link_status.hellos_answered,
            t.link_status.hellos_superseded,
        ] = t_hellos;
        check::actuator_mask_of(t.sensor_invalid, t.section_count)?;
        for i in 0..usize::from(t.section_count) {
            let s = SectionTelemetry::read(&mut r)?;
            if let Some(slot) = t.sections.get_mut(i) {
                *slot = s;
            }
        }
        for i in 0..usize::from(t.disc_count) {
            let d = DiscTelemetry::read(&mut r, t.section_count)?;
            if let Some(slot) = t.discs.get_mut(i) {
                *slot = d;
            }
        }
        Ok(t)
    }
}
