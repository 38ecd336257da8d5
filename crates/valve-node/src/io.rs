//! The node's analog outputs and inputs, in the counts of its object dictionary: the
//! one trait between the CANopen logic and the valves and sensors of a board (a DAC and
//! an ADC) or of an emulator (a valve model).

/// Analog outputs (6411h sub 1..=3): one valve set-point per actuator.
pub const OUTPUTS: usize = 3;
/// Analog inputs (6401h sub 1..=6): sub 1..3 the pressures, sub 4..6 the lengths of the
/// three actuators.
pub const INPUTS: usize = 6;

/// The valves and sensors of one node, in object-dictionary counts.
///
/// The node calls [`AnalogIo::write_output`] whenever an output's value takes effect (on
/// SYNC after an RPDO, on an SDO write of 6411h, on communication loss, on reset) and
/// [`AnalogIo::read_inputs`] once per SYNC (and once when built). Neither may block.
pub trait AnalogIo {
    /// Drives output `channel` (0..[`OUTPUTS`]) with `raw` 6411h counts.
    fn write_output(&mut self, channel: usize, raw: i16);

    /// Samples every input (6401h counts, sub-index `ch + 1` at index `ch`); `None` when
    /// the converter failed (the node keeps the previous sample).
    fn read_inputs(&mut self) -> Option<[i16; INPUTS]>;
}
