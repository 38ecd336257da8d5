//! Configuration: TOML files parsed by serde into raw structs ([`raw`]), then validated
//! into the typed [`RcsConfig`] and [`ArmConfig`] the rest of the crate uses.
//!
//! Two files: the RCS file (`config/rcs.toml` by default: loop, link, watchdog, safety,
//! plant, controller, synergy caps, log, real-time options) names an **arm file**
//! (`arm = "octarm-v.toml"`, relative to the RCS file's folder) that describes the
//! sections. Every error ([`ConfigError`]) names the file, the dotted key and the line,
//! also for values that parse but make no sense (`length_min_m > length_max_m`).
//!
//! Relative paths: `arm` is relative to the RCS file; `log.dir` and `link.key_file` are
//! relative to the working directory (so `cargo run -p rcs` from the repository root logs
//! to `logs/`).
//!
//! With no `--config` and no `config/rcs.toml` in the working directory, the copies of
//! `config/rcs.toml` and `config/octarm-v.toml` compiled into the binary are used, so the
//! built-in defaults are exactly the shipped files.
//!
//! This file holds [`RcsConfig`], its loading and the order in which the tables are
//! validated; each table's typed settings and checks live in a file of their own:
//! [`arm`] (the arm file), [`loop_thread`] (`[loop]`, `[realtime]`), [`link`]
//! (`[link]`, `[watchdog]`), [`safety`] and [`sensing`] (`[safety]`, `[estimator]`),
//! [`plant`] with [`rod`] and [`can`] (`[plant]`), [`control`] (`[controller]`,
//! `[synergy]`) and [`log`] (`[log]`). Their types are re-exported here.

pub mod arm;
pub mod can;
pub mod control;
pub mod link;
pub mod log;
pub mod loop_thread;
pub mod plant;
#[allow(missing_docs)]
pub mod raw;
pub mod rod;
pub mod safety;
pub mod sensing;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

pub use self::link::{LinkConfig, WatchdogConfig};
pub use arm::{
    ArmConfig, DEFAULT_CONTACT_TOLERANCE_M, DiscBody, MAX_DISCS, MAX_SECTIONS, SectionConfig,
};
pub use control::{ControllerGains, MODE_KEYS, SpeedCap, SynergyConfig};
pub use log::LogConfig;
pub use loop_thread::{DEFAULT_SPIN_US, LoopConfig, RealtimeConfig};
pub use plant::{EmulatedConfig, PlantConfig};
pub use safety::{EstopAction, SafetyConfig};
pub use sensing::{EstimatorConfig, SensingSafety};

pub use config_error::ConfigError;
use config_error::{Ctx, read};
// `can.rs` reaches this through `super::`.
use config_error::opt_in;

/// The shipped RCS file, compiled in.
pub const BUILTIN_RCS_TOML: &str = include_str!("../../../../config/rcs.toml");
/// The shipped three-section arm file, compiled in.
pub const BUILTIN_ARM_TOML: &str = include_str!("../../../../config/octarm-v.toml");
/// The default RCS file path (relative to the working directory).
pub const DEFAULT_CONFIG_PATH: &str = "config/rcs.toml";

/// The whole validated configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct RcsConfig {
    /// Where the RCS config came from (a path or `<built-in>`).
    pub source: PathBuf,
    /// Where the arm config came from.
    pub arm_source: PathBuf,
    /// The arm.
    pub arm: ArmConfig,
    /// Loop timing.
    pub loop_: LoopConfig,
    /// Link.
    pub link: LinkConfig,
    /// Watchdog.
    pub watchdog: WatchdogConfig,
    /// Safety.
    pub safety: SafetyConfig,
    /// Plant.
    pub plant: PlantConfig,
    /// State estimator.
    pub estimator: EstimatorConfig,
    /// Controller gains.
    pub controller: ControllerGains,
    /// Synergy limits.
    pub synergy: SynergyConfig,
    /// Log.
    pub log: LogConfig,
    /// Real time.
    pub realtime: RealtimeConfig,
    /// The RCS file's text as read (written to the run log).
    pub source_text: String,
}

impl RcsConfig {
    /// Loads `path` and the arm file it names. Errors name file, key and line.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let src = read(path)?;
        let raw: raw::RawRcs = parse(path, &src)?;
        let ctx = Ctx {
            file: path,
            src: &src,
        };
        let arm_rel = raw.arm.get_ref();
        let arm_path = path.parent().unwrap_or(Path::new(".")).join(arm_rel);
        let arm_src = std::fs::read_to_string(&arm_path).map_err(|e| {
            ctx.at(
                "arm",
                raw.arm.span(),
                format!("cannot read arm file {}: {e}", arm_path.display()),
            )
        })?;
        let arm = ArmConfig::parse(&arm_path, &arm_src)?;
        validate(ctx, &raw, path.to_path_buf(), arm_path, arm)
    }

    /// The compiled-in copies of `config/rcs.toml` and `config/octarm-v.toml`.
    pub fn builtin() -> Result<Self, ConfigError> {
        Self::from_strs(BUILTIN_RCS_TOML, BUILTIN_ARM_TOML)
    }

    /// Whether the settings the control path uses (arm, watchdog, safety, plant,
    /// controller, synergy) are exactly what the two file texts say. The run log stores
    /// the texts, so only then can a replay rebuild this configuration from the log (a
    /// config edited in code after loading, as tests do, cannot be).
    #[must_use]
    pub fn control_path_matches_text(&self) -> bool {
        Self::from_strs(&self.source_text, &self.arm.source_text).is_ok_and(|t| {
            t.arm == self.arm
                && t.watchdog == self.watchdog
                && t.safety == self.safety
                && t.plant == self.plant
                && t.estimator == self.estimator
                && t.controller == self.controller
                && t.synergy == self.synergy
        })
    }

    /// Parses an RCS file and an arm file given as text (the arm file name in the RCS
    /// text is ignored). Sources are reported as `<built-in>` / `<built-in arm>`.
    pub fn from_strs(rcs_toml: &str, arm_toml: &str) -> Result<Self, ConfigError> {
        let path = Path::new("<built-in>");
        let arm_path = Path::new("<built-in arm>");
        let raw: raw::RawRcs = parse(path, rcs_toml)?;
        let arm = ArmConfig::parse(arm_path, arm_toml)?;
        validate(
            Ctx {
                file: path,
                src: rcs_toml,
            },
            &raw,
            path.into(),
            arm_path.into(),
            arm,
        )
    }
}

fn parse<T: serde::de::DeserializeOwned>(file: &Path, src: &str) -> Result<T, ConfigError> {
    Ctx { file, src }.parse()
}

fn validate(
    ctx: Ctx<'_>,
    raw: &raw::RawRcs,
    source: PathBuf,
    arm_source: PathBuf,
    arm: ArmConfig,
) -> Result<RcsConfig, ConfigError> {
    let loop_ = loop_thread::validate_loop(ctx, &raw.loop_)?;
    let rate_hz = loop_.rate_hz;
    let link = self::link::validate_link(ctx, &raw.link, rate_hz)?;
    let watchdog = self::link::validate_watchdog(ctx, &raw.watchdog)?;
    let safety = safety::validate(ctx, &raw.safety, rate_hz)?;
    let emulated = plant::validate_emulated(ctx, &raw.plant.emulated)?;
    let plant = plant::validate(ctx, &raw.plant, &arm, rate_hz, emulated)?;
    let estimator = sensing::estimator(ctx, &raw.estimator, &emulated, &plant, &raw.plant)?;
    let controller = control::validate_controller(ctx, &raw.controller)?;
    let synergy = control::validate_synergy(ctx, &raw.synergy)?;
    let log = log::validate(ctx, &raw.log, rate_hz)?;
    let realtime = loop_thread::validate_realtime(ctx, &raw.realtime)?;

    Ok(RcsConfig {
        source,
        arm_source,
        arm,
        loop_,
        link,
        watchdog,
        safety,
        plant,
        estimator,
        controller,
        synergy,
        log,
        realtime,
        source_text: ctx.src.to_string(),
    })
}
