//! Link codec costs: parse + verify of a command through `CommandAcceptor` (the RCS's hot
//! path), and emit + sign of telemetry with 3 and 16 sections. Target: ≤ 1 µs each.
//!
//! Run: `cargo bench --bench link_codec`.

use std::hint::black_box;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use octarm::link::wire::{COMMAND_LEN, HELLO_LEN};
use octarm::link::{
    Command, CommandAcceptor, Key, MAX_DATAGRAM_LEN, MAX_SECTIONS, Mode, SectionTelemetry,
    Telemetry, TelemetryReceiver,
};

fn key() -> Key {
    Key::from_bytes(core::array::from_fn(|i| i as u8))
}

/// An RCS and OCU with an established session, and the OCU's next command datagram.
fn connected() -> (CommandAcceptor, TelemetryReceiver, [u8; COMMAND_LEN]) {
    let mut rcs = CommandAcceptor::new(&key(), 16).expect("rcs");
    let mut ocu = TelemetryReceiver::new(&key());
    let mut hello = [0u8; HELLO_LEN];
    ocu.hello([1; 16], 0, &mut hello).expect("hello");
    let welcome = rcs.on_hello(&hello, [2; 16]).expect("welcome");
    ocu.on_welcome(welcome.as_bytes())
        .expect("welcome accepted");
    let mut cmd = Command {
        mode: Mode::TunedSweep,
        stick_x: 0.3,
        stick_y: -0.7,
        active_sections: 0xFFFF,
        tuned_sections: 0x00F0,
        alpha: 0.8,
        max_curvature_rate_per_m_s: 2.0,
        max_length_rate_m_s: 0.05,
        ..Command::default()
    };
    let mut first = [0u8; COMMAND_LEN];
    ocu.emit_command(&mut cmd, &mut first).expect("emit");
    rcs.accept_command(&first)
        .expect("first command makes the session current");
    let mut next = [0u8; COMMAND_LEN];
    ocu.emit_command(&mut cmd, &mut next).expect("emit");
    (rcs, ocu, next)
}

fn telemetry(n: u8) -> Telemetry {
    let mut sections = [SectionTelemetry::default(); MAX_SECTIONS];
    for (i, s) in sections.iter_mut().enumerate() {
        let f = i as f32;
        *s = SectionTelemetry {
            length_m: 0.2 + 0.01 * f,
            signed_curvature_per_m: 1.0 - 0.1 * f,
            actuator_lengths_m: [0.2, 0.21, 0.19],
            pressures_kpa: [120.0, 80.0, 95.5],
            valve_commands: [0.4, 0.6, 0.5],
        };
    }
    Telemetry {
        section_count: n,
        sections,
        tip_m: [0.1, 0.2, 0.6],
        ..Telemetry::default()
    }
}

fn bench(c: &mut Criterion) {
    let (rcs, mut ocu, datagram) = connected();

    c.bench_function("command accept (parse+verify+session)", |b| {
        b.iter_batched(
            || rcs.clone(),
            |mut r| black_box(r.accept_command(black_box(&datagram))).map(|c| c.sequence),
            BatchSize::SmallInput,
        );
    });

    let mut out = [0u8; MAX_DATAGRAM_LEN];
    for n in [3u8, 16] {
        let mut rcs_tx = rcs.clone();
        let mut t = telemetry(n);
        c.bench_function(&format!("telemetry emit+sign ({n} sections)"), |b| {
            b.iter(|| black_box(rcs_tx.emit_telemetry(black_box(&mut t), &mut out)));
        });
    }

    // The OCU side, for completeness: accept 16-section telemetry.
    let mut rcs_tx = rcs.clone();
    let mut t = telemetry(16);
    let n = rcs_tx.emit_telemetry(&mut t, &mut out).expect("emit");
    let dgram = out[..n].to_vec();
    let ocu_fresh = ocu.clone();
    c.bench_function("telemetry accept (16 sections)", |b| {
        b.iter_batched(
            || ocu_fresh.clone(),
            |mut o| black_box(o.accept_telemetry(black_box(&dgram))).map(|t| t.sequence),
            BatchSize::SmallInput,
        );
    });
    // Reference: the HMAC alone over the signed part of a 16-section telemetry datagram.
    let auth = octarm::link::Authenticator::new(&key());
    let signed = &dgram[..dgram.len() - octarm::link::wire::TAG_LEN];
    c.bench_function("hmac tag only (823 bytes)", |b| {
        b.iter(|| black_box(auth.tag(black_box(signed))));
    });
    let mut cmd = Command::default();
    c.bench_function("command emit+sign", |b| {
        b.iter(|| black_box(ocu.emit_command(black_box(&mut cmd), &mut out)));
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
