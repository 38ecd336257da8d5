//! The emulated valve node: one section of the emulator's valve/actuator model
//! ([`EmulatedPlant`] of a one-section arm) as the [`AnalogIo`] of a
//! `valve_node::ValveNode`, with the bus's scaling between counts and physical units. The
//! `valve-node` program puts one per section on a SocketCAN interface; the host tests put
//! them on the in-memory bus ([`SimNet`]).
//!
//! Rules: an output of `raw` counts commands the valve to `raw / valve_full_scale`,
//! clamped to 0..1; an input is the sensed pressure / length divided by its count's
//! scale, rounded and clamped to the i16 range. Initial outputs are the model's initial
//! valve commands in counts (a straight, pre-pressurised arm).

use canopen::NodeId;
use valve_node::{AnalogIo, INPUTS, OUTPUTS, ValveNode};
use valvebus::{BusConfig, HostedNode, ModelIo};

use crate::config::{ArmConfig, EmulatedConfig};
use crate::plant::emulated::EmulatedPlant;
use crate::plant::{Plant, Reading};

/// The in-memory bus with emulated valve nodes.
pub type SimNet = valvebus::sim::SimNet<EmulatedValves>;
/// The manager's end of [`SimNet`].
pub type SimCan = valvebus::sim::SimCan<EmulatedValves>;

/// One section's emulated valves and sensors, in counts.
#[derive(Debug)]
pub struct EmulatedValves {
    plant: EmulatedPlant,
    commands: [f64; OUTPUTS],
    valve_full_scale: f64,
    pressure_kpa_per_count: f64,
    length_m_per_count: f64,
}

impl EmulatedValves {
    /// The emulated valves and actuators.
    #[must_use]
    pub fn plant(&self) -> &EmulatedPlant {
        &self.plant
    }
}

impl AnalogIo for EmulatedValves {
    fn write_output(&mut self, channel: usize, raw: i16) {
        if let Some(c) = self.commands.get_mut(channel) {
            *c = (f64::from(raw) / self.valve_full_scale).clamp(0.0, 1.0);
            let _ = self.plant.write_valves(&self.commands);
        }
    }

    fn read_inputs(&mut self) -> Option<[i16; INPUTS]> {
        let mut r = [Reading::MISSING; 3];
        self.plant.read(&mut r).ok()?;
        let (pk, lm) = (self.pressure_kpa_per_count, self.length_m_per_count);
        let c = |v: f64| (v.round().clamp(-32768.0, 32767.0)) as i16;
        let mut v = [0i16; INPUTS];
        for (j, x) in r.iter().enumerate() {
            v[j] = c(x.pressure_kpa / pk);
            v[3 + j] = c(x.length_m / lm);
        }
        Some(v)
    }
}

impl ModelIo for EmulatedValves {
    fn advance(&mut self, dt_s: f64) {
        self.plant.advance(dt_s);
    }
}

/// Node `id` for section `section` of `arm`, its valves and actuators starting as the
/// emulated plant's do (`params`, the seed offset by the section), with the mapping and
/// scaling of `bus`.
#[must_use]
pub fn emulated_node(
    id: NodeId,
    arm: &ArmConfig,
    section: usize,
    params: EmulatedConfig,
    bus: &BusConfig,
) -> HostedNode<EmulatedValves> {
    let one = ArmConfig {
        name: format!("{} section {section}", arm.name),
        supply_pressure_kpa: arm.supply_pressure_kpa,
        sections: vec![arm.sections[section.min(arm.sections.len() - 1)].clone()],
        source_text: String::new(),
        discs: Vec::new(),
        disc_bodies: Vec::new(),
        contact_tolerance_m: arm.contact_tolerance_m,
    };
    let mut p = params;
    p.seed = params.seed.wrapping_add(section as u64);
    let plant = EmulatedPlant::new(&one, p);
    let full = f64::from(bus.valve_full_scale);
    let mut commands = [0.0; OUTPUTS];
    let mut outputs = [0i16; OUTPUTS];
    for ((c, o), u) in commands.iter_mut().zip(&mut outputs).zip(plant.commands()) {
        *c = u;
        *o = (u * full).round() as i16;
    }
    let io = EmulatedValves {
        plant,
        commands,
        valve_full_scale: full,
        pressure_kpa_per_count: bus.pressure_kpa_per_count,
        length_m_per_count: bus.length_m_per_count,
    };
    HostedNode::new(ValveNode::new(id, bus.node_config(), io, outputs))
}

/// One emulated node per id of `bus.node_ids()`, node `i` driving section `i` of `arm`.
#[must_use]
pub fn emulated_nodes(
    arm: &ArmConfig,
    params: EmulatedConfig,
    bus: &BusConfig,
) -> Vec<HostedNode<EmulatedValves>> {
    bus.node_ids()
        .iter()
        .enumerate()
        .filter_map(|(i, &id)| NodeId::new(id).map(|n| emulated_node(n, arm, i, params, bus)))
        .collect()
}

/// The in-memory bus with [`emulated_nodes`] on it; `seed` drives its fault injection.
#[must_use]
pub fn emulated_net(arm: &ArmConfig, params: EmulatedConfig, bus: &BusConfig, seed: u64) -> SimNet {
    SimNet::new(emulated_nodes(arm, params, bus), seed)
}
