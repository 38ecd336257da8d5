//! Pneumatic actuation on the rod: per section three extensors at the arm file's radius
//! and angles, each behind an electro-pneumatic valve.
//!
//! - **Valve** (the emulator's model, operation for operation): command `u ∈ [0,1]` →
//!   target `u · supply`; the pressure follows a first-order lag `valve_time_constant_s`
//!   whose change per sub-step is limited to `valve_flow_limit_kpa_per_s · h`, never
//!   below 0, in sub-steps of at most 1 ms.
//! - **Static map** (the emulator's): an actuator at pressure p has the free length
//!   `l_free = clamp(l_min + p (l_max − l_min)/p_full · (1 + stroke_gain_error))`.
//! - **Force on the backbone**: the three extensors act in parallel on the section: the
//!   free lengths give the section's free shape by the constant-curvature relation
//!   `l_i = s − d (a cos σ_i + b sin σ_i)` (solved for `(s, a, b)`), and the actuators'
//!   axial force and in-plane moment are those that hold the rod at that shape,
//!   `N = E A (σ3 − σ3⁰)`, `M = E I (κ − κ⁰)`, with the rest strains
//!   `σ3⁰ = e · sinc(κ e l0/2) − 1` (so each element is the chord of the free arc),
//!   `e = s/s_ref` and the rest turn `κ e l0` per element, where `κ = a/s`. An unloaded
//!   rod therefore rests exactly on the emulator's steady lengths and constant-curvature
//!   shape. The out-of-plane part `b` has no effect on the planar rod. The emulator's
//!   actuator length lag is replaced by the rod's own inertia and damping.
//! - **Sensed length**: the path of actuator `i` along the deformed rod: the points
//!   `x_k + d cos σ_i d1(θ̄_k)` at the section's nodes, each chord lengthened to the arc
//!   of its turn, `c (Δ/2)/sin(Δ/2)`: exact on a piecewise circular arc. θ̄_k is the
//!   node's tangent: 0 at the base; at the tip the last element's angle plus half its
//!   rest turn; elsewhere the angle of the element before plus that element's half of the
//!   bond's rest turn plus the elastic part of the turn split in proportion to the two
//!   half elements' rest lengths.

use crate::cosserat::Rod;
use crate::math::{cos, exp, sin, sqrt};
use crate::params::{Clamp, RodError, RodParams, positive};
use alloc::vec;
use alloc::vec::Vec;

/// Largest valve integration sub-step (s), as the emulator.
pub const MAX_VALVE_SUBSTEP_S: f64 = 1e-3;

/// One section's actuators, as in the arm file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionSpec {
    /// Actuator distance from the backbone d (m).
    pub actuator_radius_m: f64,
    /// Actuator angles σ_i (rad, counter-clockwise from +x).
    pub actuator_angles_rad: [f64; 3],
    /// Length at 0 kPa (m).
    pub length_min_m: f64,
    /// Length at full stroke (m).
    pub length_max_m: f64,
    /// Pressure of full stroke in the static map (kPa).
    pub full_stroke_pressure_kpa: f64,
}

/// The valves and the static map's error, as the emulator's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValveParams {
    /// Pressure behind a fully open valve (kPa).
    pub supply_pressure_kpa: f64,
    /// Valve lag (s).
    pub valve_time_constant_s: f64,
    /// Valve flow limit (kPa/s).
    pub valve_flow_limit_kpa_per_s: f64,
    /// The real stroke differs from the static map by this fraction.
    pub stroke_gain_error: f64,
    /// Start state of every actuator as a fraction of its stroke (0..1).
    pub initial_stroke_fraction: f64,
}

#[derive(Debug, Clone, Copy)]
struct Section {
    spec: SectionSpec,
    /// Rows of M⁻¹ for s and a (l = M (s, a, b)).
    inv_s: [f64; 3],
    inv_a: [f64; 3],
    stroke_m_per_kpa: f64,
    rest_length_m: f64,
    first_element: usize,
}

/// A pneumatic arm: a rod with [`Clamp::BaseFrame`], sections of `elements_per_section`
/// elements, three valves and extensors per section.
#[derive(Debug, Clone)]
pub struct PneumaticArm {
    rod: Rod,
    sections: Vec<Section>,
    valves: ValveParams,
    commands: Vec<f64>,
    pressures_kpa: Vec<f64>,
    elements_per_section: usize,
    /// Half the rest turn of the tip section's elements (rad): the free end's tangent.
    tip_half_turn_rad: f64,
    /// Per bond, the part of its rest turn that belongs to the element before it (rad).
    left_half_turn_rad: Vec<f64>,
}

fn inverse3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    if !(det.abs() > 1e-12) {
        return None;
    }
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            let (a, b) = ((j + 1) % 3, (j + 2) % 3);
            let (c, d) = ((i + 1) % 3, (i + 2) % 3);
            *v = (m[a][c] * m[b][d] - m[a][d] * m[b][c]) / det;
        }
    }
    Some(r)
}

#[inline]
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        sin(x) / x
    }
}

impl PneumaticArm {
    /// An arm of `sections` (base first), its rod of `rod` parameters (the clamp is set
    /// to [`Clamp::BaseFrame`]) with `elements_per_section` elements each, at rest in the
    /// shape its initial pressures hold (as the emulator: `initial_stroke_fraction` of
    /// every stroke, with the valve commands that hold those pressures).
    pub fn new(
        mut rod: RodParams,
        elements_per_section: usize,
        sections: &[SectionSpec],
        valves: ValveParams,
    ) -> Result<Self, RodError> {
        rod.clamp = Clamp::BaseFrame;
        if sections.is_empty() || elements_per_section == 0 {
            return Err(RodError::ElementCount);
        }
        positive("supply_pressure_kpa", valves.supply_pressure_kpa)?;
        positive("valve_time_constant_s", valves.valve_time_constant_s)?;
        positive(
            "valve_flow_limit_kpa_per_s",
            valves.valve_flow_limit_kpa_per_s,
        )?;
        if !(valves.stroke_gain_error > -1.0 && valves.stroke_gain_error.is_finite()) {
            return Err(RodError::NotFinite("stroke_gain_error"));
        }
        let mut secs = Vec::with_capacity(sections.len());
        let mut rest = Vec::with_capacity(sections.len() * elements_per_section);
        for (q, s) in sections.iter().enumerate() {
            positive("actuator_radius_m", s.actuator_radius_m)?;
            positive("length_min_m", s.length_min_m)?;
            positive("full_stroke_pressure_kpa", s.full_stroke_pressure_kpa)?;
            if !(s.length_max_m >= s.length_min_m && s.length_max_m.is_finite()) {
                return Err(RodError::NotPositive("length_max_m - length_min_m"));
            }
            let d = s.actuator_radius_m;
            let m = s
                .actuator_angles_rad
                .map(|a| [1.0, -d * cos(a), -d * sin(a)]);
            let inv = inverse3(m).ok_or(RodError::NotFinite("actuator angles"))?;
            let rest_length_m = 0.5 * (s.length_min_m + s.length_max_m);
            secs.push(Section {
                spec: *s,
                inv_s: inv[0],
                inv_a: inv[1],
                stroke_m_per_kpa: (s.length_max_m - s.length_min_m) / s.full_stroke_pressure_kpa
                    * (1.0 + valves.stroke_gain_error),
                rest_length_m,
                first_element: q * elements_per_section,
            });
            rest.extend(core::iter::repeat_n(
                rest_length_m / elements_per_section as f64,
                elements_per_section,
            ));
        }
        let rod = Rod::new(rod, &rest)?;
        let frac = if valves.initial_stroke_fraction.is_finite() {
            valves.initial_stroke_fraction.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let supply = valves.supply_pressure_kpa;
        let mut pressures_kpa = Vec::with_capacity(3 * secs.len());
        for s in &secs {
            let wanted = s.spec.length_min_m + frac * (s.spec.length_max_m - s.spec.length_min_m);
            let p = ((wanted - s.spec.length_min_m) / s.stroke_m_per_kpa).clamp(0.0, supply);
            pressures_kpa.extend([p; 3]);
        }
        let mut arm = Self {
            rod,
            sections: secs,
            valves,
            commands: pressures_kpa.iter().map(|p| p / supply).collect(),
            pressures_kpa,
            elements_per_section,
            tip_half_turn_rad: 0.0,
            left_half_turn_rad: Vec::new(),
        };
        arm.left_half_turn_rad = vec![0.0; arm.rod.elements()];
        arm.update_rest_shape();
        arm.rod.place_at_rest();
        Ok(arm)
    }

    /// Number of actuators (3 per section).
    #[must_use]
    pub fn actuator_count(&self) -> usize {
        self.pressures_kpa.len()
    }

    /// Elements per section.
    #[must_use]
    pub fn elements_per_section(&self) -> usize {
        self.elements_per_section
    }

    /// Sets every valve command: clamped into [0, 1], NaN = 0.
    pub fn write_commands(&mut self, commands: &[f64]) -> Result<(), RodError> {
        if commands.len() != self.commands.len() {
            return Err(RodError::SliceLength);
        }
        for (c, &u) in self.commands.iter_mut().zip(commands) {
            *c = if u.is_nan() { 0.0 } else { u.clamp(0.0, 1.0) };
        }
        Ok(())
    }

    /// Lets `dt_s` pass: valves in sub-steps of at most 1 ms (the emulator's), the rest
    /// shape updated after each, the rod advanced over it. Non-positive or non-finite dt
    /// does nothing; more than 10 s is cut to 10 s.
    pub fn advance(&mut self, dt_s: f64) {
        if !(dt_s > 0.0) || !dt_s.is_finite() {
            return;
        }
        let v = self.valves;
        let mut remaining = dt_s.min(10.0);
        while remaining > 0.0 {
            let h = remaining.min(MAX_VALVE_SUBSTEP_S);
            let kv = 1.0 - exp(-h / v.valve_time_constant_s);
            let max_dp = v.valve_flow_limit_kpa_per_s * h;
            for (p, u) in self.pressures_kpa.iter_mut().zip(&self.commands) {
                let target = u * v.supply_pressure_kpa;
                let dp = ((target - *p) * kv).clamp(-max_dp, max_dp);
                *p = (*p + dp).max(0.0);
            }
            self.update_rest_shape();
            self.rod.advance(h);
            remaining -= h;
        }
    }

    fn update_rest_shape(&mut self) {
        let k = self.elements_per_section;
        let mut prev_half_turn = 0.0;
        for (q, s) in self.sections.iter().enumerate() {
            let p = &self.pressures_kpa[3 * q..3 * q + 3];
            let lf = [0, 1, 2].map(|i| {
                (s.spec.length_min_m + s.stroke_m_per_kpa * p[i])
                    .clamp(s.spec.length_min_m, s.spec.length_max_m)
            });
            let len = s.inv_s[0] * lf[0] + s.inv_s[1] * lf[1] + s.inv_s[2] * lf[2];
            let a = s.inv_a[0] * lf[0] + s.inv_a[1] * lf[1] + s.inv_a[2] * lf[2];
            let kappa = a / len;
            let e = len / s.rest_length_m;
            let l0 = s.rest_length_m / k as f64;
            let turn = kappa * e * l0;
            let stretch = e * sinc(0.5 * turn) - 1.0;
            for j in s.first_element..s.first_element + k {
                // Index always valid: the rod was built with these elements.
                let _ = self.rod.set_rest_stretch(j, stretch);
                let left = if j == s.first_element {
                    prev_half_turn
                } else {
                    0.5 * turn
                };
                let _ = self.rod.set_rest_turn(j, left + 0.5 * turn);
                self.left_half_turn_rad[j] = left;
            }
            prev_half_turn = 0.5 * turn;
        }
        self.tip_half_turn_rad = prev_half_turn;
    }

    /// The actuators' true path lengths along the deformed rod (m) into `out`.
    pub fn actuator_lengths_m(&self, out: &mut [f64]) -> Result<(), RodError> {
        if out.len() != self.actuator_count() {
            return Err(RodError::SliceLength);
        }
        let rod = &self.rod;
        let n = rod.n;
        let node_angle = |i: usize| -> f64 {
            if i == 0 {
                0.0
            } else if i == n {
                rod.th[n - 1] + self.tip_half_turn_rad
            } else {
                // The rest tangent at the node, plus the elastic turn split in proportion
                // to the two half elements (exact for a piecewise arc).
                let elastic = rod.th[i] - rod.th[i - 1] - rod.rest_turn_rad(i);
                let w = rod.l0[i - 1] / (rod.l0[i - 1] + rod.l0[i]);
                rod.th[i - 1] + self.left_half_turn_rad[i] + w * elastic
            }
        };
        for (q, s) in self.sections.iter().enumerate() {
            let first = s.first_element;
            let last = first + self.elements_per_section;
            for i in 0..3 {
                let off = s.spec.actuator_radius_m * cos(s.spec.actuator_angles_rad[i]);
                let mut total = 0.0;
                let mut ang0 = node_angle(first);
                let (mut px, mut pz) = (
                    rod.x[first] + off * cos(ang0),
                    rod.z[first] - off * sin(ang0),
                );
                for node in first + 1..=last {
                    let ang = node_angle(node);
                    let (qx, qz) = (rod.x[node] + off * cos(ang), rod.z[node] - off * sin(ang));
                    let chord = sqrt((qx - px) * (qx - px) + (qz - pz) * (qz - pz));
                    total += chord / sinc(0.5 * (ang - ang0));
                    (px, pz, ang0) = (qx, qz, ang);
                }
                out[3 * q + i] = total;
            }
        }
        Ok(())
    }

    /// True pressures (kPa).
    #[must_use]
    pub fn pressures_kpa(&self) -> &[f64] {
        &self.pressures_kpa
    }

    /// Valve commands in force (0..1).
    #[must_use]
    pub fn commands(&self) -> &[f64] {
        &self.commands
    }

    /// The rod.
    #[must_use]
    pub fn rod(&self) -> &Rod {
        &self.rod
    }

    /// The rod, to add discs or loads.
    pub fn rod_mut(&mut self) -> &mut Rod {
        &mut self.rod
    }

    /// The node index where section `q` starts (its end is the next section's start).
    #[must_use]
    pub fn section_first_node(&self, q: usize) -> Option<usize> {
        self.sections.get(q).map(|s| s.first_element)
    }
}
