//! What the loop tells the operator: [`Event`]s, sent by value from the loop thread (no
//! allocation there) and printed through `tracing` by the thread that joins it.

use std::net::SocketAddr;

use crate::core::PlantCounters;
use crate::state::{Fault, State};
use crate::timing::StatsSnapshot;

/// Something the operator should see, sent by value from the loop thread to the thread
/// that prints (see [`crate::run::RcsHandle::join`]).
// By value on purpose: the loop thread never allocates, and the large variant (the status
// line, with per-actuator sensor counts) is sent once per status interval.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// A session was offered to an OCU.
    Offered(SocketAddr),
    /// The state changed.
    StateChanged {
        /// Before.
        from: State,
        /// After.
        to: State,
        /// The fault after.
        fault: Fault,
        /// The fault an e-stop superseded.
        earlier_fault: Fault,
    },
    /// The periodic status line.
    Status {
        /// State.
        state: State,
        /// Fault.
        fault: Fault,
        /// The fault an e-stop superseded.
        earlier_fault: Fault,
        /// The window's figures.
        window: StatsSnapshot,
        /// Baseline wake latency p99 (µs).
        baseline_wake_p99_us: Option<u64>,
        /// Rejected datagrams so far (the link's reasons).
        rejected: u32,
        /// Authentic commands dropped as delayed so far.
        delayed: u32,
        /// The newest authentic command was late.
        commands_late: bool,
        /// Plant I/O failure counters.
        plant: PlantCounters,
        /// Per-actuator sensor validity (`docs/sensing.md`).
        sensors: crate::sensors::SensorSummary,
        /// Log records dropped so far.
        log_dropped: u64,
    },
}

impl Event {
    /// Prints the event via tracing.
    pub fn trace(&self) {
        match *self {
            Self::Offered(to) => tracing::info!("session offered to {to}"),
            Self::StateChanged {
                from,
                to: State::Fault,
                fault,
                earlier_fault,
            } => {
                if earlier_fault == Fault::None {
                    tracing::warn!("state {} -> fault: {fault}", State::name(from));
                } else {
                    tracing::warn!(
                        "state {} -> fault: {fault} (during an earlier fault: {earlier_fault})",
                        State::name(from)
                    );
                }
            }
            Self::StateChanged { from, to, .. } => {
                tracing::info!("state {} -> {}", State::name(from), State::name(to))
            }
            Self::Status {
                state,
                fault,
                earlier_fault,
                window: w,
                baseline_wake_p99_us,
                rejected,
                delayed,
                commands_late,
                plant,
                sensors,
                log_dropped,
            } => tracing::info!(
                "status: {}{} | {:.1} Hz, period p50/p99/max {}/{}/{} us, wake p99 {} us (bare-loop baseline {}), work p99 {} us, overruns {} | rejects {}, delayed {}{} | plant: valve writes refused {} ({} in the window), reads refused {}, dropout ticks {} | {sensors} | log dropped {}",
                State::name(state),
                status_fault(fault, earlier_fault),
                w.rate_hz,
                w.period_p50_us,
                w.period_p99_us,
                w.period_max_us,
                w.wake_p99_us,
                baseline_wake_p99_us.map_or_else(|| "-".to_string(), |b| format!("{b} us")),
                w.work_p99_us,
                w.overruns,
                rejected,
                delayed,
                if commands_late {
                    " (commands arrive LATE)"
                } else {
                    ""
                },
                plant.write_failures,
                plant.write_failures_in_window,
                plant.read_failures,
                plant.dropout_ticks,
                log_dropped
            ),
        }
    }
}

/// ` (fault: …)` for the status line, naming a fault an e-stop superseded.
pub(crate) fn status_fault(fault: Fault, earlier: Fault) -> String {
    match (fault, earlier) {
        (Fault::None, _) => String::new(),
        (f, Fault::None) => format!(" ({f})"),
        (f, e) => format!(" ({f}; earlier: {e})"),
    }
}
