//! The in-memory CAN bus rig shared by `can_sim.rs` and `can_timing.rs`: a SocketCAN
//! configuration of the shipped arm, the emulator's valve parameters for the simulated
//! nodes, and [`BusClock`], a mock clock whose sleeps let the bus's time pass too.
#![allow(dead_code)]

use rcs::config::{BUILTIN_ARM_TOML, PlantConfig, RcsConfig};
use rcs::plant::can::SimNet;
use rcs::timing::{Clock, MockClock, Timestamp};

/// The `[estimator]` process model a SocketCAN configuration must give (here the
/// emulator's: the simulated nodes run the emulator's valves).
pub const CAN_ESTIMATOR: &str = "[estimator]\nvalve_time_constant_s = 0.05\nvalve_flow_limit_kpa_per_s = 2000.0\nactuator_time_constant_s = 0.15\n";

/// The shipped arm on the CAN plant, with `extra` lines in `[plant.socketcan]`.
pub fn config(extra: &str) -> RcsConfig {
    let src = format!(
        "arm = \"octarm-v.toml\"\n[plant]\nkind = \"socketcan\"\n[plant.socketcan]\n{extra}\n{CAN_ESTIMATOR}"
    );
    RcsConfig::from_strs(&src, BUILTIN_ARM_TOML).expect("valid config")
}

/// The shipped emulated plant's parameters (the simulated nodes' valves).
pub fn emulated_params() -> rcs::config::EmulatedConfig {
    let PlantConfig::Emulated(e) = RcsConfig::builtin().expect("valid").plant else {
        panic!("emulated")
    };
    e
}

/// A mock clock whose sleeps let the bus's time pass too (for the blocking start-up).
pub struct BusClock<'a> {
    pub clock: MockClock,
    pub net: &'a SimNet,
}

impl Clock for BusClock<'_> {
    fn now(&self) -> Timestamp {
        self.clock.now()
    }
    fn sleep_until(&self, t: Timestamp) {
        let before = self.clock.now();
        self.clock.sleep_until(t);
        let dt = self.clock.now().saturating_since(before).as_secs_f64();
        self.net.step(dt);
    }
}
