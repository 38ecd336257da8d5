//! `[plant.socketcan]`: the CANopen valve bus, validated into [`SocketCanConfig`].
//!
//! Every value is checked with the same `file:line:col: key: message` errors as the rest
//! of the file, and the whole bus is checked too: node ids distinct and one per section,
//! the PDO mappings carrying every valve set-point (6411h sub 1..3) and every pressure
//! and length (6401h sub 1..6) exactly once, and the worst-case bus load of the
//! configuration (loop rate / SYNC divisor, node count, mapping, heartbeats) within
//! `max_bus_load` of the bit rate; a configuration over the limit is refused with the
//! figures and what would fit.

use canopen::od;
use canopen::pdo::MapEntry;
use toml::Spanned;

use super::raw::RawSocketCan;
use super::{ConfigError, EmulatedConfig, MAX_SECTIONS};
use config_error::{Ctx, int};

pub use valvebus::config::{
    BusConfig, CommunicationLossAction, DEFAULT_RPDO1, DEFAULT_TPDO1, DEFAULT_TPDO2, InterfaceName,
    PdoMap,
};

/// The validated `[plant.socketcan]`: the bus ([`BusConfig`], the valve bus's own type)
/// and the valve model of the emulated nodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SocketCanConfig {
    /// The bus: interface, node ids, timeouts, mappings, scaling.
    pub bus: BusConfig,
    /// The valve/actuator model of the emulated valve nodes (`valve-node`): the
    /// `[plant.emulated]` parameters of the same file.
    pub node_model: EmulatedConfig,
}

impl SocketCanConfig {
    /// The defaults for `sections` sections (nodes 1..=sections on `vcan0`, 1 Mbit/s),
    /// with `node_model` for emulated nodes.
    #[must_use]
    pub fn default_for(sections: usize, node_model: EmulatedConfig) -> Self {
        Self {
            bus: BusConfig::default_for(sections.min(MAX_SECTIONS)),
            node_model,
        }
    }
}

/// Validates `[plant.socketcan]` for an arm of `sections` sections driven at `loop_hz`.
/// `kind_span` (of `plant.kind`) is where a whole-bus error (bus load) points when no
/// single key is to blame.
pub(crate) fn validate(
    ctx: Ctx<'_>,
    r: &RawSocketCan,
    sections: usize,
    loop_hz: f64,
    kind_span: core::ops::Range<usize>,
    node_model: EmulatedConfig,
) -> Result<SocketCanConfig, ConfigError> {
    let k = |f: &str| format!("plant.socketcan.{f}");
    let mut c = BusConfig::default_for(sections.min(MAX_SECTIONS));
    if let Some(i) = &r.interface {
        c.interface = InterfaceName::new(i.get_ref()).ok_or_else(|| {
            ctx.at(
                &k("interface"),
                i.span(),
                format!(
                    "not an interface name (1..=15 bytes, no '/' or spaces): \"{}\"",
                    i.get_ref()
                ),
            )
        })?;
    }
    c.bitrate = int(
        ctx,
        &k("bitrate"),
        r.bitrate.as_ref(),
        c.bitrate,
        10_000,
        1_000_000,
    )?;
    c.manager_id = int(
        ctx,
        &k("manager_id"),
        r.manager_id.as_ref(),
        c.manager_id,
        1,
        127,
    )?;
    if let Some(ids) = &r.node_ids {
        let list = ids.get_ref();
        if list.len() != sections {
            return Err(ctx.at(
                &k("node_ids"),
                ids.span(),
                format!(
                    "need one node id per section ({sections}), found {}",
                    list.len()
                ),
            ));
        }
        for (i, &id) in list.iter().enumerate() {
            if !(1..=127).contains(&id) {
                return Err(ctx.at(
                    &k("node_ids"),
                    ids.span(),
                    format!("node id {id} (entry {i}) is outside 1..=127"),
                ));
            }
            c.set_node_id(i, id as u8);
        }
    }
    let ids = c.node_ids();
    for (i, a) in ids.iter().enumerate() {
        if ids[..i].contains(a) || *a == c.manager_id {
            let span = r
                .node_ids
                .as_ref()
                .map(Spanned::span)
                .or_else(|| r.manager_id.as_ref().map(Spanned::span))
                .unwrap_or(kind_span.clone());
            return Err(ctx.at(
                &k("node_ids"),
                span,
                format!(
                    "node id {a} is used twice (node ids and manager_id {} must be distinct)",
                    c.manager_id
                ),
            ));
        }
    }
    c.sync_divisor = int(ctx, &k("sync_divisor"), r.sync_divisor.as_ref(), 1, 1, 1000)?;
    c.heartbeat_ms = int(
        ctx,
        &k("heartbeat_ms"),
        r.heartbeat_ms.as_ref(),
        c.heartbeat_ms,
        1,
        10_000,
    )?;
    c.heartbeat_timeout_ms = int(
        ctx,
        &k("heartbeat_timeout_ms"),
        r.heartbeat_timeout_ms.as_ref(),
        c.heartbeat_timeout_ms,
        1,
        60_000,
    )?;
    if c.heartbeat_timeout_ms <= u32::from(c.heartbeat_ms) {
        let span = r
            .heartbeat_timeout_ms
            .as_ref()
            .or(r.heartbeat_ms.as_ref())
            .map_or(kind_span.clone(), Spanned::span);
        return Err(ctx.at(
            &k("heartbeat_timeout_ms"),
            span,
            format!(
                "{} ms must exceed heartbeat_ms ({} ms), e.g. 3 heartbeats",
                c.heartbeat_timeout_ms, c.heartbeat_ms
            ),
        ));
    }
    c.tpdo_timeout_ms = int(
        ctx,
        &k("tpdo_timeout_ms"),
        r.tpdo_timeout_ms.as_ref(),
        c.tpdo_timeout_ms,
        1,
        60_000,
    )?;
    let sync_period_ms = 1000.0 * f64::from(c.sync_divisor) / loop_hz;
    if f64::from(c.tpdo_timeout_ms) < 2.0 * sync_period_ms {
        let span = r
            .tpdo_timeout_ms
            .as_ref()
            .or(r.sync_divisor.as_ref())
            .map_or(kind_span.clone(), Spanned::span);
        return Err(ctx.at(
            &k("tpdo_timeout_ms"),
            span,
            format!(
                "{} ms is less than two SYNC periods ({sync_period_ms:.1} ms each): every TPDO would time out",
                c.tpdo_timeout_ms
            ),
        ));
    }
    c.frozen_tpdo_ms = int(
        ctx,
        &k("frozen_tpdo_ms"),
        r.frozen_tpdo_ms.as_ref(),
        c.frozen_tpdo_ms,
        0,
        600_000,
    )?;
    c.node_command_timeout_ms = int(
        ctx,
        &k("node_command_timeout_ms"),
        r.node_command_timeout_ms.as_ref(),
        c.node_command_timeout_ms,
        1,
        60_000,
    )?;
    if c.node_command_timeout_ms <= c.heartbeat_ms {
        let span = r
            .node_command_timeout_ms
            .as_ref()
            .map_or(kind_span.clone(), Spanned::span);
        return Err(ctx.at(
            &k("node_command_timeout_ms"),
            span,
            format!(
                "{} ms must exceed the manager's heartbeat_ms ({} ms)",
                c.node_command_timeout_ms, c.heartbeat_ms
            ),
        ));
    }
    if let Some(a) = &r.on_communication_loss {
        c.on_communication_loss = match a.get_ref().as_str() {
            "hold" => CommunicationLossAction::Hold,
            "vent" => CommunicationLossAction::Vent,
            other => {
                return Err(ctx.at(
                    &k("on_communication_loss"),
                    a.span(),
                    format!("must be \"hold\" or \"vent\", got \"{other}\""),
                ));
            }
        };
    }
    c.max_bus_load = super::opt_in(
        ctx,
        &k("max_bus_load"),
        r.max_bus_load.as_ref(),
        c.max_bus_load,
        0.01,
        1.0,
    )?;
    c.startup_timeout_ms = int(
        ctx,
        &k("startup_timeout_ms"),
        r.startup_timeout_ms.as_ref(),
        c.startup_timeout_ms,
        10,
        600_000,
    )?;
    c.sdo_timeout_ms = int(
        ctx,
        &k("sdo_timeout_ms"),
        r.sdo_timeout_ms.as_ref(),
        c.sdo_timeout_ms,
        1,
        10_000,
    )?;
    if let Some(v) = &r.vendor_id {
        c.vendor_id = Some(int(
            ctx,
            &k("vendor_id"),
            Some(v),
            0u32,
            0,
            i64::from(u32::MAX),
        )?);
    }
    if let Some(v) = &r.product_code {
        c.product_code = Some(int(
            ctx,
            &k("product_code"),
            Some(v),
            0u32,
            0,
            i64::from(u32::MAX),
        )?);
    }
    c.valve_full_scale = int(
        ctx,
        &k("valve_full_scale"),
        r.valve_full_scale.as_ref(),
        c.valve_full_scale,
        1,
        32767,
    )?;
    c.pressure_kpa_per_count = super::opt_in(
        ctx,
        &k("pressure_kpa_per_count"),
        r.pressure_kpa_per_count.as_ref(),
        c.pressure_kpa_per_count,
        1e-6,
        1e3,
    )?;
    c.length_m_per_count = super::opt_in(
        ctx,
        &k("length_m_per_count"),
        r.length_m_per_count.as_ref(),
        c.length_m_per_count,
        1e-9,
        1.0,
    )?;
    mappings(ctx, r, &mut c)?;

    let budget = c.budget(loop_hz);
    let load = budget.load(c.bitrate);
    if load > c.max_bus_load {
        let span = r
            .sync_divisor
            .as_ref()
            .map(Spanned::span)
            .or_else(|| r.bitrate.as_ref().map(Spanned::span))
            .unwrap_or(kind_span);
        let mut fit = c.sync_divisor;
        while fit < 1000 && {
            let mut t = c;
            t.sync_divisor = fit;
            t.budget(loop_hz).load(c.bitrate) > c.max_bus_load
        } {
            fit += 1;
        }
        return Err(ctx.at(
            &k("sync_divisor"),
            span,
            format!(
                "worst-case bus load {:.1} % exceeds max_bus_load {:.1} % at {} bit/s ({} nodes, SYNC {:.1} Hz = loop {loop_hz} Hz / sync_divisor {}, {} bits per SYNC round, heartbeats every {} ms); sync_divisor = {fit} would fit",
                100.0 * load,
                100.0 * c.max_bus_load,
                c.bitrate,
                c.node_ids().len(),
                budget.sync_hz,
                c.sync_divisor,
                budget.bits_per_cycle(),
                c.heartbeat_ms,
            ),
        ));
    }
    Ok(SocketCanConfig { bus: c, node_model })
}

/// The PDO mappings: every 6411h sub 1..3 in an RPDO and every 6401h sub 1..6 in a
/// TPDO, exactly once, 16 bits each, nothing else.
fn mappings(ctx: Ctx<'_>, r: &RawSocketCan, c: &mut BusConfig) -> Result<(), ConfigError> {
    let rp = [("rpdo1", &r.rpdo1), ("rpdo2", &r.rpdo2)];
    let tp = [
        ("tpdo1", &r.tpdo1),
        ("tpdo2", &r.tpdo2),
        ("tpdo3", &r.tpdo3),
    ];
    let any_r = rp.iter().any(|(_, v)| v.is_some());
    let any_t = tp.iter().any(|(_, v)| v.is_some());
    let parse = |name: &str,
                 v: &Spanned<Vec<i64>>,
                 index: u16,
                 subs: u8|
     -> Result<PdoMap, ConfigError> {
        let key = format!("plant.socketcan.{name}");
        let list = v.get_ref();
        let mut e = Vec::with_capacity(list.len());
        for &x in list {
            let m = u32::try_from(x).map(MapEntry::from_u32).ok();
            match m {
                Some(m) if m.index == index && (1..=subs).contains(&m.sub) && m.bits == 16 => {
                    e.push(m)
                }
                _ => {
                    return Err(ctx.at(
                        &key,
                        v.span(),
                        format!(
                            "entry 0x{x:08X} is not a 16-bit mapping of {index:04X}h sub 1..={subs} (e.g. 0x{index:04X}0110)"
                        ),
                    ));
                }
            }
        }
        if e.len() > 4 {
            return Err(ctx.at(
                &key,
                v.span(),
                format!("{} entries of 16 bits exceed a PDO's 8 bytes", e.len()),
            ));
        }
        Ok(PdoMap::new(&e))
    };
    if any_r {
        let mut seen = [false; 3];
        for (i, (name, v)) in rp.iter().enumerate() {
            c.rpdo[i] = PdoMap::EMPTY;
            if let Some(v) = v {
                let m = parse(name, v, od::ANALOG_OUTPUT_16, 3)?;
                for e in m.entries() {
                    let s = &mut seen[usize::from(e.sub - 1)];
                    if *s {
                        return Err(ctx.at(
                            &format!("plant.socketcan.{name}"),
                            v.span(),
                            format!("6411h sub {} is mapped twice", e.sub),
                        ));
                    }
                    *s = true;
                }
                c.rpdo[i] = m;
            }
        }
        if let Some(missing) = seen.iter().position(|s| !s) {
            let span = rp
                .iter()
                .find_map(|(_, v)| v.as_ref().map(Spanned::span))
                .unwrap_or(0..0);
            return Err(ctx.at(
                "plant.socketcan.rpdo1",
                span,
                format!(
                    "6411h sub {} (valve {}) is not mapped to any RPDO",
                    missing + 1,
                    missing + 1
                ),
            ));
        }
    }
    if any_t {
        let mut seen = [false; 6];
        for (i, (name, v)) in tp.iter().enumerate() {
            c.tpdo[i] = PdoMap::EMPTY;
            if let Some(v) = v {
                let m = parse(name, v, od::ANALOG_INPUT_16, 6)?;
                for e in m.entries() {
                    let s = &mut seen[usize::from(e.sub - 1)];
                    if *s {
                        return Err(ctx.at(
                            &format!("plant.socketcan.{name}"),
                            v.span(),
                            format!("6401h sub {} is mapped twice", e.sub),
                        ));
                    }
                    *s = true;
                }
                c.tpdo[i] = m;
            }
        }
        if let Some(missing) = seen.iter().position(|s| !s) {
            let span = tp
                .iter()
                .find_map(|(_, v)| v.as_ref().map(Spanned::span))
                .unwrap_or(0..0);
            return Err(ctx.at(
                "plant.socketcan.tpdo1",
                span,
                format!(
                    "6401h sub {} is not mapped to any TPDO (subs 1..3 pressures, 4..6 lengths)",
                    missing + 1
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{BUILTIN_ARM_TOML, PlantConfig, RcsConfig};

    fn load(extra: &str) -> Result<RcsConfig, ConfigError> {
        // The [estimator] process model a SocketCAN config must give, last (so the
        // line numbers of `extra` stay as they are).
        let src = format!(
            "arm = \"x.toml\"\n[plant]\nkind = \"socketcan\"\n{extra}{}",
            crate::config::sensing::tests::CAN_ESTIMATOR
        );
        RcsConfig::from_strs(&src, BUILTIN_ARM_TOML)
    }

    fn err(extra: &str) -> ConfigError {
        load(extra).expect_err("must be refused")
    }

    #[test]
    fn defaults_are_the_documented_ones() {
        let PlantConfig::SocketCan(c) = load("").expect("valid").plant else {
            panic!("socketcan")
        };
        let PlantConfig::Emulated(e) = RcsConfig::builtin().expect("valid").plant else {
            panic!("emulated")
        };
        assert_eq!(c, SocketCanConfig::default_for(3, e));
        assert_eq!(c.bus.node_ids(), &[1, 2, 3]);
        assert_eq!(c.bus.interface.as_str(), "vcan0");
        assert_eq!(c.bus.rpdo[0].byte_len(), 6);
        // 3 nodes at the default 500 Hz on 1 Mbit/s: 55 % worst case.
        let l = c.bus.budget(500.0).load(c.bus.bitrate);
        assert!((l - 0.55).abs() < 0.005, "{l}");
    }

    #[test]
    fn bus_load_over_the_limit_is_refused_with_the_figures() {
        let e = err("[plant.socketcan]\nbitrate = 500000\n");
        assert_eq!(
            (e.key(), e.line()),
            (Some("plant.socketcan.sync_divisor"), Some(5))
        );
        let t = e.to_string();
        assert!(
            t.contains("110.0 %") && t.contains("sync_divisor = 2 would fit"),
            "{t}"
        );
        load("[plant.socketcan]\nbitrate = 500000\nsync_divisor = 2\ntpdo_timeout_ms = 20\n")
            .expect("fits at 250 Hz");
    }

    #[test]
    fn every_key_error_names_its_line() {
        let cases = [
            ("interface = \"a/b\"", "plant.socketcan.interface"),
            ("node_ids = [1, 2]", "plant.socketcan.node_ids"),
            ("node_ids = [1, 2, 2]", "plant.socketcan.node_ids"),
            ("node_ids = [1, 2, 200]", "plant.socketcan.node_ids"),
            ("manager_id = 2", "plant.socketcan.node_ids"),
            (
                "heartbeat_timeout_ms = 40",
                "plant.socketcan.heartbeat_timeout_ms",
            ),
            ("tpdo_timeout_ms = 3", "plant.socketcan.tpdo_timeout_ms"),
            (
                "node_command_timeout_ms = 10",
                "plant.socketcan.node_command_timeout_ms",
            ),
            (
                "on_communication_loss = \"explode\"",
                "plant.socketcan.on_communication_loss",
            ),
            ("rpdo1 = [0x64110110, 0x64110210]", "plant.socketcan.rpdo1"),
            (
                "rpdo1 = [0x64110110, 0x64110210, 0x64010310]",
                "plant.socketcan.rpdo1",
            ),
            ("tpdo1 = [0x64010110, 0x64010110]", "plant.socketcan.tpdo1"),
            ("max_bus_load = 2.0", "plant.socketcan.max_bus_load"),
            ("typo = 1", "plant.socketcan.typo"),
        ];
        for (line, key) in cases {
            let e = err(&format!("[plant.socketcan]\n{line}\n"));
            assert_eq!((e.key(), e.line()), (Some(key), Some(5)), "{line}: {e}");
        }
    }

    #[test]
    fn a_mapping_may_move_signals_between_pdos() {
        let PlantConfig::SocketCan(c) = load(
            "[plant.socketcan]\ntpdo1 = [0x64010110, 0x64010410, 0x64010210, 0x64010510]\ntpdo2 = [0x64010310, 0x64010610]\n",
        )
        .expect("valid")
        .plant
        else {
            panic!("socketcan")
        };
        assert_eq!(c.bus.tpdo[0].byte_len(), 8);
        assert_eq!(c.bus.tpdo[1].byte_len(), 4);
        assert!(c.bus.tpdo[2].entries().is_empty());
    }
}
