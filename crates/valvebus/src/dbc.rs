//! The valve bus as a DBC file (for candump decoders, cantools, SavvyCAN, ...), written
//! from the configured node ids, manager id, PDO mappings and scaling of
//! the RCS's `[plant.socketcan]`, so a lab with other ids can decode its own bus:
//! `cargo run -p rcs -- dbc [--config FILE] [--out FILE]`. The shipped
//! `config/octarm-valves.dbc` is this for the default configuration (a test keeps the two
//! the same).
//!
//! Described: NMT, SYNC, the manager's heartbeat, and per node every used RPDO/TPDO (one
//! signal per mapping entry: `ValveN` for 6411h sub N, `PressureN` for 6401h sub N = 1..3,
//! `LengthN` for 6401h sub N + 3, scaled to 0..1, kPa and m), its EMCY and its heartbeat.
//! SDO is not (it is a protocol, not signals).

use std::fmt::Write as _;

use canopen::od;
use canopen::pdo::MapEntry;

use crate::config::BusConfig;

/// The DBC text for `cfg`.
#[must_use]
pub fn dbc(cfg: &BusConfig) -> String {
    let ids = cfg.node_ids();
    let nodes: Vec<String> = ids.iter().map(|n| format!("Node{n}")).collect();
    let all = nodes.join(",");
    let mut s = String::new();
    s.push_str(
        "VERSION \"octarm valve bus 1\"\n\n\nNS_ :\n\tCM_\n\tVAL_\n\tBA_DEF_\n\tBA_\n\nBS_:\n",
    );
    let _ = writeln!(s, "BU_: RCS {}\n", nodes.join(" "));
    let _ = writeln!(
        s,
        "BO_ 0 NMT: 2 RCS\n SG_ Command : 0|8@1+ (1,0) [0|255] \"\" {all}\n SG_ NodeId : 8|8@1+ (1,0) [0|127] \"\" {all}\n"
    );
    s.push_str("BO_ 128 SYNC: 0 RCS\n\n");
    let manager_hb = 0x700 + u32::from(cfg.manager_id);
    let _ = writeln!(
        s,
        "BO_ {manager_hb} Heartbeat_RCS: 1 RCS\n SG_ State : 0|8@1+ (1,0) [0|127] \"\" {all}\n"
    );
    let mut comments = Vec::new();
    for (&n, name) in ids.iter().zip(&nodes) {
        let n32 = u32::from(n);
        for (k, map) in cfg.rpdo.iter().enumerate() {
            let cob = [0x200, 0x300][k] + n32;
            pdo(
                &mut s,
                &mut comments,
                cob,
                &format!("RPDO{}", k + 1),
                n,
                map.entries(),
                "RCS",
                name,
                cfg,
            );
        }
        for (k, map) in cfg.tpdo.iter().enumerate() {
            let cob = [0x180, 0x280, 0x380][k] + n32;
            pdo(
                &mut s,
                &mut comments,
                cob,
                &format!("TPDO{}", k + 1),
                n,
                map.entries(),
                name,
                "RCS",
                cfg,
            );
        }
        let _ = writeln!(
            s,
            "BO_ {} EMCY_{name}: 8 {name}\n SG_ ErrorCode : 0|16@1+ (1,0) [0|65535] \"\" RCS\n SG_ ErrorRegister : 16|8@1+ (1,0) [0|255] \"\" RCS\n SG_ Vendor : 24|40@1+ (1,0) [0|1099511627775] \"\" RCS\n",
            0x80 + n32
        );
        let _ = writeln!(
            s,
            "BO_ {} Heartbeat_{name}: 1 {name}\n SG_ State : 0|8@1+ (1,0) [0|127] \"\" RCS\n",
            0x700 + n32
        );
    }
    let id_list: Vec<String> = ids.iter().map(u8::to_string).collect();
    let _ = writeln!(
        s,
        "\nCM_ \"octarm valve bus, mapping of docs/can-protocol.md (nodes {}, manager heartbeat as node {}). SDO (0x580+n, 0x600+n) is not described here.\";",
        id_list.join(", "),
        cfg.manager_id
    );
    for c in comments {
        s.push_str(&c);
    }
    let states = "0 \"boot-up\" 4 \"stopped\" 5 \"operational\" 127 \"pre-operational\" ;";
    let _ = writeln!(
        s,
        "\nVAL_ 0 Command 1 \"start\" 2 \"stop\" 128 \"enter pre-operational\" 129 \"reset node\" 130 \"reset communication\" ;"
    );
    let _ = writeln!(s, "VAL_ {manager_hb} State {states}");
    for &n in ids {
        let _ = writeln!(s, "VAL_ {} State {states}", 0x700 + u32::from(n));
    }
    s
}

/// One PDO message (nothing for an unused PDO) and its comment.
#[allow(clippy::too_many_arguments)]
fn pdo(
    s: &mut String,
    comments: &mut Vec<String>,
    cob: u32,
    kind: &str,
    node: u8,
    entries: &[MapEntry],
    sender: &str,
    receiver: &str,
    cfg: &BusConfig,
) {
    if entries.is_empty() {
        return;
    }
    let bytes: u32 = entries
        .iter()
        .map(|e| u32::from(e.bits))
        .sum::<u32>()
        .div_ceil(8);
    let _ = writeln!(s, "BO_ {cob} {kind}_Node{node}: {bytes} {sender}");
    let mut bit = 0u32;
    let mut what = Vec::new();
    for e in entries {
        let (name, scale, unit) = signal(e, cfg);
        let (lo, hi) = if e.index == od::ANALOG_OUTPUT_16 {
            (0.0, 1.0)
        } else {
            let half = f64::from(1u32 << (e.bits - 1));
            (-half * scale, (half - 1.0) * scale)
        };
        let _ = writeln!(
            s,
            " SG_ {name} : {bit}|{}@1- ({},0) [{}|{}] \"{unit}\" {receiver}",
            e.bits,
            py_float(scale),
            short(lo),
            short(hi)
        );
        bit += u32::from(e.bits);
        what.push(format!("{:04X}h sub {} {name}", e.index, e.sub));
    }
    s.push('\n');
    comments.push(format!(
        "CM_ BO_ {cob} \"{kind} of node {node}: {}{}\";\n",
        what.join(", "),
        if entries.iter().any(|e| e.index == od::ANALOG_OUTPUT_16) {
            format!(
                " (valve set-points 0..1, {} counts = fully open)",
                cfg.valve_full_scale
            )
        } else {
            String::new()
        }
    ));
}

/// Signal name, scale (unit per count) and unit of a mapping entry.
fn signal(e: &MapEntry, cfg: &BusConfig) -> (String, f64, &'static str) {
    match (e.index, e.sub) {
        (od::ANALOG_OUTPUT_16, s) => (
            format!("Valve{s}"),
            1.0 / f64::from(cfg.valve_full_scale),
            "",
        ),
        (od::ANALOG_INPUT_16, s @ 1..=3) => {
            (format!("Pressure{s}"), cfg.pressure_kpa_per_count, "kPa")
        }
        (od::ANALOG_INPUT_16, s @ 4..=6) => {
            (format!("Length{}", s - 3), cfg.length_m_per_count, "m")
        }
        (i, s) => (format!("Object{i:04X}sub{s}"), 1.0, ""),
    }
}

/// A float as Python's `repr` writes it (what DBC tools print): shortest round trip,
/// exponent form below 1e-4 with a two-digit exponent (`3.051850947599719e-05`).
fn py_float(x: f64) -> String {
    if x != 0.0 && (x.abs() < 1e-4 || x.abs() >= 1e16) {
        let e = format!("{x:e}");
        match e.split_once('e') {
            Some((m, exp)) => {
                let (sign, digits) = exp.strip_prefix('-').map_or(("+", exp), |d| ("-", d));
                format!("{m}e{sign}{digits:0>2}")
            }
            None => e,
        }
    } else {
        format!("{x}")
    }
}

/// A range limit rounded to 9 decimals (no `3276.7000000000003`).
fn short(x: f64) -> String {
    let r = (x * 1e9).round() / 1e9;
    if r == 0.0 { "0".into() } else { format!("{r}") }
}

#[cfg(test)]
mod tests {
    use super::py_float;

    #[test]
    fn floats_as_dbc_tools_write_them() {
        assert_eq!(py_float(1.0 / 32767.0), "3.051850947599719e-05");
        assert_eq!(py_float(0.1), "0.1");
        assert_eq!(py_float(0.0001), "0.0001");
        assert_eq!(py_float(1e-5), "1e-05");
        assert_eq!(py_float(1.0), "1");
    }
}
