//! The manager on the in-memory bus with valve nodes over a trivial model (an output
//! drives the same-numbered input), without the RCS: start-up to ready, set-points out and
//! readings back in counts, a silent node reported, a rebooted node configured again.

use canopen::NodeId;
use valve_node::{AnalogIo, INPUTS, NodeFaults, OUTPUTS, ValveNode};
use valvebus::sim::{self, SimNet};
use valvebus::{BusConfig, BusFault, HostedNode, Manager, ModelIo};

/// Input k (and k + 3) reads output k: the valve's pressure and length follow at once.
#[derive(Debug, Default)]
struct Mirror([i16; OUTPUTS]);

impl AnalogIo for Mirror {
    fn write_output(&mut self, channel: usize, raw: i16) {
        self.0[channel] = raw;
    }
    fn read_inputs(&mut self) -> Option<[i16; INPUTS]> {
        let o = self.0;
        Some([o[0], o[1], o[2], o[0], o[1], o[2]])
    }
}

impl ModelIo for Mirror {
    fn advance(&mut self, _dt_s: f64) {}
}

const DT_S: f64 = 0.002;

fn bus() -> (BusConfig, SimNet<Mirror>, Manager<sim::SimCan<Mirror>>) {
    let cfg = BusConfig::default_for(2);
    let nodes = cfg
        .node_ids()
        .iter()
        .map(|&n| {
            let id = NodeId::new(n).expect("id");
            HostedNode::new(ValveNode::new(
                id,
                cfg.node_config(),
                Mirror::default(),
                [0; 3],
            ))
        })
        .collect();
    let net = SimNet::new(nodes, 1);
    let m = Manager::new(net.manager(), sim::classify, cfg);
    (cfg, net, m)
}

fn started() -> (SimNet<Mirror>, Manager<sim::SimCan<Mirror>>) {
    let (_, net, mut m) = bus();
    let n2 = net.clone();
    m.start_up(|| {
        n2.step(DT_S);
        DT_S
    })
    .expect("start-up");
    assert!(m.ready());
    (net, m)
}

fn tick(net: &SimNet<Mirror>, m: &mut Manager<sim::SimCan<Mirror>>, u: &[f64]) {
    m.advance(DT_S);
    let _ = m.write_valves(u);
    net.step(DT_S);
}

#[test]
fn set_points_go_out_and_readings_come_back() {
    let (net, mut m) = started();
    let u = [0.5, 0.25, 1.0, 0.0, 0.75, 0.1];
    for _ in 0..5 {
        tick(&net, &mut m, &u);
    }
    assert_eq!(m.fault(), None);
    let full = 32767.0;
    for node in 0..2 {
        let (p, l) = m.readings(node).expect("fresh");
        for j in 0..3 {
            let counts = (u[3 * node + j] * full).round();
            assert_eq!(p[j], counts * 0.1, "pressure node {node} ch {j}");
            assert_eq!(l[j], counts * 0.0001, "length node {node} ch {j}");
        }
    }
    assert_eq!(m.write_valves(&[0.0; 5]), Err(BusFault::SliceLength));
}

#[test]
fn a_silent_node_is_reported_and_a_rebooted_one_comes_back() {
    let (net, mut m) = started();
    let silent = NodeFaults {
        silent: true,
        ..NodeFaults::default()
    };
    net.set_node_faults(2, silent);
    let mut seen = None;
    for _ in 0..200 {
        tick(&net, &mut m, &[0.1; 6]);
        if let Some(f) = m.fault() {
            seen = Some(f);
            break;
        }
    }
    assert_eq!(seen, Some(BusFault::NodeSensorTimeout { node: 2 }));
    assert_eq!(m.readings(1), None);
    net.set_node_faults(2, NodeFaults::default());
    net.reboot(2);
    let mut back = false;
    for _ in 0..2000 {
        tick(&net, &mut m, &[0.1; 6]);
        if m.ready() {
            back = true;
            break;
        }
    }
    assert!(
        back,
        "node 2 configured and started again: {}",
        m.counters_line()
    );
    assert!(m.node_counters().any(|(id, c)| id == 2 && c.restarts >= 1));
}
