//! `valve-node`: the arm's CANopen CiA 401 valve nodes on a SocketCAN interface, one per
//! section: the `valve-node` crate's node logic over the emulated plant's valve/actuator
//! model (`rcs::plant::can::emulated_node`), run by `valvebus::runner::NodeRunner`. With
//! the RCS on the same interface (`plant.kind = "socketcan"`) this is the whole loop with
//! real frames. It lives in the `rcs` package because the valve model is the RCS's
//! emulated plant; the node and bus code it runs is not.
//!
//! ```text
//! cargo run -p rcs --bin valve-node -- --can vcan0 [--config config/rcs.toml]
//!     [--fault silent:2@3.0] [--fault stuck:2.1@1] [--fault frozen:3@2] [--fault bus-errors:1@2]
//! ```
//!
//! It reads the arm, the `[plant.emulated]` model and the `[plant.socketcan]` node ids,
//! mapping and scaling from the RCS's configuration file, so both sides agree. It prints
//! every NMT state change, EMCY and the node timeouts it acts on (one line each).

#[cfg(target_os = "linux")]
fn main() -> std::process::ExitCode {
    linux::main()
}

#[cfg(not(target_os = "linux"))]
fn main() -> std::process::ExitCode {
    eprintln!("valve-node: needs Linux SocketCAN");
    std::process::ExitCode::from(2)
}

#[cfg(target_os = "linux")]
mod linux {
    use std::os::fd::AsRawFd;
    use std::path::PathBuf;
    use std::process::ExitCode;
    use std::time::Instant;

    use canopen::Message;
    use clap::Parser;
    use rcs::config::can::SocketCanConfig;
    use rcs::config::{DEFAULT_CONFIG_PATH, PlantConfig, RcsConfig};
    use rcs::plant::can::emulated_node::emulated_nodes;
    use socketcan::Socket as _;
    use valve_node::NodeFaults;
    use valvebus::HostedNode;
    use valvebus::runner::NodeRunner;

    /// The arm's CANopen CiA 401 valve nodes, emulated on a SocketCAN interface.
    #[derive(Debug, Parser)]
    #[command(name = "valve-node", version)]
    struct Args {
        /// CAN interface (e.g. vcan0).
        #[arg(long, default_value = "vcan0")]
        can: String,
        /// The RCS configuration to take the arm, model, node ids and mapping from
        /// (default: config/rcs.toml if present, else the built-in one).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Create the interface as a vcan over netlink if it does not exist (needs
        /// CAP_NET_ADMIN).
        #[arg(long)]
        create_vcan: bool,
        /// A fault switch: `silent:NODE@T`, `stuck:NODE.CHANNEL@T` (channel 1..3),
        /// `frozen:NODE@T`, `bus-errors:NODE@T`; T seconds after start (default 0).
        #[arg(long = "fault")]
        faults: Vec<String>,
        /// Stop after this many seconds.
        #[arg(long)]
        duration: Option<f64>,
        /// Physics step of the valves and actuators (µs).
        #[arg(long, default_value_t = 1000)]
        step_us: u64,
    }

    /// Frames waiting for the socket beyond this are dropped (and counted).
    const MAX_PENDING: usize = 8192;
    /// Frames read per wake at most (the physics step runs between batches).
    const MAX_READ_PER_WAKE: usize = 512;

    #[derive(Debug, Clone, Copy)]
    struct Switch {
        at_s: f64,
        node: u8,
        apply: fn(&mut NodeFaults, u8),
        arg: u8,
    }

    fn parse_fault(s: &str) -> Result<Switch, String> {
        let (what, at) = s.split_once('@').unwrap_or((s, "0"));
        let at_s: f64 = at.parse().map_err(|_| format!("bad time in --fault {s}"))?;
        let (kind, target) = what
            .split_once(':')
            .ok_or_else(|| format!("--fault {s}: expected KIND:NODE[@T]"))?;
        let (node, arg) = target.split_once('.').unwrap_or((target, "0"));
        let node: u8 = node
            .parse()
            .map_err(|_| format!("bad node in --fault {s}"))?;
        let arg: u8 = arg
            .parse()
            .map_err(|_| format!("bad channel in --fault {s}"))?;
        let apply: fn(&mut NodeFaults, u8) = match kind {
            "silent" => |f, _| f.silent = true,
            "stuck" => |f, ch| f.stuck_valve = Some(usize::from(ch.clamp(1, 3) - 1)),
            "frozen" => |f, _| f.frozen_sensor = true,
            "bus-errors" => |f, _| f.bus_errors = true,
            _ => {
                return Err(format!(
                    "--fault {s}: kind must be silent, stuck, frozen or bus-errors"
                ));
            }
        };
        Ok(Switch {
            at_s,
            node,
            apply,
            arg,
        })
    }

    fn load(args: &Args) -> Result<(RcsConfig, SocketCanConfig), String> {
        let cfg = match &args.config {
            Some(p) => RcsConfig::load(p),
            None if std::path::Path::new(DEFAULT_CONFIG_PATH).exists() => {
                RcsConfig::load(std::path::Path::new(DEFAULT_CONFIG_PATH))
            }
            None => RcsConfig::builtin(),
        }
        .map_err(|e| e.to_string())?;
        let bus = match cfg.plant {
            PlantConfig::SocketCan(c) => c,
            PlantConfig::Emulated(e) => SocketCanConfig::default_for(cfg.arm.section_count(), e),
            PlantConfig::Rod(r) => {
                SocketCanConfig::default_for(cfg.arm.section_count(), r.emulated)
            }
        };
        Ok((cfg, bus))
    }

    pub fn main() -> ExitCode {
        let args = Args::parse();
        match run(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("valve-node: error: {e}");
                ExitCode::from(2)
            }
        }
    }

    fn run(args: &Args) -> Result<(), String> {
        let (cfg, bus) = load(args)?;
        let mut switches = args
            .faults
            .iter()
            .map(|s| parse_fault(s))
            .collect::<Result<Vec<_>, _>>()?;
        if args.create_vcan && socketcan::CanSocket::open(&args.can).is_err() {
            let i = socketcan::CanInterface::create_vcan(&args.can, None)
                .map_err(|e| format!("creating vcan {}: {e}", args.can))?;
            i.bring_up()
                .map_err(|e| format!("bringing up {}: {e}", args.can))?;
        }
        let mut sock = valvebus::socket::open(&args.can)
            .map_err(|e| format!("CAN interface {}: {e}", args.can))?;
        grow_receive_buffer(&sock);
        let nodes = emulated_nodes(&cfg.arm, bus.node_model, &bus.bus);
        println!(
            "valve-node: {} node(s) {:?} on {} (arm {}, {} sections), step {} us",
            nodes.len(),
            bus.bus.node_ids(),
            args.can,
            cfg.arm.name,
            cfg.arm.section_count(),
            args.step_us
        );
        let start = Instant::now();
        let step_us = args.step_us.max(100);
        let mut runner = NodeRunner::new(nodes, 0, step_us, MAX_PENDING);
        let mut last_states: Vec<_> = runner.nodes().iter().map(HostedNode::state).collect();
        let mut clock = || start.elapsed().as_micros() as u64;
        loop {
            let now = clock();
            if args.duration.is_some_and(|d| now as f64 * 1e-6 >= d) {
                break;
            }
            // Wait for a frame, room to send, or the next physics step.
            let wait_ms = runner.next_step_us().saturating_sub(now).div_ceil(1000) as i32;
            let mut pfd = libc::pollfd {
                fd: sock.as_raw_fd(),
                events: if runner.pending() == 0 {
                    libc::POLLIN
                } else {
                    libc::POLLIN | libc::POLLOUT
                },
                revents: 0,
            };
            // SAFETY: one valid pollfd, for the duration of the call.
            let _ = unsafe { libc::poll(&mut pfd, 1, wait_ms) };
            // Every frame stamped when read; bounded per wake so that the physics step
            // still runs under a flood (the rest is read on the next wake, at once).
            runner.receive(&mut sock, &mut clock, MAX_READ_PER_WAKE);
            let now = clock();
            if now >= runner.next_step_us() {
                let elapsed = now as f64 * 1e-6;
                switches.retain(|s| {
                    if elapsed < s.at_s {
                        return true;
                    }
                    if let Some(n) = runner
                        .nodes_mut()
                        .iter_mut()
                        .find(|n| n.id().raw() == s.node)
                    {
                        let mut f = n.faults();
                        (s.apply)(&mut f, s.arg);
                        n.set_faults(f);
                        println!(
                            "valve-node: t={elapsed:.3} s node {}: fault switch {f:?}",
                            s.node
                        );
                    }
                    false
                });
                runner.step_if_due(now);
            }
            let t_s = clock() as f64 * 1e-6;
            let mut emcys = Vec::new();
            runner.collect(|i, f| {
                if let Ok(Message::Emcy { emcy, .. }) = Message::parse(f) {
                    emcys.push((i, emcy));
                }
            });
            for (i, emcy) in emcys {
                let n = &runner.nodes()[i];
                println!(
                    "valve-node: t={t_s:.3} s node {}: EMCY 0x{:04X} ({}), outputs {:?}",
                    n.id().raw(),
                    emcy.code,
                    emcy.text(),
                    n.outputs()
                );
            }
            for (n, last) in runner.nodes().iter().zip(last_states.iter_mut()) {
                if n.state() != *last {
                    println!(
                        "valve-node: t={t_s:.3} s node {}: {} -> {}, outputs {:?}",
                        n.id().raw(),
                        *last,
                        n.state(),
                        n.outputs()
                    );
                    *last = n.state();
                }
            }
            // Send in order; what the socket cannot take now waits (like a controller's
            // transmit queue), up to MAX_PENDING frames; beyond that dropped and counted.
            runner.flush(&mut sock, |e| {
                matches!(e, socketcan::Error::Io(io) if io.raw_os_error() == Some(libc::ENOBUFS))
            });
        }
        let c = runner.counters();
        println!(
            "valve-node: done: rx {} (ignored {}, errors {}), tx {}, tx dropped (queue full) {}, tx errors {}, deepest queue {}, steps {}",
            c.rx_frames,
            c.rx_ignored,
            c.rx_errors,
            c.tx_frames,
            c.tx_dropped,
            c.tx_errors,
            c.max_pending,
            c.steps
        );
        Ok(())
    }

    /// A receive buffer for bursts (a flood of SDO requests while a physics step runs):
    /// 4 MiB, forced past `rmem_max` when allowed (root / CAP_NET_ADMIN), else as large as
    /// the kernel allows.
    fn grow_receive_buffer(sock: &socketcan::CanSocket) {
        let size: libc::c_int = 4 << 20;
        for opt in [libc::SO_RCVBUFFORCE, libc::SO_RCVBUF] {
            // SAFETY: a valid socket and a c_int option value of the right size.
            let rc = unsafe {
                libc::setsockopt(
                    sock.as_raw_fd(),
                    libc::SOL_SOCKET,
                    opt,
                    (&raw const size).cast(),
                    std::mem::size_of::<libc::c_int>() as libc::socklen_t,
                )
            };
            if rc == 0 {
                return;
            }
        }
    }
}
