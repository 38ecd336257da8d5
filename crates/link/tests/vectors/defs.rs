// Shared definitions of the test-vector messages (included by tests/vectors.rs).
use link::{
    Command, CommandFlags, DiscTelemetry, FaultReason, Hello, LinkStatus, LoopStats, MAX_DISCS,
    MAX_SECTIONS, Mode, PlantIo, RcsState, RejectReason, SectionTelemetry, SessionId, Telemetry,
    Welcome,
};

pub const NONCE: [u8; 16] = [
    0xa0, 0xa1, 0xa2, 0xa3, 0xa4, 0xa5, 0xa6, 0xa7, 0xa8, 0xa9, 0xaa, 0xab, 0xac, 0xad, 0xae, 0xaf,
];
pub const SESSION: SessionId = SessionId([
    0xc0, 0xc1, 0xc2, 0xc3, 0xc4, 0xc5, 0xc6, 0xc7, 0xc8, 0xc9, 0xca, 0xcb, 0xcc, 0xcd, 0xce, 0xcf,
]);

pub fn v1_hello() -> Hello {
    Hello {
        client_nonce: NONCE,
        client_time_us: 1_000_000,
    }
}

pub fn v2_welcome() -> Welcome {
    Welcome {
        client_nonce: NONCE,
        session: SESSION,
        section_count: 3,
    }
}

pub fn v3_command() -> Command {
    Command {
        session: SESSION,
        sequence: 1,
        sent_at_us: 1_020_000,
        mode: Mode::WrapAndPull,
        stick_x: 0.5,
        stick_y: -0.25,
        active_sections: 0b111,
        tuned_sections: 0b100,
        wrapping_sections: 0b110,
        direct_section: 2,
        alpha: 1.5,
        max_curvature_rate_per_m_s: 2.0,
        max_length_rate_m_s: 0.0625,
        flags: CommandFlags {
            enable: true,
            estop: false,
            rearm: false,
            sweep_right: false,
        },
    }
}

pub fn v4_command() -> Command {
    Command {
        session: SESSION,
        sequence: 2,
        sent_at_us: 1_040_000,
        mode: Mode::Direct,
        stick_x: -1.0,
        stick_y: 1.0,
        active_sections: 0x8001,
        tuned_sections: 0,
        wrapping_sections: 0,
        direct_section: 15,
        alpha: 0.0,
        max_curvature_rate_per_m_s: 0.5,
        max_length_rate_m_s: 0.0,
        flags: CommandFlags {
            enable: false,
            estop: true,
            rearm: true,
            sweep_right: true,
        },
    }
}

pub fn v5_telemetry() -> Telemetry {
    let mut sections = [SectionTelemetry::default(); MAX_SECTIONS];
    for (i, s) in sections.iter_mut().take(3).enumerate() {
        let f = i as f32;
        *s = SectionTelemetry {
            length_m: 0.25 + 0.0625 * f,
            signed_curvature_per_m: 2.0 - 2.0 * f,
            actuator_lengths_m: [0.25, 0.25 + 0.0625 * f, 0.3125],
            pressures_kpa: [100.0 + f, 150.5, 0.0],
            valve_commands: [0.5, 0.25, 1.0],
        };
    }
    Telemetry {
        session: SESSION,
        sequence: 7,
        rcs_time_us: 5_000_000,
        last_applied_command: 1,
        echo_sent_at_us: 1_020_000,
        state: RcsState::Moving,
        fault: FaultReason::None,
        mode: Mode::WrapAndPull,
        active_sections: 0b111,
        tuned_sections: 0b100,
        wrapping_sections: 0b110,
        direct_section: 2,
        alpha: 1.5,
        max_curvature_rate_per_m_s: 2.0,
        max_length_rate_m_s: 0.0625,
        loop_stats: LoopStats {
            period_p50_us: 2000,
            period_p99_us: 2150,
            period_max_us: 4800,
            overruns: 3,
            wake_latency_p99_us: 90,
        },
        rejected: 12,
        link_status: LinkStatus {
            commands_late: false,
            delayed: 2,
            last_excess_delay_us: 1_500,
            hellos_answered: 2,
            hellos_superseded: 1,
        },
        plant_io: PlantIo {
            valve_write_failures: 4,
            sensor_read_failures: 1,
            bus_rx_frames: 60_000,
            bus_tx_frames: 45_000,
            bus_timeouts: 2,
            bus_errors: 3,
        },
        // 10 bad tags + 2 replays = rejected.
        reject_counts: {
            let mut c = [0; RejectReason::COUNT];
            c[RejectReason::BadTag.index()] = 10;
            c[RejectReason::Replayed.index()] = 2;
            c
        },
        sweep_right: false,
        estop_vents: false,
        loop_rate_hz: 487.5,
        // Actuator 2 of section 2 (bit 8) has no valid reading.
        sensor_invalid: 0x100,
        tip_m: [0.125, -0.5, 0.75],
        section_count: 3,
        sections,
        // Disc 0: sections 1 and 2 touch, section 2 penetrates 2^-9 m deep, wrapped 1.5 rad;
        // disc 1: clear of the arm.
        disc_count: 2,
        discs: {
            let mut d = [DiscTelemetry::default(); MAX_DISCS];
            d[0] = DiscTelemetry {
                centre_x_m: 0.125,
                centre_z_m: 0.5,
                radius_m: 0.0625,
                touching: 0b110,
                penetrating: 0b100,
                min_clearance_m: -0.001_953_125,
                wrap_rad: 1.5,
            };
            d[1] = DiscTelemetry {
                centre_x_m: -0.25,
                centre_z_m: 0.375,
                radius_m: 0.03125,
                touching: 0,
                penetrating: 0,
                min_clearance_m: 0.125,
                wrap_rad: 0.0,
            };
            d
        },
    }
}

pub fn v6_telemetry() -> Telemetry {
    let mut sections = [SectionTelemetry::default(); MAX_SECTIONS];
    // The arm of the Welcome (v2): 3 sections, all alike.
    for s in sections.iter_mut().take(3) {
        *s = SectionTelemetry {
            length_m: 0.2,
            signed_curvature_per_m: f32::NAN,
            actuator_lengths_m: [0.2, 0.2, 0.2],
            pressures_kpa: [f32::NAN, f32::NAN, f32::NAN],
            valve_commands: [0.0, 0.0, 0.0],
        };
    }
    Telemetry {
        session: SESSION,
        sequence: 8,
        rcs_time_us: 5_600_000,
        last_applied_command: 2,
        echo_sent_at_us: 1_040_000,
        state: RcsState::Fault,
        fault: FaultReason::EStop,
        mode: Mode::Direct,
        active_sections: 1,
        tuned_sections: 0,
        wrapping_sections: 0,
        direct_section: 0,
        alpha: 0.0,
        max_curvature_rate_per_m_s: 0.5,
        max_length_rate_m_s: 0.0,
        loop_stats: LoopStats::default(),
        rejected: 0,
        link_status: LinkStatus {
            commands_late: true,
            delayed: 7,
            last_excess_delay_us: 150_000,
            hellos_answered: 1,
            hellos_superseded: 0,
        },
        plant_io: PlantIo::default(),
        reject_counts: [0; RejectReason::COUNT],
        sweep_right: true,
        estop_vents: true,
        loop_rate_hz: f32::NAN,
        sensor_invalid: 0,
        tip_m: [0.0, 0.0, 0.6],
        section_count: 3,
        sections,
        disc_count: 0,
        discs: [DiscTelemetry::default(); MAX_DISCS],
    }
}
