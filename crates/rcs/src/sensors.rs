//! What the RCS believes about each actuator's sensors, tick by tick
//! (`docs/sensing.md`): plausibility of every reading from the arm file's validated limits,
//! the model gate of the [`Estimator`], the per-actuator invalid counts and windows, and
//! the state estimate the control path uses instead of the raw readings.
//!
//! A reading of actuator `i` is **invalid** this tick when
//! 1. it is missing (NaN, or the whole read was refused);
//! 2. its length is outside `[length_min_m − m, length_max_m + m]`
//!    (`m = safety.length_margin_m`), or its pressure outside `[−m_p, supply + m_p]`
//!    (`m_p = safety.pressure_margin_kpa`);
//! 3. it moved from the actuator's last valid reading faster than the actuator can
//!    ([`RateBounds`]);
//! 4. it disagreed with the model for `estimator.gate_ticks` ticks in a row, or
//! 5. the actuator's previous reading was invalid and this one still disagrees with the
//!    model (an invalid streak ends only on a reading that agrees with the model again).
//!
//! An invalid reading is never used: the controller gets NaN for that actuator
//! (feedforward plus the held integral: its hold value), the estimate follows the model
//! alone from the last valid one. `safety.sensor_dropout_ticks` invalid ticks in a row of
//! one actuator, or more than `safety.sensor_invalid_percent` % of the last
//! `safety.failure_window_ticks`, are a fault naming the actuator and the reason.
//!
//! Nothing here allocates after [`Sensors::new`].

use core::fmt;

use crate::config::{ArmConfig, EstimatorConfig, SensingSafety};
use crate::estimator::Estimator;
use crate::plant::Reading;
use crate::timing::Timestamp;

/// Why a reading was invalid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SensorReason {
    /// No reading (NaN, or the read was refused).
    Missing,
    /// The length is outside the actuator's range plus the margin.
    LengthOutOfRange,
    /// The pressure is outside `[−margin, supply + margin]`.
    PressureOutOfRange,
    /// The length moved faster than the actuator can.
    LengthTooFast,
    /// The pressure moved faster than the valve can.
    PressureTooFast,
    /// The length disagreed with the model for the gate's ticks (stuck or drifting).
    LengthDisagreesWithModel,
    /// The pressure disagreed with the model for the gate's ticks (stuck or drifting).
    PressureDisagreesWithModel,
}

impl SensorReason {
    /// A stable kebab-case name (log, telemetry text).
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Missing => "missing",
            Self::LengthOutOfRange => "length-out-of-range",
            Self::PressureOutOfRange => "pressure-out-of-range",
            Self::LengthTooFast => "length-too-fast",
            Self::PressureTooFast => "pressure-too-fast",
            Self::LengthDisagreesWithModel => "length-disagrees-with-model",
            Self::PressureDisagreesWithModel => "pressure-disagrees-with-model",
        }
    }
}

impl fmt::Display for SensorReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Missing => "no reading",
            Self::LengthOutOfRange => "length outside the actuator's range",
            Self::PressureOutOfRange => "pressure outside [0, supply]",
            Self::LengthTooFast => "length changed faster than the actuator can move",
            Self::PressureTooFast => "pressure changed faster than the valve can flow",
            Self::LengthDisagreesWithModel => {
                "length disagrees with the model (stuck or drifting sensor)"
            }
            Self::PressureDisagreesWithModel => {
                "pressure disagrees with the model (stuck or drifting sensor)"
            }
        })
    }
}

/// How fast a reading may change, derived from the plant model (`[estimator]`) and the
/// arm file: `|Δl| ≤ length_rate_m_per_s·Δt + length_jump_m`, the same for pressure,
/// `Δt` since the actuator's last valid reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateBounds {
    /// Fastest length change (m/s): `1.5 · stroke · max(1, supply / full_stroke) / τa`.
    pub length_rate_m_per_s: f64,
    /// Fastest pressure change (kPa/s): `1.5 · valve_flow_limit_kpa_per_s`.
    pub pressure_rate_kpa_per_s: f64,
    /// Noise allowance on a length difference: `8 · estimator.length_noise_m`.
    pub length_jump_m: f64,
    /// Noise allowance on a pressure difference: `8 · estimator.pressure_noise_kpa`.
    pub pressure_jump_kpa: f64,
}

/// Allowance for model error on the rate bounds.
const RATE_FACTOR: f64 = 1.5;
/// Noise allowance, in standard deviations, on a difference of two readings.
const JUMP_SIGMAS: f64 = 8.0;

#[derive(Debug, Clone, Copy)]
struct Limits {
    length_min_m: f64,
    length_max_m: f64,
    rates: RateBounds,
}

#[derive(Debug, Clone, Copy)]
struct Track {
    last_valid: Reading,
    last_valid_at: Option<Timestamp>,
    valid: bool,
    in_a_row: u32,
    total: u64,
    reason: Option<SensorReason>,
    /// The reason of the first invalid reading of the current invalid run.
    run_reason: Option<SensorReason>,
    ever_valid: bool,
}

/// A sliding window of pass/fail ticks with its failure count (a ring of bits).
#[derive(Debug, Clone)]
pub struct RateWindow {
    bits: Vec<u64>,
    len: usize,
    pos: usize,
    count: u32,
}

impl RateWindow {
    /// A window of `len` ticks (at least 1), all passing.
    #[must_use]
    pub fn new(len: u32) -> Self {
        let len = (len as usize).max(1);
        Self {
            bits: vec![0; len.div_ceil(64)],
            len,
            pos: 0,
            count: 0,
        }
    }

    /// Records one tick and returns the failures in the window.
    pub fn push(&mut self, failed: bool) -> u32 {
        let (w, b) = (self.pos / 64, self.pos % 64);
        let old = self.bits[w] >> b & 1 == 1;
        if old {
            self.count -= 1;
        }
        if failed {
            self.bits[w] |= 1 << b;
            self.count += 1;
        } else {
            self.bits[w] &= !(1 << b);
        }
        self.pos = (self.pos + 1) % self.len;
        self.count
    }

    /// Failures in the window.
    #[must_use]
    pub fn count(&self) -> u32 {
        self.count
    }

    /// The window's length (ticks).
    #[must_use]
    pub fn len(&self) -> u32 {
        self.len as u32
    }

    /// Never empty: at least one tick long.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The fault a tick's sensor assessment calls for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorVerdict {
    /// Actuator `actuator` was invalid `sensor_dropout_ticks` ticks in a row.
    Run {
        /// Actuator index (base first).
        actuator: u16,
        /// The reason of the run's first invalid reading.
        reason: SensorReason,
    },
    /// Actuator `actuator` was invalid in more than the allowed share of the window.
    Rate {
        /// Actuator index.
        actuator: u16,
        /// Invalid ticks in the window.
        invalid: u32,
        /// Window length (ticks).
        window: u32,
    },
}

/// Most actuators a [`SensorSummary`] carries (16 sections).
pub const MAX_ACTUATORS: usize = 48;

/// Every actuator's sensor state in a few words, by value (the status line).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SensorSummary {
    /// Actuators of the arm.
    pub actuators: u8,
    /// Invalid readings so far, per actuator (saturating).
    pub invalid_total: [u32; MAX_ACTUATORS],
    /// Bit `i`: actuator `i`'s reading is invalid now.
    pub invalid_now: u64,
    /// Bit `i`: actuator `i` has not yet delivered a valid reading.
    pub waiting: u64,
}

impl fmt::Display for SensorSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let list = |f: &mut fmt::Formatter<'_>, bits: u64| -> fmt::Result {
            let mut first = true;
            for i in (0..64).filter(|i| bits >> i & 1 == 1) {
                write!(f, "{}{i}", if first { "" } else { ", " })?;
                first = false;
            }
            Ok(())
        };
        if self.waiting != 0 {
            f.write_str("waiting for sensors: actuators ")?;
            return list(f, self.waiting);
        }
        let mut any = false;
        for (i, n) in self
            .invalid_total
            .iter()
            .enumerate()
            .take(usize::from(self.actuators))
        {
            if *n > 0 {
                f.write_str(if any { ", " } else { "invalid readings: " })?;
                write!(f, "actuator {i} {n}")?;
                if self.invalid_now >> i & 1 == 1 {
                    f.write_str(" (now)")?;
                }
                any = true;
            }
        }
        if !any {
            f.write_str("every reading valid")?;
        }
        Ok(())
    }
}

/// Every actuator's sensor state and estimate.
#[derive(Debug, Clone)]
pub struct Sensors {
    safety: SensingSafety,
    supply_kpa: f64,
    dropout_limit: u32,
    invalid_trip: u32,
    limits: Vec<Limits>,
    tracks: Vec<Track>,
    windows: Vec<RateWindow>,
    estimator: Estimator,
    control: Vec<Reading>,
    ready: bool,
    gate_ticks: u32,
    estimate_enabled: bool,
}

impl Sensors {
    /// The sensors of `arm`'s actuators, none read yet.
    #[must_use]
    pub fn new(
        arm: &ArmConfig,
        safety: SensingSafety,
        dropout_limit: u32,
        est: EstimatorConfig,
    ) -> Self {
        let n = arm.actuator_count();
        let mut limits = Vec::with_capacity(n);
        for s in &arm.sections {
            let r = s.geometry.length_limits();
            let over = (arm.supply_pressure_kpa / s.full_stroke_pressure_kpa).max(1.0);
            let l = Limits {
                length_min_m: r.min_m,
                length_max_m: r.max_m,
                rates: RateBounds {
                    length_rate_m_per_s: RATE_FACTOR * (r.max_m - r.min_m) * over
                        / est.actuator_time_constant_s,
                    pressure_rate_kpa_per_s: RATE_FACTOR * est.valve_flow_limit_kpa_per_s,
                    length_jump_m: JUMP_SIGMAS * est.length_noise_m,
                    pressure_jump_kpa: JUMP_SIGMAS * est.pressure_noise_kpa,
                },
            };
            limits.extend([l; 3]);
        }
        let t = Track {
            last_valid: Reading::MISSING,
            last_valid_at: None,
            valid: false,
            in_a_row: 0,
            total: 0,
            reason: Some(SensorReason::Missing),
            run_reason: None,
            ever_valid: false,
        };
        Self {
            safety,
            supply_kpa: arm.supply_pressure_kpa,
            dropout_limit,
            invalid_trip: safety.trip_count(safety.sensor_invalid_percent),
            limits,
            tracks: vec![t; n],
            windows: vec![RateWindow::new(safety.failure_window_ticks); n],
            estimator: Estimator::new(arm, est),
            control: vec![Reading::MISSING; n],
            ready: false,
            gate_ticks: est.gate_ticks,
            estimate_enabled: est.enabled,
        }
    }

    /// The rate bounds of actuator `i`.
    #[must_use]
    pub fn rate_bounds(&self, i: usize) -> Option<RateBounds> {
        self.limits.get(i).map(|l| l.rates)
    }

    /// Plausibility of `r` for actuator `i` against its last valid reading (checks 1–3).
    fn plausible(&self, i: usize, r: &Reading, now: Timestamp) -> Result<(), SensorReason> {
        let (lim, t) = (&self.limits[i], &self.tracks[i]);
        if !r.is_valid() {
            return Err(SensorReason::Missing);
        }
        let m = self.safety.length_margin_m;
        if r.length_m < lim.length_min_m - m || r.length_m > lim.length_max_m + m {
            return Err(SensorReason::LengthOutOfRange);
        }
        let mp = self.safety.pressure_margin_kpa;
        if r.pressure_kpa < -mp || r.pressure_kpa > self.supply_kpa + mp {
            return Err(SensorReason::PressureOutOfRange);
        }
        if let Some(at) = t.last_valid_at {
            let dt = now.saturating_since(at).as_secs_f64();
            let b = &lim.rates;
            if (r.length_m - t.last_valid.length_m).abs()
                > b.length_rate_m_per_s * dt + b.length_jump_m
            {
                return Err(SensorReason::LengthTooFast);
            }
            if (r.pressure_kpa - t.last_valid.pressure_kpa).abs()
                > b.pressure_rate_kpa_per_s * dt + b.pressure_jump_kpa
            {
                return Err(SensorReason::PressureTooFast);
            }
        }
        Ok(())
    }

    /// The readings read before the first tick (no time yet): range checks only; a
    /// valid one counts as delivered (the first tick's rate check is then skipped).
    pub fn prime(&mut self, readings: &[Reading]) {
        for i in 0..self.tracks.len() {
            let r = readings.get(i).copied().unwrap_or(Reading::MISSING);
            let ok = self.plausible(i, &r, Timestamp::from_nanos(0)).is_ok();
            let t = &mut self.tracks[i];
            t.valid = ok;
            if ok {
                t.last_valid = r;
                t.ever_valid = true;
                t.reason = None;
            }
        }
        if self.tracks.iter().all(|t| t.ever_valid) {
            self.ready = true;
            for i in 0..self.tracks.len() {
                let lv = self.tracks[i].last_valid;
                self.estimator.start(i, &lv);
            }
        }
        self.fill_control();
    }

    fn fill_control(&mut self) {
        for (i, c) in self.control.iter_mut().enumerate() {
            let t = &self.tracks[i];
            *c = if !self.ready || !t.valid {
                Reading::MISSING
            } else if self.estimate_enabled {
                self.estimator.estimates()[i]
            } else {
                t.last_valid
            };
        }
    }

    /// One tick: `readings` as read (NaN where missing), `applied` the valve commands the
    /// valves hold (the last accepted write), `dt_s` the time since the previous tick.
    /// Returns the fault the readings call for, if any; the estimate and the readings for
    /// the controller are updated.
    pub fn assess(
        &mut self,
        now: Timestamp,
        dt_s: f64,
        readings: &[Reading],
        applied: &[f64],
    ) -> Option<SensorVerdict> {
        let mut verdict = None;
        let was_ready = self.ready;
        for i in 0..self.tracks.len() {
            let r = readings.get(i).copied().unwrap_or(Reading::MISSING);
            if was_ready {
                let u = applied.get(i).copied().unwrap_or(0.0);
                self.estimator.predict(i, u, dt_s);
            }
            let mut check = self.plausible(i, &r, now);
            if was_ready && r.is_valid() {
                let g = self.estimator.gate(i, &r);
                let prev_invalid = !self.tracks[i].valid;
                let disagree_l = g.length_ticks > 0;
                let disagree_p = g.pressure_ticks > 0;
                if check.is_ok() {
                    if g.length_ticks >= self.gate_ticks
                        || (prev_invalid && self.tracks[i].ever_valid && disagree_l)
                    {
                        check = Err(SensorReason::LengthDisagreesWithModel);
                    } else if g.pressure_ticks >= self.gate_ticks
                        || (prev_invalid && self.tracks[i].ever_valid && disagree_p)
                    {
                        check = Err(SensorReason::PressureDisagreesWithModel);
                    }
                }
                // The disagreement began `gate` ticks ago: those ticks count as invalid.
                let gate = g.length_ticks.max(g.pressure_ticks);
                if gate >= self.gate_ticks {
                    let t = &mut self.tracks[i];
                    t.in_a_row = t.in_a_row.max(gate.saturating_sub(1));
                }
            }
            let t = &mut self.tracks[i];
            match check {
                Ok(()) => {
                    t.valid = true;
                    t.in_a_row = 0;
                    t.reason = None;
                    t.run_reason = None;
                    t.last_valid = r;
                    t.last_valid_at = Some(now);
                    if !t.ever_valid {
                        t.ever_valid = true;
                    }
                    if was_ready {
                        self.estimator.update(i, &r);
                    }
                }
                Err(reason) => {
                    t.valid = false;
                    t.in_a_row = t.in_a_row.saturating_add(1);
                    t.total = t.total.saturating_add(1);
                    t.reason = Some(reason);
                    let first = *t.run_reason.get_or_insert(reason);
                    if was_ready && verdict.is_none() && t.in_a_row >= self.dropout_limit {
                        verdict = Some(SensorVerdict::Run {
                            actuator: i as u16,
                            reason: first,
                        });
                    }
                }
            }
            // The window counts from the tick every actuator had been read (start-up
            // waiting is the start-up timeout's business).
            let invalid = if was_ready {
                self.windows[i].push(check.is_err())
            } else {
                0
            };
            if was_ready && verdict.is_none() && invalid >= self.invalid_trip {
                verdict = Some(SensorVerdict::Rate {
                    actuator: i as u16,
                    invalid,
                    window: self.windows[i].len(),
                });
            }
        }
        if !was_ready && self.tracks.iter().all(|t| t.ever_valid) {
            // Every actuator has delivered a valid reading: start the filters there.
            self.ready = true;
            for i in 0..self.tracks.len() {
                let lv = self.tracks[i].last_valid;
                self.estimator.start(i, &lv);
            }
        }
        self.fill_control();
        verdict
    }

    /// Every actuator has delivered a valid reading at least once.
    #[must_use]
    pub fn ready(&self) -> bool {
        self.ready
    }

    /// Actuators (base first) that have not yet delivered a valid reading.
    pub fn never_read(&self) -> impl Iterator<Item = usize> + '_ {
        self.tracks
            .iter()
            .enumerate()
            .filter(|(_, t)| !t.ever_valid)
            .map(|(i, _)| i)
    }

    /// Whether every actuator's reading was valid this tick.
    #[must_use]
    pub fn all_valid(&self) -> bool {
        self.tracks.iter().all(|t| t.valid)
    }

    /// Whether actuator `i`'s reading was valid this tick.
    #[must_use]
    pub fn is_valid(&self, i: usize) -> bool {
        self.tracks.get(i).is_some_and(|t| t.valid)
    }

    /// Why actuator `i`'s reading was invalid this tick (None: valid).
    #[must_use]
    pub fn reason(&self, i: usize) -> Option<SensorReason> {
        self.tracks.get(i).and_then(|t| t.reason)
    }

    /// Invalid readings of actuator `i` so far.
    #[must_use]
    pub fn invalid_total(&self, i: usize) -> u64 {
        self.tracks.get(i).map_or(0, |t| t.total)
    }

    /// Invalid readings of actuator `i` in the current window.
    #[must_use]
    pub fn invalid_in_window(&self, i: usize) -> u32 {
        self.windows.get(i).map_or(0, RateWindow::count)
    }

    /// Whether every actuator is under its window threshold.
    #[must_use]
    pub fn windows_healthy(&self) -> bool {
        self.windows.iter().all(|w| w.count() < self.invalid_trip)
    }

    /// Readings for the controller: the estimate (or the newest valid reading, with the
    /// estimator disabled) of valid actuators, NaN for invalid ones.
    #[must_use]
    pub fn control_readings(&self) -> &[Reading] {
        &self.control
    }

    /// The state estimate of every actuator, the last valid reading carried on by the
    /// model (with the estimator disabled: the newest valid reading). NaN until ready.
    pub fn estimate(&self, i: usize) -> Reading {
        if !self.ready {
            return Reading::MISSING;
        }
        if self.estimate_enabled {
            self.estimator.estimates()[i]
        } else {
            self.tracks[i].last_valid
        }
    }

    /// Writes every actuator's estimate into `out` (see [`Self::estimate`]).
    pub fn estimates_into(&self, out: &mut [Reading]) {
        for (i, o) in out.iter_mut().enumerate().take(self.tracks.len()) {
            *o = self.estimate(i);
        }
    }

    /// The summary for the status line.
    #[must_use]
    pub fn summary(&self) -> SensorSummary {
        let mut s = SensorSummary {
            actuators: self.tracks.len().min(MAX_ACTUATORS) as u8,
            invalid_total: [0; MAX_ACTUATORS],
            invalid_now: 0,
            waiting: 0,
        };
        for (i, t) in self.tracks.iter().enumerate().take(MAX_ACTUATORS) {
            s.invalid_total[i] = u32::try_from(t.total).unwrap_or(u32::MAX);
            if !t.valid {
                s.invalid_now |= 1 << i;
            }
            if !t.ever_valid {
                s.waiting |= 1 << i;
            }
        }
        s
    }

    /// Bit `i`: actuator `i`'s reading is valid this tick (telemetry, log).
    #[must_use]
    pub fn valid_mask(&self) -> u64 {
        self.tracks
            .iter()
            .enumerate()
            .take(64)
            .filter(|(_, t)| t.valid)
            .fold(0, |m, (i, _)| m | 1 << i)
    }

    /// The estimator.
    #[must_use]
    pub fn estimator(&self) -> &Estimator {
        &self.estimator
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_says_who_is_waiting_or_invalid() {
        let mut s = SensorSummary {
            actuators: 9,
            invalid_total: [0; MAX_ACTUATORS],
            invalid_now: 0,
            waiting: 1 << 3 | 1 << 7,
        };
        assert_eq!(s.to_string(), "waiting for sensors: actuators 3, 7");
        s.waiting = 0;
        assert_eq!(s.to_string(), "every reading valid");
        s.invalid_total[4] = 12;
        s.invalid_now = 1 << 4;
        assert_eq!(s.to_string(), "invalid readings: actuator 4 12 (now)");
    }

    #[test]
    fn window_counts_the_last_len_ticks() {
        let mut w = RateWindow::new(100);
        for k in 0..1000 {
            let c = w.push(k % 4 == 0);
            if k >= 100 {
                assert_eq!(c, 25, "tick {k}");
            }
        }
        let mut w = RateWindow::new(25);
        // 24 of every 25 refused: the count reaches 24.
        for k in 0..100 {
            w.push(k % 25 != 0);
        }
        assert_eq!(w.count(), 24);
    }
}
