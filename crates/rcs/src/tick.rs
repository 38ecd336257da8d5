//! The loop's per-tick path after the wake-up, as one callable step ([`LoopTick::step`]):
//! the same code [`crate::run::run_loop`] runs every period, so that benchmarks and the
//! zero-allocation test exercise exactly what the loop does, not a copy of it.
//!
//! One step, in order:
//! 1. the wake-up figures go into the loop statistics;
//! 2. the socket is drained to the newest authentic, fresh command ([`Net::drain`]:
//!    receive with the kernel's arrival time, verify, session, sequence and delay checks
//!    on that time; late commands and e-stops reported), rejects and accepted commands
//!    are logged;
//! 3. [`Core::tick_arrivals`]: plant step and read, watchdog and state machine, synergy,
//!    clamp, shape → lengths, controller, valve write; a state or fault change is logged
//!    and reported;
//! 4. the per-tick arm record is enqueued to the run log (with the tick's wake time, the
//!    clock read right after the valve write, and the sequence of the command applied: the
//!    input-to-valve latency join, docs/performance.md), the Foxglove transforms and scene
//!    at `log.scene_rate_hz`; for a plant that moves discs their positions every tick
//!    (`/rcs/objects`), for a simulating plant its physics at the scene rate
//!    ([`crate::physics_rec`]);
//! 5. telemetry is filled, signed and sent every `1 / link.telemetry_rate_hz` of RCS time
//!    ([`TelemetrySchedule`]: on the first tick at or after each deadline, whatever ticks
//!    a stall cost; deadlines a stall skipped are not made up in a burst);
//! 6. every `loop.status_interval_s` the statistics window is closed, logged and reported;
//! 7. the work time (wake-up to here) is recorded.
//!
//! Nothing here allocates or blocks (`crates/rcs/tests/no_alloc.rs` counts it).

use link::Telemetry;

use crate::config::RcsConfig;
use crate::core::{Arrivals, Core, TickInput, TickOutcome};
use crate::event::Event;
use crate::logrec::{LogRecord, RejectRec, StateRec};
use crate::net::{Net, RejectKind};
use crate::physics_rec;
use crate::plant::Plant;
use crate::records::{
    CH_ARM, CH_COMMAND, CH_CONTACT, CH_OBJECTS, CH_PHYSICS, CH_PHYSICS_SCENE, CH_REJECT, CH_SCENE,
    CH_STATE, CH_TF, CH_TIMING, Log, arm_record, command_record, contact_record, fault_cause,
    scene_record, timing_record,
};
use crate::state::{Fault, State};
use crate::telemetry::fill_telemetry;
use crate::timing::{Clock, LoopStats, StatsSnapshot, TickTiming, Timestamp, Waited};

/// What one [`LoopTick::step`] did, beyond the core's own outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The core's outcome.
    pub tick: TickOutcome,
    /// A command was accepted and applied this tick.
    pub command: bool,
    /// A telemetry datagram was sent this tick.
    pub telemetry_sent: bool,
    /// The Foxglove transforms and scene were enqueued this tick.
    pub scene: bool,
    /// The status window was closed this tick.
    pub status: bool,
}

/// The loop's state between ticks: the core, the link endpoint, the log sender, the
/// statistics and the counters of the periodic outputs.
#[derive(Debug)]
pub struct LoopTick<P> {
    pub(crate) core: Core<P>,
    pub(crate) net: Net,
    pub(crate) log: Log,
    pub(crate) stats: LoopStats,
    pub(crate) accepted: u64,
    telemetry: Telemetry,
    tick: u64,
    telemetry_schedule: TelemetrySchedule,
    scene_every: u64,
    /// What each tick's `/rcs/arm` record carries.
    arm_log: crate::logrec::ArmLogPolicy,
    status_every: u64,
    baseline_wake_p99_us: Option<u64>,
    period_ns: u64,
    late_finishes: u64,
    spun_ns: u64,
    holds: u64,
    faults: u64,
}

/// When telemetry is due, on the RCS's clock: every `period_ns` from the first tick,
/// whatever ticks are lost (docs/protocol.md §8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TelemetrySchedule {
    period_ns: u64,
    next_ns: Option<u64>,
}

impl TelemetrySchedule {
    /// One frame every `period_ns` (at least 1 ns).
    #[must_use]
    pub const fn new(period_ns: u64) -> Self {
        Self {
            period_ns: if period_ns == 0 { 1 } else { period_ns },
            next_ns: None,
        }
    }

    /// The schedule for `rate_hz` frames per second.
    #[must_use]
    pub fn from_rate_hz(rate_hz: f64) -> Self {
        Self::new((1e9 / rate_hz).round() as u64)
    }

    /// Whether a frame is due at `now_ns` (then the next deadline moves on past `now_ns`:
    /// deadlines a stall skipped are dropped, not sent in a burst). The first call is due.
    pub fn due(&mut self, now_ns: u64) -> bool {
        let next = *self.next_ns.get_or_insert(now_ns);
        if now_ns < next {
            return false;
        }
        let skipped = (now_ns - next) / self.period_ns;
        self.next_ns = Some(next.saturating_add((skipped + 1).saturating_mul(self.period_ns)));
        true
    }
}

/// Every `rate / hz` ticks, at least every tick.
fn every(rate_hz: f64, hz: f64) -> u64 {
    ((rate_hz / hz).round() as u64).max(1)
}

impl<P: Plant> LoopTick<P> {
    pub(crate) fn new(cfg: &RcsConfig, core: Core<P>, net: Net, log: Log) -> Self {
        let rate = cfg.loop_.rate_hz;
        Self {
            core,
            net,
            log,
            stats: LoopStats::new(),
            accepted: 0,
            telemetry: Telemetry::default(),
            tick: 0,
            telemetry_schedule: TelemetrySchedule::from_rate_hz(cfg.link.telemetry_rate_hz),
            scene_every: every(rate, cfg.log.scene_rate_hz),
            arm_log: crate::logrec::ArmLogPolicy::of(cfg),
            status_every: ((cfg.loop_.status_interval_s * rate).round() as u64).max(1),
            baseline_wake_p99_us: None,
            period_ns: cfg.loop_.period_ns(),
            late_finishes: 0,
            spun_ns: 0,
            holds: 0,
            faults: 0,
        }
    }

    /// Accounts for the wait before this tick (the hybrid wait's spinning).
    pub fn note_wait(&mut self, w: Waited) {
        self.spun_ns = self.spun_ns.saturating_add(w.spun_ns);
    }

    /// Time spent spinning in hybrid waits so far (ns).
    #[must_use]
    pub fn spun_ns(&self) -> u64 {
        self.spun_ns
    }

    /// Ticks that finished after the next deadline (wake latency + work > period).
    #[must_use]
    pub fn late_finishes(&self) -> u64 {
        self.late_finishes
    }

    /// Entries into Holding (the watchdog's stale-command hold) and into Fault so far.
    #[must_use]
    pub fn holds_and_faults(&self) -> (u64, u64) {
        (self.holds, self.faults)
    }

    /// Sets the bare-loop baseline reported beside the status line, and logs it.
    pub fn set_baseline(&mut self, now: Timestamp, baseline: StatsSnapshot) {
        self.baseline_wake_p99_us = Some(baseline.wake_p99_us);
        let rec = timing_record("baseline", baseline, &self.log, &self.net, &self.core);
        self.log.send(CH_TIMING, now, LogRecord::Timing(rec));
    }

    /// The core.
    pub fn core(&self) -> &Core<P> {
        &self.core
    }

    /// The link endpoint.
    pub fn net(&self) -> &Net {
        &self.net
    }

    /// Ticks run so far.
    #[must_use]
    pub fn ticks(&self) -> u64 {
        self.tick
    }

    /// Commands accepted so far.
    #[must_use]
    pub fn accepted(&self) -> u64 {
        self.accepted
    }

    /// The loop statistics.
    #[must_use]
    pub fn stats(&self) -> &LoopStats {
        &self.stats
    }

    /// Log records dropped so far (queue full).
    #[must_use]
    pub fn log_dropped(&self) -> u64 {
        self.log.dropped()
    }

    /// One tick woken at `now` with timing `t` (from [`crate::timing::Scheduler::on_wake`]);
    /// `clock` is read once more at the end for the work time.
    pub fn step<C: Clock>(
        &mut self,
        clock: &C,
        now: Timestamp,
        t: &TickTiming,
        events: &mut impl FnMut(Event),
    ) -> StepOutcome {
        self.stats
            .record_wake(t.period_ns, t.wake_latency_ns, t.missed);
        self.tick += 1;
        let tick = self.tick;
        let log = &self.log;
        let accepted = &mut self.accepted;

        let mut rejected_now = self.net.rejected_total();
        let drained = self.net.drain(
            clock,
            |r| {
                if let RejectKind::Link(_) = r.reason {
                    rejected_now = rejected_now.saturating_add(1);
                }
                log.send(
                    CH_REJECT,
                    now,
                    LogRecord::Reject(RejectRec {
                        reason: r.reason.name(),
                        excess_delay_us: match r.reason {
                            RejectKind::Delayed { excess_delay_us } => Some(excess_delay_us),
                            RejectKind::Link(_) => None,
                        },
                        from: r.from,
                        len: r.len,
                        total: rejected_now,
                    }),
                );
            },
            |c, from, arrived| {
                *accepted += 1;
                log.send(
                    CH_COMMAND,
                    now,
                    LogRecord::Command(command_record(c, from, now, arrived)),
                );
            },
            |o| events(Event::Offered(o.to)),
        );

        let core = &mut self.core;
        let arrivals = Arrivals {
            command: drained.command.as_ref(),
            late: drained.late_by_us.is_some(),
            estop: drained.estop,
            new_session: drained.new_session,
        };
        let out = core.tick_arrivals(now, t.period_ns as f64 * 1e-9, t.dt_s(), arrivals);
        // The valve write is the core tick's last step: this is when the valves got it.
        let valves_written = clock.now();
        let d = out.decision;
        if d.changed_from.is_some() || d.fault_changed {
            let prev = d.changed_from.unwrap_or(d.state);
            match d.state {
                State::Holding if d.changed_from.is_some() => self.holds += 1,
                State::Fault if d.changed_from.is_some() => self.faults += 1,
                _ => {}
            }
            log.send(
                CH_STATE,
                now,
                LogRecord::State(StateRec {
                    from: State::name(prev),
                    to: State::name(d.state),
                    fault: Fault::name(d.fault),
                    cause: fault_cause(d.fault),
                    earlier_fault: Fault::name(d.earlier_fault),
                    tick,
                }),
            );
            events(Event::StateChanged {
                from: prev,
                to: d.state,
                fault: d.fault,
                earlier_fault: d.earlier_fault,
            });
        }
        let logged = self.arm_log.of_tick(tick);
        let mut arm = arm_record(core, logged, tick, now, t, TickInput::of(&arrivals));
        arm.valves_written_mono_ns = valves_written.as_nanos();
        log.send(CH_ARM, now, LogRecord::Arm(arm));
        if !core.discs().is_empty() {
            log.send(
                CH_CONTACT,
                now,
                LogRecord::Contact(contact_record(core, tick)),
            );
        }
        if core.objects_moved() {
            let rec = physics_rec::objects_record(tick, core.discs());
            log.send(CH_OBJECTS, now, LogRecord::Objects(rec));
        }
        let scene = tick.is_multiple_of(self.scene_every);
        if scene {
            let rec = scene_record(core, log.unix_ns(now));
            log.send(CH_TF, now, LogRecord::Frames(rec));
            log.send(CH_SCENE, now, LogRecord::Scene(rec));
            if let Some(p) = physics_rec::physics_record(core, tick, log.unix_ns(now)) {
                log.send(CH_PHYSICS, now, LogRecord::Physics(p));
                log.send(CH_PHYSICS_SCENE, now, LogRecord::PhysicsScene(p));
            }
        }
        let mut telemetry_sent = false;
        if self.telemetry_schedule.due(now.as_nanos()) {
            let now_us = now.as_nanos() / 1000;
            fill_telemetry(
                &mut self.telemetry,
                core,
                now_us,
                &self.stats.last_window(),
                &self.net.counters(),
            );
            telemetry_sent = self.net.send_telemetry(&mut self.telemetry);
        }
        let status = tick.is_multiple_of(self.status_every);
        if status {
            let w = self.stats.close_window();
            // Only plants with counters of their own (SocketCAN) format a line here.
            if let Some(c) = core.plant().counters() {
                tracing::info!("plant: {c}");
            }
            let rec = timing_record("window", w, log, &self.net, core);
            log.send(CH_TIMING, now, LogRecord::Timing(rec));
            events(Event::Status {
                state: core.state(),
                fault: core.fault(),
                earlier_fault: core.earlier_fault(),
                window: w,
                baseline_wake_p99_us: self.baseline_wake_p99_us,
                rejected: self.net.rejected_total(),
                delayed: self.net.delayed(),
                commands_late: self.net.commands_late(),
                plant: core.plant_counters(),
                sensors: core.sensors().summary(),
                log_dropped: log.dropped(),
            });
        }
        let work_ns = clock.now().as_nanos().saturating_sub(now.as_nanos());
        self.stats.record_work(work_ns);
        if t.wake_latency_ns.saturating_add(work_ns) > self.period_ns {
            self.late_finishes += 1;
        }
        StepOutcome {
            tick: out,
            command: drained.command.is_some(),
            telemetry_sent,
            scene,
            status,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::TelemetrySchedule;

    const MS: u64 = 1_000_000;

    /// Sends at each tick from `ticks_ns` the schedule says is due; returns those times.
    fn sent(s: &mut TelemetrySchedule, ticks_ns: impl IntoIterator<Item = u64>) -> Vec<u64> {
        ticks_ns.into_iter().filter(|&t| s.due(t)).collect()
    }

    #[test]
    fn telemetry_is_due_every_period_of_rcs_time_at_the_nominal_rate() {
        let mut s = TelemetrySchedule::from_rate_hz(50.0);
        let got = sent(&mut s, (0..100).map(|k| k * 2 * MS));
        assert_eq!(got, (0..10).map(|k| k * 20 * MS).collect::<Vec<_>>());
    }

    #[test]
    fn lost_ticks_do_not_lower_the_telemetry_rate() {
        // The loop runs at 400 Hz instead of 500 (ticks 2.5 ms apart): still one frame
        // per 20 ms deadline, on the first tick at or after it.
        let mut s = TelemetrySchedule::from_rate_hz(50.0);
        let got = sent(&mut s, (0..400).map(|k| k * 2_500_000));
        assert_eq!(got.len(), 50, "{got:?}");
        for (k, t) in got.iter().enumerate() {
            let deadline = k as u64 * 20 * MS;
            assert!((deadline..deadline + 2_500_000).contains(t), "{k}: {t}");
        }
        // Ticks only every 7 ms (a loaded machine): every deadline still gets its frame
        // as long as a tick falls before the next one.
        let mut s = TelemetrySchedule::from_rate_hz(50.0);
        assert_eq!(sent(&mut s, (0..300).map(|k| k * 7 * MS)).len(), 105);
    }

    #[test]
    fn a_stall_skips_deadlines_without_a_burst_after_it() {
        let mut s = TelemetrySchedule::from_rate_hz(50.0);
        assert!(s.due(0));
        // 150 ms without a tick: one frame after it, then the schedule goes on.
        assert!(s.due(150 * MS));
        assert!(!s.due(152 * MS), "no catch-up burst");
        assert!(!s.due(159 * MS));
        assert!(s.due(160 * MS));
        assert!(s.due(180 * MS));
    }
}
