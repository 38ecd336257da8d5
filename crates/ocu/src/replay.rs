//! `ocu replay OCU.mcap`: feed a recorded session's raw input events, with their logged
//! times, through the mapping and the operator core again, and check that the same commands
//! come out — so a mapping or operator change can be checked against real sessions.
//!
//! The rebuild follows the loop in [`crate::app`] exactly (the loop was written so that
//! this holds):
//! 1. the start state is [`OperatorState::new`] with the logged section count and start
//!    time, under [`crate::app::operator_config`] of the configuration (the run's own text
//!    from `/ocu/run`, or another file to check a change against the session);
//! 2. each input event at its `at_us`: the passage of time first ([`OperatorState::tick`]),
//!    then [`OperatorState::apply`];
//! 3. each Welcome: [`OperatorState::with_section_count`];
//! 4. each logged command at its `sent_at_us`: tick, then [`OperatorState::intent`], whose
//!    fields must equal the logged command's (floats bit for bit: the log's JSON carries
//!    f32 exactly).
//!
//! What is not replayed: when commands were sent (the pacer's choice depends on the
//! loop's wake-ups; the commands are compared where they were sent), and the link's
//! session and sequence. A log whose writer dropped messages (queue full) may show a
//! difference that is not the mapping's.

use crate::app::operator_config;
use crate::config::OcuConfig;
use crate::link_client::command_from_intent;
use crate::log::CommandView;
use crate::operator::OperatorState;
use crate::session::{Item, Session};
use crate::time::MonoTime;

/// One field that differs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldDiff {
    /// The field's name, as logged.
    pub field: &'static str,
    /// The logged value.
    pub logged: String,
    /// The value the replay produced.
    pub replayed: String,
}

/// The first command that came out differently.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// Its index among the session's commands (0-based).
    pub index: usize,
    /// Its sequence.
    pub sequence: u64,
    /// When it was sent (OCU clock, µs).
    pub sent_at_us: u64,
    /// The fields that differ.
    pub fields: Vec<FieldDiff>,
}

impl std::fmt::Display for Difference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "command {} (sequence {}, sent at {:.6} s) differs:",
            self.index + 1,
            self.sequence,
            self.sent_at_us as f64 * 1e-6
        )?;
        for d in &self.fields {
            write!(
                f,
                " {}: logged {}, replayed {};",
                d.field, d.logged, d.replayed
            )?;
        }
        Ok(())
    }
}

/// What a replay found.
#[derive(Debug, Clone, PartialEq)]
pub enum ReplayOutcome {
    /// Every command came out the same.
    Identical {
        /// Commands compared.
        commands: usize,
        /// Input events re-fed.
        inputs: usize,
    },
    /// The first difference.
    Differs(Difference),
}

fn diff_fields(logged: &CommandView, replayed: &CommandView) -> Vec<FieldDiff> {
    let mut out = Vec::new();
    let mut cmp = |field: &'static str, a: String, b: String| {
        if a != b {
            out.push(FieldDiff {
                field,
                logged: a,
                replayed: b,
            });
        }
    };
    // f32 compared by bits (a NaN would equal itself; -0 and 0 differ, as on the wire).
    let f = |v: f32| format!("{v:?} (0x{:08x})", v.to_bits());
    let (l, r) = (logged, replayed);
    cmp("mode", l.mode.clone(), r.mode.clone());
    cmp("stick_x", f(l.stick_x), f(r.stick_x));
    cmp("stick_y", f(l.stick_y), f(r.stick_y));
    cmp(
        "active_sections",
        format!("{:#b}", l.active_sections),
        format!("{:#b}", r.active_sections),
    );
    cmp(
        "tuned_sections",
        format!("{:#b}", l.tuned_sections),
        format!("{:#b}", r.tuned_sections),
    );
    cmp(
        "wrapping_sections",
        format!("{:#b}", l.wrapping_sections),
        format!("{:#b}", r.wrapping_sections),
    );
    cmp(
        "direct_section",
        l.direct_section.to_string(),
        r.direct_section.to_string(),
    );
    cmp("alpha", f(l.alpha), f(r.alpha));
    cmp(
        "max_curvature_rate_per_m_s",
        f(l.max_curvature_rate_per_m_s),
        f(r.max_curvature_rate_per_m_s),
    );
    cmp(
        "max_length_rate_m_s",
        f(l.max_length_rate_m_s),
        f(r.max_length_rate_m_s),
    );
    cmp("enable", l.enable.to_string(), r.enable.to_string());
    cmp("estop", l.estop.to_string(), r.estop.to_string());
    cmp("rearm", l.rearm.to_string(), r.rearm.to_string());
    cmp(
        "sweep_right",
        l.sweep_right.to_string(),
        r.sweep_right.to_string(),
    );
    out
}

/// Replays `session` under `config` (pure: no clock, no socket).
#[must_use]
pub fn replay(session: &Session, config: &OcuConfig) -> ReplayOutcome {
    let op = operator_config(config, session.run.script);
    let mut state = OperatorState::new(
        &op,
        session.run.sections,
        MonoTime::from_micros(session.run.start_us),
    );
    let (mut commands, mut inputs) = (0usize, 0usize);
    for item in &session.items {
        match item {
            Item::Input(r) => {
                let t = MonoTime::from_micros(r.at_us);
                state = state.tick(&op, t).apply(&op, &r.event, t);
                inputs += 1;
            }
            Item::Welcome { section_count, .. } => {
                state = state.with_section_count(&op, *section_count);
            }
            Item::Command(logged) => {
                let t = MonoTime::from_micros(logged.sent_at_us);
                state = state.tick(&op, t);
                let mut cmd = command_from_intent(&state.intent(t), logged.sent_at_us);
                cmd.sequence = logged.sequence;
                let replayed = CommandView::of(&cmd, logged.reason);
                let fields = diff_fields(logged, &replayed);
                if !fields.is_empty() {
                    return ReplayOutcome::Differs(Difference {
                        index: commands,
                        sequence: logged.sequence,
                        sent_at_us: logged.sent_at_us,
                        fields,
                    });
                }
                commands += 1;
            }
        }
    }
    ReplayOutcome::Identical { commands, inputs }
}
