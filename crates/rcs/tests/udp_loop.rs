//! The real loop (real clock, real UDP on loopback) driven by a test OCU speaking the
//! link protocol. Assertions are on behaviour, with generous waits: the machine may lose
//! the CPU for tens of milliseconds at any time.

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use link::{
    Command, CommandFlags, FaultReason, Key, MAX_DATAGRAM_LEN, Mode, RcsState, Telemetry,
    TelemetryReceiver,
};
use rcs::config::RcsConfig;
use rcs::run::{RcsHandle, RunOptions, RunSummary, plant_from_config, prepare};

struct Rcs {
    handle: RcsHandle,
    key: Key,
    _dir: tempfile::TempDir,
}

fn start(log: bool) -> Rcs {
    start_with_discs(log, Vec::new())
}

fn start_with_discs(log: bool, discs: Vec<octarm_kin::contact::Disc>) -> Rcs {
    start_with(log, discs, None)
}

/// The real loop over the emulated plant wrapped in the fault injector with `plan`.
fn start_faulty(plan: rcs::plant::faulty::FaultPlan) -> Rcs {
    start_with(false, Vec::new(), Some(plan))
}

fn start_with(
    log: bool,
    discs: Vec<octarm_kin::contact::Disc>,
    plan: Option<rcs::plant::faulty::FaultPlan>,
) -> Rcs {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = RcsConfig::builtin().expect("valid");
    cfg.arm.discs = discs;
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.path().join("link.key"));
    cfg.log.dir = dir.path().join("logs");
    cfg.log.enabled = log;
    cfg.loop_.baseline_s = 0.0;
    cfg.loop_.status_interval_s = 0.5;
    let mut plant = plant_from_config(&cfg).expect("plant");
    if let Some(plan) = plan {
        plant = Box::new(rcs::plant::faulty::FaultyPlant::new(plant, plan, 3));
    }
    let prepared = prepare(cfg, plant).expect("prepare");
    assert!(prepared.key().created, "first run makes the key");
    let key = link::keyfile::load(&prepared.key().path).expect("key is loadable by the OCU side");
    let handle = prepared
        .spawn(Arc::new(AtomicBool::new(false)), RunOptions::default())
        .expect("spawn");
    Rcs {
        handle,
        key,
        _dir: dir,
    }
}

struct Ocu {
    sock: UdpSocket,
    rcs: SocketAddr,
    link: TelemetryReceiver,
    buf: [u8; MAX_DATAGRAM_LEN],
    latest: Option<Telemetry>,
    /// Origin of the send timestamps (`sent_at_us`, a monotonic clock, as the real OCU).
    t0: Instant,
    /// Hellos sent so far.
    hellos: u32,
}

impl Ocu {
    fn connect(rcs: SocketAddr, key: &Key) -> Self {
        let sock = UdpSocket::bind("127.0.0.1:0").expect("bind");
        sock.set_read_timeout(Some(Duration::from_millis(20)))
            .expect("timeout");
        let mut o = Self {
            sock,
            rcs,
            link: TelemetryReceiver::new(key),
            buf: [0; MAX_DATAGRAM_LEN],
            latest: None,
            t0: Instant::now(),
            hellos: 0,
        };
        let deadline = Instant::now() + Duration::from_secs(5);
        while o.link.session().is_none() {
            assert!(Instant::now() < deadline, "no Welcome from the RCS");
            let n = o.link.hello([7; 16], 1, &mut o.buf).expect("hello");
            o.sock.send_to(&o.buf[..n], rcs).expect("send");
            o.hellos += 1;
            o.pump();
        }
        o
    }

    /// Reads whatever arrived; keeps the newest telemetry.
    fn pump(&mut self) {
        let mut b = [0u8; MAX_DATAGRAM_LEN];
        while let Ok((n, _)) = self.sock.recv_from(&mut b) {
            if let Ok(link::Outbound::Telemetry(t)) = self.link.handle(&b[..n]) {
                self.latest = Some(t);
            }
            self.sock.set_nonblocking(true).expect("nb");
        }
        self.sock.set_nonblocking(false).expect("blocking");
    }

    /// Stamps (`sent_at_us` = now) and signs; returns the datagram and its sequence
    /// without sending it.
    fn sign(&mut self, mut c: Command) -> (Vec<u8>, u64) {
        c.sent_at_us = u64::try_from(self.t0.elapsed().as_micros()).expect("fits") + 1;
        let n = self.link.emit_command(&mut c, &mut self.buf).expect("emit");
        (self.buf[..n].to_vec(), c.sequence)
    }

    /// Stamps, signs and sends; returns the datagram.
    fn send(&mut self, c: Command) -> Vec<u8> {
        let (d, _) = self.sign(c);
        self.send_raw(&d);
        d
    }

    fn send_raw(&self, bytes: &[u8]) {
        self.sock.send_to(bytes, self.rcs).expect("send");
    }

    /// Sends `c` at ~50 Hz until the telemetry satisfies `pred` (or `timeout`).
    fn drive_until(
        &mut self,
        c: Option<Command>,
        timeout: Duration,
        pred: impl Fn(&Telemetry) -> bool,
    ) -> Telemetry {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(c) = c {
                self.send(c);
            }
            self.pump();
            if let Some(t) = self.latest.filter(|t| pred(t)) {
                return t;
            }
            assert!(
                Instant::now() < deadline,
                "condition not reached; last telemetry {:?}",
                self.latest.map(|t| (t.state, t.fault))
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Sends `c` at ~50 Hz for `d`.
    fn drive_for(&mut self, c: Command, d: Duration) {
        let end = Instant::now() + d;
        while Instant::now() < end {
            self.send(c);
            self.pump();
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

fn cmd(x: f32, y: f32, enable: bool) -> Command {
    Command {
        mode: Mode::Direct,
        stick_x: x,
        stick_y: y,
        active_sections: 0b111,
        direct_section: 2,
        alpha: 1.0,
        max_curvature_rate_per_m_s: 50.0,
        max_length_rate_m_s: 1.0,
        flags: CommandFlags {
            enable,
            ..CommandFlags::default()
        },
        ..Command::default()
    }
}

const WAIT: Duration = Duration::from_secs(5);

#[test]
fn commands_move_the_arm_and_the_log_has_every_channel() {
    let rcs = start(true);
    let mut ocu = Ocu::connect(rcs.handle.local_addr, &rcs.key);
    let t = ocu.drive_until(Some(cmd(0.0, 0.0, false)), WAIT, |t| {
        t.state == RcsState::Armed
    });
    assert_eq!(t.section_count, 3);
    // The emulated arm starts straight at mid-stroke (tip section 0.24 m): extend the tip
    // section, then curve it right; the emulated arm follows.
    assert!(
        t.sections[2].signed_curvature_per_m.abs() < 0.1,
        "starts straight"
    );
    ocu.drive_until(Some(cmd(0.0, 1.0, true)), WAIT, |t| {
        t.state == RcsState::Moving
    });
    ocu.drive_until(Some(cmd(0.0, 1.0, true)), WAIT, |t| {
        t.sections[2].length_m > 0.25
    });
    let t = ocu.drive_until(Some(cmd(1.0, 0.0, true)), WAIT, |t| {
        t.sections[2].signed_curvature_per_m > 0.5
    });
    assert!(
        t.tip_m[0] > 0.0,
        "tip moves toward +x (right): {:?}",
        t.tip_m
    );
    assert!(t.last_applied_command > 0 && t.echo_sent_at_us > 0);
    // Only the direct section moved.
    assert!(
        t.sections[0].signed_curvature_per_m.abs() < 0.2,
        "{:?}",
        t.sections[0]
    );
    let path = rcs.handle.log_path.clone().expect("logging");
    let s: RunSummary = rcs.handle.stop_and_join().expect("clean stop");
    assert!(s.accepted > 20);
    assert_eq!(s.log.map(|l| l.dropped), Some(0));
    let back = runlog::read_back(&path).expect("readable");
    assert!(back.complete, "finished file has summary and footer");
    // No rejects in this run; the shipped arm has no discs; the emulator moves no objects
    // and simulates no physics.
    const EMPTY_HERE: [&str; 5] = [
        "/rcs/reject",
        "/rcs/contact",
        "/rcs/objects",
        "/rcs/physics",
        "/arm/physics",
    ];
    for (topic, _) in rcs::logrec::channels() {
        if EMPTY_HERE.contains(&topic) {
            continue;
        }
        assert!(
            back.count(topic) > 0,
            "topic {topic} has messages: {:?}",
            back.channels.keys()
        );
    }
    for topic in EMPTY_HERE {
        assert!(back.channels.contains_key(topic), "{topic} registered");
        assert_eq!(back.count(topic), 0, "{topic}");
    }
    assert_eq!(back.channels["/tf"].schema_name, "foxglove.FrameTransforms");
    assert_eq!(
        back.channels["/arm/scene"].schema_name,
        "foxglove.SceneUpdate"
    );
    assert_eq!(back.channels["/rcs/arm"].schema_name, "octarm.rcs.v1.Arm");
    assert_eq!(back.channels["/rcs/arm"].schema_encoding, "protobuf");
    let arm = logschema::read_topic::<logschema::rcs::Arm>(&path).expect("arm");
    // The last checkpoint (log format 2: outputs on checkpoints only).
    let last = &arm
        .iter()
        .rev()
        .find(|a| a.message.omitted & 1 == 0)
        .expect("a checkpoint")
        .message;
    assert_eq!(last.valve_commands.len(), 9);
    assert_eq!(last.measured_curvature_per_m.len(), 3);

    // The latency fields: every tick's valve write follows its wake, ticks advance, and the
    // sequence a tick applied is an accepted command's, received at that tick's wake.
    let accepted: std::collections::HashMap<u64, u64> =
        logschema::read_topic::<logschema::rcs::Command>(&path)
            .expect("commands")
            .iter()
            .map(|m| (m.message.sequence, m.message.received_mono_ns))
            .collect();
    let mut prev_wake = 0u64;
    let mut applied = 0usize;
    for m in &arm {
        let a = &m.message;
        let (wake, written) = (a.now_ns, a.valves_written_mono_ns);
        assert!(wake > prev_wake && written >= wake, "{a:?}");
        prev_wake = wake;
        if let Some(c) = &a.command {
            assert_eq!(accepted.get(&c.sequence), Some(&wake), "tick {a:?}");
            applied += 1;
        }
    }
    assert!(applied > 20, "{applied} ticks applied a command");
}

/// A disc right of the tip section (as in contact_sim.rs): telemetry carries it, clear while
/// the arm is straight, then touched by the tip section and wrapped as it curls right.
#[test]
fn telemetry_carries_the_contact_with_a_disc() {
    let disc = octarm_kin::contact::Disc::new(0.25, 0.75, 0.17).expect("disc");
    let rcs = start_with_discs(false, vec![disc]);
    let mut ocu = Ocu::connect(rcs.handle.local_addr, &rcs.key);
    let t = ocu.drive_until(Some(cmd(0.0, 0.0, false)), WAIT, |t| {
        t.state == RcsState::Armed
    });
    assert_eq!(t.disc_count, 1);
    let d = t.discs[0];
    assert_eq!((d.centre_x_m, d.centre_z_m, d.radius_m), (0.25, 0.75, 0.17));
    assert_eq!(
        (d.touching, d.penetrating),
        (0, 0),
        "straight arm is clear: {d:?}"
    );
    assert!(d.min_clearance_m > 0.0, "{d:?}");
    let t = ocu.drive_until(Some(cmd(1.0, 0.0, true)), WAIT, |t| {
        t.discs[0].touching & 0b100 != 0 && t.discs[0].wrap_rad > 0.1
    });
    assert_eq!(t.disc_count, 1);
    assert!(t.discs[0].min_clearance_m <= 0.01, "{:?}", t.discs[0]);
    rcs.handle.stop_and_join().expect("clean stop");
}

#[test]
fn forged_replayed_malformed_datagrams_are_rejected_counted_and_never_acted_on() {
    let rcs = start(true);
    let mut ocu = Ocu::connect(rcs.handle.local_addr, &rcs.key);
    let first = ocu.send(cmd(0.0, 0.0, false));
    ocu.drive_until(Some(cmd(0.0, 0.0, false)), WAIT, |t| {
        t.state == RcsState::Armed
    });

    // Forged: a full OCU with the wrong key (its Hello and an e-stop command).
    let wrong = Key::from_bytes([0x55; 32]);
    let mut forger = TelemetryReceiver::new(&wrong);
    let mut b = [0u8; MAX_DATAGRAM_LEN];
    let n = forger.hello([1; 16], 0, &mut b).expect("hello");
    ocu.send_raw(&b[..n]);
    // A forged command needs a session on the forger's side: fake one with a Welcome the
    // forger signs itself (it never gets a real one).
    let mut estop = cmd(0.0, 0.0, false);
    estop.flags.estop = true;
    estop.session = link::SessionId([9; 16]);
    estop.sequence = 1_000_000;
    let n = estop
        .emit(&link::Authenticator::new(&wrong), &mut b)
        .expect("emit");
    ocu.send_raw(&b[..n]);
    // A correctly signed e-stop, truncated by one byte, and with one bit flipped.
    let mut estop_ok = cmd(0.0, 0.0, false);
    estop_ok.flags.estop = true;
    let mut raw = ocu.link.clone();
    let n = raw.emit_command(&mut estop_ok, &mut b).expect("emit");
    ocu.send_raw(&b[..n - 1]);
    let mut flipped = b[..n].to_vec();
    flipped[n / 2] ^= 0x10;
    ocu.send_raw(&flipped);
    // Malformed: garbage, empty, oversize.
    ocu.send_raw(b"hello rcs");
    ocu.send_raw(&[]);
    ocu.send_raw(&vec![0xAB; MAX_DATAGRAM_LEN + 100]);
    // Replayed: the first command again.
    ocu.send_raw(&first);

    // Still armed, never faulted; the RCS counted every reject.
    let t = ocu.drive_until(Some(cmd(0.0, 0.0, false)), WAIT, |t| {
        // A fault is latched: had a forged or truncated e-stop been acted on, the RCS
        // would never be Armed again here.
        t.rejected >= 8 && t.state == RcsState::Armed
    });
    assert_eq!(t.fault, FaultReason::None);
    ocu.drive_for(cmd(0.0, 0.0, false), Duration::from_millis(100));
    let path = rcs.handle.log_path.clone().expect("log");
    let s = rcs.handle.stop_and_join().expect("stop");
    // Armed (or Holding, if the machine stalled the loop past 100 ms at the very end):
    // never a fault, so the forged and truncated e-stops were not acted on.
    assert_ne!(s.final_state, rcs::state::State::Fault);
    assert_eq!(s.final_fault, rcs::state::Fault::None);
    let by = |name: &str| {
        s.rejects
            .iter()
            .find(|(r, _)| *r == name)
            .map_or(0, |(_, n)| *n)
    };
    assert!(by("bad_tag") >= 3, "{:?}", s.rejects);
    assert!(by("bad_length") >= 2, "{:?}", s.rejects);
    assert!(by("replayed") >= 1, "{:?}", s.rejects);
    assert!(
        s.rejects.iter().map(|(_, n)| n).sum::<u32>() >= 8,
        "{:?}",
        s.rejects
    );
    let back = runlog::read_back(&path).expect("log");
    assert!(back.count("/rcs/reject") >= 8);
}

#[test]
fn link_loss_faults_then_rearm_works() {
    let rcs = start(false);
    let mut ocu = Ocu::connect(rcs.handle.local_addr, &rcs.key);
    ocu.drive_until(Some(cmd(0.0, 0.0, false)), WAIT, |t| {
        t.state == RcsState::Armed
    });
    ocu.drive_until(Some(cmd(0.0, 0.5, true)), WAIT, |t| {
        t.state == RcsState::Moving
    });
    // Silence: holding, then fault (telemetry keeps coming to the last sender).
    ocu.drive_until(None, WAIT, |t| {
        t.state == RcsState::Holding || t.state == RcsState::Fault
    });
    let t = ocu.drive_until(None, WAIT, |t| t.state == RcsState::Fault);
    assert_eq!(t.fault, FaultReason::LinkLost);
    // Commands alone do not clear the fault.
    ocu.drive_for(cmd(0.0, 0.5, true), Duration::from_millis(200));
    assert_eq!(ocu.latest.map(|t| t.state), Some(RcsState::Fault));
    // Re-arm with the deadman released, then move again.
    let mut rearm = cmd(0.0, 0.0, false);
    rearm.flags.rearm = true;
    ocu.drive_until(Some(rearm), WAIT, |t| t.state == RcsState::Armed);
    ocu.drive_until(Some(cmd(0.0, 0.5, true)), WAIT, |t| {
        t.state == RcsState::Moving
    });
    let s = rcs.handle.stop_and_join().expect("stop");
    assert!(s.stats.ticks > 100);
}

/// An attacker holds an authentic command back and releases it later (the link crate
/// accepts it: it is signed, of the current session and the newest). The RCS measures its
/// lateness against the session's best delay and drops it as stale ("delayed"): it is
/// never applied; the watchdog holds, and the RCS latches the `CommandsLate` fault.
#[test]
fn a_command_held_back_and_released_late_is_not_applied() {
    let rcs = start(true);
    let mut ocu = Ocu::connect(rcs.handle.local_addr, &rcs.key);
    ocu.drive_until(Some(cmd(0.0, 0.0, false)), WAIT, |t| {
        t.state == RcsState::Armed
    });
    // Moving with the stick centred: nothing changes shape.
    let t = ocu.drive_until(Some(cmd(0.0, 0.0, true)), WAIT, |t| {
        t.state == RcsState::Moving
    });
    let k_before = t.sections[2].signed_curvature_per_m;
    // The OCU sends "stick right" (direct mode, tip), but the attacker holds it back...
    let (held, held_seq) = ocu.sign(cmd(1.0, 0.0, true));
    // ...until the RCS holds (stale, 100 ms), then releases it 300 ms after it was sent.
    ocu.drive_until(None, WAIT, |t| {
        t.state == RcsState::Holding || t.state == RcsState::Fault
    });
    let sent_at = Instant::now();
    while sent_at.elapsed() < Duration::from_millis(300) {
        ocu.pump();
    }
    ocu.send_raw(&held);
    // Watch the telemetry for a while: the command is never applied.
    let watch = Instant::now();
    let mut last = None;
    while watch.elapsed() < Duration::from_millis(400) {
        ocu.pump();
        if let Some(t) = ocu.latest {
            assert_ne!(
                t.state,
                RcsState::Moving,
                "a delayed command resumed motion"
            );
            assert!(
                t.last_applied_command < held_seq,
                "the delayed command was applied"
            );
            last = Some(t);
        }
    }
    let t = last.expect("telemetry keeps coming");
    assert!(
        (t.sections[2].signed_curvature_per_m - k_before).abs() < 0.1,
        "the tip did not move: {k_before} -> {}",
        t.sections[2].signed_curvature_per_m
    );
    assert_eq!(t.rejected, 0, "delayed is not a link reject reason");
    assert!(
        t.link_status.delayed >= 1 && t.link_status.commands_late,
        "telemetry says the commands arrive late: {:?}",
        t.link_status
    );
    assert!(t.link_status.last_excess_delay_us > 250_000);
    // Nothing fresh arrives and the only command was late: the state says so (latched
    // until a re-arm), rather than "link lost".
    let t = ocu.drive_until(None, WAIT, |t| t.state == RcsState::Fault);
    assert_eq!(t.fault, FaultReason::CommandsLate);
    let path = rcs.handle.log_path.clone().expect("log");
    let s = rcs.handle.stop_and_join().expect("stop");
    let delayed = s
        .rejects
        .iter()
        .find(|(r, _)| *r == "delayed")
        .map_or(0, |(_, n)| *n);
    assert_eq!(delayed, 1, "{:?}", s.rejects);
    let rejects = logschema::read_topic::<logschema::rcs::Reject>(&path).expect("rejects");
    let rec: Vec<_> = rejects
        .into_iter()
        .map(|m| m.message)
        .filter(|v| v.reason == "delayed")
        .collect();
    assert_eq!(rec.len(), 1, "{rec:?}");
    let late_us = rec[0].excess_delay_us.expect("excess delay logged");
    assert!(late_us > 250_000, "late by {late_us} us");
}

/// Through the real loop (issue 19): each kind of implausible length reading on actuator 4
/// of a holding arm — CAN full scale, zero, negative, out of range, too fast (in range but
/// a jump no actuator makes in a tick) — faults the RCS naming the actuator and the
/// reason; telemetry says Fault and flags actuator 4, and the run's final fault names it.
#[test]
fn an_implausible_sensor_faults_the_real_loop_naming_the_actuator() {
    use rcs::plant::faulty::{FaultPlan, SensorInjection, SensorMisbehaviour};
    use rcs::sensors::SensorReason;
    for (name, length_m, reason) in [
        ("CAN full scale", 6.5535, SensorReason::LengthOutOfRange),
        ("zero", 0.0, SensorReason::LengthOutOfRange),
        ("negative", -0.05, SensorReason::LengthOutOfRange),
        ("out of range", 0.68, SensorReason::LengthOutOfRange),
        ("too fast", 0.336, SensorReason::LengthTooFast),
    ] {
        let rcs = start_faulty(FaultPlan {
            sensor: Some(SensorInjection {
                actuator: 4,
                from_s: 1.0,
                kind: SensorMisbehaviour::Length(length_m),
            }),
            ..FaultPlan::default()
        });
        let mut ocu = Ocu::connect(rcs.handle.local_addr, &rcs.key);
        ocu.drive_until(Some(cmd(0.0, 0.0, false)), WAIT, |t| {
            t.state == RcsState::Armed
        });
        let t = ocu.drive_until(Some(cmd(0.0, 0.0, false)), WAIT, |t| {
            t.state == RcsState::Fault
        });
        assert_eq!(t.fault, FaultReason::SensorFault, "{name}");
        assert_ne!(
            t.sensor_invalid & 1 << 4,
            0,
            "{name}: actuator 4 flagged invalid"
        );
        let s = rcs.handle.stop_and_join().expect("stop");
        // A scheduling stall of tens of ms on the jump's tick widens the rate bound (it
        // grows with the time since the last valid reading) so far that the jump passes
        // it; the model gate then catches the reading instead. Either names actuator 4.
        let gate = rcs::state::Fault::Sensor {
            actuator: 4,
            reason: SensorReason::LengthDisagreesWithModel,
        };
        let want = rcs::state::Fault::Sensor {
            actuator: 4,
            reason,
        };
        assert!(
            s.final_fault == want
                || (reason == SensorReason::LengthTooFast && s.final_fault == gate),
            "{name}: {}",
            s.final_fault
        );
    }
}

/// Through the real loop: with no valid reading at all, commands do not arm the RCS (it
/// stays Idle, the valves untouched) and it faults after the start-up timeout.
#[test]
fn no_reading_no_shape_in_the_real_loop() {
    use rcs::plant::faulty::FaultPlan;
    let rcs = start_faulty(FaultPlan {
        dropout_window_s: Some((0.0, 1e6)),
        ..FaultPlan::default()
    });
    let mut ocu = Ocu::connect(rcs.handle.local_addr, &rcs.key);
    ocu.drive_until(Some(cmd(0.0, 0.0, false)), WAIT, |t| {
        t.state == RcsState::Idle
    });
    let t = ocu.drive_until(Some(cmd(0.0, 0.0, false)), WAIT, |t| {
        t.state == RcsState::Fault
    });
    assert_eq!(t.fault, FaultReason::SensorsAbsent);
    let s = rcs.handle.stop_and_join().expect("stop");
    assert_eq!(
        s.final_fault,
        rcs::state::Fault::SensorsAbsent {
            missing: 9,
            first: 0
        }
    );
}

/// Issue 20 items 2 and 3 through the real loop: every valid Hello of a burst is either
/// answered or counted (`hellos_answered + hellos_superseded` = Hellos sent), telemetry
/// carries the loop's achieved rate and the e-stop action, and it runs on RCS time: never
/// more than one datagram per 20 ms period (no burst after a stall).
#[test]
fn hellos_are_answered_or_counted_and_telemetry_runs_on_rcs_time() {
    let rcs = start(false);
    let addr = rcs.handle.local_addr;
    // Another client hammering the RCS with valid Hellos.
    let other = UdpSocket::bind("127.0.0.1:0").expect("bind");
    let mut rival = TelemetryReceiver::new(&rcs.key);
    let mut b = [0u8; MAX_DATAGRAM_LEN];
    const BURST: u32 = 64;
    for i in 0..BURST {
        let nonce = [u8::try_from(i).expect("small"); 16];
        let n = rival.hello(nonce, 1, &mut b).expect("hello");
        other.send_to(&b[..n], addr).expect("send");
    }
    let mut ocu = Ocu::connect(addr, &rcs.key);
    let t = ocu.drive_until(Some(cmd(0.0, 0.0, false)), WAIT, |t| {
        t.state == RcsState::Armed && t.loop_rate_hz.is_finite()
    });
    let l = t.link_status;
    assert_eq!(
        l.hellos_answered + l.hellos_superseded,
        BURST + ocu.hellos,
        "every valid Hello answered or counted: {l:?}"
    );
    assert!(l.hellos_answered >= 1);
    assert!(t.loop_rate_hz > 0.0, "{}", t.loop_rate_hz);
    assert!(!t.estop_vents, "the shipped config holds on e-stop");
    // One telemetry datagram per 20 ms of RCS time at most: count the sequence numbers
    // spent over a span of RCS time.
    let first = t;
    let end = Instant::now() + Duration::from_millis(600);
    while Instant::now() < end {
        ocu.send(cmd(0.0, 0.0, false));
        ocu.pump();
        std::thread::sleep(Duration::from_millis(20));
    }
    let last = ocu.latest.expect("telemetry keeps coming");
    let frames = last.sequence - first.sequence;
    let periods = (last.rcs_time_us - first.rcs_time_us) / 20_000;
    assert!(
        frames >= 1 && frames <= periods + 1,
        "{frames} frames in {periods} periods"
    );
    rcs.handle.stop_and_join().expect("stop");
}
