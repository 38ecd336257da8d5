//! # rcs — the octarm robot control system
//!
//! A library (the loop and everything it drives) with a thin binary over it.
//! `cargo run -p rcs` from the repository root starts it on the emulated plant with the
//! shipped `config/rcs.toml`, bound to `127.0.0.1:47800`, ready for an OCU.
//!
//! ## Layers, from the outside in
//! - [`run`]: set-up (plant, key, socket, log), banner, and the fixed-rate loop thread.
//! - [`tick`]: the loop's per-tick path after the wake-up as one callable step (the code
//!   the loop runs, also driven by the whole-tick benchmark and the allocation test).
//! - [`live`]: the live-loop measurement against a same-run bare baseline
//!   (`rcs-live-loop`); [`loopback`]: a scripted OCU on loopback and synthetic arms.
//! - [`replay`]: a run re-run from its own log, bit for bit, or on another configuration
//!   (what-if), with the first difference or a side-by-side summary.
//! - [`net`]: non-blocking UDP, the link crate's acceptor, reject counters, telemetry;
//!   [`arrival`]: each datagram's kernel arrival time on the RCS's monotonic clock.
//! - [`logrec`]: the MCAP records (per-tick arm state, commands, rejects, states, timing,
//!   Foxglove transforms and scene), encoded in the runlog writer thread: the RCS's own
//!   records as protobuf (the `logschema` crate's `.proto`, prost types), the 3D view as
//!   the Foxglove SDK's well-known messages (`foxglove` crate, chosen for its official
//!   schemas and its WebSocket server rather than copying schema texts).
//! - [`physics_rec`]: the records of a simulating plant (the rod's true centre line, the
//!   discs where they are, contact forces; `/rcs/objects`, `/rcs/physics`, `/arm/physics`).
//! - [`live_view`]: `rcs --foxglove`: the same records served live by the SDK's
//!   WebSocket server, behind a bounded queue that drops and counts; [`live_relay`]: the
//!   WebSocket relay in front of it that counts what each client lost.
//! - [`core`]: one tick of the control path with time and inputs passed in.
//! - [`state`]: the pure safety state machine (idle → armed → moving → holding → fault).
//! - [`sensors`]: plausibility of every reading, per-actuator invalid counts and
//!   windows, and the state estimate ([`estimator`]: a Kalman filter per actuator over
//!   the valve/actuator model, with the model gate) that control uses instead of the raw
//!   readings (`docs/sensing.md`).
//! - [`control`]: shape setpoint → feasible → actuator lengths → feedforward + PI with
//!   anti-windup → valve commands in `[0, 1]`.
//! - [`plant`]: the one narrow [`plant::Plant`] trait; the emulated nine-valve plant, the
//!   Cosserat-rod plant, a seeded fault injector, and the CAN plant: only an adapter
//!   ([`plant::can::CanOpenPlant`]) over the `valvebus` crate's CANopen manager, whose
//!   nodes are the `valve-node` crate's `no_std` logic. The loop cannot see past the trait.
//!
//! ## Why the valve bus is two crates of its own
//! The node logic (`valve-node`) is firmware for a valve board as much as the emulator's
//! node, so it has no std, no allocation and no clock; the manager (`valvebus`) is std
//! (it keeps per-node scripts and counters) but knows nothing of the loop. The RCS depends
//! on `valvebus` for the bus and on `valve-node` only to run the emulated valves as a
//! node's I/O (`plant::can::emulated_node`, the `valve-node` program and the tests).
//! - [`timing`]: clock trait (real and mock), absolute deadlines without catch-up bursts,
//!   the wait (sleep or hybrid sleep-then-spin), fixed-size histograms, the bare-loop
//!   baseline.
//! - [`config`]: TOML → raw serde structs → validated typed config; every error names
//!   file, key and line.
//! - [`rt`]: optional SCHED_FIFO, CPU affinity and mlockall, with warnings when refused.
//! - [`notify`]: systemd readiness, watchdog and stopping (`sd_notify`), sent from a
//!   thread of its own that watches the loop's tick counter (`docs/deploy.md`).
//!
//! ## Safety in one paragraph
//! Only authentic, fresh commands of the current session move the arm (link crate); an
//! authentic command held back on the way and released later is dropped as stale when it
//! is more than `watchdog.max_command_delay_ms` late ([`net::DelayGate`]). The RCS holds
//! the shape when commands are 100 ms old and faults (latched) at 500 ms; e-stop holds or
//! vents; idle, armed and holding hold the current shape (a pre-pressurised arm is never
//! vented by itself; the RCS vents only on e-stop-vent and at shutdown); re-arming needs an explicit request with the deadman released. Every
//! shape setpoint is clamped to the feasible set before it becomes actuator lengths, and
//! valve commands never exceed the full-stroke pressure, so no command sequence can drive
//! the arm past its limits.
#![warn(missing_docs)]

pub mod arrival;
pub mod config;
pub mod control;
pub mod core;
pub mod estimator;
pub mod event;
pub mod live;
pub mod live_relay;
pub mod live_view;
pub mod logrec;
pub mod loopback;
pub mod net;
pub mod notify;
pub mod physics_rec;
pub mod plant;
pub mod records;
pub mod replay;
pub mod rt;
pub mod run;
pub mod sensors;
pub mod state;
pub mod telemetry;
pub mod tick;
pub mod timing;
