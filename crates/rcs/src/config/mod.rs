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

pub mod can;
#[allow(missing_docs)]
pub mod raw;
pub mod rod;
pub mod sensing;

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

pub use sensing::{EstimatorConfig, SensingSafety};

use crate::timing::WaitMode;
use octarm_kin::contact::Disc;
use octarm_kin::{LengthRange, SectionGeometry};
use toml::Spanned;

pub use config_error::ConfigError;
use config_error::{Ctx, opt_in, opt_int, pos, read};

/// The shipped RCS file, compiled in.
pub const BUILTIN_RCS_TOML: &str = include_str!("../../../../config/rcs.toml");
/// The shipped three-section arm file, compiled in.
pub const BUILTIN_ARM_TOML: &str = include_str!("../../../../config/octarm-v.toml");
/// The default RCS file path (relative to the working directory).
pub const DEFAULT_CONFIG_PATH: &str = "config/rcs.toml";

/// Largest number of sections (the wire format's limit).
pub const MAX_SECTIONS: usize = 16;

/// One section of the arm.
#[derive(Debug, Clone, PartialEq)]
pub struct SectionConfig {
    /// Human name ("base", "mid", "tip", …).
    pub name: String,
    /// Geometry and limits (validated by octarm-kin).
    pub geometry: SectionGeometry,
    /// Pressure (kPa) at which an actuator of this section reaches its full stroke
    /// `length_max_m` in the static map; the controller never commands more.
    pub full_stroke_pressure_kpa: f64,
}

impl SectionConfig {
    /// Static map of an actuator of this section: steady length (m) at pressure (kPa).
    /// Linear from `length_min_m` at 0 kPa to `length_max_m` at full stroke.
    #[must_use]
    pub fn static_length_m(&self, pressure_kpa: f64) -> f64 {
        let r = self.geometry.length_limits();
        r.min_m + (r.max_m - r.min_m) * pressure_kpa / self.full_stroke_pressure_kpa
    }

    /// Inverse static map: pressure (kPa) that holds an actuator at `length_m`.
    #[must_use]
    pub fn static_pressure_kpa(&self, length_m: f64) -> f64 {
        let r = self.geometry.length_limits();
        (length_m - r.min_m) / (r.max_m - r.min_m) * self.full_stroke_pressure_kpa
    }
}

/// The arm: sections from base (index 0) to tip.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmConfig {
    /// Name of the arm.
    pub name: String,
    /// Pressure (kPa) behind a fully open valve: valve command 1.0 → this pressure.
    pub supply_pressure_kpa: f64,
    /// Sections, base first; 1..=16.
    pub sections: Vec<SectionConfig>,
    /// The arm file's text as read (written to the run log, so a log says which arm ran).
    pub source_text: String,
    /// Objects in the bend plane whose contact with the arm is computed each tick
    /// (`[[disc]]`, at most [`MAX_DISCS`]; `docs/grasp.md`).
    pub discs: Vec<Disc>,
    /// Per disc (same order), how the rod plant moves it: `mass_kg` and ground `friction`
    /// (absent mass: fixed). The other plants ignore it.
    pub disc_bodies: Vec<DiscBody>,
    /// Contact tolerance (m, `contact_tolerance_m`, default [`DEFAULT_CONTACT_TOLERANCE_M`]).
    pub contact_tolerance_m: f64,
}

/// A disc's body for the rod plant (`mass_kg`, `friction` of a `[[disc]]`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DiscBody {
    /// Mass (kg); `None`: the disc is fixed.
    pub mass_kg: Option<f64>,
    /// Coulomb friction coefficient against the ground plane (default 0).
    pub friction: f64,
}

/// Most `[[disc]]` tables an arm file may have.
pub const MAX_DISCS: usize = 8;
/// Contact tolerance when the arm file gives none (m).
pub const DEFAULT_CONTACT_TOLERANCE_M: f64 = 0.005;

impl ArmConfig {
    /// Number of sections.
    #[must_use]
    pub fn section_count(&self) -> usize {
        self.sections.len()
    }

    /// Number of actuators (valves): three per section.
    #[must_use]
    pub fn actuator_count(&self) -> usize {
        3 * self.sections.len()
    }

    /// Section geometries, base first.
    #[must_use]
    pub fn geometries(&self) -> Vec<SectionGeometry> {
        self.sections.iter().map(|s| s.geometry).collect()
    }
}

/// Loop timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopConfig {
    /// Control rate (Hz).
    pub rate_hz: f64,
    /// Upper bound of the dt handed to the synergy, in periods.
    pub max_dt_periods: f64,
    /// Length (s) of the bare sleep-until baseline measured at start-up (0 = off).
    pub baseline_s: f64,
    /// Interval (s) of the status line.
    pub status_interval_s: f64,
    /// How the loop waits for its deadlines (`loop.wait`, `loop.spin_us`).
    pub wait: WaitMode,
}

impl LoopConfig {
    /// The period (ns).
    #[must_use]
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.rate_hz).round() as u64
    }
}

/// The operator link.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkConfig {
    /// UDP address to bind.
    pub bind: SocketAddr,
    /// Key file; `None` = the link crate's default path.
    pub key_file: Option<PathBuf>,
    /// Make a key file on first run if there is none.
    pub create_key_if_missing: bool,
    /// Telemetry rate (Hz) to the operator.
    pub telemetry_rate_hz: f64,
}

/// Watchdog timeouts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WatchdogConfig {
    /// No command for this long → hold (ms).
    pub stale_ms: f64,
    /// No command for this long → fault (ms).
    pub lost_ms: f64,
    /// An authentic command that arrived more than this much later than the session's
    /// best one-way delay (link's `DelayMonitor`) is dropped as stale (ms). Default:
    /// `stale_ms`.
    pub max_command_delay_ms: f64,
    /// Clock drift between OCU and RCS tolerated by the delay check (ppm): the best-delay
    /// floor rises by this much of elapsed time.
    pub clock_drift_ppm: u32,
}

impl WatchdogConfig {
    /// The watchdog of the shipped config: stale 100 ms, lost 500 ms, delay bound 100 ms,
    /// drift 200 ppm.
    pub const DEFAULT: Self = Self {
        stale_ms: 100.0,
        lost_ms: 500.0,
        max_command_delay_ms: 100.0,
        clock_drift_ppm: link::DelayMonitor::DEFAULT_DRIFT_ALLOWANCE_PPM,
    };

    /// The delay bound in µs.
    #[must_use]
    pub fn max_command_delay_us(&self) -> u64 {
        (self.max_command_delay_ms * 1e3).round() as u64
    }
}

/// What the arm does on e-stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstopAction {
    /// Keep the current shape under closed-loop control.
    Hold,
    /// Close every valve (command 0): the arm relaxes to its rest length.
    Vent,
}

/// Safety settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// E-stop action.
    pub estop_action: EstopAction,
    /// Consecutive ticks of missing sensor readings before a plant fault.
    pub sensor_dropout_ticks: u32,
    /// Consecutive valve writes the plant refuses before a plant fault.
    pub valve_write_failure_ticks: u32,
    /// Plausibility margins, failure-rate windows, start-up and time-step bounds.
    pub sensing: SensingSafety,
}

/// Emulated plant parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmulatedConfig {
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Valve pressure lag time constant (s).
    pub valve_time_constant_s: f64,
    /// Largest rate of pressure change (kPa/s) the valve's flow allows.
    pub valve_flow_limit_kpa_per_s: f64,
    /// Actuator length lag time constant (s).
    pub actuator_time_constant_s: f64,
    /// Relative error of the real stroke vs the static map (0.05 = 5 % more stroke per
    /// kPa), so the feedback has something to correct.
    pub stroke_gain_error: f64,
    /// Standard deviation of pressure sensor noise (kPa).
    pub pressure_noise_kpa: f64,
    /// Standard deviation of length sensor noise (m).
    pub length_noise_m: f64,
    /// Resolution of the pressure readings (kPa): each reading is the nearest whole multiple
    /// of it, as the CAN nodes' 0.1 kPa counts (default 0.1; 0 = not quantised).
    pub pressure_resolution_kpa: f64,
    /// Resolution of the length readings (m): as the CAN nodes' 0.1 mm counts (default
    /// 0.0001; 0 = not quantised).
    pub length_resolution_m: f64,
    /// Where every actuator starts, as a fraction of its stroke: 0 = fully contracted
    /// (`length_min_m`, vented, no curvature feasible), 0.5 = mid-stroke (the default: a
    /// straight, pre-pressurised arm that can bend either way, like the paper's), 1 = full
    /// stroke. The emulator starts with the pressures (and valve commands) that hold it
    /// there.
    pub initial_stroke_fraction: f64,
}

/// Plant selection. (`Copy` on purpose: the CAN variant is larger, but the
/// configuration is built once.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantConfig {
    /// The emulated nine-valve (3 per section) plant.
    Emulated(EmulatedConfig),
    /// Real valves: CANopen CiA 401 nodes on a CAN bus (SocketCAN on Linux).
    SocketCan(can::SocketCanConfig),
    /// The emulator's valves and sensors on a Cosserat rod with gravity and contact.
    Rod(rod::RodPlantConfig),
}

/// Per-actuator PI gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerGains {
    /// Proportional gain: valve command per metre of length error (1/m).
    pub kp_per_m: f64,
    /// Integral gain: valve command per metre-second of length error (1/(m·s)).
    pub ki_per_m_s: f64,
    /// Largest magnitude of the integral term (valve command units, 0..1).
    pub integral_limit: f64,
}

/// Speed cap of one synergy mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedCap {
    /// Curvature rate (1/(m·s)).
    pub curvature_rate_per_m_s: f64,
    /// Length rate (m/s).
    pub length_rate_m_s: f64,
}

/// Synergy limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynergyConfig {
    /// Alpha (tuned-sweep ratio) range: min, max, hat step.
    pub alpha_min: f64,
    /// Largest alpha.
    pub alpha_max: f64,
    /// Alpha step of the hat switch.
    pub alpha_step: f64,
    /// Speed caps, indexed by mode code (direct, wrap-and-pull, curling reach,
    /// corralling sweep, tuned sweep).
    pub speed_caps: [SpeedCap; 5],
}

/// Run log.
#[derive(Debug, Clone, PartialEq)]
pub struct LogConfig {
    /// Write a log at all.
    pub enabled: bool,
    /// Folder of `rcs-<UTC>.mcap`.
    pub dir: PathBuf,
    /// Capacity of the channel to the writer thread (records).
    pub channel_capacity: usize,
    /// Rate (Hz) of Foxglove transforms and scene.
    pub scene_rate_hz: f64,
}

/// Optional real-time settings; each is attempted and refused with a warning.
#[derive(Debug, Clone, PartialEq)]
pub struct RealtimeConfig {
    /// SCHED_FIFO priority 1..=99 for the loop thread; `None` = normal scheduling.
    pub sched_fifo_priority: Option<i32>,
    /// CPUs to pin the loop thread to (empty = no pinning).
    pub cpu_affinity: Vec<usize>,
    /// Lock all memory (mlockall).
    pub mlockall: bool,
}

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

impl ArmConfig {
    /// Loads an arm file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let src = read(path)?;
        Self::parse(path, &src)
    }

    /// Parses and validates arm-file text; `file` is used in errors.
    pub fn parse(file: &Path, src: &str) -> Result<Self, ConfigError> {
        let raw: raw::RawArm = parse(file, src)?;
        let ctx = Ctx { file, src };
        let name = raw.name.get_ref().trim().to_string();
        if name.is_empty() {
            return Err(ctx.at("name", raw.name.span(), "must not be empty"));
        }
        let supply = pos(ctx, "supply_pressure_kpa", &raw.supply_pressure_kpa)?;
        let list = raw.section.get_ref();
        if list.is_empty() || list.len() > MAX_SECTIONS {
            return Err(ctx.at(
                "section",
                raw.section.span(),
                format!(
                    "need 1..={MAX_SECTIONS} [[section]] tables, found {}",
                    list.len()
                ),
            ));
        }
        let mut sections = Vec::with_capacity(list.len());
        for (i, s) in list.iter().enumerate() {
            let k = |f: &str| format!("section[{i}].{f}");
            let radius = pos(ctx, &k("actuator_radius_m"), &s.actuator_radius_m)?;
            let lmin = pos(ctx, &k("length_min_m"), &s.length_min_m)?;
            let lmax = pos(ctx, &k("length_max_m"), &s.length_max_m)?;
            if lmin > lmax {
                return Err(ctx.at(
                    &k("length_min_m"),
                    s.length_min_m.span(),
                    format!("length_min_m ({lmin}) is greater than length_max_m ({lmax})"),
                ));
            }
            let range = LengthRange::new(lmin, lmax)
                .map_err(|e| ctx.at(&k("length_min_m"), s.length_min_m.span(), e.to_string()))?;
            let mut geometry = SectionGeometry::new(radius, range).map_err(|e| {
                ctx.at(
                    &k("actuator_radius_m"),
                    s.actuator_radius_m.span(),
                    e.to_string(),
                )
            })?;
            if let Some(cap) = &s.curvature_cap_per_m {
                let c = pos(ctx, &k("curvature_cap_per_m"), cap)?;
                geometry = geometry
                    .with_curvature_cap(c)
                    .map_err(|e| ctx.at(&k("curvature_cap_per_m"), cap.span(), e.to_string()))?;
            }
            let fsp = pos(
                ctx,
                &k("full_stroke_pressure_kpa"),
                &s.full_stroke_pressure_kpa,
            )?;
            if fsp > supply {
                return Err(ctx.at(
                    &k("full_stroke_pressure_kpa"),
                    s.full_stroke_pressure_kpa.span(),
                    format!("{fsp} kPa exceeds supply_pressure_kpa ({supply} kPa): full stroke unreachable"),
                ));
            }
            let name = s
                .name
                .as_ref()
                .map_or_else(|| format!("section {i}"), |n| n.get_ref().clone());
            sections.push(SectionConfig {
                name,
                geometry,
                full_stroke_pressure_kpa: fsp,
            });
        }
        let contact_tolerance_m = match &raw.contact_tolerance_m {
            Some(t) if !(t.get_ref().is_finite() && *t.get_ref() >= 0.0) => {
                return Err(ctx.at(
                    "contact_tolerance_m",
                    t.span(),
                    "must be a finite number >= 0 (m)",
                ));
            }
            Some(t) => *t.get_ref(),
            None => DEFAULT_CONTACT_TOLERANCE_M,
        };
        let mut discs = Vec::new();
        let mut disc_bodies = Vec::new();
        if let Some(list) = &raw.disc {
            if list.get_ref().len() > MAX_DISCS {
                return Err(ctx.at(
                    "disc",
                    list.span(),
                    format!(
                        "at most {MAX_DISCS} [[disc]] tables, found {}",
                        list.get_ref().len()
                    ),
                ));
            }
            for (i, d) in list.get_ref().iter().enumerate() {
                let k = |f: &str| format!("disc[{i}].{f}");
                let finite = |key: &str, v: &Spanned<f64>| {
                    if v.get_ref().is_finite() {
                        Ok(*v.get_ref())
                    } else {
                        Err(ctx.at(key, v.span(), "must be finite"))
                    }
                };
                let x = finite(&k("centre_x_m"), &d.centre_x_m)?;
                let z = finite(&k("centre_z_m"), &d.centre_z_m)?;
                let r = pos(ctx, &k("radius_m"), &d.radius_m)?;
                discs.push(
                    Disc::new(x, z, r)
                        .map_err(|e| ctx.at(&k("radius_m"), d.radius_m.span(), e.to_string()))?,
                );
                let mass_kg = match &d.mass_kg {
                    Some(m) => Some(pos(ctx, &k("mass_kg"), m)?),
                    None => None,
                };
                let friction =
                    config_error::opt_in(ctx, &k("friction"), d.friction.as_ref(), 0.0, 0.0, 10.0)?;
                disc_bodies.push(DiscBody { mass_kg, friction });
            }
        }
        Ok(Self {
            name,
            supply_pressure_kpa: supply,
            sections,
            source_text: src.to_string(),
            discs,
            disc_bodies,
            contact_tolerance_m,
        })
    }
}

fn parse<T: serde::de::DeserializeOwned>(file: &Path, src: &str) -> Result<T, ConfigError> {
    Ctx { file, src }.parse()
}

/// Mode names as they appear under `[synergy.speed_caps]`, in mode-code order.
pub const MODE_KEYS: [&str; 5] = [
    "direct",
    "wrap_and_pull",
    "curling_reach",
    "corralling_sweep",
    "tuned_sweep",
];

/// `loop.wait` ("sleep" or "hybrid") and `loop.spin_us` (hybrid only, below one period).
fn wait_mode(ctx: Ctx<'_>, l: &raw::RawLoop, rate_hz: f64) -> Result<WaitMode, ConfigError> {
    let hybrid = match &l.wait {
        None => false,
        Some(w) => match w.get_ref().as_str() {
            "sleep" => false,
            "hybrid" => true,
            other => {
                return Err(ctx.at(
                    "loop.wait",
                    w.span(),
                    format!("must be \"sleep\" or \"hybrid\", got \"{other}\""),
                ));
            }
        },
    };
    if !hybrid {
        if let Some(s) = &l.spin_us {
            return Err(ctx.at(
                "loop.spin_us",
                s.span(),
                "is only used with loop.wait = \"hybrid\"".to_string(),
            ));
        }
        return Ok(WaitMode::Sleep);
    }
    let period_us = 1e6 / rate_hz;
    let spin_us = opt_in(
        ctx,
        "loop.spin_us",
        l.spin_us.as_ref(),
        DEFAULT_SPIN_US.min(0.5 * period_us),
        1.0,
        period_us,
    )?;
    Ok(WaitMode::Hybrid {
        spin_ns: (spin_us * 1000.0).round() as u64,
    })
}

/// Default `loop.spin_us` of the hybrid wait: above the p99 wake latency of a plain
/// sleep on the machines measured (`docs/performance.md`), capped at half a period.
pub const DEFAULT_SPIN_US: f64 = 200.0;

fn validate(
    ctx: Ctx<'_>,
    raw: &raw::RawRcs,
    source: PathBuf,
    arm_source: PathBuf,
    arm: ArmConfig,
) -> Result<RcsConfig, ConfigError> {
    let l = &raw.loop_;
    let rate_hz = opt_in(
        ctx,
        "loop.rate_hz",
        l.rate_hz.as_ref(),
        500.0,
        1.0,
        10_000.0,
    )?;
    let loop_ = LoopConfig {
        rate_hz,
        max_dt_periods: opt_in(
            ctx,
            "loop.max_dt_periods",
            l.max_dt_periods.as_ref(),
            2.0,
            1.0,
            100.0,
        )?,
        baseline_s: opt_in(
            ctx,
            "loop.baseline_s",
            l.baseline_s.as_ref(),
            1.0,
            0.0,
            60.0,
        )?,
        status_interval_s: opt_in(
            ctx,
            "loop.status_interval_s",
            l.status_interval_s.as_ref(),
            2.0,
            0.1,
            3600.0,
        )?,
        wait: wait_mode(ctx, l, rate_hz)?,
    };

    let k = &raw.link;
    let bind = match &k.bind {
        None => SocketAddr::from(([127, 0, 0, 1], 47800)),
        Some(b) => b.get_ref().parse().map_err(|e| {
            ctx.at(
                "link.bind",
                b.span(),
                format!("not an address:port ({e}), e.g. \"127.0.0.1:47800\""),
            )
        })?,
    };
    let key_file = k
        .key_file
        .as_ref()
        .map(|p| PathBuf::from(p.get_ref()))
        .filter(|p| !p.as_os_str().is_empty());
    let telemetry_rate_hz = opt_in(
        ctx,
        "link.telemetry_rate_hz",
        k.telemetry_rate_hz.as_ref(),
        50.0,
        0.1,
        rate_hz,
    )?;
    let link = LinkConfig {
        bind,
        key_file,
        create_key_if_missing: k.create_key_if_missing.unwrap_or(true),
        telemetry_rate_hz,
    };

    let w = &raw.watchdog;
    let stale_ms = opt_in(
        ctx,
        "watchdog.stale_ms",
        w.stale_ms.as_ref(),
        100.0,
        1.0,
        10_000.0,
    )?;
    let lost_ms = opt_in(
        ctx,
        "watchdog.lost_ms",
        w.lost_ms.as_ref(),
        500.0,
        1.0,
        60_000.0,
    )?;
    if lost_ms <= stale_ms {
        let span = w.lost_ms.as_ref().map_or(0..0, Spanned::span);
        return Err(ctx.at(
            "watchdog.lost_ms",
            span,
            format!("must be greater than stale_ms ({stale_ms})"),
        ));
    }
    let max_command_delay_ms = opt_in(
        ctx,
        "watchdog.max_command_delay_ms",
        w.max_command_delay_ms.as_ref(),
        stale_ms,
        1.0,
        60_000.0,
    )?;
    let clock_drift_ppm = opt_int(
        ctx,
        "watchdog.clock_drift_ppm",
        w.clock_drift_ppm.as_ref(),
        i64::from(link::DelayMonitor::DEFAULT_DRIFT_ALLOWANCE_PPM),
        0,
        10_000,
    )? as u32;
    let watchdog = WatchdogConfig {
        stale_ms,
        lost_ms,
        max_command_delay_ms,
        clock_drift_ppm,
    };

    let s = &raw.safety;
    let estop_action = match &s.estop_action {
        None => EstopAction::Hold,
        Some(a) => match a.get_ref().as_str() {
            "hold" => EstopAction::Hold,
            "vent" => EstopAction::Vent,
            other => {
                return Err(ctx.at(
                    "safety.estop_action",
                    a.span(),
                    format!("must be \"hold\" or \"vent\", got \"{other}\""),
                ));
            }
        },
    };
    let sensor_dropout_ticks = opt_int(
        ctx,
        "safety.sensor_dropout_ticks",
        s.sensor_dropout_ticks.as_ref(),
        25,
        1,
        100_000,
    )? as u32;
    let valve_write_failure_ticks = opt_int(
        ctx,
        "safety.valve_write_failure_ticks",
        s.valve_write_failure_ticks.as_ref(),
        25,
        1,
        100_000,
    )? as u32;
    let safety = SafetyConfig {
        estop_action,
        sensor_dropout_ticks,
        valve_write_failure_ticks,
        sensing: sensing::safety(ctx, s, 1e3 / loop_.rate_hz)?,
    };

    let p = &raw.plant;
    let e = &p.emulated;
    let emulated = EmulatedConfig {
        seed: opt_int(ctx, "plant.emulated.seed", e.seed.as_ref(), 1, 0, i64::MAX)? as u64,
        valve_time_constant_s: opt_in(
            ctx,
            "plant.emulated.valve_time_constant_s",
            e.valve_time_constant_s.as_ref(),
            0.05,
            1e-4,
            10.0,
        )?,
        valve_flow_limit_kpa_per_s: opt_in(
            ctx,
            "plant.emulated.valve_flow_limit_kpa_per_s",
            e.valve_flow_limit_kpa_per_s.as_ref(),
            2000.0,
            1.0,
            1e6,
        )?,
        actuator_time_constant_s: opt_in(
            ctx,
            "plant.emulated.actuator_time_constant_s",
            e.actuator_time_constant_s.as_ref(),
            0.15,
            1e-4,
            10.0,
        )?,
        stroke_gain_error: opt_in(
            ctx,
            "plant.emulated.stroke_gain_error",
            e.stroke_gain_error.as_ref(),
            0.05,
            -0.5,
            0.5,
        )?,
        pressure_noise_kpa: opt_in(
            ctx,
            "plant.emulated.pressure_noise_kpa",
            e.pressure_noise_kpa.as_ref(),
            0.5,
            0.0,
            100.0,
        )?,
        length_noise_m: opt_in(
            ctx,
            "plant.emulated.length_noise_m",
            e.length_noise_m.as_ref(),
            0.0002,
            0.0,
            0.01,
        )?,
        pressure_resolution_kpa: opt_in(
            ctx,
            "plant.emulated.pressure_resolution_kpa",
            e.pressure_resolution_kpa.as_ref(),
            0.1,
            0.0,
            10.0,
        )?,
        length_resolution_m: opt_in(
            ctx,
            "plant.emulated.length_resolution_m",
            e.length_resolution_m.as_ref(),
            0.0001,
            0.0,
            0.01,
        )?,
        initial_stroke_fraction: opt_in(
            ctx,
            "plant.emulated.initial_stroke_fraction",
            e.initial_stroke_fraction.as_ref(),
            0.5,
            0.0,
            1.0,
        )?,
    };
    let estimator = sensing::estimator(ctx, &raw.estimator, &emulated)?;
    let plant = match &p.kind {
        None => PlantConfig::Emulated(emulated),
        Some(kind) => match kind.get_ref().as_str() {
            "emulated" => PlantConfig::Emulated(emulated),
            "rod" => PlantConfig::Rod(rod::validate(
                ctx,
                &p.rod,
                &arm,
                1.0 / loop_.rate_hz,
                kind.span(),
                emulated,
            )?),
            "socketcan" => PlantConfig::SocketCan(can::validate(
                ctx,
                &p.socketcan,
                arm.section_count(),
                loop_.rate_hz,
                kind.span(),
                emulated,
            )?),
            other => {
                return Err(ctx.at(
                    "plant.kind",
                    kind.span(),
                    format!("must be \"emulated\", \"rod\" or \"socketcan\", got \"{other}\""),
                ));
            }
        },
    };

    let c = &raw.controller;
    let controller = ControllerGains {
        kp_per_m: opt_in(
            ctx,
            "controller.kp_per_m",
            c.kp_per_m.as_ref(),
            20.0,
            0.0,
            1e5,
        )?,
        ki_per_m_s: opt_in(
            ctx,
            "controller.ki_per_m_s",
            c.ki_per_m_s.as_ref(),
            40.0,
            0.0,
            1e6,
        )?,
        integral_limit: opt_in(
            ctx,
            "controller.integral_limit",
            c.integral_limit.as_ref(),
            0.3,
            0.0,
            1.0,
        )?,
    };

    let sy = &raw.synergy;
    let alpha_min = opt_in(
        ctx,
        "synergy.alpha.min",
        sy.alpha.min.as_ref(),
        0.0,
        0.0,
        synergy::ALPHA_MAX,
    )?;
    let alpha_max = opt_in(
        ctx,
        "synergy.alpha.max",
        sy.alpha.max.as_ref(),
        5.0,
        0.0,
        synergy::ALPHA_MAX,
    )?;
    if alpha_max < alpha_min {
        let span = sy.alpha.max.as_ref().map_or(0..0, Spanned::span);
        return Err(ctx.at(
            "synergy.alpha.max",
            span,
            format!("must be >= synergy.alpha.min ({alpha_min})"),
        ));
    }
    let alpha_step = opt_in(
        ctx,
        "synergy.alpha.step",
        sy.alpha.step.as_ref(),
        0.5,
        1e-6,
        synergy::ALPHA_MAX,
    )?;
    let caps = &sy.speed_caps;
    let raw_caps = [
        &caps.direct,
        &caps.wrap_and_pull,
        &caps.curling_reach,
        &caps.corralling_sweep,
        &caps.tuned_sweep,
    ];
    let mut speed_caps = [SpeedCap {
        curvature_rate_per_m_s: 3.0,
        length_rate_m_s: 0.06,
    }; 5];
    for (i, rc) in raw_caps.iter().enumerate() {
        if let Some(rc) = rc {
            let key = |f: &str| format!("synergy.speed_caps.{}.{f}", MODE_KEYS[i]);
            speed_caps[i] = SpeedCap {
                curvature_rate_per_m_s: opt_in(
                    ctx,
                    &key("curvature_rate_per_m_s"),
                    rc.curvature_rate_per_m_s.as_ref(),
                    3.0,
                    0.0,
                    1000.0,
                )?,
                length_rate_m_s: opt_in(
                    ctx,
                    &key("length_rate_m_s"),
                    rc.length_rate_m_s.as_ref(),
                    0.06,
                    0.0,
                    10.0,
                )?,
            };
        }
    }
    let synergy = SynergyConfig {
        alpha_min,
        alpha_max,
        alpha_step,
        speed_caps,
    };

    let g = &raw.log;
    let log = LogConfig {
        enabled: g.enabled.unwrap_or(true),
        dir: g
            .dir
            .as_ref()
            .map_or_else(|| PathBuf::from("logs"), |d| PathBuf::from(d.get_ref())),
        channel_capacity: opt_int(
            ctx,
            "log.channel_capacity",
            g.channel_capacity.as_ref(),
            8192,
            16,
            1 << 24,
        )? as usize,
        scene_rate_hz: opt_in(
            ctx,
            "log.scene_rate_hz",
            g.scene_rate_hz.as_ref(),
            30.0,
            0.1,
            rate_hz,
        )?,
    };

    let r = &raw.realtime;
    let prio = opt_int(
        ctx,
        "realtime.sched_fifo_priority",
        r.sched_fifo_priority.as_ref(),
        0,
        0,
        99,
    )? as i32;
    let mut cpu_affinity = Vec::new();
    if let Some(list) = &r.cpu_affinity {
        for &cpu in list.get_ref() {
            if !(0..1024).contains(&cpu) {
                return Err(ctx.at(
                    "realtime.cpu_affinity",
                    list.span(),
                    format!("CPU {cpu} is not within 0..1024"),
                ));
            }
            cpu_affinity.push(cpu as usize);
        }
    }
    let realtime = RealtimeConfig {
        sched_fifo_priority: (prio > 0).then_some(prio),
        cpu_affinity,
        mlockall: r.mlockall.unwrap_or(false),
    };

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_config_is_valid() {
        let c = RcsConfig::builtin().expect("shipped config must be valid");
        assert_eq!(c.arm.section_count(), 3);
        assert_eq!(c.link.bind.to_string(), "127.0.0.1:47800");
        assert_eq!(c.watchdog.stale_ms, 100.0);
        assert_eq!(c.watchdog.lost_ms, 500.0);
        assert_eq!(c.watchdog, WatchdogConfig::DEFAULT);
        let PlantConfig::Emulated(e) = c.plant else {
            panic!("emulated")
        };
        assert_eq!(e.initial_stroke_fraction, 0.5);
        assert!(matches!(c.plant, PlantConfig::Emulated(_)));
    }

    /// The code's defaults (used for keys left out) are exactly the shipped file's values.
    #[test]
    fn defaults_equal_the_shipped_file() {
        let mut minimal =
            RcsConfig::from_strs("arm = \"octarm-v.toml\"\n", BUILTIN_ARM_TOML).expect("valid");
        let shipped = RcsConfig::builtin().expect("valid");
        // Only the text (kept for the run log) differs.
        minimal.source_text.clone_from(&shipped.source_text);
        assert_eq!(minimal, shipped);
    }

    #[test]
    fn delay_bound_defaults_to_the_stale_timeout() {
        let c = RcsConfig::from_strs(
            "arm = \"x.toml\"\n[watchdog]\nstale_ms = 60\n",
            BUILTIN_ARM_TOML,
        )
        .expect("valid");
        assert_eq!(c.watchdog.max_command_delay_ms, 60.0);
        assert_eq!(c.watchdog.max_command_delay_us(), 60_000);
        let c = RcsConfig::from_strs(
            "arm = \"x.toml\"\n[watchdog]\nmax_command_delay_ms = 40\nclock_drift_ppm = 50\n",
            BUILTIN_ARM_TOML,
        )
        .expect("valid");
        assert_eq!(
            (
                c.watchdog.stale_ms,
                c.watchdog.max_command_delay_ms,
                c.watchdog.clock_drift_ppm
            ),
            (100.0, 40.0, 50)
        );
    }

    #[test]
    fn six_section_file_is_valid() {
        let src = include_str!("../../../../config/six-section.toml");
        let arm = ArmConfig::parse(Path::new("six-section.toml"), src).expect("valid");
        assert_eq!(arm.section_count(), 6);
    }

    fn arm_err(src: &str) -> ConfigError {
        ArmConfig::parse(Path::new("arm.toml"), src).expect_err("must be refused")
    }

    const SECTION: &str = "[[section]]\nactuator_radius_m = 0.03\nlength_min_m = 0.3\nlength_max_m = 0.4\nfull_stroke_pressure_kpa = 400\n";

    #[test]
    fn discs_are_parsed_and_bad_ones_named_with_key_and_line() {
        let base = include_str!("../../../../config/octarm-v.toml");
        let ok = format!(
            "contact_tolerance_m = 0.01\n{base}\n[[disc]]\ncentre_x_m = 0.2\ncentre_z_m = 0.6\nradius_m = 0.15\n"
        );
        let arm = ArmConfig::parse("arm.toml".as_ref(), &ok).expect("valid");
        assert_eq!(arm.discs.len(), 1);
        assert_eq!(arm.contact_tolerance_m, 0.01);
        assert_eq!(
            ArmConfig::parse("arm.toml".as_ref(), base)
                .expect("valid")
                .discs
                .len(),
            0
        );
        let bad =
            format!("{base}\n[[disc]]\ncentre_x_m = 0.2\ncentre_z_m = 0.6\nradius_m = -0.15\n");
        let e = ArmConfig::parse("arm.toml".as_ref(), &bad).expect_err("negative radius");
        assert_eq!(e.key(), Some("disc[0].radius_m"));
        assert_eq!(e.line(), Some(bad.lines().count()));
        assert!(e.to_string().starts_with("arm.toml:"), "{e}");
        let tol = format!("contact_tolerance_m = -1.0\n{base}");
        let e = ArmConfig::parse("arm.toml".as_ref(), &tol).expect_err("tolerance");
        assert_eq!((e.key(), e.line()), (Some("contact_tolerance_m"), Some(1)));
    }

    #[test]
    fn min_above_max_names_key_and_line() {
        let src = format!(
            "name = \"a\"\nsupply_pressure_kpa = 450\n{SECTION}[[section]]\nactuator_radius_m = 0.03\nlength_min_m = 0.5\nlength_max_m = 0.4\nfull_stroke_pressure_kpa = 400\n"
        );
        let e = arm_err(&src);
        assert_eq!(e.key(), Some("section[1].length_min_m"));
        assert_eq!(e.line(), Some(10));
        let text = e.to_string();
        assert!(text.starts_with("arm.toml:10:"), "{text}");
    }

    #[test]
    fn type_error_names_key_and_line() {
        let src = format!("name = \"a\"\nsupply_pressure_kpa = \"lots\"\n{SECTION}");
        let e = arm_err(&src);
        assert_eq!(e.key(), Some("supply_pressure_kpa"));
        assert_eq!(e.line(), Some(2));
    }

    #[test]
    fn unknown_key_is_refused() {
        let src = format!("name = \"a\"\nsupply_pressure_kpa = 450\n{SECTION}radius_typo = 1\n");
        let e = arm_err(&src);
        assert_eq!(e.key(), Some("section[0].radius_typo"));
        assert_eq!(e.line(), Some(8));
    }

    #[test]
    fn missing_key_is_named() {
        let src = "name = \"a\"\nsupply_pressure_kpa = 450\n[[section]]\nactuator_radius_m = 0.03\nlength_min_m = 0.3\nfull_stroke_pressure_kpa = 400\n";
        let e = arm_err(src);
        assert!(e.key().is_some_and(|k| k.ends_with("length_max_m")), "{e}");
    }

    fn rcs_err(extra: &str) -> ConfigError {
        let src = format!("arm = \"x.toml\"\n{extra}");
        RcsConfig::from_strs(&src, BUILTIN_ARM_TOML).expect_err("must be refused")
    }

    #[test]
    fn wait_mode_is_parsed_and_checked_with_positions() {
        let ok = |extra: &str| {
            let src = format!("arm = \"x.toml\"\n{extra}");
            RcsConfig::from_strs(&src, BUILTIN_ARM_TOML).expect("valid")
        };
        assert_eq!(ok("").loop_.wait, WaitMode::Sleep);
        assert_eq!(
            ok("[loop]\nrate_hz = 1000\nwait = \"hybrid\"\nspin_us = 150\n")
                .loop_
                .wait,
            WaitMode::Hybrid { spin_ns: 150_000 }
        );
        // The default spin is capped at half a period.
        assert_eq!(
            ok("[loop]\nrate_hz = 10000\nwait = \"hybrid\"\n")
                .loop_
                .wait,
            WaitMode::Hybrid { spin_ns: 50_000 }
        );
        let e = rcs_err("[loop]\nwait = \"yield\"\n");
        assert_eq!((e.key(), e.line()), (Some("loop.wait"), Some(3)));
        assert!(
            e.to_string().starts_with("<built-in>:3:8: `loop.wait`"),
            "{e}"
        );
        let e = rcs_err("[loop]\nrate_hz = 1000\nwait = \"hybrid\"\nspin_us = 2000\n");
        assert_eq!((e.key(), e.line()), (Some("loop.spin_us"), Some(5)));
        let e = rcs_err("[loop]\nspin_us = 100\n");
        assert_eq!((e.key(), e.line()), (Some("loop.spin_us"), Some(3)));
        assert!(e.to_string().contains("only used with"), "{e}");
    }

    #[test]
    fn rcs_semantic_errors() {
        let e = rcs_err("[watchdog]\nstale_ms = 600\nlost_ms = 500\n");
        assert_eq!((e.key(), e.line()), (Some("watchdog.lost_ms"), Some(4)));
        let e = rcs_err("[link]\nbind = \"nowhere\"\n");
        assert_eq!((e.key(), e.line()), (Some("link.bind"), Some(3)));
        let e = rcs_err("[safety]\nestop_action = \"explode\"\n");
        assert_eq!((e.key(), e.line()), (Some("safety.estop_action"), Some(3)));
        let e = rcs_err("[loop]\nrate_hz = -5\n");
        assert_eq!((e.key(), e.line()), (Some("loop.rate_hz"), Some(3)));
        let e = rcs_err("[plant]\nkind = \"warp\"\n");
        assert_eq!((e.key(), e.line()), (Some("plant.kind"), Some(3)));
        let e = rcs_err("[synergy.speed_caps.wrap_and_pull]\nlength_rate_m_s = -1\n");
        assert_eq!(
            e.key(),
            Some("synergy.speed_caps.wrap_and_pull.length_rate_m_s")
        );
        let e = rcs_err("[watchdog]\nmax_command_delay_ms = 0\n");
        assert_eq!(
            (e.key(), e.line()),
            (Some("watchdog.max_command_delay_ms"), Some(3))
        );
        let e = rcs_err("[watchdog]\nclock_drift_ppm = -1\n");
        assert_eq!(
            (e.key(), e.line()),
            (Some("watchdog.clock_drift_ppm"), Some(3))
        );
        let e = rcs_err("[plant.emulated]\ninitial_stroke_fraction = 1.5\n");
        assert_eq!(
            (e.key(), e.line()),
            (Some("plant.emulated.initial_stroke_fraction"), Some(3))
        );
        let e = rcs_err("[realtime]\nsched_fifo_priority = 120\n");
        assert_eq!(
            (e.key(), e.line()),
            (Some("realtime.sched_fifo_priority"), Some(3))
        );
    }

    #[test]
    fn static_map_round_trip() {
        let c = RcsConfig::builtin().expect("valid");
        for s in &c.arm.sections {
            for l in [0.2, 0.25, 0.31, 0.35] {
                assert!((s.static_length_m(s.static_pressure_kpa(l)) - l).abs() < 1e-12);
            }
        }
    }
}
