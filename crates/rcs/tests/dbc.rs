//! The DBC written from the configuration (`rcs dbc`, `valvebus::dbc`): the shipped
//! `config/octarm-valves.dbc` is exactly the one for the default configuration, and for
//! other node and manager ids every message id is the one the manager and the nodes put on
//! the bus. (`tests/eds_dbc.rs` decodes frames with the shipped file through cantools.)

use std::path::Path;

use canopen::{Message, NmtState, NodeId};
use rcs::config::{BUILTIN_ARM_TOML, BUILTIN_RCS_TOML, PlantConfig, RcsConfig};
use valvebus::dbc::dbc;

fn bus(src: &str) -> valvebus::BusConfig {
    let cfg = RcsConfig::from_strs(src, BUILTIN_ARM_TOML).expect("valid");
    match cfg.plant {
        PlantConfig::SocketCan(c) => c.bus,
        PlantConfig::Emulated(_) | PlantConfig::Rod(_) => {
            valvebus::BusConfig::default_for(cfg.arm.section_count())
        }
    }
}

#[test]
fn shipped_dbc_is_the_one_written_for_the_default_configuration() {
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/octarm-valves.dbc"),
    )
    .expect("config/octarm-valves.dbc");
    let written = dbc(&bus(BUILTIN_RCS_TOML));
    assert!(
        shipped == written,
        "config/octarm-valves.dbc is stale: regenerate it with \
         `cargo run -p rcs -- dbc --config config/rcs.toml --out config/octarm-valves.dbc`"
    );
}

#[test]
fn dbc_for_other_ids_names_the_frames_they_put_on_the_bus() {
    let src = BUILTIN_RCS_TOML
        .replace("kind = \"emulated\"", "kind = \"socketcan\"")
        .replace("node_ids = [1, 2, 3]", "node_ids = [5, 6, 17]")
        .replace("manager_id = 127", "manager_id = 100");
    let text = dbc(&bus(&src));
    let has = |id: u16, name: &str| text.contains(&format!("BO_ {id} {name}:"));
    let hb = |n: u8| {
        Message::Heartbeat {
            node: NodeId::new(n).expect("id"),
            state: NmtState::Operational,
        }
        .emit()
        .id()
    };
    assert!(has(hb(100), "Heartbeat_RCS"), "{text}");
    for n in [5u8, 6, 17] {
        let id = NodeId::new(n).expect("id");
        assert!(has(
            Message::rpdo(1, id, &[0; 6]).emit().id(),
            &format!("RPDO1_Node{n}")
        ));
        assert!(has(
            Message::tpdo(1, id, &[0; 6]).emit().id(),
            &format!("TPDO1_Node{n}")
        ));
        assert!(has(
            Message::tpdo(2, id, &[0; 6]).emit().id(),
            &format!("TPDO2_Node{n}")
        ));
        assert!(has(0x80 + u16::from(n), &format!("EMCY_Node{n}")));
        assert!(has(hb(n), &format!("Heartbeat_Node{n}")));
        assert!(text.contains(&format!("VAL_ {} State", hb(n))));
    }
    assert!(text.contains("BU_: RCS Node5 Node6 Node17\n"));
    assert!(!text.contains("Node1:") && !text.contains("Node1 ") && !text.contains("1919"));
}
