//! `config/octarm-valve-node.eds` and `config/octarm-valves.dbc` checked against the code
//! with independent tools from PyPI (`canopen` parses the EDS, `cantools` decodes frames
//! our encoder produced), in a venv under the target folder. Skipped, saying so, only
//! when PyPI cannot be reached; any other failure fails.

use std::path::{Path, PathBuf};
use std::process::Command;

use canopen::sdo::SdoRequest;
use canopen::{Message, NodeId, SdoResponse};
use rcs::config::can::SocketCanConfig;
use rcs::config::{PlantConfig, RcsConfig};
use rcs::plant::Plant;
use rcs::plant::can::{CanOpenPlant, SimNet, emulated_net, emulated_node};
use rcs::timing::{Clock, MockClock, Timestamp};
use valvebus::HostedNode;
use valvebus::sim;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn bus_config() -> (RcsConfig, SocketCanConfig) {
    let cfg = RcsConfig::builtin().expect("valid");
    let PlantConfig::Emulated(e) = cfg.plant else {
        panic!("emulated")
    };
    let bus = SocketCanConfig::default_for(cfg.arm.section_count(), e);
    (cfg, bus)
}

/// Every (index, sub) the node's SDO server answers: value, length, access.
fn od_dump() -> Vec<serde_json::Value> {
    let (cfg, bus) = bus_config();
    let id = NodeId::new(1).expect("id");
    let mut node = emulated_node(id, &cfg.arm, 0, bus.node_model, &bus.bus);
    node.tick(0, 0.001); // boot-up → pre-operational (SDO served)
    node.drain_outbox().for_each(drop);
    let mut ask = |req: SdoRequest| -> SdoResponse {
        let f = Message::SdoRequest { node: id, req }.emit();
        node.receive(0, &f);
        let out: Vec<_> = node.drain_outbox().collect();
        match Message::parse(out.last().expect("an answer")) {
            Ok(Message::SdoResponse { resp, .. }) => resp,
            other => panic!("{other:?}"),
        }
    };
    let mut out = Vec::new();
    for index in 0x1000u16..=0x1FFF {
        for sub in 0..=8u8 {
            if let r @ SdoResponse::Upload { len, .. } = ask(SdoRequest::Upload { index, sub }) {
                let v = r.value_u32().expect("value");
                let w = ask(SdoRequest::download_u32(index, sub, v, len));
                let access = if matches!(w, SdoResponse::DownloadOk { .. }) {
                    "rw"
                } else {
                    "ro"
                };
                out.push(serde_json::json!([index, sub, v, len, access]));
            }
        }
    }
    for index in [0x6401u16, 0x6411, 0x6443, 0x6444] {
        for sub in 0..=8u8 {
            if let r @ SdoResponse::Upload { len, .. } = ask(SdoRequest::Upload { index, sub }) {
                let v = r.value_u32().expect("value");
                let w = ask(SdoRequest::download_u32(index, sub, v, len));
                let access = if matches!(w, SdoResponse::DownloadOk { .. }) {
                    "rw"
                } else {
                    "ro"
                };
                out.push(serde_json::json!([index, sub, v, len, access]));
            }
        }
    }
    out
}

struct BusClock<'a> {
    clock: MockClock,
    net: &'a SimNet,
}

impl Clock for BusClock<'_> {
    fn now(&self) -> Timestamp {
        self.clock.now()
    }
    fn sleep_until(&self, t: Timestamp) {
        let before = self.clock.now();
        self.clock.sleep_until(t);
        self.net
            .step(self.clock.now().saturating_since(before).as_secs_f64());
    }
}

/// RPDOs and TPDOs of a short run, with what they mean according to the code.
fn frames() -> Vec<serde_json::Value> {
    let (cfg, bus) = bus_config();
    let net = emulated_net(&cfg.arm, bus.node_model, &bus.bus, 1);
    let mut plant = CanOpenPlant::new(net.manager(), sim::classify, bus.bus);
    let clock = BusClock {
        clock: MockClock::new(0),
        net: &net,
    };
    plant.start_up(&clock, 2_000_000).expect("start-up");
    net.keep_trace();
    let commands: Vec<f64> = (0..9).map(|i| 0.05 + 0.1 * f64::from(i)).collect();
    let mut out = Vec::new();
    for _ in 0..3 {
        plant.advance(0.002);
        plant.write_valves(&commands).expect("write");
        net.step(0.002);
    }
    for (_, from_manager, f) in net.trace() {
        let hex: String = f.data().iter().map(|b| format!("{b:02x}")).collect();
        let node = (f.id() & 0x7F) as u8;
        match (f.id() & 0x780, from_manager) {
            (0x200, true) => {
                let i = usize::from(node - 1);
                out.push(serde_json::json!({"id": f.id(), "data": hex, "tol": 0.5 / 32767.0,
                    "expect": {"Valve1": commands[3 * i], "Valve2": commands[3 * i + 1], "Valve3": commands[3 * i + 2]}}));
            }
            (0x180 | 0x280, false) => {
                let inp = net.with_node(node, HostedNode::inputs).expect("node");
                let now: Vec<u8> = if f.id() & 0x780 == 0x180 {
                    inp[..3].iter().flat_map(|v| v.to_le_bytes()).collect()
                } else {
                    inp[3..].iter().flat_map(|v| v.to_le_bytes()).collect()
                };
                if now != f.data() {
                    continue; // an older sample than the node's last one
                }
                let (names, scale, base) = if f.id() & 0x780 == 0x180 {
                    (
                        ["Pressure1", "Pressure2", "Pressure3"],
                        bus.bus.pressure_kpa_per_count,
                        0,
                    )
                } else {
                    (
                        ["Length1", "Length2", "Length3"],
                        bus.bus.length_m_per_count,
                        3,
                    )
                };
                let mut e = serde_json::Map::new();
                for (j, n) in names.iter().enumerate() {
                    e.insert((*n).into(), (f64::from(inp[base + j]) * scale).into());
                }
                out.push(serde_json::json!({"id": f.id(), "data": hex, "tol": scale * 1e-6, "expect": e}));
            }
            _ => {}
        }
    }
    assert!(out.len() >= 9, "{} frames", out.len());
    out
}

#[path = "tools/pyvenv.rs"]
mod pyvenv;

#[test]
fn eds_and_dbc_agree_with_the_code_by_independent_tools() {
    let Some(py) = pyvenv::venv_python(
        "pyvenv-canbus",
        "canopen, cantools",
        &["canopen==2.4.1", "cantools==45.1"],
        "EDS/DBC (canopen, cantools)",
    ) else {
        return;
    };
    let dump = serde_json::json!({"od": od_dump(), "frames": frames()});
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("eds_dbc_dump.json");
    std::fs::write(&path, serde_json::to_vec_pretty(&dump).expect("json")).expect("write dump");
    let r = repo();
    let out = Command::new(&py)
        .arg(r.join("crates/rcs/tests/tools/check_eds_dbc.py"))
        .arg(r.join("config/octarm-valve-node.eds"))
        .arg(r.join("config/octarm-valves.dbc"))
        .arg(&path)
        .output()
        .expect("run the checker");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{text}");
    assert!(out.status.success(), "{text}");
}
