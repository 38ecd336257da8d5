//! The telemetry datagram's contents, filled from the core each telemetry tick without
//! allocating: state and fault in their wire form, link and plant counters, loop figures,
//! the measured shape and the discs' contact.

use link::{DiscTelemetry, FaultReason, RcsState, SectionTelemetry, Telemetry};
use octarm_kin::forward;

use crate::core::Core;
use crate::net::LinkCounters;
use crate::plant::Plant;
use crate::records::sat_u32;
use crate::state::{Fault, State};
use crate::timing::StatsSnapshot;

/// Wire state of a [`State`].
#[must_use]
pub fn wire_state(s: State) -> RcsState {
    match s {
        State::Idle => RcsState::Idle,
        State::Armed => RcsState::Armed,
        State::Moving => RcsState::Moving,
        State::Holding => RcsState::Holding,
        State::Fault => RcsState::Fault,
    }
}

/// Wire fault of a [`Fault`].
#[must_use]
pub fn wire_fault(f: Fault) -> FaultReason {
    match f {
        Fault::None => FaultReason::None,
        Fault::LinkLost => FaultReason::LinkLost,
        Fault::CommandsLate => FaultReason::CommandsLate,
        Fault::Plant(_) | Fault::ValveWrites(_) | Fault::ValveWriteRate { .. } => {
            FaultReason::PlantFault
        }
        Fault::Sensor { .. } | Fault::SensorRate { .. } => FaultReason::SensorFault,
        Fault::SensorsAbsent { .. } => FaultReason::SensorsAbsent,
        Fault::TimeStep(_) => FaultReason::TimeStep,
        Fault::EStop => FaultReason::EStop,
    }
}

/// The low `bits` bits set (at most 64).
fn mask_of(bits: usize) -> u64 {
    if bits >= 64 {
        u64::MAX
    } else {
        (1u64 << bits) - 1
    }
}

/// Fills the telemetry message from the core's state (no allocation).
pub fn fill_telemetry<P: Plant>(
    t: &mut Telemetry,
    core: &Core<P>,
    now_us: u64,
    stats: &StatsSnapshot,
    link: &LinkCounters,
) {
    t.rcs_time_us = now_us;
    t.link_status = link::LinkStatus {
        commands_late: link.commands_late,
        delayed: link.delayed,
        last_excess_delay_us: sat_u32(link.last_excess_delay_us),
        hellos_answered: link.hellos_answered,
        hellos_superseded: link.hellos_superseded,
    };
    t.estop_vents = core.estop_action() == crate::config::EstopAction::Vent;
    // NaN (not available) until the loop has run a tick.
    t.loop_rate_hz = if stats.ticks == 0 {
        f32::NAN
    } else {
        stats.rate_hz as f32
    };
    t.reject_counts = link.reject_counts;
    let p = core.plant_counters();
    let bus = core.plant().io_totals();
    t.plant_io = link::PlantIo {
        valve_write_failures: sat_u32(p.write_failures),
        sensor_read_failures: sat_u32(p.read_failures),
        bus_rx_frames: sat_u32(bus.rx_frames),
        bus_tx_frames: sat_u32(bus.tx_frames),
        bus_timeouts: sat_u32(bus.timeouts),
        bus_errors: sat_u32(bus.errors),
    };
    t.state = wire_state(core.state());
    t.fault = wire_fault(core.fault());
    // The last used command of the session this telemetry goes to (§4.4): 0 until that
    // session's first command is used (a late one never is).
    match core.command() {
        Some(c) if Some(c.session) == link.session => {
            t.last_applied_command = c.sequence;
            t.echo_sent_at_us = c.sent_at_us;
        }
        _ => {
            t.last_applied_command = 0;
            t.echo_sent_at_us = 0;
        }
    }
    if let Some(c) = core.command() {
        t.mode = c.mode;
    }
    let input = core.input();
    t.active_sections = input.active.bits();
    t.tuned_sections = input.tuned.bits();
    t.wrapping_sections = input.wrapping.bits();
    t.direct_section = input.direct_section;
    t.alpha = input.alpha as f32;
    t.max_curvature_rate_per_m_s = input.speeds.curvature_rate_per_m_s as f32;
    t.max_length_rate_m_s = input.speeds.length_rate_m_s as f32;
    t.sweep_right = input.sweep_side == octarm_kin::Side::Right;
    t.loop_stats = link::LoopStats {
        period_p50_us: sat_u32(stats.period_p50_us),
        period_p99_us: sat_u32(stats.period_p99_us),
        period_max_us: sat_u32(stats.period_max_us),
        overruns: sat_u32(stats.overruns),
        wake_latency_p99_us: sat_u32(stats.wake_p99_us),
    };
    t.rejected = link.rejected;
    let measured = core.measured();
    let tip = forward::tip_pose(measured)
        .map(|p| p.translation.vector)
        .ok();
    t.tip_m = tip.map_or([f32::NAN; 3], |v| [v[0] as f32, v[1] as f32, v[2] as f32]);
    let n = measured.len().min(link::MAX_SECTIONS);
    t.section_count = n as u8;
    // The state estimate, not the raw readings (those stay in the log).
    let (r, v) = (core.estimates(), core.valves());
    // Bit 3·i + j: actuator j of section i has no valid reading this tick (missing,
    // implausible or disagreeing with the model: docs/sensing.md).
    t.sensor_invalid = !core.sensors().valid_mask() & mask_of(3 * n);
    for (i, s) in t.sections.iter_mut().take(n).enumerate() {
        let a = |j: usize| 3 * i + j;
        *s = SectionTelemetry {
            length_m: measured[i].length_m as f32,
            signed_curvature_per_m: measured[i].signed_curvature_per_m as f32,
            actuator_lengths_m: [0, 1, 2].map(|j| r[a(j)].length_m as f32),
            pressures_kpa: [0, 1, 2].map(|j| r[a(j)].pressure_kpa as f32),
            valve_commands: [0, 1, 2].map(|j| v[a(j)] as f32),
        };
    }
    fill_contacts(t, core);
}

// The arm file allows no more discs than one telemetry message carries.
const _: () = assert!(crate::config::MAX_DISCS <= link::MAX_DISCS);

/// A finite f64 as the nearest finite f32 (saturating, so a disc far away in f64 does not
/// become an infinity the receiver would reject); NaN, which the core never produces, as 0.
fn finite_f32(v: f64) -> f32 {
    if v.is_nan() {
        0.0
    } else {
        v.clamp(-f64::from(f32::MAX), f64::from(f32::MAX)) as f32
    }
}

/// The discs and this tick's contact with each, in the form telemetry checks: finite,
/// radius > 0 even after rounding to f32, penetrating ⊆ touching, 16-bit masks.
fn fill_contacts<P: Plant>(t: &mut Telemetry, core: &Core<P>) {
    const MASK: u32 = (1 << link::MAX_SECTIONS) - 1;
    t.disc_count = 0;
    for (slot, (disc, c)) in t
        .discs
        .iter_mut()
        .zip(core.discs().iter().zip(core.contacts()))
    {
        let touching = c.touching & MASK;
        *slot = DiscTelemetry {
            centre_x_m: finite_f32(disc.centre_x_m),
            centre_z_m: finite_f32(disc.centre_z_m),
            radius_m: finite_f32(disc.radius_m).max(f32::MIN_POSITIVE),
            touching,
            penetrating: c.penetrating & touching,
            min_clearance_m: finite_f32(c.min_clearance_m),
            wrap_rad: finite_f32(c.wrap_rad),
        };
        t.disc_count += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::finite_f32;

    #[test]
    fn contact_figures_reach_telemetry_finite() {
        assert_eq!(finite_f32(0.25), 0.25);
        assert_eq!(finite_f32(1e300), f32::MAX);
        assert_eq!(finite_f32(-1e300), -f32::MAX);
        assert_eq!(finite_f32(f64::NAN), 0.0);
    }
}
