//! Real-kernel tests of the CAN path on a Linux `vcan0` (SocketCAN), run by `scripts/hil`
//! inside a QEMU VM with a real Debian kernel, or natively on a Linux that has vcan:
//! `cargo test -p rcs --test hil -- --ignored --test-threads=1`. Ignored by default: the
//! build hosts' kernel has no CAN, so `cargo test` lists them as ignored, never as passed.
//!
//! - frames out and in through the kernel's CAN stack;
//! - the driver's own timeouts (start-up with no node answering);
//! - the whole loop: `Core` + CAN plant on vcan0 ↔ the `valve-node` binary, moving the arm
//!   to a setpoint and holding it, with the loop's period statistics beside the same loop
//!   on the emulated plant;
//! - a node going silent faults the RCS within its timeout;
//! - the `rcs` binary SIGKILLed: each node's own command timeout (1016h) vents its valves;
//! - the `rcs` binary on the shipped configuration (500 Hz, 1 s baseline, log on), hold
//!   and vent: no node times out or leaves operational while the RCS starts, the RCS is
//!   idle when its loop runs, no pressure drops; the start-up bus trace is printed.
#![cfg(target_os = "linux")]

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use canopen::sdo::SdoRequest;
use canopen::{Message, NodeId, SdoResponse};
use embedded_can::Frame as _;
use embedded_can::nb::Can as _;
use octarm_kin::PlanarShape;
use rcs::config::can::SocketCanConfig;
use rcs::config::{BUILTIN_ARM_TOML, BUILTIN_RCS_TOML, PlantConfig, RcsConfig};
use rcs::core::Core;
use rcs::plant::Plant;
use rcs::plant::PlantFault;
use rcs::plant::can::CanOpenPlant;
use rcs::plant::emulated::EmulatedPlant;
use rcs::timing::{Clock, MonotonicClock, Timestamp};
use socketcan::{CanFrame, CanSocket};
use valvebus::StartupError;
use valvebus::socket as linux;

const IFACE: &str = "vcan0";

fn ensure_vcan() {
    if socketcan::CanInterface::open(IFACE).is_err() {
        let i = socketcan::CanInterface::create_vcan(IFACE, None)
            .unwrap_or_else(|e| panic!("{IFACE} missing and cannot be created: {e}"));
        i.bring_up().expect("bring vcan0 up");
    }
}

fn sock() -> CanSocket {
    ensure_vcan();
    linux::open(IFACE).expect("open vcan0")
}

fn frame(m: Message) -> CanFrame {
    let f = m.emit();
    CanFrame::new(embedded_can::StandardId::new(f.id()).expect("id"), f.data()).expect("frame")
}

fn parse(f: &CanFrame) -> Option<Message> {
    let embedded_can::Id::Standard(id) = f.id() else {
        return None;
    };
    Message::parse(&canopen::Frame::new(id.as_raw(), f.data())?).ok()
}

/// A socket that records every frame with its arrival time, in a thread.
struct Monitor {
    frames: Arc<Mutex<Vec<(Instant, Message)>>>,
    stop: Arc<AtomicBool>,
}

impl Monitor {
    fn start() -> Self {
        // Only what the tests look at (heartbeats, EMCY/SYNC, TPDO1, RPDO1): the kernel
        // filters the rest, which saves the emulated CPU thousands of reads a second.
        Self::start_with(&[
            (0x700, 0x780),
            (0x080, 0x780),
            (0x180, 0x780),
            (0x200, 0x780),
        ])
    }
    /// A monitor of the frames that pass any of `filters` (id, mask).
    fn start_with(filters: &[(u32, u32)]) -> Self {
        let mut s = sock();
        // Blocking with a timeout: no busy loop to steal the (emulated) CPU.
        socketcan::Socket::set_nonblocking(&s, false).expect("blocking");
        socketcan::Socket::set_read_timeout(&s, Duration::from_millis(50)).expect("timeout");
        let f: Vec<_> = filters
            .iter()
            .map(|&(id, mask)| socketcan::CanFilter::new(id, mask))
            .collect();
        socketcan::SocketOptions::set_filters(&s, &f).expect("filters");
        let frames = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (f, st) = (Arc::clone(&frames), Arc::clone(&stop));
        std::thread::spawn(move || {
            while !st.load(Ordering::Relaxed) {
                // An error is the read timeout (or an error frame): look at `stop` again.
                if let Ok(fr) = s.receive()
                    && let Some(m) = parse(&fr)
                {
                    f.lock().expect("lock").push((Instant::now(), m));
                }
            }
        });
        Self { frames, stop }
    }
    fn snapshot(&self) -> Vec<(Instant, Message)> {
        self.frames.lock().expect("lock").clone()
    }
    fn wait_for(&self, what: &str, timeout: Duration, f: impl Fn(&[(Instant, Message)]) -> bool) {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            // Checked in place, not on a copy: under TCG a copy of thousands of frames
            // every few ms would starve the processes under test.
            if f(&self.frames.lock().expect("lock")) {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        panic!("timed out waiting for {what}");
    }
}

impl Drop for Monitor {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The `valve-node` binary on vcan0 with the given config folder and fault switches;
/// its output is echoed with a prefix.
fn valve_node(config: Option<&PathBuf>, faults: &[&str]) -> Proc {
    let mut c = Command::new(env!("CARGO_BIN_EXE_valve-node"));
    c.args(["--can", IFACE]).current_dir(std::env::temp_dir());
    if let Some(p) = config {
        c.arg("--config").arg(p);
    }
    for f in faults {
        c.args(["--fault", f]);
    }
    let mut child = c.stdout(Stdio::piped()).spawn().expect("spawn valve-node");
    let out = child.stdout.take().expect("stdout");
    std::thread::spawn(move || {
        for l in BufReader::new(out).lines().map_while(Result::ok) {
            println!("  | {l}");
        }
    });
    Proc(child)
}

/// The valve-node binary, once its three nodes have sent their boot-up messages.
fn booted_nodes(config: Option<&PathBuf>, faults: &[&str]) -> (Proc, Monitor) {
    let mon = Monitor::start();
    let p = valve_node(config, faults);
    mon.wait_for("boot-up of nodes 1..3", Duration::from_secs(10), |f| {
        (1..=3u8).all(|n| {
            f.iter().any(|(_, m)| {
                matches!(m, Message::Heartbeat { node, state: canopen::NmtState::BootUp } if node.raw() == n)
            })
        })
    });
    (p, mon)
}

/// The shipped configuration on the CAN plant at a 100 Hz loop (SYNC) with the
/// sensor-PDO timeout raised from 20 to 100 ms (ten SYNC periods, as at 500 Hz) and the
/// heartbeat timeout from 150 to 300 ms: under TCG emulation one
/// vCPU carries the loop, the nodes and the monitor, and at 500 Hz the frame traffic
/// (about 15 000 socket calls a second) saturated it, and with the host busy (other builds
/// on its two cores) stalls of 60 ms were seen.
/// The exact timeouts at 500 Hz are checked under the mock clock in `can_sim.rs`; here
/// the behaviour on the real kernel stack.
fn hil_rcs_toml() -> String {
    BUILTIN_RCS_TOML
        .replace("kind = \"emulated\"", "kind = \"socketcan\"")
        .replace("rate_hz = 500", "rate_hz = 100")
        .replace("tpdo_timeout_ms = 20", "tpdo_timeout_ms = 100")
        .replace("heartbeat_timeout_ms = 150", "heartbeat_timeout_ms = 300")
}

fn default_bus() -> (RcsConfig, SocketCanConfig) {
    let src = hil_rcs_toml();
    let cfg = RcsConfig::from_strs(&src, BUILTIN_ARM_TOML).expect("valid");
    let PlantConfig::SocketCan(c) = cfg.plant else {
        panic!("socketcan")
    };
    (cfg, c)
}

#[test]
#[ignore = "needs a kernel with vcan: run by scripts/hil"]
fn vcan_frames_out_and_in() {
    let mut a = sock();
    let mut b = sock();
    assert!(
        matches!(b.receive(), Err(nb::Error::WouldBlock)),
        "nothing queued yet"
    );
    let sent = Message::Nmt {
        command: canopen::NmtCommand::Start,
        node: NodeId::new(5),
    };
    a.transmit(&frame(sent)).expect("send");
    let t0 = Instant::now();
    loop {
        match b.receive() {
            Ok(f) => {
                assert_eq!(parse(&f), Some(sent));
                assert_eq!(f.data(), &[0x01, 0x05]);
                break;
            }
            Err(nb::Error::WouldBlock) if t0.elapsed() < Duration::from_secs(1) => {
                std::thread::sleep(Duration::from_micros(100));
            }
            Err(e) => panic!("no frame on the second socket: {e:?}"),
        }
    }
    println!(
        "frame out on one socket, in on another after {:?}",
        t0.elapsed()
    );
}

#[test]
#[ignore = "needs a kernel with vcan: run by scripts/hil"]
fn driver_startup_times_out_without_nodes_and_names_the_node() {
    let (cfg, c) = default_bus();
    let mut plant = CanOpenPlant::new(sock(), linux::classify, c.bus);
    let t0 = Instant::now();
    let e = plant
        .start_up(&MonotonicClock, cfg.loop_.period_ns())
        .expect_err("nobody answers");
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    println!("start-up refused after {ms:.1} ms: {e}");
    assert!(
        matches!(
            e,
            StartupError::SdoTimeout {
                index: 0x1000,
                sub: 0,
                ..
            }
        ),
        "{e:?}"
    );
    // Asked again (3 tries of 50 ms each, a node may still be booting) until the
    // start-up time (2 s) runs out.
    assert!((1990.0..2600.0).contains(&ms), "{ms} ms");
}

/// Start-up, or a failure with the plant's counters and the node frames seen on the bus.
fn start(plant: &mut CanOpenPlant<CanSocket>, cfg: &RcsConfig, mon: &Monitor) {
    let t0 = Instant::now();
    if let Err(e) = plant.start_up(&MonotonicClock, cfg.loop_.period_ns()) {
        let f = mon.snapshot();
        for n in 1..=3u8 {
            let hb: Vec<String> = f
                .iter()
                .filter(|(_, m)| matches!(m, Message::Heartbeat { node, .. } if node.raw() == n))
                .map(|(t, m)| {
                    format!(
                        "{:.0}ms:{m:?}",
                        t.saturating_duration_since(t0).as_secs_f64() * 1e3
                    )
                })
                .collect();
            let tp = f
                .iter()
                .filter(|(_, m)| matches!(m, Message::Tpdo { node, .. } if node.raw() == n))
                .count();
            println!("node {n}: {tp} TPDOs, heartbeats {hb:?}");
        }
        panic!("start-up: {e}; counters: {}", plant.counters_line());
    }
}

/// Period statistics (µs) of a loop: p50, p99, max.
fn stats(periods_ns: &mut [u64]) -> (f64, f64, f64) {
    periods_ns.sort_unstable();
    let q = |p: f64| periods_ns[((periods_ns.len() - 1) as f64 * p) as usize] as f64 / 1e3;
    (q(0.5), q(0.99), q(1.0))
}

/// Runs `core` at the configured rate on the real clock for `ticks`; returns the periods
/// and, if `until_fault`, stops at the first plant fault (returning when).
fn run_real<P: Plant>(
    core: &mut Core<P>,
    period_ns: u64,
    ticks: u64,
    mut each: impl FnMut(&mut Core<P>, u64) -> bool,
) -> Vec<u64> {
    let clock = MonotonicClock;
    let mut next = clock.now();
    let mut last = next;
    let mut periods = Vec::with_capacity(ticks as usize);
    for k in 0..ticks {
        next = next.plus_nanos(period_ns);
        clock.sleep_until(next);
        let now = clock.now();
        let dt = now.as_nanos().saturating_sub(last.as_nanos());
        periods.push(dt);
        last = now;
        let dt_s = dt as f64 * 1e-9;
        core.tick(now, dt_s, dt_s.min(2.0 * period_ns as f64 * 1e-9), None);
        if each(core, k) {
            break;
        }
    }
    periods
}

#[test]
#[ignore = "needs a kernel with vcan: run by scripts/hil"]
fn loop_on_vcan_with_the_valve_node_reaches_and_holds_a_setpoint() {
    let (cfg, c) = default_bus();
    let (_nodes, mon) = booted_nodes(None, &[]);
    let mut plant = CanOpenPlant::new(sock(), linux::classify, c.bus);
    let t0 = Instant::now();
    start(&mut plant, &cfg, &mon);
    println!(
        "start-up on vcan0: {:.1} ms",
        t0.elapsed().as_secs_f64() * 1e3
    );
    let mut core = Core::new(&cfg, plant).expect("core");
    let target = [
        PlanarShape {
            length_m: 0.35,
            signed_curvature_per_m: 2.0,
        },
        PlanarShape {
            length_m: 0.30,
            signed_curvature_per_m: -2.5,
        },
        PlanarShape {
            length_m: 0.24,
            signed_curvature_per_m: 3.0,
        },
    ];
    core.set_setpoint(&target);
    let period = cfg.loop_.period_ns();
    let mut worst_after_3s: f64 = 0.0;
    let ticks = (5.0 * cfg.loop_.rate_hz) as u64;
    let settled = (3.0 * cfg.loop_.rate_hz) as u64;
    let mut periods = run_real(&mut core, period, ticks, |core, k| {
        assert_eq!(core.plant().fault(), None, "tick {k}");
        if k >= settled {
            for (m, t) in core.measured().iter().zip(&target) {
                worst_after_3s = worst_after_3s.max((m.length_m - t.length_m).abs());
            }
        }
        false
    });
    println!("plant: {}", core.plant().describe());
    println!("counters: {}", core.plant().counters_line());
    println!(
        "measured over the bus after 3-5 s: worst length error {:.2} mm",
        worst_after_3s * 1e3
    );
    assert!(worst_after_3s < 2e-3, "{worst_after_3s}");
    for (m, t) in core.measured().iter().zip(&target) {
        assert!(
            (m.signed_curvature_per_m - t.signed_curvature_per_m).abs() < 0.3,
            "{m:?} vs {t:?}"
        );
    }
    let (p50, p99, max) = stats(&mut periods);
    // The same loop on the emulated plant, for the period statistics side by side.
    let PlantConfig::SocketCan(sc) = cfg.plant else {
        unreachable!()
    };
    let mut emu = Core::new(&cfg, EmulatedPlant::new(&cfg.arm, sc.node_model)).expect("core");
    emu.set_setpoint(&target);
    let mut ep = run_real(&mut emu, period, ticks, |_, _| false);
    let (e50, e99, emax) = stats(&mut ep);
    println!(
        "LOOP PERIOD at {} Hz over {ticks} ticks (us): vcan+valve-node p50 {p50:.0} p99 {p99:.0} max {max:.0} | emulated p50 {e50:.0} p99 {e99:.0} max {emax:.0}",
        cfg.loop_.rate_hz
    );
}

#[test]
#[ignore = "needs a kernel with vcan: run by scripts/hil"]
fn silent_node_faults_the_rcs_within_its_timeout() {
    let (cfg, c) = default_bus();
    let (_nodes, mon) = booted_nodes(None, &["silent:2@2.5"]);
    let mut plant = CanOpenPlant::new(sock(), linux::classify, c.bus);
    start(&mut plant, &cfg, &mon);
    let mut core = Core::new(&cfg, plant).expect("core");
    let mut fault = None;
    run_real(&mut core, cfg.loop_.period_ns(), 1000, |core, _| {
        fault = core.plant().fault().map(|f| (Instant::now(), f));
        fault.is_some()
    });
    let (at, f) = fault.expect("a plant fault");
    assert_eq!(f, PlantFault::NodeSensorTimeout { node: 2 });
    let last = mon
        .snapshot()
        .into_iter()
        .filter(|(_, m)| matches!(m, Message::Tpdo { node, .. } if node.raw() == 2))
        .map(|(t, _)| t)
        .next_back()
        .expect("node 2 sent TPDOs before");
    let ms = at.duration_since(last).as_secs_f64() * 1e3;
    println!(
        "node 2 silent: RCS plant fault \"{f}\" {ms:.1} ms after its last TPDO (timeout {} ms)",
        c.bus.tpdo_timeout_ms
    );
    assert!(
        ms > f64::from(c.bus.tpdo_timeout_ms) - 1.0 && ms < f64::from(c.bus.tpdo_timeout_ms) + 60.0,
        "{ms}"
    );
    // The RCS's state machine latches it.
    core.tick(
        Timestamp::from_nanos(MonotonicClock.now().as_nanos()),
        0.002,
        0.002,
        None,
    );
    assert_eq!(core.state(), rcs::state::State::Fault);
}

#[test]
#[ignore = "needs a kernel with vcan: run by scripts/hil"]
fn killed_rcs_binary_leaves_the_nodes_to_vent_by_their_own_timeout() {
    let dir = tempfile::tempdir().expect("tempdir");
    // The real `rcs` binary; only the nodes' own timeout (1016h = 150 ms after the last
    // manager heartbeat, heartbeats every 50 ms: the shipped values) is measured here. The
    // RCS's own loop rate and timeouts are relaxed as in the other VM tests: at 500 Hz the
    // frame traffic of three processes saturates the VM's single emulated CPU and the
    // RCS's start-up can miss the nodes' first heartbeats.
    let rcs_toml = BUILTIN_RCS_TOML
        .replace("rate_hz = 500", "rate_hz = 100")
        .replace("tpdo_timeout_ms = 20", "tpdo_timeout_ms = 100")
        .replace("heartbeat_timeout_ms = 150", "heartbeat_timeout_ms = 300")
        .replace("kind = \"emulated\"", "kind = \"socketcan\"")
        .replace(
            "on_communication_loss = \"hold\"",
            "on_communication_loss = \"vent\"",
        )
        .replace("bind = \"127.0.0.1:47800\"", "bind = \"127.0.0.1:0\"")
        .replace("baseline_s = 1.0", "baseline_s = 0.0");
    std::fs::write(dir.path().join("rcs.toml"), rcs_toml).expect("write");
    std::fs::write(dir.path().join("octarm-v.toml"), BUILTIN_ARM_TOML).expect("write");
    let config = dir.path().join("rcs.toml");
    let (_nodes, mon) = booted_nodes(Some(&config), &[]);
    let mut rcs = Command::new(env!("CARGO_BIN_EXE_rcs"))
        .arg("--config")
        .arg(&config)
        .arg("--key-file")
        .arg(dir.path().join("link.key"))
        .arg("--no-log")
        .stdin(Stdio::null())
        .spawn()
        .expect("spawn rcs");
    // Running: every node operational and receiving RPDOs.
    mon.wait_for("RPDOs to all three nodes", Duration::from_secs(5), |f| {
        (1..=3u8).all(|n| {
            f.iter()
                .filter(|(_, m)| matches!(m, Message::Rpdo { node, .. } if node.raw() == n))
                .count()
                > 50
        })
    });
    rcs.kill().expect("SIGKILL rcs");
    let _ = rcs.wait();
    let killed = Instant::now();
    mon.wait_for("EMCY 8130h from every node", Duration::from_secs(2), |f| {
        (1..=3u8).all(|n| {
            f.iter().any(|(t, m)| *t > killed - Duration::from_millis(5) && matches!(m, Message::Emcy { node, emcy } if node.raw() == n && emcy.code == 0x8130))
        })
    });
    let frames = mon.snapshot();
    let last_hb = frames
        .iter()
        .filter(|(_, m)| matches!(m, Message::Heartbeat { node, .. } if node.raw() == 127))
        .map(|(t, _)| *t)
        .next_back()
        .expect("manager heartbeats");
    let mut s = sock();
    for n in 1..=3u8 {
        let emcy_at = frames
            .iter()
            .find(|(t, m)| *t > last_hb && matches!(m, Message::Emcy { node, emcy } if node.raw() == n && emcy.code == 0x8130))
            .map(|(t, _)| *t)
            .expect("emcy");
        let ms = emcy_at.duration_since(last_hb).as_secs_f64() * 1e3;
        println!(
            "node {n}: heartbeat-consumer timeout {ms:.1} ms after the last manager heartbeat (1016h = 150 ms)"
        );
        // 150 ms after the last heartbeat, plus the node's 1 ms step and the VM's jitter.
        assert!(ms > 145.0 && ms < 250.0, "{ms}");
        // Its outputs are vented (6444h = 0), read back over SDO.
        let id = NodeId::new(n).expect("id");
        for sub in 1..=3u8 {
            s.transmit(&frame(Message::SdoRequest {
                node: id,
                req: SdoRequest::Upload { index: 0x6411, sub },
            }))
            .expect("sdo");
            let t0 = Instant::now();
            let v = loop {
                match s.receive() {
                    Ok(f) => {
                        if let Some(Message::SdoResponse { node, resp }) = parse(&f)
                            && node == id
                            && resp.address() == (0x6411, sub)
                        {
                            break resp;
                        }
                    }
                    Err(_) if t0.elapsed() < Duration::from_secs(1) => {
                        std::thread::sleep(Duration::from_micros(200))
                    }
                    Err(e) => panic!("no SDO answer: {e:?}"),
                }
            };
            assert!(matches!(v, SdoResponse::Upload { .. }), "{v:?}");
            assert_eq!(v.value_u32(), Some(0), "node {n} output {sub} vented");
        }
    }
}

/// Reads `index:sub` of node `n` over SDO on `s`; `None` when no answer came within 1 s
/// (a loaded VM).
fn try_sdo_read(s: &mut CanSocket, n: u8, index: u16, sub: u8) -> Option<u32> {
    let id = NodeId::new(n).expect("id");
    s.transmit(&frame(Message::SdoRequest {
        node: id,
        req: SdoRequest::Upload { index, sub },
    }))
    .expect("sdo");
    let t0 = Instant::now();
    loop {
        match s.receive() {
            Ok(f) => {
                if let Some(Message::SdoResponse { node, resp }) = parse(&f)
                    && node == id
                    && resp.address() == (index, sub)
                {
                    return resp.value_u32();
                }
            }
            Err(_) if t0.elapsed() < Duration::from_secs(1) => {
                std::thread::sleep(Duration::from_micros(200));
            }
            Err(_) => return None,
        }
    }
}

/// Every node's three pressures (6401h:1..3, kPa) over SDO (NaN: no answer in time).
fn pressures_kpa(s: &mut CanSocket) -> [f64; 9] {
    let mut p = [f64::NAN; 9];
    for n in 1..=3u8 {
        for sub in 1..=3u8 {
            if let Some(raw) = try_sdo_read(s, n, 0x6401, sub) {
                p[usize::from(3 * (n - 1) + sub - 1)] = f64::from(raw as u16 as i16) * 0.1;
            }
        }
    }
    p
}

/// The shipped configuration (config/rcs.toml: 500 Hz, the 1 s baseline, the run log on,
/// every node-side timeout as shipped; only the RCS's own sensor-PDO timeout is relaxed for
/// the VM's slow loop, see below) with the plant switched to the CAN bus, the link on a
/// free port and `on_communication_loss` as given: the real `rcs` binary against the
/// `valve-node` binary (issue 18). During start-up, set-up and baseline no node may time
/// out (EMCY 8130h) or leave operational, the RCS must be idle (never faulted) when its
/// loop runs, and with `vent` the pressures must not drop. Prints the start-up trace.
fn shipped_configuration_starts_cleanly(action: &str) {
    let dir = tempfile::tempdir().expect("tempdir");
    let rcs_toml = BUILTIN_RCS_TOML
        .replace("kind = \"emulated\"", "kind = \"socketcan\"")
        .replace(
            "on_communication_loss = \"hold\"",
            &format!("on_communication_loss = \"{action}\""),
        )
        .replace("bind = \"127.0.0.1:47800\"", "bind = \"127.0.0.1:0\"")
        // The one change beyond the plant: the RCS's own sensor-PDO timeout. Under TCG on
        // one vCPU (and a loaded host) the loop runs at 250–290 Hz with periods up to
        // ~26 ms, over the shipped 20 ms, which is a loop-rate limit of the VM, not a
        // start-up fault. The nodes' side (heartbeat consumer 150 ms, command timeout) is
        // as shipped: that is what this test is about.
        .replace("tpdo_timeout_ms = 20", "tpdo_timeout_ms = 100");
    assert!(rcs_toml.contains("rate_hz = 500") && rcs_toml.contains("baseline_s = 1.0"));
    assert!(
        rcs_toml.contains("tpdo_timeout_ms = 100"),
        "the PDO timeout key moved"
    );
    std::fs::write(dir.path().join("rcs.toml"), rcs_toml).expect("write");
    std::fs::write(dir.path().join("octarm-v.toml"), BUILTIN_ARM_TOML).expect("write");
    let config = dir.path().join("rcs.toml");
    let log_dir = dir.path().join("logs");
    // NMT, SYNC/EMCY and heartbeats only (the PDOs at 500 Hz would load the VM's CPU).
    let mon = Monitor::start_with(&[(0x000, 0x7FF), (0x080, 0x780), (0x700, 0x780)]);
    let _nodes = valve_node(Some(&config), &[]);
    mon.wait_for("boot-up of nodes 1..3", Duration::from_secs(10), |f| {
        (1..=3u8).all(|n| {
            f.iter().any(|(_, m)| {
                matches!(m, Message::Heartbeat { node, state: canopen::NmtState::BootUp } if node.raw() == n)
            })
        })
    });
    let mut s = sock();
    let before = pressures_kpa(&mut s);
    println!("[{action}] pressures before the RCS (kPa): {before:.1?}");
    let spawned = Instant::now();
    let mut rcs = Proc(
        Command::new(env!("CARGO_BIN_EXE_rcs"))
            .arg("--config")
            .arg(&config)
            .arg("--key-file")
            .arg(dir.path().join("link.key"))
            .arg("--log-dir")
            .arg(&log_dir)
            // 8 s: at the VM's 230–370 Hz the loop still reaches its first status line
            // (printed every 1000 ticks), which says what state the RCS is in.
            .args(["--duration-s", "8"])
            .env("RUST_LOG", "info")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .spawn()
            .expect("spawn rcs"),
    );
    let lines = Arc::new(Mutex::new(Vec::<String>::new()));
    // When the RCS said its loop stopped: from then on it sends no heartbeat by design
    // (its shutdown, log and threads may take a while longer in the VM before it exits).
    let stopped_at = Arc::new(Mutex::new(None::<Instant>));
    let out = rcs.0.stdout.take().expect("stdout");
    let l2 = Arc::clone(&lines);
    let s2 = Arc::clone(&stopped_at);
    let reader = std::thread::spawn(move || {
        for l in BufReader::new(out).lines().map_while(Result::ok) {
            println!("  rcs| {l}");
            if l.contains("stopped: ") {
                s2.lock().expect("lock").get_or_insert_with(Instant::now);
            }
            l2.lock().expect("lock").push(l);
        }
    });
    // Poll the pressures until the RCS's first status line (2 s into its loop) or its end
    // (its shutdown vents: not looked at).
    let mut lowest = before;
    let t0 = Instant::now();
    while !lines
        .lock()
        .expect("lock")
        .iter()
        .any(|l| l.contains("status: ") || l.contains("stopped: "))
        && rcs.0.try_wait().ok().flatten().is_none()
    {
        assert!(t0.elapsed() < Duration::from_secs(30), "rcs did not run");
        let p = pressures_kpa(&mut s);
        for (lo, v) in lowest.iter_mut().zip(p) {
            if v.is_finite() {
                *lo = lo.min(v);
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let status = rcs.0.wait().expect("rcs exits after its duration");
    // After its run the RCS stops sending: the nodes then time out 150 ms later, as
    // designed; everything below looks at the frames before its loop said it stopped (or
    // before it exited, whichever came first).
    let _ = reader.join();
    let exited = stopped_at
        .lock()
        .expect("lock")
        .unwrap_or_else(Instant::now);
    let lines = lines.lock().expect("lock").clone();
    let frames = mon.snapshot();
    drop(mon);
    // The start-up bus trace, relative to the rcs process's spawn.
    let ms = |t: Instant| t.saturating_duration_since(spawned).as_secs_f64() * 1e3;
    let first = |f: &dyn Fn(&Message) -> bool| frames.iter().find(|(t, m)| *t >= spawned && f(m));
    let mut trace = Vec::new();
    if let Some((t, _)) =
        first(&|m| matches!(m, Message::Heartbeat { node, .. } if node.raw() == 127))
    {
        trace.push(format!("first manager heartbeat {:.1} ms", ms(*t)));
    }
    for n in 1..=3u8 {
        if let Some((t, _)) = first(
            &|m| matches!(m, Message::Nmt { command: canopen::NmtCommand::Start, node: Some(id) } if id.raw() == n),
        ) {
            trace.push(format!("NMT start node {n} {:.1} ms", ms(*t)));
        }
        if let Some((t, _)) = first(
            &|m| matches!(m, Message::Heartbeat { node, state: canopen::NmtState::Operational } if node.raw() == n),
        ) {
            trace.push(format!("node {n} operational {:.1} ms", ms(*t)));
        }
    }
    if let Some((t, _)) = first(&|m| matches!(m, Message::Sync { .. })) {
        trace.push(format!("first SYNC {:.1} ms", ms(*t)));
    }
    let hb: Vec<Instant> = frames
        .iter()
        .filter(|(t, m)| {
            *t >= spawned && matches!(m, Message::Heartbeat { node, .. } if node.raw() == 127)
        })
        .map(|(t, _)| *t)
        .collect();
    let longest_gap_ms = hb
        .windows(2)
        .map(|w| w[1].duration_since(w[0]).as_secs_f64() * 1e3)
        .fold(0.0, f64::max);
    let mean_ms = if hb.len() > 1 {
        hb[hb.len() - 1].duration_since(hb[0]).as_secs_f64() * 1e3 / (hb.len() - 1) as f64
    } else {
        f64::NAN
    };
    println!(
        "[{action}] START-UP TRACE: {}; manager heartbeats {} over the run, mean interval {mean_ms:.2} ms, longest gap {longest_gap_ms:.1} ms",
        trace.join(", "),
        hb.len()
    );
    println!("[{action}] lowest pressures while starting (kPa): {lowest:.1?}");
    assert!(status.success(), "rcs: {status}");
    // No node timed out, none left operational once operational.
    let timeouts: Vec<_> = frames
        .iter()
        .filter(|(t, m)| {
            *t >= spawned
                && *t < exited
                && matches!(m, Message::Emcy { emcy, .. } if emcy.code == 0x8130)
        })
        .map(|(t, m)| format!("{:.1} ms {m:?}", ms(*t)))
        .collect();
    assert!(
        timeouts.is_empty(),
        "[{action}] EMCY 8130h during start-up: {timeouts:?}"
    );
    for n in 1..=3u8 {
        let states: Vec<(Instant, canopen::NmtState)> = frames
            .iter()
            .filter_map(|(t, m)| match m {
                Message::Heartbeat { node, state }
                    if node.raw() == n && *t >= spawned && *t < exited =>
                {
                    Some((*t, *state))
                }
                _ => None,
            })
            .collect();
        let op = states
            .iter()
            .position(|(_, s)| *s == canopen::NmtState::Operational)
            .unwrap_or_else(|| panic!("[{action}] node {n} never operational"));
        let left: Vec<_> = states[op..]
            .iter()
            .filter(|(_, s)| *s != canopen::NmtState::Operational)
            .map(|(t, s)| format!("{:.1} ms {s:?}", ms(*t)))
            .collect();
        assert!(
            left.is_empty(),
            "[{action}] node {n} left operational: {left:?}"
        );
    }
    // No pressure drop at start (vent would drop them to 0 on a node timeout).
    for (k, (lo, b)) in lowest.iter().zip(before).enumerate() {
        assert!(
            *lo >= 0.9 * b - 2.0,
            "[{action}] actuator {k}: pressure fell from {b:.1} to {lo:.1} kPa"
        );
    }
    // The RCS idle when its loop runs, never faulted.
    assert!(
        lines.iter().any(|l| l.contains("status: idle")),
        "[{action}] no idle status line"
    );
    let faults: Vec<_> = lines.iter().filter(|l| l.contains("-> fault")).collect();
    assert!(faults.is_empty(), "[{action}] RCS faulted: {faults:?}");
    let logs = std::fs::read_dir(&log_dir).map_or(0, Iterator::count);
    assert!(logs > 0, "[{action}] the run log was written");
}

#[test]
#[ignore = "needs a kernel with vcan: run by scripts/hil"]
fn shipped_configuration_starts_without_a_node_timeout_hold() {
    shipped_configuration_starts_cleanly("hold");
}

#[test]
#[ignore = "needs a kernel with vcan: run by scripts/hil"]
fn shipped_configuration_starts_without_a_node_timeout_vent() {
    shipped_configuration_starts_cleanly("vent");
}
