//! The simulated loop shared by the core's test files (`core_sim.rs`, `sensing.rs`): the
//! shipped configuration, its emulated plant, and [`Sim`], the [`Core`] ticked at k · 2 ms
//! with a mock clock. Each test file adds its own driving helpers in an `impl Sim` of its
//! own (inherent impls may live anywhere in the test crate).
#![allow(dead_code)]

use link::Command;
use rcs::config::{PlantConfig, RcsConfig};
use rcs::core::Core;
use rcs::plant::Plant;
use rcs::plant::emulated::EmulatedPlant;
use rcs::timing::Timestamp;

/// One tick of the simulated loop.
pub const DT_NS: u64 = 2_000_000;
/// The same, in seconds.
pub const DT_S: f64 = 0.002;

/// The shipped configuration.
pub fn config() -> RcsConfig {
    RcsConfig::builtin().expect("shipped config is valid")
}

/// The configuration's emulated plant.
pub fn emulated(cfg: &RcsConfig) -> EmulatedPlant {
    let PlantConfig::Emulated(e) = cfg.plant else {
        panic!("default plant is emulated")
    };
    EmulatedPlant::new(&cfg.arm, e)
}

/// A simulated loop: tick k happens at k · 2 ms; commands get consecutive sequences.
pub struct Sim<P> {
    pub core: Core<P>,
    pub k: u64,
    pub seq: u64,
}

impl<P: Plant> Sim<P> {
    pub fn new(cfg: &RcsConfig, plant: P) -> Self {
        Self {
            core: Core::new(cfg, plant).expect("core"),
            k: 0,
            seq: 0,
        }
    }
    pub fn now(&self) -> Timestamp {
        Timestamp::from_nanos(self.k * DT_NS)
    }
    pub fn tick(&mut self, cmd: Option<Command>) -> rcs::core::TickOutcome {
        self.k += 1;
        let cmd = cmd.map(|mut c| {
            self.seq += 1;
            c.sequence = self.seq;
            c
        });
        self.core.tick(self.now(), DT_S, DT_S, cmd.as_ref())
    }
}
