//! The CAN plant over the in-memory bus with emulated valve nodes, under a mock clock:
//! start-up, the loop reaching a setpoint, and every timeout and fault of
//! `docs/can-protocol.md` (drops, delay, reordering, a silent node, a reboot, a frozen
//! TPDO, bus-off, a full transmit queue, the nodes' own command timeout, EMCY).

use canopen::{Message, NmtCommand, NmtState};
use link::{Command, CommandFlags, Mode};
use octarm_kin::PlanarShape;
use rcs::config::{PlantConfig, RcsConfig};
use rcs::core::Core;
use rcs::plant::can::{CanOpenPlant, SimCan, SimNet, emulated_net};
use rcs::plant::{Plant, PlantFault};
use rcs::state::{Fault, State};
use rcs::timing::{Clock, MockClock, Timestamp};
use valve_node::NodeFaults;
use valvebus::StartupError;
use valvebus::sim::{self, SimError, SimFaults};

const DT_NS: u64 = 2_000_000;
const DT_S: f64 = 0.002;

#[path = "tools/can_rig.rs"]
mod can_rig;
use can_rig::{BusClock, config, emulated_params};

fn plant_on(cfg: &RcsConfig, seed: u64) -> (SimNet, CanOpenPlant<SimCan>) {
    let PlantConfig::SocketCan(c) = cfg.plant else {
        panic!("socketcan plant")
    };
    let net = emulated_net(&cfg.arm, emulated_params(), &c.bus, seed);
    let plant = CanOpenPlant::new(net.manager(), sim::classify, c.bus);
    (net, plant)
}

fn started(cfg: &RcsConfig) -> (SimNet, CanOpenPlant<SimCan>, u64) {
    let (net, mut plant) = plant_on(cfg, 7);
    net.keep_trace();
    let clock = BusClock {
        clock: MockClock::new(0),
        net: &net,
    };
    plant.start_up(&clock, DT_NS).expect("start-up");
    let t = clock.now().as_nanos();
    (net, plant, t)
}

/// The loop over the bus: each tick the bus runs for dt, then the core ticks.
struct Sim {
    net: SimNet,
    core: Core<CanOpenPlant<SimCan>>,
    t_ns: u64,
    seq: u64,
}

impl Sim {
    fn new(cfg: &RcsConfig) -> Self {
        let (net, plant, t_ns) = started(cfg);
        Self {
            net,
            core: Core::new(cfg, plant).expect("core"),
            t_ns,
            seq: 0,
        }
    }
    fn tick(&mut self, cmd: Option<Command>) -> rcs::core::TickOutcome {
        self.t_ns += DT_NS;
        self.net.step(DT_S);
        let cmd = cmd.map(|mut c| {
            self.seq += 1;
            c.sequence = self.seq;
            c.sent_at_us = self.t_ns / 1000;
            c
        });
        self.core
            .tick(Timestamp::from_nanos(self.t_ns), DT_S, DT_S, cmd.as_ref())
    }
    fn run(&mut self, ticks: u64) {
        for _ in 0..ticks {
            self.tick(None);
        }
    }
    /// Ticks until the plant reports a fault; returns it and the time it took (ms).
    fn until_fault(&mut self, max_ticks: u64) -> (PlantFault, f64) {
        let t0 = self.t_ns;
        for _ in 0..max_ticks {
            self.tick(None);
            if let Some(f) = self.core.plant().fault() {
                return (f, (self.t_ns - t0) as f64 * 1e-6);
            }
        }
        panic!("no plant fault within {max_ticks} ticks")
    }
}

fn rearm() -> Command {
    Command {
        mode: Mode::Direct,
        stick_x: 0.0,
        stick_y: 0.0,
        active_sections: 0b111,
        tuned_sections: 0,
        wrapping_sections: 0,
        direct_section: 0,
        alpha: 1.0,
        max_curvature_rate_per_m_s: 1.0,
        max_length_rate_m_s: 1.0,
        flags: CommandFlags {
            rearm: true,
            ..CommandFlags::default()
        },
        ..Command::default()
    }
}

#[test]
fn startup_checks_identity_configures_and_starts_every_node() {
    let cfg = config("vendor_id = 0x0054434F\non_communication_loss = \"vent\"\n");
    let (net, mut plant, t_ns) = started(&cfg);
    assert!(plant.fault().is_none(), "{:?}", plant.fault());
    assert!(plant.ready());
    let mut r = [rcs::plant::Reading::MISSING; 9];
    plant.read(&mut r).expect("read");
    assert!(r.iter().all(rcs::plant::Reading::is_valid), "{r:?}");
    let ms = t_ns as f64 * 1e-6;
    assert!(ms < 200.0, "start-up took {ms} ms");
    for id in 1..=3u8 {
        assert_eq!(
            net.with_node(id, |n| n.state()),
            Some(NmtState::Operational)
        );
    }
    // Node 2's frames from the manager, in order: pre-operational, the SDO script
    // (device type, vendor id, 6443h/6444h x3, 1017h, 1016h), start.
    let to2: Vec<Message> = net
        .trace()
        .into_iter()
        .filter(|(_, from_manager, _)| *from_manager)
        .filter_map(|(_, _, f)| Message::parse(&f).ok())
        .filter(|m| match m {
            Message::Nmt { node, .. } => node.is_some_and(|n| n.raw() == 2),
            Message::SdoRequest { node, .. } => node.raw() == 2,
            _ => false,
        })
        .collect();
    let names: Vec<String> = to2
        .iter()
        .map(|m| match m {
            Message::Nmt { command, .. } => format!("{command:?}"),
            Message::SdoRequest { req, .. } => {
                let (i, s) = req.address();
                format!("{i:04X}:{s}")
            }
            _ => unreachable!(),
        })
        .collect();
    assert_eq!(
        names,
        [
            "EnterPreOperational",
            "1000:0",
            "1018:1",
            "6443:1",
            "6444:1",
            "6443:2",
            "6444:2",
            "6443:3",
            "6444:3",
            "1017:0",
            "1016:1",
            "Start"
        ]
    );
    assert!(matches!(
        to2.last(),
        Some(Message::Nmt {
            command: NmtCommand::Start,
            ..
        })
    ));
}

#[test]
fn wrong_identity_refuses_startup_in_words() {
    let cfg = config("vendor_id = 0x12345678\n");
    let (net, mut plant) = plant_on(&cfg, 1);
    let clock = BusClock {
        clock: MockClock::new(0),
        net: &net,
    };
    let e = plant.start_up(&clock, DT_NS).expect_err("must refuse");
    assert!(
        matches!(
            e,
            StartupError::WrongIdentity {
                node: 1,
                sub: 1,
                expected: 0x1234_5678,
                found: 0x0054_434F
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("vendor id"), "{e}");
}

#[test]
fn silent_node_at_startup_is_named() {
    let cfg = config("startup_timeout_ms = 300\n");
    let (net, mut plant) = plant_on(&cfg, 1);
    net.set_faults(SimFaults {
        silent: vec![3],
        ..SimFaults::default()
    });
    let clock = BusClock {
        clock: MockClock::new(0),
        net: &net,
    };
    let e = plant.start_up(&clock, DT_NS).expect_err("must refuse");
    assert!(
        matches!(
            e,
            StartupError::SdoTimeout {
                node: 3,
                index: 0x1000,
                sub: 0
            }
        ),
        "{e:?}"
    );
}

#[test]
fn loop_over_the_bus_reaches_and_holds_the_setpoint() {
    let cfg = config("");
    let mut sim = Sim::new(&cfg);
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
    sim.core.set_setpoint(&target);
    let err = |sim: &Sim| {
        let sp = sim.core.length_setpoints_m().to_vec();
        let mut e: f64 = 0.0;
        for id in 1..=3u8 {
            let l: Vec<f64> = sim
                .net
                .with_node(id, |n| n.io().plant().true_lengths_m().collect())
                .expect("node");
            for (j, x) in l.iter().enumerate() {
                e = e.max((x - sp[3 * usize::from(id - 1) + j]).abs());
            }
        }
        e
    };
    sim.run(1500);
    assert!(
        sim.core.plant().fault().is_none(),
        "{:?}",
        sim.core.plant().fault()
    );
    assert_eq!(sim.core.state(), State::Idle);
    // The bus adds one SYNC period of delay and 0.1 mm / 0.1 kPa quantisation.
    assert!(err(&sim) < 1e-3, "after 3 s: max error {} m", err(&sim));
    sim.run(500);
    assert!(
        err(&sim) < 1e-3,
        "held after 4 s: max error {} m",
        err(&sim)
    );
    for (m, t) in sim.core.measured().iter().zip(&target) {
        assert!((m.length_m - t.length_m).abs() < 1.5e-3, "{m:?} vs {t:?}");
    }
    let c = sim.core.plant().bus_counters();
    assert_eq!((c.tx_full, c.errors), (0, 0));
    // The totals telemetry and the log carry, and the per-node counters of the log.
    use rcs::plant::Plant;
    let t = sim.core.plant().io_totals();
    assert_eq!((t.rx_frames, t.tx_frames), (c.rx_frames, c.tx_frames));
    assert!(t.rx_frames > 2000 && t.tx_frames > 2000, "{t:?}");
    assert_eq!((t.timeouts, t.errors), (0, 0));
    let mut nodes = [rcs::plant::NodeIo::default(); rcs::plant::MAX_NODES];
    assert_eq!(sim.core.plant().node_io(&mut nodes), 3);
    assert_eq!(nodes.map(|n| n.node)[..3], [1, 2, 3]);
    assert!(
        nodes[..3]
            .iter()
            .all(|n| n.rx_frames > 600 && n.tx_frames > 0)
    );
    let mut tel = link::Telemetry::default();
    rcs::run::fill_telemetry(
        &mut tel,
        &sim.core,
        1,
        &rcs::timing::StatsSnapshot::default(),
        &rcs::net::LinkCounters::default(),
    );
    assert_eq!(u64::from(tel.plant_io.bus_rx_frames), t.rx_frames);
}

#[test]
fn silent_node_faults_within_the_tpdo_then_the_heartbeat_timeout() {
    let cfg = config("");
    let mut sim = Sim::new(&cfg);
    sim.run(50);
    sim.net.set_faults(SimFaults {
        silent: vec![2],
        ..SimFaults::default()
    });
    let (f, ms) = sim.until_fault(100);
    assert_eq!(f, PlantFault::NodeSensorTimeout { node: 2 });
    // 20 ms TPDO timeout; the last TPDO came within one tick before the silence.
    assert!(
        ms > 18.0 && ms <= 22.0 + 2.0,
        "sensor timeout after {ms} ms"
    );
    sim.tick(None);
    assert_eq!(sim.core.state(), State::Fault);
    assert_eq!(
        sim.core.fault(),
        Fault::Plant(PlantFault::NodeSensorTimeout { node: 2 })
    );
    // Its readings are missing, the others' are not.
    assert!(sim.core.readings()[3..6].iter().all(|r| !r.is_valid()));
    assert!(sim.core.readings()[0..3].iter().all(|r| r.is_valid()));
    // Heartbeat timeout 150 ms (heartbeats every 50 ms).
    let mut hb_ms = None;
    for k in 0..100 {
        sim.tick(None);
        if sim.core.plant().fault() == Some(PlantFault::NodeSilent { node: 2 }) {
            hb_ms = Some(ms + 2.0 * (k + 2) as f64);
            break;
        }
    }
    let hb_ms = hb_ms.expect("heartbeat timeout");
    assert!(
        hb_ms > 100.0 && hb_ms <= 152.0 + 2.0,
        "heartbeat timeout after {hb_ms} ms"
    );
    let c: Vec<_> = sim.core.plant().node_counters().collect();
    assert_eq!((c[1].1.tpdo_timeouts, c[1].1.heartbeat_timeouts), (1, 1));
    // The status line shows them (through the boxed trait object as the loop holds it).
    let boxed: Box<dyn Plant> = Box::new(plant_on(&cfg, 1).1);
    assert!(boxed.counters().is_some_and(|l| l.contains("node 2: rx 0")));
    let line = sim.core.plant().counters().expect("counters");
    assert!(
        line.contains("node 2:") && line.contains("hb-timeouts 1 pdo-timeouts 1"),
        "{line}"
    );
    assert_eq!((c[0].1.tpdo_timeouts, c[0].1.heartbeat_timeouts), (0, 0));
    // Telemetry's bus totals and the log's per-node counters see both timeouts.
    assert_eq!(sim.core.plant().io_totals().timeouts, 2);
    let mut nodes = [rcs::plant::NodeIo::default(); rcs::plant::MAX_NODES];
    sim.core.plant().node_io(&mut nodes);
    assert_eq!(
        (nodes[1].node, nodes[1].timeouts, nodes[0].timeouts),
        (2, 2, 0)
    );
}

#[test]
fn drops_jitter_and_reordering_within_the_timeouts_do_not_fault() {
    let cfg = config("");
    let mut sim = Sim::new(&cfg);
    sim.net.set_faults(SimFaults {
        drop_to_manager: 0.05,
        drop_to_nodes: 0.05,
        jitter_us: 3000,
        ..SimFaults::default()
    });
    for _ in 0..1500 {
        sim.tick(None);
        assert_eq!(sim.core.plant().fault(), None);
    }
    assert_eq!(sim.core.state(), State::Idle);
}

#[test]
fn delay_longer_than_the_tpdo_timeout_faults() {
    let cfg = config("");
    let mut sim = Sim::new(&cfg);
    sim.run(20);
    sim.net.set_faults(SimFaults {
        delay_us: 30_000,
        ..SimFaults::default()
    });
    let (f, ms) = sim.until_fault(100);
    assert!(
        matches!(f, PlantFault::NodeSensorTimeout { node: 1 }),
        "{f:?}"
    );
    assert!(ms <= 24.0, "{ms}");
}

#[test]
fn node_reboot_mid_run_faults_then_is_reconfigured_and_rearm_works() {
    let cfg = config("");
    let mut sim = Sim::new(&cfg);
    sim.run(50);
    sim.net.reboot(1);
    let (f, ms) = sim.until_fault(10);
    assert_eq!(f, PlantFault::NodeNotOperational { node: 1, state: 0 });
    assert!(ms <= 4.0, "boot-up seen after {ms} ms");
    sim.tick(None);
    assert_eq!(sim.core.state(), State::Fault);
    // The manager configures and starts it again; the fault clears in the plant, the RCS
    // stays latched until re-armed.
    let mut cleared = false;
    for _ in 0..200 {
        sim.tick(None);
        if sim.core.plant().fault().is_none() {
            cleared = true;
            break;
        }
    }
    assert!(cleared, "still {:?}", sim.core.plant().fault());
    assert_eq!(
        sim.net.with_node(1, |n| n.state()),
        Some(NmtState::Operational)
    );
    assert_eq!(sim.core.state(), State::Fault);
    // The rebooted node's pressures return to what the valves are commanded; until they
    // agree with the model again its readings stay invalid and a re-arm is refused
    // ("plant healthy", docs/sensing.md).
    sim.tick(Some(rearm()));
    let mut waited = 0;
    while !sim.core.sensors().all_valid() {
        assert_eq!(sim.core.state(), State::Fault);
        sim.tick(None);
        waited += 1;
        assert!(waited < 500, "{:?}", sim.core.sensors().reason(0));
    }
    sim.tick(Some(rearm()));
    assert_eq!(sim.core.state(), State::Armed, "{}", sim.core.fault());
    let c: Vec<_> = sim.core.plant().node_counters().collect();
    assert_eq!(c[0].1.restarts, 1);
}

#[test]
fn frozen_tpdo_faults_after_the_frozen_limit() {
    let cfg = config("");
    let mut sim = Sim::new(&cfg);
    sim.run(20);
    sim.net.set_faults(SimFaults {
        frozen_tpdo: vec![3],
        ..SimFaults::default()
    });
    let (f, ms) = sim.until_fault(400);
    assert_eq!(f, PlantFault::NodeSensorFrozen { node: 3 });
    assert!(ms > 498.0 && ms <= 504.0, "frozen after {ms} ms");
}

#[test]
fn bus_off_and_error_passive_fault_and_restart_clears() {
    let cfg = config("");
    let mut sim = Sim::new(&cfg);
    sim.run(10);
    sim.net.inject_error(SimError::ErrorPassive);
    sim.tick(None);
    assert_eq!(sim.core.plant().fault(), Some(PlantFault::BusErrorPassive));
    sim.net.inject_error(SimError::BusOff);
    sim.tick(None);
    assert_eq!(sim.core.plant().fault(), Some(PlantFault::BusOff));
    assert_eq!(sim.core.state(), State::Fault);
    sim.net.inject_error(SimError::Restarted);
    sim.tick(None);
    assert_eq!(sim.core.plant().fault(), None);
    let c = sim.core.plant().bus_counters();
    assert_eq!((c.bus_off, c.error_passive, c.errors), (1, 1, 3));
}

#[test]
fn full_transmit_queue_is_the_write_error() {
    let cfg = config("");
    let (net, mut plant, _) = started(&cfg);
    net.set_faults(SimFaults {
        tx_capacity: 2,
        ..SimFaults::default()
    });
    net.step(DT_S);
    plant.advance(DT_S);
    assert_eq!(plant.write_valves(&[0.5; 9]), Err(PlantFault::TxQueueFull));
    assert!(plant.bus_counters().tx_full >= 1);
    net.set_faults(SimFaults::default());
    net.step(DT_S);
    plant.advance(DT_S);
    assert_eq!(plant.write_valves(&[0.5; 9]), Ok(()));
}

/// When the RCS stops (killed: no more heartbeats, RPDOs or SYNC), each node's own
/// heartbeat consumer (1016h) times out and applies 6443h/6444h.
/// Outputs before and after, the time the nodes timed out (ms), their states after.
type NodeTimeout = (Vec<[i16; 3]>, Vec<[i16; 3]>, f64, Vec<NmtState>);

fn node_timeout(action: &str) -> NodeTimeout {
    let cfg = config(&format!("on_communication_loss = \"{action}\"\n"));
    let mut sim = Sim::new(&cfg);
    sim.run(100);
    // The RCS is gone after its last tick: the nodes apply its last RPDO on its last
    // SYNC, then only the bus and the nodes run on.
    sim.net.step(DT_S);
    let before: Vec<[i16; 3]> = (1..=3)
        .map(|id| sim.net.with_node(id, |n| n.outputs()).expect("node"))
        .collect();
    let mut at = None;
    for k in 1..200u32 {
        sim.net.step(DT_S);
        if at.is_none() && sim.net.with_node(1, |n| n.state()) == Some(NmtState::PreOperational) {
            at = Some(2.0 * f64::from(k + 1));
        }
    }
    let after: Vec<[i16; 3]> = (1..=3)
        .map(|id| sim.net.with_node(id, |n| n.outputs()).expect("node"))
        .collect();
    let states = (1..=3)
        .map(|id| sim.net.with_node(id, |n| n.state()).expect("node"))
        .collect();
    (before, after, at.expect("node timed out"), states)
}

#[test]
fn node_command_timeout_vents_when_configured_to() {
    let (before, after, ms, states) = node_timeout("vent");
    assert!(before.iter().flatten().any(|&c| c > 1000), "{before:?}");
    assert_eq!(after, vec![[0; 3]; 3]);
    // 150 ms consumer time after the last manager heartbeat (sent every 50 ms).
    assert!(ms > 100.0 && ms <= 154.0, "node timeout after {ms} ms");
    assert!(states.iter().all(|&s| s == NmtState::PreOperational));
}

#[test]
fn node_command_timeout_holds_when_configured_to() {
    let (before, after, _, states) = node_timeout("hold");
    assert_eq!(before, after);
    assert!(states.iter().all(|&s| s == NmtState::PreOperational));
}

#[test]
fn stuck_valve_emergency_is_a_fault_in_words() {
    let cfg = config("");
    let mut sim = Sim::new(&cfg);
    sim.run(10);
    sim.net.set_node_faults(
        2,
        NodeFaults {
            stuck_valve: Some(1),
            ..NodeFaults::default()
        },
    );
    let (f, _) = sim.until_fault(5);
    assert_eq!(
        f,
        PlantFault::NodeEmergency {
            node: 2,
            code: 0x2300
        }
    );
    assert_eq!(
        f.to_string(),
        "CAN node 2: emergency 0x2300 (current, device output side (output stage))"
    );
    // Cleared by the node's EMCY 0000h.
    sim.net.set_node_faults(2, NodeFaults::default());
    sim.run(2);
    assert_eq!(sim.core.plant().fault(), None);
}

/// With `sync_divisor = 2` the ticks without SYNC send no valve frames; they report the
/// newest SYNC tick's outcome, so a bus that refuses every SYNC round's frames trips the
/// consecutive write-failure rule within `valve_write_failure_ticks` ticks (issue 19:
/// before, every other tick reported success and the rule could never trip).
#[test]
fn sync_divisor_two_still_trips_the_write_failure_rule() {
    let cfg = config("sync_divisor = 2\ntpdo_timeout_ms = 500\nfrozen_tpdo_ms = 0\n");
    let limit = u64::from(cfg.safety.valve_write_failure_ticks);
    let mut sim = Sim::new(&cfg);
    sim.run(100);
    assert_eq!(sim.core.plant_counters().write_failures, 0);
    // The transmit queue takes one frame per step: a SYNC round (3 RPDOs + SYNC) fails.
    sim.net.set_faults(SimFaults {
        tx_capacity: 1,
        ..SimFaults::default()
    });
    let mut refused = 0;
    for k in 1..=2 * limit {
        let out = sim.tick(None);
        refused += u64::from(out.write_refused.is_some());
        if out.decision.state == State::Fault {
            assert!(
                matches!(
                    out.decision.fault,
                    Fault::ValveWrites(PlantFault::TxQueueFull)
                ),
                "{}",
                out.decision.fault
            );
            assert!(k <= limit + 2, "after {k} ticks");
            assert!(refused >= limit, "{refused}");
            return;
        }
    }
    panic!("no fault; {:?}", sim.core.plant_counters());
}
