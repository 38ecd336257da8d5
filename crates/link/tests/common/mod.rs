//! Shared generators and fixtures for the link crate's integration tests.
#![allow(dead_code)]

use link::{
    Command, CommandFlags, DiscTelemetry, FaultReason, Key, LinkStatus, LoopStats, MAX_DISCS,
    MAX_SECTIONS, Mode, PlantIo, RcsState, RejectReason, SectionTelemetry, SessionId, Telemetry,
};
use proptest::prelude::*;

/// The test-vector key: bytes 0x00..=0x1f.
pub fn vector_key() -> Key {
    Key::from_bytes(core::array::from_fn(|i| i as u8))
}

pub fn finite_f32() -> impl Strategy<Value = f32> + Clone {
    -1.0e6f32..1.0e6f32
}

pub fn non_negative_f32() -> impl Strategy<Value = f32> {
    prop_oneof![Just(0.0f32), 0.0f32..1.0e6f32]
}

pub fn unit_f32() -> impl Strategy<Value = f32> {
    prop_oneof![Just(-1.0f32), Just(1.0f32), Just(0.0f32), -1.0f32..=1.0f32]
}

pub fn mask() -> impl Strategy<Value = u32> {
    0u32..=0xFFFF
}

pub fn mode() -> impl Strategy<Value = Mode> {
    prop::sample::select(Mode::ALL.to_vec())
}

pub fn flags() -> impl Strategy<Value = CommandFlags> {
    any::<[bool; 4]>().prop_map(|[enable, estop, rearm, sweep_right]| CommandFlags {
        enable,
        estop,
        rearm,
        sweep_right,
    })
}

prop_compose! {
    pub fn command()(
        session in any::<[u8; 16]>(),
        sequence in any::<u64>(),
        sent_at_us in any::<u64>(),
        mode in mode(),
        stick_x in unit_f32(),
        stick_y in unit_f32(),
        masks in (mask(), mask(), mask()),
        direct_section in 0u8..16,
        alpha in non_negative_f32(),
        max_curvature_rate_per_m_s in non_negative_f32(),
        max_length_rate_m_s in non_negative_f32(),
        flags in flags(),
    ) -> Command {
        Command {
            session: SessionId(session),
            sequence,
            sent_at_us,
            mode,
            stick_x,
            stick_y,
            active_sections: masks.0,
            tuned_sections: masks.1,
            wrapping_sections: masks.2,
            direct_section,
            alpha,
            max_curvature_rate_per_m_s,
            max_length_rate_m_s,
            flags,
        }
    }
}

pub fn section(f: impl Strategy<Value = f32> + Clone) -> impl Strategy<Value = SectionTelemetry> {
    prop::collection::vec(f, 11).prop_map(|v| SectionTelemetry {
        length_m: v[0],
        signed_curvature_per_m: v[1],
        actuator_lengths_m: [v[2], v[3], v[4]],
        pressures_kpa: [v[5], v[6], v[7]],
        valve_commands: [v[8], v[9], v[10]],
    })
}

prop_compose! {
    /// A valid disc record (finite, radius > 0, penetrating ⊆ touching).
    pub fn disc()(
        centre in (finite_f32(), finite_f32()),
        radius_m in prop_oneof![Just(f32::MIN_POSITIVE), 1.0e-6f32..1.0e3],
        touching in mask(),
        pen in mask(),
        min_clearance_m in finite_f32(),
        wrap_rad in -20.0f32..20.0,
    ) -> DiscTelemetry {
        DiscTelemetry {
            centre_x_m: centre.0,
            centre_z_m: centre.1,
            radius_m,
            touching,
            penetrating: touching & pen,
            min_clearance_m,
            wrap_rad,
        }
    }
}

/// Telemetry whose float fields come from `f` (finite for equality tests, any bits for
/// byte-level tests).
pub fn telemetry_with(
    f: impl Strategy<Value = f32> + Clone + 'static,
) -> impl Strategy<Value = Telemetry> {
    let head = (
        any::<[u8; 16]>(),
        any::<[u64; 4]>(),
        prop::sample::select(RcsState::ALL.to_vec()),
        prop::sample::select(FaultReason::ALL.to_vec()),
        mode(),
        (any::<u32>(), any::<u32>(), any::<u32>()),
        any::<u8>(),
        (f.clone(), f.clone(), f.clone()),
        any::<[u32; 6]>(),
        (f.clone(), f.clone(), f.clone()),
        (
            any::<bool>(),
            any::<[u32; 8]>(),
            any::<[u32; RejectReason::COUNT]>(),
        ),
    );
    let secs = (1u8..=MAX_SECTIONS as u8).prop_flat_map(move |n| {
        (
            Just(n),
            prop::collection::vec(section(f.clone()), usize::from(n)),
        )
    });
    let discs = prop::collection::vec(disc(), 0..=MAX_DISCS);
    (head, secs, discs).prop_map(|(h, (n, secs), disc_list)| {
        let (session, times, state, fault, mode, masks, direct_section, rates, stats, tip, extra) =
            h;
        let (commands_late, io, reject_counts) = extra;
        let mut sections = [SectionTelemetry::default(); MAX_SECTIONS];
        sections[..secs.len()].copy_from_slice(&secs);
        let mut discs = [DiscTelemetry::default(); MAX_DISCS];
        discs[..disc_list.len()].copy_from_slice(&disc_list);
        // Disc masks name only sections of this arm.
        let in_arm = (1u32 << n) - 1;
        for d in &mut discs[..disc_list.len()] {
            d.touching &= in_arm;
            d.penetrating &= in_arm;
        }
        let actuators = (1u64 << (3 * u32::from(n))) - 1;
        Telemetry {
            session: SessionId(session),
            sequence: times[0],
            rcs_time_us: times[1],
            last_applied_command: times[2],
            echo_sent_at_us: times[3],
            state,
            fault,
            mode,
            active_sections: masks.0,
            tuned_sections: masks.1,
            wrapping_sections: masks.2,
            direct_section,
            alpha: rates.0,
            max_curvature_rate_per_m_s: rates.1,
            max_length_rate_m_s: rates.2,
            loop_stats: LoopStats {
                period_p50_us: stats[0],
                period_p99_us: stats[1],
                period_max_us: stats[2],
                overruns: stats[3],
                wake_latency_p99_us: stats[4],
            },
            rejected: stats[5],
            link_status: LinkStatus {
                commands_late,
                delayed: io[0],
                last_excess_delay_us: io[1],
                hellos_answered: io[2] ^ io[5],
                hellos_superseded: io[3] ^ io[6],
            },
            plant_io: PlantIo {
                valve_write_failures: io[2],
                sensor_read_failures: io[3],
                bus_rx_frames: io[4],
                bus_tx_frames: io[5],
                bus_timeouts: io[6],
                bus_errors: io[7],
            },
            reject_counts,
            sweep_right: commands_late ^ (io[0] % 2 == 1),
            estop_vents: io[1] % 2 == 1,
            loop_rate_hz: rates.0,
            sensor_invalid: (times[0] ^ times[3]) & actuators,
            tip_m: [tip.0, tip.1, tip.2],
            section_count: n,
            sections,
            disc_count: disc_list.len() as u8,
            discs,
        }
    })
}

/// A plausible still-stick command.
pub fn idle_command() -> Command {
    Command {
        mode: Mode::Direct,
        active_sections: 0b111,
        max_curvature_rate_per_m_s: 1.0,
        max_length_rate_m_s: 0.01,
        sequence: 1,
        ..Command::default()
    }
}
