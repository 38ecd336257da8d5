//! `ocu latency OCU.mcap RCS.mcap`: the input-to-valve latency of a session, from the
//! timestamps in both run logs (one machine: both use `CLOCK_MONOTONIC`; loopback).
//!
//! The chain, per input event that changed the command:
//! 1. **event → sent**: the event's time (`event_us`: a script event's due time, a pad or
//!    key event's read time) to the send of the first command after it, which must be a
//!    `change` command (one that differs from the command before it);
//! 2. **sent → accepted**: that command's send to the wake of the RCS tick that accepted
//!    it (`received_mono_ns`): the loopback hop plus the wait for the next tick;
//! 3. **accepted → valves**: that tick's wake to its valve write (`valves_written_mono_ns`);
//! 4. **end to end**: the event to the valve write.
//!
//! Which events count: for each `change` command, the earliest input event logged after
//! the previous command (events in between are the ones the command carries; if the
//! earliest of them did not itself change anything, its figure is too long, so the
//! latency script changes the stick at every event). `first` and `heartbeat` commands
//! carry no change. A command the RCS did not accept (before the session, or lost) is
//! counted and left out.

use crate::log::CommandView;
use crate::pacer::SendReason;
use crate::rcs_log::RcsLog;
use crate::session::{Item, Session};

/// Samples of one stage (ns), and their quantiles.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Stage {
    /// The samples, sorted.
    pub samples_ns: Vec<u64>,
}

impl Stage {
    fn new(mut samples_ns: Vec<u64>) -> Self {
        samples_ns.sort_unstable();
        Self { samples_ns }
    }

    /// The `q` quantile (nearest rank, 0 < q ≤ 1), `None` without samples.
    #[must_use]
    pub fn quantile(&self, q: f64) -> Option<u64> {
        let n = self.samples_ns.len();
        if n == 0 {
            return None;
        }
        let rank = ((q * n as f64).ceil() as usize).clamp(1, n);
        self.samples_ns.get(rank - 1).copied()
    }

    /// The largest sample.
    #[must_use]
    pub fn max(&self) -> Option<u64> {
        self.samples_ns.last().copied()
    }
}

/// The join's result.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    /// The RCS loop rate (Hz).
    pub loop_rate_hz: f64,
    /// `change` commands in the OCU log.
    pub change_commands: usize,
    /// Of those, not found in the RCS log (not accepted).
    pub not_accepted: usize,
    /// Of those accepted, whose tick has no arm record (log dropped, or run ended).
    pub no_tick: usize,
    /// Event → command sent.
    pub event_to_sent: Stage,
    /// Command sent → accepted by the RCS tick.
    pub sent_to_accepted: Stage,
    /// Accepted → that tick's valve write.
    pub accepted_to_valves: Stage,
    /// Event → valve write.
    pub end_to_end: Stage,
}

impl Report {
    /// The target of issue 12 for the end-to-end p99: one RCS period + 200 µs (ns).
    #[must_use]
    pub fn target_ns(&self) -> u64 {
        let period_ns = if self.loop_rate_hz > 0.0 {
            (1e9 / self.loop_rate_hz).round() as u64
        } else {
            0
        };
        period_ns + 200_000
    }

    /// Whether the end-to-end p99 meets [`Self::target_ns`] (`None` without samples).
    #[must_use]
    pub fn meets_target(&self) -> Option<bool> {
        self.end_to_end
            .quantile(0.99)
            .map(|p| p <= self.target_ns())
    }
}

/// Why the join cannot be made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum JoinError {
    /// The OCU log does not place its clock on `CLOCK_MONOTONIC`.
    #[error("the OCU log has no CLOCK_MONOTONIC origin (not recorded on Linux?)")]
    NoMonotonicOrigin,
}

/// Joins an OCU session with the RCS log of the same run (pure).
pub fn join(ocu: &Session, rcs: &RcsLog) -> Result<Report, JoinError> {
    let origin_ns = ocu.run.mono_origin_ns.ok_or(JoinError::NoMonotonicOrigin)?;
    let mono = |us: u64| origin_ns.saturating_add(us.saturating_mul(1000));
    let accepted: std::collections::HashMap<(u64, u64), u64> = rcs
        .commands
        .iter()
        .map(|c| ((c.sequence, c.sent_at_us), c.received_mono_ns))
        .collect();
    let ticks: std::collections::HashMap<u64, u64> = rcs
        .ticks
        .iter()
        .map(|t| (t.tick_mono_ns, t.valves_written_mono_ns))
        .collect();

    let mut r = Report {
        loop_rate_hz: rcs.loop_rate_hz,
        ..Report::default()
    };
    let (mut s1, mut s2, mut s3, mut s4) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    // The earliest input event since the previous command (event time, µs).
    let mut first_event_us: Option<u64> = None;
    for item in &ocu.items {
        match item {
            Item::Input(i) => {
                first_event_us.get_or_insert(i.event_us);
            }
            Item::Welcome { .. } => {}
            Item::Command(c) => {
                let event = first_event_us.take();
                if c.reason != Some(SendReason::Change) {
                    continue;
                }
                r.change_commands += 1;
                let Some(event_us) = event else { continue };
                let Some(&acc_ns) = accepted.get(&(c.sequence, c.sent_at_us)) else {
                    r.not_accepted += 1;
                    continue;
                };
                let Some(&valves_ns) = ticks.get(&acc_ns) else {
                    r.no_tick += 1;
                    continue;
                };
                push_stages(
                    c,
                    event_us,
                    acc_ns,
                    valves_ns,
                    &mono,
                    [&mut s1, &mut s2, &mut s3, &mut s4],
                );
            }
        }
    }
    r.event_to_sent = Stage::new(s1);
    r.sent_to_accepted = Stage::new(s2);
    r.accepted_to_valves = Stage::new(s3);
    r.end_to_end = Stage::new(s4);
    Ok(r)
}

fn push_stages(
    c: &CommandView,
    event_us: u64,
    acc_ns: u64,
    valves_ns: u64,
    mono: &impl Fn(u64) -> u64,
    [s1, s2, s3, s4]: [&mut Vec<u64>; 4],
) {
    let event_ns = mono(event_us);
    let sent_ns = mono(c.sent_at_us);
    s1.push(sent_ns.saturating_sub(event_ns));
    s2.push(acc_ns.saturating_sub(sent_ns));
    s3.push(valves_ns.saturating_sub(acc_ns));
    s4.push(valves_ns.saturating_sub(event_ns));
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let period_us = if self.loop_rate_hz > 0.0 {
            1e6 / self.loop_rate_hz
        } else {
            f64::NAN
        };
        writeln!(
            f,
            "RCS loop {:.0} Hz (period {:.0} us); {} change commands, {} not accepted by the RCS, {} without a logged tick",
            self.loop_rate_hz, period_us, self.change_commands, self.not_accepted, self.no_tick
        )?;
        writeln!(
            f,
            "{:<22} {:>7} {:>9} {:>9} {:>9} {:>9}",
            "stage (us)", "n", "p50", "p90", "p99", "max"
        )?;
        let us = |v: Option<u64>| {
            v.map_or_else(|| "-".to_string(), |x| format!("{:.1}", x as f64 / 1000.0))
        };
        for (name, s) in [
            ("event -> sent", &self.event_to_sent),
            ("sent -> accepted", &self.sent_to_accepted),
            ("accepted -> valves", &self.accepted_to_valves),
            ("end to end", &self.end_to_end),
        ] {
            writeln!(
                f,
                "{:<22} {:>7} {:>9} {:>9} {:>9} {:>9}",
                name,
                s.samples_ns.len(),
                us(s.quantile(0.5)),
                us(s.quantile(0.9)),
                us(s.quantile(0.99)),
                us(s.max())
            )?;
        }
        match self.meets_target() {
            Some(ok) => write!(
                f,
                "target: end-to-end p99 <= one RCS period + 200 us = {:.0} us: {}",
                self.target_ns() as f64 / 1000.0,
                if ok { "met" } else { "NOT met" }
            ),
            None => write!(f, "target: no samples"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::InputEvent;
    use crate::log::{InputRec, RunRec};
    use crate::rcs_log::{RcsCommand, RcsTick};

    fn cmd(seq: u64, at_us: u64, reason: SendReason) -> Item {
        let mut c = crate::link_client::command_from_intent(
            &crate::operator::OperatorState::new(
                &crate::operator::OperatorConfig::default(),
                3,
                crate::time::MonoTime::ZERO,
            )
            .intent(crate::time::MonoTime::ZERO),
            at_us,
        );
        c.sequence = seq;
        Item::Command(CommandView::of(&c, Some(reason)))
    }

    fn input(at_us: u64, event_us: u64) -> Item {
        Item::Input(InputRec {
            at_us,
            event_us,
            event: InputEvent::Stick { x: 0.5, y: 0.0 },
        })
    }

    #[test]
    fn joins_the_stages_and_skips_heartbeats_and_unaccepted() {
        let origin = 1_000_000_000u64;
        let session = Session {
            run: RunRec {
                config_path: String::new(),
                config_toml: String::new(),
                script: true,
                start_us: 0,
                sections: 3,
                mono_origin_ns: Some(origin),
            },
            items: vec![
                cmd(1, 100, SendReason::First),
                input(1_000, 990),
                cmd(2, 1_010, SendReason::Change),
                cmd(3, 21_010, SendReason::Heartbeat),
                input(30_000, 30_000),
                input(30_000, 30_000),
                cmd(4, 30_005, SendReason::Change),
                input(40_000, 40_000),
                cmd(5, 40_001, SendReason::Change),
            ],
        };
        let ns = |us: u64| origin + us * 1000;
        let rcs = RcsLog {
            loop_rate_hz: 500.0,
            commands: vec![
                RcsCommand {
                    sequence: 2,
                    sent_at_us: 1_010,
                    received_mono_ns: ns(2_000),
                },
                RcsCommand {
                    sequence: 4,
                    sent_at_us: 30_005,
                    received_mono_ns: ns(32_000),
                },
                // sequence 5 never arrived
            ],
            ticks: vec![
                RcsTick {
                    tick_mono_ns: ns(2_000),
                    valves_written_mono_ns: ns(2_030),
                    command_sequence: 2,
                },
                RcsTick {
                    tick_mono_ns: ns(32_000),
                    valves_written_mono_ns: ns(32_040),
                    command_sequence: 4,
                },
            ],
        };
        let r = join(&session, &rcs).unwrap();
        assert_eq!((r.change_commands, r.not_accepted, r.no_tick), (3, 1, 0));
        assert_eq!(r.event_to_sent.samples_ns, vec![5_000, 20_000]);
        assert_eq!(r.sent_to_accepted.samples_ns, vec![990_000, 1_995_000]);
        assert_eq!(r.accepted_to_valves.samples_ns, vec![30_000, 40_000]);
        assert_eq!(r.end_to_end.samples_ns, vec![1_040_000, 2_040_000]);
        assert_eq!(r.target_ns(), 2_200_000);
        assert_eq!(r.meets_target(), Some(true));
        let no_origin = Session {
            run: RunRec {
                mono_origin_ns: None,
                ..session.run.clone()
            },
            ..session
        };
        assert_eq!(join(&no_origin, &rcs), Err(JoinError::NoMonotonicOrigin));
    }

    #[test]
    fn quantiles_are_nearest_rank() {
        let s = Stage::new((1..=100).rev().collect());
        assert_eq!(s.quantile(0.5), Some(50));
        assert_eq!(s.quantile(0.99), Some(99));
        assert_eq!(s.max(), Some(100));
        assert_eq!(Stage::default().quantile(0.5), None);
    }
}
