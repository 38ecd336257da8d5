//! Prints the worst-case bus-load table of `docs/can-protocol.md`: the default mapping
//! (SYNC without counter, per node RPDO1 6 bytes, TPDO1 6 bytes, TPDO2 6 bytes,
//! heartbeats every 50 ms from every node and from the manager), one SYNC per loop tick.
//!
//! `cargo run -p canopen --example busload`

use canopen::busload::BusBudget;

fn main() {
    println!("| sections (nodes) | loop / SYNC rate | bits per cycle | 500 kbit/s | 1 Mbit/s |");
    println!("|---|---|---|---|---|");
    for nodes in [3u32, 6, 16] {
        for hz in [100.0, 250.0, 500.0, 1000.0] {
            let b = BusBudget {
                nodes,
                sync_hz: hz,
                sync_bytes: 0,
                rpdo_bytes: [6, 0, 0, 0],
                tpdo_bytes: [6, 6, 0, 0],
                node_heartbeat_hz: 20.0,
                manager_heartbeat_hz: 20.0,
            };
            println!(
                "| {nodes} | {hz} Hz | {} | {:.1} % | {:.1} % |",
                b.bits_per_cycle(),
                100.0 * b.load(500_000),
                100.0 * b.load(1_000_000)
            );
        }
    }
}
