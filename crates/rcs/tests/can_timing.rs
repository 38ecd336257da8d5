//! Timing rules of the CAN manager under a mock clock on the in-memory bus (issue 18):
//! the manager heartbeat on the tick nearest its due time without drift, SDO retries only
//! after their timeout measured from the send (an answer in the same drain taken first),
//! and the keep-alive between start-up and the loop: no node times out however long the
//! RCS's set-up takes.

use canopen::{Message, NmtState};
use rcs::config::{PlantConfig, RcsConfig};
use rcs::core::Core;
use rcs::plant::Plant;
use rcs::plant::can::{CanOpenPlant, SimCan, SimNet, emulated_net};
use rcs::state::State;
use rcs::timing::{MockClock, Timestamp};
use valvebus::sim::{self, SimFaults};

#[path = "tools/can_rig.rs"]
mod can_rig;
use can_rig::{BusClock, config, emulated_params};

fn plant_on(cfg: &RcsConfig, faults: SimFaults) -> (SimNet, CanOpenPlant<SimCan>) {
    let PlantConfig::SocketCan(c) = cfg.plant else {
        panic!("socketcan plant")
    };
    let net = emulated_net(&cfg.arm, emulated_params(), &c.bus, 7);
    net.set_faults(faults);
    net.keep_trace();
    let plant = CanOpenPlant::new(net.manager(), sim::classify, c.bus);
    (net, plant)
}

fn start(net: &SimNet, plant: &mut CanOpenPlant<SimCan>, period_ns: u64) {
    let clock = BusClock {
        clock: MockClock::new(0),
        net,
    };
    plant.start_up(&clock, period_ns).expect("start-up");
}

/// Manager heartbeat times (µs) in the trace from `from_us` on.
fn manager_heartbeats(net: &SimNet, from_us: u64) -> Vec<u64> {
    net.trace()
        .into_iter()
        .filter(|&(t, mine, f)| mine && t >= from_us && f.id() == 0x77F)
        .map(|(t, _, _)| t)
        .collect()
}

/// Runs the plant as the loop does for `ticks` ticks of `dt_us(k)`: the bus, then
/// advance, then the valve writes.
fn run(net: &SimNet, plant: &mut CanOpenPlant<SimCan>, ticks: u64, dt_us: impl Fn(u64) -> u64) {
    let u = vec![0.3; plant.actuator_count()];
    for k in 0..ticks {
        let dt = dt_us(k) as f64 * 1e-6;
        net.step(dt);
        plant.advance(dt);
        let _ = plant.write_valves(&u);
    }
}

/// Checks the heartbeats: each within `tol_us` of `t0 + k·interval` (no drift), and the
/// mean interval within `mean_tol_us` of the configured one.
fn assert_on_time(hb: &[u64], interval_us: u64, tol_us: u64, mean_tol_us: f64) {
    assert!(hb.len() > 50, "{} heartbeats", hb.len());
    let t0 = hb[0];
    for (k, &t) in hb.iter().enumerate() {
        let due = t0 + k as u64 * interval_us;
        assert!(
            t.abs_diff(due) <= tol_us,
            "heartbeat {k} at {t} us, due {due} us (drift {} us)",
            t as i64 - due as i64
        );
    }
    let mean = (hb[hb.len() - 1] - t0) as f64 / (hb.len() - 1) as f64;
    assert!(
        (mean - interval_us as f64).abs() <= mean_tol_us,
        "mean interval {mean} us, configured {interval_us} us"
    );
}

#[test]
fn manager_heartbeat_on_the_nearest_tick_without_drift_at_a_jittered_500_hz() {
    let cfg = config("");
    let (net, mut plant) = plant_on(&cfg, SimFaults::default());
    start(&net, &mut plant, 2_000_000);
    let from = net.now_us();
    // 1.8..2.2 ms ticks (a loop with wake jitter), deterministic.
    run(&net, &mut plant, 10_000, |k| 1800 + (k * 7919 % 401));
    let hb = manager_heartbeats(&net, from);
    // No drift: every heartbeat within a (longest) tick of its due time; the mean interval
    // equals 50 ms to well within one tick (the old "one heartbeat_ms after the last"
    // rule ran one tick slow about half the time: +2 %, drifting without bound).
    assert_on_time(&hb, 50_000, 2200, 100.0);
}

#[test]
fn manager_heartbeat_at_ticks_that_do_not_divide_it_averages_heartbeat_ms() {
    let cfg = config("");
    let (net, mut plant) = plant_on(&cfg, SimFaults::default());
    start(&net, &mut plant, 3_000_000);
    let from = net.now_us();
    run(&net, &mut plant, 4000, |_| 3000);
    let hb = manager_heartbeats(&net, from);
    // 3 ms ticks: intervals of 48 or 51 ms, each heartbeat on the tick nearest its due
    // time (within half a tick of it, so within a tick of the first one's grid), the mean
    // within one tick of 50 ms.
    let intervals: Vec<u64> = hb.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(
        intervals.iter().all(|&i| i == 48_000 || i == 51_000),
        "{intervals:?}"
    );
    assert_on_time(&hb, 50_000, 3000, 3000.0);
}

#[test]
fn manager_heartbeat_after_a_stall_resumes_without_a_burst() {
    let cfg = config("");
    let (net, mut plant) = plant_on(&cfg, SimFaults::default());
    start(&net, &mut plant, 2_000_000);
    let from = net.now_us();
    // One 400 ms tick (a stalled machine), then 2 ms ticks.
    run(&net, &mut plant, 1000, |k| {
        if k == 100 { 400_000 } else { 2000 }
    });
    let hb = manager_heartbeats(&net, from);
    let min = hb
        .windows(2)
        .map(|w| w[1] - w[0])
        .min()
        .expect("heartbeats");
    assert!(
        min >= 48_000,
        "no catch-up burst: shortest interval {min} us"
    );
}

/// SDO requests in the trace: (time µs, node, index, sub).
fn sdo_requests(net: &SimNet) -> Vec<(u64, u8, u16, u8)> {
    net.trace()
        .into_iter()
        .filter(|&(_, mine, _)| mine)
        .filter_map(|(t, _, f)| match Message::parse(&f) {
            Ok(Message::SdoRequest { node, req }) => {
                let (i, s) = req.address();
                Some((t, node.raw(), i, s))
            }
            _ => None,
        })
        .collect()
}

/// Every repeat of the same SDO request to the same node came at least `timeout_us`
/// after the try before it; returns the number of repeats.
fn assert_retries_after_timeout(net: &SimNet, timeout_us: u64) -> usize {
    let reqs = sdo_requests(net);
    let mut repeats = 0;
    for (k, &(t, n, i, s)) in reqs.iter().enumerate() {
        // The previous request to this node (one SDO at a time per node).
        if let Some(&(tp, _, ip, sp)) = reqs[..k].iter().rev().find(|r| r.1 == n)
            && (ip, sp) == (i, s)
        {
            repeats += 1;
            assert!(
                t - tp >= timeout_us,
                "node {n}: {i:04X}h:{s} again after {} us (timeout {timeout_us} us)",
                t - tp
            );
        }
    }
    repeats
}

fn sdo_retries(plant: &CanOpenPlant<SimCan>) -> u64 {
    plant.node_counters().map(|(_, c)| c.sdo_retries).sum()
}

#[test]
fn sdo_answers_delayed_within_the_timeout_are_never_retried() {
    let cfg = config("");
    // 40 ms to the manager with up to 6 ms jitter (reordering): every answer is in
    // before its 50 ms timeout.
    let (net, mut plant) = plant_on(
        &cfg,
        SimFaults {
            delay_us: 40_000,
            jitter_us: 6_000,
            ..SimFaults::default()
        },
    );
    start(&net, &mut plant, 2_000_000);
    assert_eq!(sdo_retries(&plant), 0, "{}", plant.counters_line());
    assert_eq!(assert_retries_after_timeout(&net, 50_000), 0);
}

#[test]
fn sdo_answer_arriving_in_the_drain_where_the_timeout_expires_is_taken_first() {
    let cfg = config("");
    // The node hears a request on the bus step after it was sent (2 ms) and answers at
    // once; 48 ms more to the manager: the answer is in the drain of the very tick at
    // which the request's 50 ms run out. It is taken, not retried.
    let (net, mut plant) = plant_on(
        &cfg,
        SimFaults {
            delay_us: 48_000,
            ..SimFaults::default()
        },
    );
    start(&net, &mut plant, 2_000_000);
    assert_eq!(sdo_retries(&plant), 0, "{}", plant.counters_line());
    assert_eq!(assert_retries_after_timeout(&net, 50_000), 0);
}

#[test]
fn sdo_answers_later_than_the_timeout_are_retried_only_after_it() {
    let cfg = config("");
    // 62 ms: each answer comes after its timeout, so each step is tried twice; the late
    // answer to the first try is taken and the script moves on.
    let (net, mut plant) = plant_on(
        &cfg,
        SimFaults {
            delay_us: 62_000,
            jitter_us: 3_000,
            ..SimFaults::default()
        },
    );
    start(&net, &mut plant, 2_000_000);
    let repeats = assert_retries_after_timeout(&net, 50_000);
    assert!(repeats > 0, "a 62 ms answer must be retried");
    assert_eq!(
        repeats as u64,
        sdo_retries(&plant),
        "{}",
        plant.counters_line()
    );
}

/// Heartbeats of nodes not operational: (time µs, node, state).
type Left = Vec<(u64, u8, NmtState)>;
/// EMCY 8130h: (time µs, node).
type Timeouts = Vec<(u64, u8)>;

/// Node state changes and EMCY 8130h seen on the bus from `from_us` on.
fn node_trouble(net: &SimNet, from_us: u64) -> (Left, Timeouts) {
    let mut left = Vec::new();
    let mut emcy = Vec::new();
    for (t, mine, f) in net.trace() {
        if mine || t < from_us {
            continue;
        }
        match Message::parse(&f) {
            Ok(Message::Heartbeat { node, state }) if state != NmtState::Operational => {
                left.push((t, node.raw(), state));
            }
            Ok(Message::Emcy { node, emcy: e }) if e.code == 0x8130 => emcy.push((t, node.raw())),
            _ => {}
        }
    }
    (left, emcy)
}

/// Start-up, then `setup_s` of set-up (with or without the keep-alive), then the loop.
fn long_setup(
    keep_alive: bool,
    setup_s: f64,
    action: &str,
) -> (SimNet, Core<CanOpenPlant<SimCan>>, u64) {
    let cfg = config(&format!("on_communication_loss = \"{action}\""));
    let (net, mut plant) = plant_on(&cfg, SimFaults::default());
    start(&net, &mut plant, 2_000_000);
    let ready_us = net.now_us();
    let steps = (setup_s / 0.002).round() as u64;
    for _ in 0..steps {
        net.step(0.002);
        if keep_alive {
            plant.keep_alive(0.002).expect("keep-alive");
        }
    }
    let mut core = Core::new(&cfg, plant).expect("core");
    let mut t_ns = net.now_us() * 1000;
    for _ in 0..500 {
        t_ns += 2_000_000;
        net.step(0.002);
        core.tick(Timestamp::from_nanos(t_ns), 0.002, 0.002, None);
    }
    (net, core, ready_us)
}

#[test]
fn keep_alive_across_a_long_set_up_keeps_every_node_operational() {
    for action in ["hold", "vent"] {
        // 1.5 s: key, socket, log and the 1 s baseline with margin.
        let (net, core, ready_us) = long_setup(true, 1.5, action);
        let (left, emcy) = node_trouble(&net, ready_us);
        assert!(
            left.is_empty(),
            "{action}: nodes left operational: {left:?}"
        );
        assert!(emcy.is_empty(), "{action}: EMCY 8130h: {emcy:?}");
        assert_eq!(core.plant().fault(), None, "{action}");
        assert_eq!(core.state(), State::Idle, "{action}");
        // With vent, the pressures were never dropped: the nodes kept their outputs.
        for node in 1..=3u8 {
            let out = net.with_node(node, |n| n.outputs()).expect("node");
            assert!(
                out.iter().all(|&o| o > 0),
                "{action}: node {node} outputs {out:?}"
            );
        }
    }
}

#[test]
fn without_the_keep_alive_a_long_set_up_times_the_nodes_out() {
    // The failure the keep-alive prevents (issue 18), so the test above can fail.
    let (net, core, ready_us) = long_setup(false, 1.5, "vent");
    let (left, emcy) = node_trouble(&net, ready_us);
    assert!(!emcy.is_empty(), "EMCY 8130h expected");
    assert!(!left.is_empty(), "nodes leave operational");
    assert_ne!(core.state(), State::Idle);
}
