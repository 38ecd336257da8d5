//! Tests of the link endpoint: draining, session offers, the delay gate, counters.

use super::*;
use crate::timing::MockClock;
use link::TelemetryReceiver;

/// The RCS clock stopped at `now_us` (µs).
fn at(now_us: u64) -> MockClock {
    MockClock::new(now_us * 1000)
}

const GATE: DelayGate = DelayGate::new(100_000, 200);

/// An RCS `Net` on an ephemeral port and a connected OCU side.
fn connected(key: &Key) -> (Net, SocketAddr, UdpSocket, TelemetryReceiver) {
    let mut net = Net::bind("127.0.0.1:0".parse().expect("addr"), key, 3, GATE).expect("bind");
    let addr = net.local_addr().expect("addr");
    let client = UdpSocket::bind("127.0.0.1:0").expect("bind");
    client
        .set_read_timeout(Some(std::time::Duration::from_secs(2)))
        .expect("timeout");
    let mut ocu = TelemetryReceiver::new(key);
    let mut b = [0u8; MAX_DATAGRAM_LEN];
    let n = ocu.hello([1; 16], 0, &mut b).expect("hello");
    client.send_to(&b[..n], addr).expect("send");
    let mut offers = 0;
    for _ in 0..200 {
        net.drain(&at(0), |_| {}, |_, _, _| {}, |_| offers += 1);
        if offers > 0 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let (n, _) = client.recv_from(&mut b).expect("welcome");
    ocu.on_welcome(&b[..n]).expect("valid welcome");
    (net, addr, client, ocu)
}

fn send_at(ocu: &mut TelemetryReceiver, client: &UdpSocket, addr: SocketAddr, sent_at_us: u64) {
    let mut b = [0u8; MAX_DATAGRAM_LEN];
    let mut c = Command {
        sent_at_us,
        ..Command::default()
    };
    let n = ocu.emit_command(&mut c, &mut b).expect("emit");
    client.send_to(&b[..n], addr).expect("send");
}

/// Drains until a datagram has been handled (loopback delivery is not instant).
fn drain_settled(net: &mut Net, now_us: u64) -> (Option<Command>, Vec<Rejected>, usize) {
    let (d, rej, acc) = drain_full(net, now_us);
    (d.command, rej, acc)
}

fn drain_full(net: &mut Net, now_us: u64) -> (Drained, Vec<Rejected>, usize) {
    std::thread::sleep(std::time::Duration::from_millis(30));
    let (mut rej, mut acc) = (Vec::new(), 0);
    let d = net.drain(&at(now_us), |r| rej.push(r), |_, _, _| acc += 1, |_| {});
    (d, rej, acc)
}

#[test]
fn drain_keeps_only_the_newest_command_and_counts_rejects() {
    let key = Key::from_bytes([3; 32]);
    let (mut net, addr, client, mut ocu) = connected(&key);
    // Ten commands wait in the socket (as after a stall of the RCS), plus junk.
    for _ in 0..10 {
        send_at(&mut ocu, &client, addr, 0);
    }
    client.send_to(b"junk", addr).expect("send");
    let (newest, rej, accepted) = drain_settled(&mut net, 0);
    assert_eq!(newest.map(|c| c.sequence), Some(10));
    assert_eq!((accepted, rej.len()), (10, 1));
    assert_eq!(net.rejects().total(), 1);
    assert_eq!(net.rejected_total(), 1);
    assert_eq!(net.peer(), Some(client.local_addr().expect("addr")));
    assert_eq!(
        net.drain(&at(0), |_| {}, |_, _, _| {}, |_| {}),
        Drained::default(),
        "socket drained"
    );
}

/// Hellos an OCU retried while the RCS was busy (its start-up baseline) draw one
/// Welcome, for the newest, which the OCU accepts: a clean start rejects nothing.
#[test]
fn hellos_queued_during_start_up_draw_one_welcome_for_the_newest() {
    let key = Key::from_bytes([8; 32]);
    let mut net = Net::bind("127.0.0.1:0".parse().expect("addr"), &key, 3, GATE).expect("bind");
    let addr = net.local_addr().expect("addr");
    let client = UdpSocket::bind("127.0.0.1:0").expect("bind");
    client
        .set_read_timeout(Some(std::time::Duration::from_millis(300)))
        .expect("timeout");
    let mut ocu = TelemetryReceiver::new(&key);
    let mut b = [0u8; MAX_DATAGRAM_LEN];
    for nonce in [[1; 16], [2; 16], [3; 16]] {
        let n = ocu.hello(nonce, 0, &mut b).expect("hello");
        client.send_to(&b[..n], addr).expect("send");
    }
    std::thread::sleep(std::time::Duration::from_millis(30));
    let mut offers = 0;
    net.drain(&at(0), |_| {}, |_, _, _| {}, |_| offers += 1);
    assert_eq!(offers, 1);
    assert_eq!(
        net.hellos(),
        (1, 2),
        "one answered, two superseded and counted"
    );
    assert_eq!(
        (
            net.counters().hellos_answered,
            net.counters().hellos_superseded
        ),
        (1, 2)
    );
    let (n, _) = client.recv_from(&mut b).expect("a welcome");
    assert!(ocu.on_welcome(&b[..n]).is_ok(), "for the newest Hello");
    assert!(client.recv_from(&mut b).is_err(), "and no other");
}

#[test]
fn the_first_used_command_of_each_session_is_flagged_new() {
    let key = Key::from_bytes([2; 32]);
    let (mut net, addr, client, mut ocu) = connected(&key);
    send_at(&mut ocu, &client, addr, 1_000);
    let (d, _, _) = drain_full(&mut net, 2_000);
    assert!(d.command.is_some() && d.new_session);
    send_at(&mut ocu, &client, addr, 21_000);
    let (d, _, _) = drain_full(&mut net, 22_000);
    assert!(d.command.is_some() && !d.new_session);
    // The OCU starts a new session: its first used command is flagged.
    let mut b = [0u8; MAX_DATAGRAM_LEN];
    let n = ocu.hello([9; 16], 0, &mut b).expect("hello");
    client.send_to(&b[..n], addr).expect("send");
    drain_full(&mut net, 30_000);
    let (n, _) = client.recv_from(&mut b).expect("welcome");
    ocu.on_welcome(&b[..n]).expect("welcome accepted");
    send_at(&mut ocu, &client, addr, 41_000);
    let (d, _, _) = drain_full(&mut net, 42_000);
    assert!(d.command.is_some() && d.new_session);
}

#[test]
fn delay_gate_measures_against_the_session_floor_and_resets_per_session() {
    let mut g = GATE;
    let at = |session: u8, sent_at_us: u64| Command {
        session: SessionId([session; 16]),
        sent_at_us,
        ..Command::default()
    };
    // OCU clock 5 s behind the RCS's, 1 ms base delay.
    let rcs = |ocu: u64| ocu + 5_000_000 + 1_000;
    assert_eq!(g.observe(&at(1, 0), rcs(0)), 0);
    let l = g.observe(&at(1, 20_000), rcs(20_000));
    assert!(!g.is_late(l), "{l}");
    // Held back 150 ms on the way.
    let late = g.observe(&at(1, 40_000), rcs(40_000) + 150_000);
    assert!(late.abs_diff(150_000) < 100 && g.is_late(late), "{late}");
    // Exactly at the bound is still fresh; 1 µs over is late.
    assert!(!g.is_late(100_000) && g.is_late(100_001));
    let just_under = g.observe(&at(1, 60_000), rcs(60_000) + 99_000);
    assert!(!g.is_late(just_under), "{just_under}");
    // A new session whose clock relation differs completely starts over: its first
    // command is the baseline, not "late" against the old session's floor.
    assert_eq!(g.observe(&at(2, 0), rcs(80_000) + 400_000), 0);
    let l = g.observe(&at(2, 20_000), rcs(100_000) + 400_000);
    assert!(!g.is_late(l), "{l}");
}

#[test]
fn a_held_back_command_is_dropped_as_delayed_and_not_used() {
    let key = Key::from_bytes([4; 32]);
    let (mut net, addr, client, mut ocu) = connected(&key);
    // OCU clock: 1_000_000 µs ahead of "now"; base delay 2 ms.
    let ocu_t = |rcs_us: u64| rcs_us + 1_000_000;
    let mut now = 10_000u64;
    send_at(&mut ocu, &client, addr, ocu_t(now - 2_000));
    let (c, rej, _) = drain_settled(&mut net, now);
    assert!(c.is_some() && rej.is_empty());
    // A command stamped at `now + 20 ms` is held back by an attacker and delivered
    // 2 s later: authentic, the newest, and refused as delayed.
    let held_sent = ocu_t(now + 20_000 - 2_000);
    send_at(&mut ocu, &client, addr, held_sent);
    now += 2_020_000;
    let (c, rej, accepted) = drain_settled(&mut net, now);
    assert_eq!(c, None, "a delayed command is never used");
    assert_eq!(accepted, 0, "a delayed command is not logged as accepted");
    assert_eq!(rej.len(), 1);
    let RejectKind::Delayed { excess_delay_us } = rej[0].reason else {
        panic!("{:?}", rej[0])
    };
    // Judged on its arrival: held 2 s, less the real time it then waited in the socket
    // before the read (≥ 30 ms, more if the machine stalls), which is not delay.
    assert!(
        (1_000_000..=2_001_000).contains(&excess_delay_us),
        "{excess_delay_us}"
    );
    assert_eq!(rej[0].reason.name(), "delayed");
    assert_eq!((net.delayed(), net.rejects().total()), (1, 0));
    assert_eq!(net.rejected_total(), 0, "delayed is counted apart");
    assert!(net.commands_late());
    assert_eq!(
        net.reject_counts().collect::<Vec<_>>(),
        vec![("delayed", 1)]
    );
    // Fresh commands are used again.
    send_at(&mut ocu, &client, addr, ocu_t(now + 20_000 - 2_000));
    now += 20_000;
    let (c, rej, _) = drain_settled(&mut net, now);
    assert!(c.is_some() && rej.is_empty(), "{rej:?}");
    assert!(!net.commands_late());
}

fn send_flags(
    ocu: &mut TelemetryReceiver,
    client: &UdpSocket,
    addr: SocketAddr,
    sent_at_us: u64,
    estop: bool,
) {
    let mut b = [0u8; MAX_DATAGRAM_LEN];
    let mut c = Command {
        sent_at_us,
        ..Command::default()
    };
    c.flags.estop = estop;
    let n = ocu.emit_command(&mut c, &mut b).expect("emit");
    client.send_to(&b[..n], addr).expect("send");
}

#[test]
fn a_late_estop_is_reported_and_telemetry_follows_the_late_sender() {
    let key = Key::from_bytes([6; 32]);
    let (mut net, addr, client, mut ocu) = connected(&key);
    let mut now = 10_000u64;
    send_flags(&mut ocu, &client, addr, now, false);
    assert!(drain_full(&mut net, now).0.command.is_some());
    // 10 s later by the RCS's clock, 20 ms later by the OCU's (its host slept).
    now += 10_000_000;
    send_flags(&mut ocu, &client, addr, 30_000, true);
    let (d, rej, accepted) = drain_full(&mut net, now);
    assert_eq!(d.command, None, "late: not used");
    assert!(d.estop, "but its e-stop is");
    assert!(d.late_by_us.is_some_and(|l| l > 9_000_000), "{d:?}");
    assert_eq!((accepted, rej.len()), (0, 1));
    assert!(net.commands_late());
    assert_eq!(net.peer(), Some(client.local_addr().expect("addr")));
    // An e-stop in a superseded (older) command of the same tick counts too.
    send_flags(&mut ocu, &client, addr, 40_000, true);
    send_flags(&mut ocu, &client, addr, 60_000, false);
    let (d, _, _) = drain_full(&mut net, now + 40_000);
    assert!(d.estop && d.command.is_none());
}

#[test]
fn an_rcs_stall_with_commands_waiting_is_not_counted_as_delay() {
    let key = Key::from_bytes([5; 32]);
    let (mut net, addr, client, mut ocu) = connected(&key);
    let mut now = 1_000u64;
    send_at(&mut ocu, &client, addr, now - 500);
    assert!(drain_settled(&mut net, now).0.is_some());
    // The RCS does not drain for 400 ms while the OCU sends every 20 ms: the older
    // waiting commands look late, but only the newest (fresh) one is judged.
    for k in 1..=20 {
        send_at(&mut ocu, &client, addr, now + k * 20_000 - 500);
    }
    now += 400_000 + 300;
    let (c, rej, accepted) = drain_settled(&mut net, now);
    assert_eq!(c.map(|c| c.sequence), Some(21));
    assert!(rej.is_empty(), "{rej:?}");
    assert_eq!((accepted, net.delayed()), (20, 0));
}

/// Issue 20: the RCS thread stalls for 150 ms *inside* a drain while a burst is queued
/// and the OCU keeps sending (real socket, real monotonic clock: the kernel stamps are
/// real time). Datagrams read after the stall keep their arrival times, so the floor
/// stays true: every fresh command after the stall is used, and a command genuinely
/// held back 150 ms is still caught. (Judged on a time taken before the read, the
/// commands that arrived during the stall would have lowered the floor by up to 150 ms
/// and every later fresh command would have been dropped as late.)
#[test]
fn a_stall_inside_a_drain_with_a_burst_queued_keeps_fresh_commands_on_time() {
    use crate::timing::MonotonicClock;
    use std::sync::mpsc;
    use std::time::Duration;
    let key = Key::from_bytes([11; 32]);
    let (mut net, addr, client, mut ocu) = connected(&key);
    let clock = MonotonicClock;
    let mono_us = move || clock.now().as_nanos() / 1000;
    // The OCU: a command every 20 ms stamped on the same monotonic clock (any offset
    // would do), then one held back 150 ms on the way.
    let (done_tx, done_rx) = mpsc::channel();
    let sender = std::thread::spawn(move || {
        for _ in 0..40 {
            send_at(&mut ocu, &client, addr, mono_us());
            std::thread::sleep(Duration::from_millis(20));
        }
        send_at(&mut ocu, &client, addr, mono_us().saturating_sub(150_000));
        done_tx.send(()).expect("main thread waits");
    });
    let mut late = Vec::new();
    let mut used = 0u32;
    let mut read_after_stall = 0u32;
    let mut drains = 0u32;
    let mut sender_done = false;
    loop {
        drains += 1;
        if drains == 100 {
            // A burst queues up while the RCS does not drain for 60 ms.
            std::thread::sleep(Duration::from_millis(60));
        }
        let mut stalled = false;
        let mut accepted_after = 0u32;
        let d = net.drain(
            &clock,
            |_| {},
            |_, _, _| {
                if drains == 100 && !stalled {
                    // The stall, mid-drain: the OCU goes on sending meanwhile.
                    stalled = true;
                    std::thread::sleep(Duration::from_millis(150));
                } else if stalled {
                    accepted_after += 1;
                }
            },
            |_| {},
        );
        if drains == 100 {
            assert!(stalled, "a burst was queued and drained");
            read_after_stall =
                accepted_after + u32::from(d.command.is_some() || d.late_by_us.is_some());
        }
        used += u32::from(d.command.is_some());
        if let Some(l) = d.late_by_us {
            late.push(l);
        }
        if sender_done && d == Drained::default() {
            break;
        }
        sender_done |= done_rx.try_recv().is_ok();
        std::thread::sleep(Duration::from_millis(2));
    }
    sender.join().expect("sender");
    assert!(
        read_after_stall >= 3,
        "commands sent during the stall were read after it: {read_after_stall}"
    );
    // Only the held-back command was late, judged ~150 ms over the floor.
    assert_eq!(late.len(), 1, "fresh commands judged late: {late:?}");
    assert!(late[0] >= 140_000, "{late:?}");
    assert_eq!(net.delayed(), 1);
    assert!(used >= 10, "{used}");
    assert!(net.kernel_stamps(), "SO_TIMESTAMPNS in use");
    assert!(
        net.arrival_stamps().kernel() >= 40,
        "{:?}",
        net.arrival_stamps()
    );
}

/// The mechanism of issue 20 on made-up clocks: stamping the datagrams of a burst with a
/// time from before a stall lowers the floor by the stall, and fresh commands look late.
/// Stamped with their arrivals, the same commands are on time.
#[test]
fn stamps_from_before_a_stall_corrupt_the_floor_arrivals_do_not() {
    let cmd = |sent_at_us: u64| Command {
        session: SessionId([1; 16]),
        sent_at_us,
        ..Command::default()
    };
    // One-way delay 1 ms, same clock. Commands every 20 ms; the RCS stalls 150 ms
    // after taking its tick time at 100 ms.
    let sent = |k: u64| k * 20_000;
    let mut by_tick_time = GATE;
    let mut by_arrival = GATE;
    for k in 0..=5 {
        by_tick_time.observe(&cmd(sent(k)), sent(k) + 1_000);
        by_arrival.observe(&cmd(sent(k)), sent(k) + 1_000);
    }
    // Sent at 120..240 ms during the stall, read after it: the old stamp is 100 ms.
    for k in 6..=12 {
        by_tick_time.observe(&cmd(sent(k)), 100_000);
        by_arrival.observe(&cmd(sent(k)), sent(k) + 1_000);
    }
    let fresh = cmd(sent(13));
    let old = by_tick_time.observe(&fresh, sent(13) + 1_000);
    let new = by_arrival.observe(&fresh, sent(13) + 1_000);
    assert!(by_tick_time.is_late(old), "the defect: {old} us");
    assert!(!by_arrival.is_late(new) && new < 1_000, "{new} us");
}
