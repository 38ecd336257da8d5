//! When the next command goes out: send on change, rate-limited, with a heartbeat.
//!
//! A fixed 50 Hz stream makes a stick movement wait up to 20 ms before it even leaves the
//! OCU. [`CommandPacer`] sends a command as soon as the operator's intent changes, but never
//! two changes within `min_interval` (a pad reporting every millisecond must not flood the
//! RCS, which applies one command per tick anyway), and keeps the fixed-rate stream as a
//! heartbeat: with no change, a command goes out `heartbeat` after the previous one, so the
//! RCS's watchdog (docs/protocol.md §8) sees the same stream as before.
//!
//! The rate limit counts from the last *change*, not from a heartbeat: a heartbeat that
//! happened to go out just before the operator moved must not hold the movement back (it
//! did, by up to `min_interval`, for one event in ten in the first measurement,
//! docs/performance.md §6). The stream stays bounded: at most one change per
//! `min_interval` plus one heartbeat per `heartbeat`.
//!
//! Rules (time passed in, nothing read here):
//! 1. nothing sent yet (or after [`CommandPacer::reset`], e.g. a Welcome): send at once;
//! 2. the intent differs from the last one sent and `min_interval` or more has passed since
//!    the last change (or first) command: send ([`SendReason::Change`]);
//! 3. `heartbeat` or more since the last send: send ([`SendReason::Heartbeat`]);
//! 4. otherwise wait until [`CommandPacer::next_deadline`].
//!
//! So (when the caller wakes at the deadlines) two commands are never more than `heartbeat`
//! apart, two change commands never less than `min_interval`, and a change is sent at most
//! `min_interval` after it happened.

use core::time::Duration;

use serde::{Deserialize, Serialize};

use crate::operator::CommandIntent;
use crate::time::MonoTime;

/// Why a command is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SendReason {
    /// The first command (of the run or after a reset).
    First,
    /// The intent changed since the last command.
    Change,
    /// No change for a heartbeat period.
    Heartbeat,
}

/// Invalid pacer settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PacerError {
    /// The minimum interval is zero.
    #[error("the minimum interval between commands must be greater than zero")]
    ZeroMinInterval,
    /// The minimum interval is longer than the heartbeat period.
    #[error("the minimum interval between commands must not exceed the heartbeat period")]
    MinIntervalAboveHeartbeat,
}

/// The send-on-change schedule (pure).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandPacer {
    heartbeat: Duration,
    min_interval: Duration,
    /// The last command sent: when, and what.
    last: Option<(MonoTime, CommandIntent)>,
    /// When the last change (or first) command was sent.
    last_change_at: MonoTime,
}

impl CommandPacer {
    /// A pacer with a `heartbeat` period and a `min_interval` between commands
    /// (`0 < min_interval ≤ heartbeat`).
    pub fn new(heartbeat: Duration, min_interval: Duration) -> Result<Self, PacerError> {
        if min_interval.is_zero() {
            return Err(PacerError::ZeroMinInterval);
        }
        if min_interval > heartbeat {
            return Err(PacerError::MinIntervalAboveHeartbeat);
        }
        Ok(Self {
            heartbeat,
            min_interval,
            last: None,
            last_change_at: MonoTime::ZERO,
        })
    }

    /// Whether a command with `intent` should go out at `now`, and why.
    #[must_use]
    pub fn due(&self, now: MonoTime, intent: &CommandIntent) -> Option<SendReason> {
        let Some((at, sent)) = &self.last else {
            return Some(SendReason::First);
        };
        // A change is named as such even when the heartbeat is due too: `Change` means
        // exactly "differs from the previous command" (the latency join relies on it).
        if sent != intent && now.saturating_since(self.last_change_at) >= self.min_interval {
            Some(SendReason::Change)
        } else if now.saturating_since(*at) >= self.heartbeat {
            Some(SendReason::Heartbeat)
        } else {
            None
        }
    }

    /// A command with `intent` was sent (or its sending attempted) at `now`.
    pub fn on_sent(&mut self, now: MonoTime, intent: CommandIntent) {
        if self.last.as_ref().is_none_or(|(_, sent)| *sent != intent) {
            self.last_change_at = now;
        }
        self.last = Some((now, intent));
    }

    /// Forget the last command: the next [`Self::due`] says [`SendReason::First`].
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// The earliest time [`Self::due`] can say yes for `intent` (`None`: at once).
    #[must_use]
    pub fn next_deadline(&self, intent: &CommandIntent) -> Option<MonoTime> {
        let (at, sent) = self.last.as_ref()?;
        Some(if sent == intent {
            at.saturating_add(self.heartbeat)
        } else {
            self.last_change_at.saturating_add(self.min_interval)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::operator::{OperatorConfig, OperatorState};
    use proptest::prelude::*;

    fn intent(x: f32) -> CommandIntent {
        let cfg = OperatorConfig::default();
        let mut i = OperatorState::new(&cfg, 3, MonoTime::ZERO).intent(MonoTime::ZERO);
        i.stick_x = x;
        i
    }

    fn ms(v: u64) -> MonoTime {
        MonoTime::from_micros(v * 1000)
    }

    #[test]
    fn settings_are_checked() {
        let hb = Duration::from_millis(20);
        assert_eq!(
            CommandPacer::new(hb, Duration::ZERO),
            Err(PacerError::ZeroMinInterval)
        );
        assert_eq!(
            CommandPacer::new(hb, Duration::from_millis(21)),
            Err(PacerError::MinIntervalAboveHeartbeat)
        );
        assert!(CommandPacer::new(hb, hb).is_ok());
    }

    #[test]
    fn change_heartbeat_and_rate_limit() {
        let mut p = CommandPacer::new(Duration::from_millis(20), Duration::from_millis(2)).unwrap();
        assert_eq!(p.due(ms(0), &intent(0.0)), Some(SendReason::First));
        p.on_sent(ms(0), intent(0.0));
        assert_eq!(p.due(ms(1), &intent(0.0)), None, "no change");
        assert_eq!(p.due(ms(1), &intent(0.5)), None, "rate-limited");
        assert_eq!(p.next_deadline(&intent(0.5)), Some(ms(2)));
        assert_eq!(p.due(ms(2), &intent(0.5)), Some(SendReason::Change));
        p.on_sent(ms(2), intent(0.5));
        assert_eq!(p.next_deadline(&intent(0.5)), Some(ms(22)));
        assert_eq!(p.due(ms(21), &intent(0.5)), None);
        assert_eq!(p.due(ms(22), &intent(0.5)), Some(SendReason::Heartbeat));
        assert_eq!(
            p.due(ms(30), &intent(0.1)),
            Some(SendReason::Change),
            "a change is a change even when the heartbeat is due"
        );
        p.on_sent(ms(22), intent(0.5));
        assert_eq!(
            p.due(ms(22), &intent(0.1)),
            Some(SendReason::Change),
            "a heartbeat just sent does not hold a change back"
        );
        p.on_sent(ms(22), intent(0.1));
        assert_eq!(
            p.due(ms(23), &intent(0.2)),
            None,
            "but a change just sent does"
        );
        assert_eq!(p.next_deadline(&intent(0.2)), Some(ms(24)));
        p.reset();
        assert_eq!(p.due(ms(23), &intent(0.5)), Some(SendReason::First));
        assert_eq!(p.next_deadline(&intent(0.5)), None);
    }

    proptest! {
        /// A loop that wakes at the pacer's deadlines and at every change: gaps between
        /// sends stay within the heartbeat, gaps between change sends at least
        /// min_interval, every change goes out within min_interval, and the last command
        /// sent carries the final intent.
        #[test]
        fn gaps_and_change_delay_are_bounded(
            min_us in 100u64..5_000,
            extra_hb_us in 0u64..30_000,
            changes in proptest::collection::vec((0u64..40_000, -1.0f32..1.0), 1..40),
        ) {
            let hb_us = min_us + extra_hb_us;
            let mut p = CommandPacer::new(
                Duration::from_micros(hb_us),
                Duration::from_micros(min_us),
            ).unwrap();
            // Change times (cumulative) and values.
            let mut t = 0u64;
            let mut timeline = Vec::new();
            for (dt, x) in &changes {
                t += dt;
                timeline.push((t, *x));
            }
            let end = t + 2 * hb_us;
            let mut now = 0u64;
            let mut cur = intent(0.0);
            let mut next_change = 0usize;
            let mut sends: Vec<(u64, CommandIntent)> = Vec::new();
            // Since when the intent has differed from the last command sent.
            let mut pending_since: Option<u64> = None;
            while now <= end {
                while next_change < timeline.len() && timeline[next_change].0 <= now {
                    cur = intent(timeline[next_change].1);
                    next_change += 1;
                }
                let unsent = sends.last().is_none_or(|(_, s)| *s != cur);
                pending_since = if unsent { pending_since.or(Some(now)) } else { None };
                let at = MonoTime::from_micros(now);
                if p.due(at, &cur).is_some() {
                    if let Some(since) = pending_since.take() {
                        prop_assert!(now - since <= min_us, "change waited {} us", now - since);
                    }
                    p.on_sent(at, cur);
                    sends.push((now, cur));
                }
                let deadline = p.next_deadline(&cur).map_or(now, MonoTime::as_micros);
                let change_at = timeline.get(next_change).map_or(u64::MAX, |c| c.0);
                let wake = deadline.min(change_at).max(now + 1);
                now = wake;
            }
            for w in sends.windows(2) {
                let gap = w[1].0 - w[0].0;
                prop_assert!(gap <= hb_us, "gap {gap} us");
            }
            // Change sends: those whose intent differs from the command before.
            let changes: Vec<u64> = sends
                .windows(2)
                .filter(|w| w[0].1 != w[1].1)
                .map(|w| w[1].0)
                .collect();
            for w in changes.windows(2) {
                prop_assert!(w[1] - w[0] >= min_us, "changes {} us apart", w[1] - w[0]);
            }
            prop_assert_eq!(sends.last().map(|s| s.1), Some(cur));
        }
    }
}
