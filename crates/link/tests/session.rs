//! Handshake, replay, reorder and session-switch behaviour of both ends.

mod common;

use common::*;
use link::wire::{COMMAND_LEN, HELLO_LEN};
use link::{
    Command, CommandAcceptor, EmitError, Inbound, Key, MAX_DATAGRAM_LEN, Outbound, RejectReason,
    Telemetry, TelemetryReceiver,
};
use proptest::prelude::*;

struct Pair {
    rcs: CommandAcceptor,
    ocu: TelemetryReceiver,
    counter: u8,
}

impl Pair {
    fn new() -> Self {
        Self {
            rcs: CommandAcceptor::new(&vector_key(), 3).expect("acceptor"),
            ocu: TelemetryReceiver::new(&vector_key()),
            counter: 0,
        }
    }

    fn fresh(&mut self) -> [u8; 16] {
        self.counter += 1;
        [self.counter; 16]
    }

    fn hello(&mut self) -> Vec<u8> {
        let mut buf = [0u8; HELLO_LEN];
        let nonce = self.fresh();
        let n = self.ocu.hello(nonce, 1, &mut buf).expect("hello");
        buf[..n].to_vec()
    }

    /// Full handshake; returns the Welcome bytes.
    fn connect(&mut self) -> Vec<u8> {
        let hello = self.hello();
        let fresh = self.fresh();
        let welcome = self.rcs.on_hello(&hello, fresh).expect("hello accepted");
        self.ocu
            .on_welcome(welcome.as_bytes())
            .expect("welcome accepted");
        welcome.as_bytes().to_vec()
    }

    fn command(&mut self) -> Vec<u8> {
        let mut cmd = idle_command();
        let mut buf = [0u8; COMMAND_LEN];
        let n = self.ocu.emit_command(&mut cmd, &mut buf).expect("emit");
        buf[..n].to_vec()
    }

    fn telemetry(&mut self) -> Vec<u8> {
        let mut t = Telemetry {
            section_count: 3,
            ..Telemetry::default()
        };
        let mut buf = [0u8; MAX_DATAGRAM_LEN];
        let n = self.rcs.emit_telemetry(&mut t, &mut buf).expect("emit");
        buf[..n].to_vec()
    }
}

#[test]
fn handshake_then_commands_and_telemetry_flow() {
    let mut p = Pair::new();
    p.connect();
    assert_eq!(p.ocu.section_count(), Some(3));
    assert_eq!(
        p.rcs.current_session(),
        None,
        "not current before first command"
    );
    let c1 = p.command();
    let cmd = p.rcs.accept_command(&c1).expect("first command");
    assert_eq!(cmd.sequence, 1);
    assert_eq!(p.rcs.current_session(), p.ocu.session());
    assert_eq!(p.rcs.pending_session(), None);
    let t = p.telemetry();
    let got = p.ocu.accept_telemetry(&t).expect("telemetry");
    assert_eq!(got.sequence, 1);
    assert_eq!(Some(got.session), p.ocu.session());
}

#[test]
fn replayed_and_reordered_commands_are_dropped_without_state_change() {
    let mut p = Pair::new();
    p.connect();
    let c1 = p.command();
    let c2 = p.command();
    let c3 = p.command();
    p.rcs.accept_command(&c1).expect("c1");
    p.rcs.accept_command(&c3).expect("c3 (c2 overtaken)");
    assert_eq!(p.rcs.accept_command(&c2), Err(RejectReason::Replayed));
    assert_eq!(p.rcs.accept_command(&c3), Err(RejectReason::Replayed));
    assert_eq!(p.rcs.accept_command(&c1), Err(RejectReason::Replayed));
    assert_eq!(p.rcs.last_sequence(), Some(3));
    let c4 = p.command();
    assert_eq!(p.rcs.accept_command(&c4).map(|c| c.sequence), Ok(4));
}

#[test]
fn commands_before_any_handshake_are_no_session() {
    let mut p = Pair::new();
    p.connect();
    let c1 = p.command();
    let mut fresh_rcs = CommandAcceptor::new(&vector_key(), 3).expect("acceptor");
    assert_eq!(fresh_rcs.accept_command(&c1), Err(RejectReason::NoSession));
    assert_eq!(fresh_rcs.current_session(), None);
}

#[test]
fn recorded_session_is_useless_in_a_later_session() {
    let mut p = Pair::new();
    p.connect();
    let old: Vec<Vec<u8>> = (0..5).map(|_| p.command()).collect();
    for c in &old[..2] {
        p.rcs.accept_command(c).expect("live");
    }
    // The OCU reconnects (e.g. after a restart): new session.
    p.connect();
    let new1 = p.command();
    p.rcs.accept_command(&new1).expect("new session takes over");
    for c in &old {
        assert_eq!(p.rcs.accept_command(c), Err(RejectReason::WrongSession));
    }
    // Even the old commands with higher sequence numbers than the new session's.
    assert_eq!(p.rcs.last_sequence(), Some(1));
}

#[test]
fn replayed_hello_cannot_kick_the_live_operator() {
    let mut p = Pair::new();
    let hello = p.hello();
    let welcome = p.rcs.on_hello(&hello, [0xAA; 16]).expect("hello");
    p.ocu.on_welcome(welcome.as_bytes()).expect("welcome");
    let c1 = p.command();
    p.rcs.accept_command(&c1).expect("c1");
    let live = p.rcs.current_session();

    // An attacker replays the recorded Hello: the RCS answers (it cannot tell), but the
    // new session is only pending and nobody without the key can use it.
    let replay_answer = p.rcs.on_hello(&hello, [0xBB; 16]).expect("replayed hello");
    assert_eq!(p.rcs.current_session(), live);
    assert_eq!(p.rcs.pending_session(), Some(replay_answer.session()));
    // The live operator keeps control.
    let c2 = p.command();
    assert_eq!(p.rcs.accept_command(&c2).map(|c| c.sequence), Ok(2));
    assert_eq!(p.rcs.current_session(), live);
    // And the OCU ignores the Welcome the replay produced (it answers an old nonce).
    assert_eq!(
        p.ocu.on_welcome(replay_answer.as_bytes()),
        Err(RejectReason::NonceMismatch)
    );
}

#[test]
fn ocu_accepts_only_the_welcome_for_its_latest_hello_once() {
    let mut p = Pair::new();
    let h1 = p.hello();
    let h2 = p.hello();
    let w1 = p.rcs.on_hello(&h1, [1; 16]).expect("w1");
    let w2 = p.rcs.on_hello(&h2, [2; 16]).expect("w2");
    assert_eq!(
        p.ocu.on_welcome(w1.as_bytes()),
        Err(RejectReason::NonceMismatch)
    );
    assert!(p.ocu.awaiting_welcome());
    p.ocu.on_welcome(w2.as_bytes()).expect("w2 accepted");
    assert!(!p.ocu.awaiting_welcome());
    // A duplicate of the same Welcome is not accepted twice (it would reset sequences).
    assert_eq!(
        p.ocu.on_welcome(w2.as_bytes()),
        Err(RejectReason::NonceMismatch)
    );
}

#[test]
fn telemetry_replay_reorder_and_wrong_session_are_rejected() {
    let mut p = Pair::new();
    let mut early = TelemetryReceiver::new(&vector_key());
    p.connect();
    let c = p.command();
    p.rcs.accept_command(&c).expect("c");
    let t1 = p.telemetry();
    let t2 = p.telemetry();
    assert_eq!(early.accept_telemetry(&t1), Err(RejectReason::NotConnected));
    p.ocu.accept_telemetry(&t2).expect("t2");
    assert_eq!(p.ocu.accept_telemetry(&t1), Err(RejectReason::Replayed));
    assert_eq!(p.ocu.accept_telemetry(&t2), Err(RejectReason::Replayed));
    // After reconnecting, old-session telemetry is refused.
    p.connect();
    let t3 = p.telemetry(); // still stamped with the RCS's current (old) session
    assert_eq!(p.ocu.accept_telemetry(&t3), Err(RejectReason::WrongSession));
}

#[test]
fn wrong_key_is_rejected_everywhere_and_changes_nothing() {
    let mut p = Pair::new();
    let mut other = TelemetryReceiver::new(&Key::from_bytes([0x55; 32]));
    let mut buf = [0u8; HELLO_LEN];
    let n = other.hello([7; 16], 0, &mut buf).expect("hello");
    assert_eq!(
        p.rcs.on_hello(&buf[..n], [9; 16]).map(drop),
        Err(RejectReason::BadTag)
    );
    assert_eq!(p.rcs.pending_session(), None);
    p.connect();
    let c = p.command();
    let mut rcs_other = CommandAcceptor::new(&Key::from_bytes([0x55; 32]), 3).expect("rcs");
    assert_eq!(rcs_other.accept_command(&c), Err(RejectReason::BadTag));
}

#[test]
fn handle_dispatches_and_only_draws_randomness_for_hellos() {
    let mut p = Pair::new();
    let hello = p.hello();
    let mut draws = 0;
    let out = p.rcs.handle(&hello, || {
        draws += 1;
        [3; 16]
    });
    let Ok(Inbound::Welcome(w)) = out else {
        panic!("expected welcome, got {out:?}");
    };
    assert!(matches!(
        p.ocu.handle(w.as_bytes()),
        Ok(Outbound::Welcome(_))
    ));
    let c = p.command();
    assert!(matches!(
        p.rcs.handle(&c, || {
            draws += 1;
            [4; 16]
        }),
        Ok(Inbound::Command(_))
    ));
    assert_eq!(draws, 1);
    let t = p.telemetry();
    assert!(matches!(p.ocu.handle(&t), Ok(Outbound::Telemetry(_))));
    // Wrong direction.
    assert_eq!(
        p.rcs.handle(&t, || [0; 16]),
        Err(RejectReason::UnexpectedMessageType)
    );
    assert_eq!(p.ocu.handle(&c), Err(RejectReason::UnexpectedMessageType));
    assert_eq!(
        p.ocu.handle(&hello),
        Err(RejectReason::UnexpectedMessageType)
    );
}

#[test]
fn emitting_without_a_session_is_refused() {
    let mut p = Pair::new();
    let mut cmd = idle_command();
    let mut buf = [0u8; MAX_DATAGRAM_LEN];
    assert_eq!(
        p.ocu.emit_command(&mut cmd, &mut buf),
        Err(EmitError::InvalidField(RejectReason::NotConnected))
    );
    let mut t = Telemetry {
        section_count: 3,
        ..Telemetry::default()
    };
    assert_eq!(
        p.rcs.emit_telemetry(&mut t, &mut buf),
        Err(EmitError::InvalidField(RejectReason::NoSession))
    );
    assert!(CommandAcceptor::new(&vector_key(), 0).is_err());
    assert!(CommandAcceptor::new(&vector_key(), 17).is_err());
}

#[test]
fn a_failed_emit_does_not_burn_a_sequence_number() {
    let mut p = Pair::new();
    p.connect();
    let mut bad = Command {
        stick_x: 3.0,
        ..idle_command()
    };
    let mut buf = [0u8; COMMAND_LEN];
    assert!(p.ocu.emit_command(&mut bad, &mut buf).is_err());
    let c = p.command();
    assert_eq!(p.rcs.accept_command(&c).map(|c| c.sequence), Ok(1));
}

proptest! {
    /// Under any delivery order with duplicates, the RCS accepts exactly the commands whose
    /// sequence exceeds every earlier accepted one, i.e. the accepted sequence strictly
    /// increases, and every rejection is `Replayed`.
    #[test]
    fn any_delivery_order_yields_strictly_increasing_accepts(
        order in prop::collection::vec(0usize..20, 1..60),
    ) {
        let mut p = Pair::new();
        p.connect();
        let cmds: Vec<Vec<u8>> = (0..20).map(|_| p.command()).collect();
        let mut last: Option<u64> = None;
        for i in order {
            let expected_ok = last.is_none_or(|l| (i as u64 + 1) > l);
            match p.rcs.accept_command(&cmds[i]) {
                Ok(c) => {
                    prop_assert!(expected_ok);
                    prop_assert_eq!(c.sequence, i as u64 + 1);
                    last = Some(c.sequence);
                }
                Err(e) => {
                    prop_assert!(!expected_ok);
                    prop_assert_eq!(e, RejectReason::Replayed);
                }
            }
        }
    }

    /// Arbitrary datagrams never change either end's state or panic.
    #[test]
    fn garbage_changes_no_state(junk in prop::collection::vec(prop::collection::vec(any::<u8>(), 0..900), 1..20)) {
        let mut p = Pair::new();
        p.connect();
        let c = p.command();
        p.rcs.accept_command(&c).expect("c");
        let (cur, pend, last) = (p.rcs.current_session(), p.rcs.pending_session(), p.rcs.last_sequence());
        let (sess, tseq) = (p.ocu.session(), p.ocu.last_telemetry_sequence());
        for j in &junk {
            prop_assert!(p.rcs.handle(j, || [0xEE; 16]).is_err());
            prop_assert!(p.ocu.handle(j).is_err());
        }
        prop_assert_eq!((cur, pend, last), (p.rcs.current_session(), p.rcs.pending_session(), p.rcs.last_sequence()));
        prop_assert_eq!((sess, tseq), (p.ocu.session(), p.ocu.last_telemetry_sequence()));
    }
}

proptest! {
    /// Authentic commands with arbitrary session ids and sequences (a buggy peer, or
    /// datagrams recorded from other sessions): the RCS's state moves only on acceptance,
    /// acceptance needs the current or pending session, and the accepted sequence strictly
    /// increases within the current session.
    #[test]
    fn authentic_commands_move_state_only_when_accepted(
        picks in prop::collection::vec((0u8..4, prop_oneof![1u64..8, 1u64..=u64::MAX]), 1..80),
    ) {
        let mut p = Pair::new();
        p.connect();
        let live = p.ocu.session().expect("connected");
        // A pending session too, from a (replayed) Hello nobody answers.
        let h = p.hello();
        let pending = p.rcs.on_hello(&h, [0x77; 16]).expect("hello").session();
        let stranger = link::SessionId([0x99; 16]);
        let auth = link::Authenticator::new(&vector_key());
        for (which, seq) in picks {
            let session = match which {
                0 | 1 => live,
                2 => pending,
                _ => stranger,
            };
            let cmd = Command { session, sequence: seq, ..idle_command() };
            let mut buf = [0u8; COMMAND_LEN];
            cmd.emit(&auth, &mut buf).expect("emit");
            let before = (p.rcs.current_session(), p.rcs.pending_session(), p.rcs.last_sequence());
            match p.rcs.accept_command(&buf) {
                Ok(c) => {
                    prop_assert_eq!(c.sequence, seq);
                    if before.0 == Some(session) {
                        prop_assert!(seq > before.2.expect("current has a sequence"));
                    } else {
                        prop_assert_eq!(before.1, Some(session), "accepted a non-pending session");
                        prop_assert_eq!(p.rcs.pending_session(), None);
                    }
                    prop_assert_eq!(p.rcs.current_session(), Some(session));
                    prop_assert_eq!(p.rcs.last_sequence(), Some(seq));
                }
                Err(e) => {
                    prop_assert!(matches!(e, RejectReason::Replayed | RejectReason::WrongSession), "{:?}", e);
                    prop_assert_eq!(before, (p.rcs.current_session(), p.rcs.pending_session(), p.rcs.last_sequence()));
                }
            }
        }
    }
}

#[test]
fn an_rcs_restart_makes_every_earlier_datagram_useless() {
    let mut p = Pair::new();
    let hello = p.hello();
    let welcome = p.rcs.on_hello(&hello, [0xA1; 16]).expect("hello");
    p.ocu.on_welcome(welcome.as_bytes()).expect("welcome");
    let recorded: Vec<Vec<u8>> = (0..4).map(|_| p.command()).collect();
    p.rcs.accept_command(&recorded[0]).expect("live");
    // The RCS restarts: a new acceptor, no sessions.
    let mut restarted = CommandAcceptor::new(&vector_key(), 3).expect("acceptor");
    for c in &recorded {
        assert_eq!(restarted.accept_command(c), Err(RejectReason::NoSession));
    }
    // A replayed Hello gets a fresh session from the new RNG draw; the recorded commands
    // still carry the old id.
    let offer = restarted
        .on_hello(&hello, [0xB2; 16])
        .expect("replayed hello");
    assert_ne!(offer.session(), welcome.session());
    for c in &recorded {
        assert_eq!(restarted.accept_command(c), Err(RejectReason::WrongSession));
    }
    assert_eq!(restarted.current_session(), None);
    // And the OCU refuses the Welcome the replay produced (old nonce, already used).
    assert_eq!(
        p.ocu.on_welcome(offer.as_bytes()),
        Err(RejectReason::NonceMismatch)
    );
}

#[test]
fn a_replayed_welcome_for_the_outstanding_hello_is_accepted_once_only() {
    // The attacker records Welcome W1 for Hello H1 and replays it while the OCU waits for
    // the answer to a *newer* Hello H2: refused, so an old Welcome cannot steer the OCU to a
    // session the RCS no longer offers.
    let mut p = Pair::new();
    let h1 = p.hello();
    let w1 = p.rcs.on_hello(&h1, [1; 16]).expect("w1");
    p.ocu.on_welcome(w1.as_bytes()).expect("w1 accepted");
    let h2 = p.hello();
    assert_eq!(
        p.ocu.on_welcome(w1.as_bytes()),
        Err(RejectReason::NonceMismatch)
    );
    let w2 = p.rcs.on_hello(&h2, [2; 16]).expect("w2");
    p.ocu.on_welcome(w2.as_bytes()).expect("w2 accepted");
    assert_eq!(p.ocu.session(), Some(w2.session()));
}
