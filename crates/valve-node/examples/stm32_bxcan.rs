//! The valve node as the firmware of a DIY valve board: an STM32 (F4, bxCAN peripheral
//! CAN1 at 0x4000_6400) driving three proportional valves from a DAC and reading three
//! pressure and three length sensors from an ADC, through the `bxcan` driver, which
//! implements `embedded_can::nb::Can`.
//!
//! Built as a library for `thumbv7em-none-eabihf` in CI (`.ci/run`, no_std step), not
//! flashed: a board crate adds its HAL's clock and pin set-up, a `#[entry]` that calls
//! [`run`], and a DAC/ADC driver behind [`BoardIo`].
//!
//! ```text
//! cargo build -p valve-node --example stm32_bxcan --target thumbv7em-none-eabihf
//! ```

#![no_std]

use bxcan::filter::Mask32;
use bxcan::{Can, Fifo, FilterOwner, Instance, RegisterBlock};
use canopen::NodeId;
use valve_node::{AnalogIo, INPUTS, NodeConfig, OUTPUTS, ValveNode};

/// The bxCAN peripheral CAN1 of an STM32F4 (the HAL normally provides this).
#[derive(Debug)]
pub struct Can1;

// SAFETY: CAN1's register block is at 0x4000_6400 on the STM32F4 family (RM0090 §2.3),
// and this zero-sized token is the only owner the firmware creates.
unsafe impl Instance for Can1 {
    const REGISTERS: *mut RegisterBlock = 0x4000_6400 as *mut RegisterBlock;
}

// SAFETY: in a single-CAN set-up CAN1 owns all 28 filter banks (RM0090 §32.7.4).
unsafe impl FilterOwner for Can1 {
    const NUM_FILTER_BANKS: u8 = 28;
}

/// The board's valves and sensors: a stand-in for its DAC and ADC drivers (here the
/// last values written and sampled, where a board writes the DAC registers and reads the
/// ADC's DMA buffer).
#[derive(Debug, Default)]
pub struct BoardIo {
    /// DAC codes of the three valves (6411h counts → 12-bit DAC, 0..=4095).
    pub dac: [u16; OUTPUTS],
    /// The newest ADC conversions (12-bit), in 6401h order: three pressures, three
    /// lengths.
    pub adc: [u16; INPUTS],
}

impl AnalogIo for BoardIo {
    fn write_output(&mut self, channel: usize, raw: i16) {
        // 0..=32767 counts → 0..=4095 DAC codes; negative set-points vent (0).
        if let Some(d) = self.dac.get_mut(channel) {
            *d = (raw.max(0) as u16) >> 3;
        }
    }

    fn read_inputs(&mut self) -> Option<[i16; INPUTS]> {
        // 12-bit conversions → 6401h counts (the scaling the manager is configured with).
        Some(self.adc.map(|a| (a << 3) as i16))
    }
}

/// Brings up CAN1 at 1 Mbit/s (APB1 at 42 MHz: prescaler 3, BS1 11 tq, BS2 2 tq),
/// accepting every frame into FIFO 0.
pub fn bring_up() -> Can<Can1> {
    let mut can = Can::builder(Can1)
        .set_bit_timing(0x001a_0002)
        .leave_disabled();
    can.modify_filters()
        .enable_bank(0, Fifo::Fifo0, Mask32::accept_all());
    // Blocks until the bus is idle (11 recessive bits), once at start-up.
    nb::block!(can.enable_non_blocking()).ok();
    can
}

/// The firmware's main loop: node `id` on `can`, time from `now_us` (a free-running
/// hardware timer). Never returns.
pub fn run(can: &mut Can<Can1>, id: NodeId, io: BoardIo, mut now_us: impl FnMut() -> u64) -> ! {
    let mut node = ValveNode::new(id, NodeConfig::default(), io, [0; OUTPUTS]);
    loop {
        // Every waiting frame is handled, then the heartbeat and timeouts; answers go
        // straight to the transmit mailboxes.
        let _ = node.poll(can, now_us(), 16);
    }
}
