//! `valve-node`: the arm's CANopen CiA 401 valve nodes on a SocketCAN interface, one per
//! section, built on the emulated plant's valve/actuator model
//! (`rcs::plant::can::node`). With the RCS on the same interface (`plant.kind =
//! "socketcan"`) this is the whole loop with real frames.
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
    use std::time::{Duration, Instant};

    use canopen::{Frame, Message, NodeId};
    use clap::Parser;
    use embedded_can::Frame as _;
    use embedded_can::nb::Can as _;
    use rcs::config::can::SocketCanConfig;
    use rcs::config::{DEFAULT_CONFIG_PATH, PlantConfig, RcsConfig};
    use rcs::plant::can::node::{NodeFaults, ValveNode};
    use socketcan::{CanFrame, Socket as _};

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
    const MAX_PENDING: usize = 1024;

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
        let mut sock = rcs::plant::can::linux::open(&args.can)
            .map_err(|e| format!("CAN interface {}: {e}", args.can))?;
        let mut nodes: Vec<ValveNode> = bus
            .node_ids()
            .iter()
            .enumerate()
            .filter_map(|(i, &id)| {
                NodeId::new(id).map(|n| ValveNode::new(n, &cfg.arm, i, bus.node_model, bus))
            })
            .collect();
        println!(
            "valve-node: {} node(s) {:?} on {} (arm {}, {} sections), step {} us",
            nodes.len(),
            bus.node_ids(),
            args.can,
            cfg.arm.name,
            cfg.arm.section_count(),
            args.step_us
        );
        let start = Instant::now();
        let step = Duration::from_micros(args.step_us.max(100));
        let mut next = start + step;
        let mut last_states: Vec<_> = nodes.iter().map(ValveNode::state).collect();
        let mut lost_tx = 0u64;
        let mut pending: std::collections::VecDeque<CanFrame> = std::collections::VecDeque::new();
        let now_us = |t: Instant| t.duration_since(start).as_micros() as u64;
        loop {
            let now = Instant::now();
            if args
                .duration
                .is_some_and(|d| now.duration_since(start).as_secs_f64() >= d)
            {
                break;
            }
            // Wait for a frame or the next physics step, whichever comes first.
            let wait_ms = next
                .saturating_duration_since(now)
                .as_micros()
                .div_ceil(1000) as i32;
            let mut pfd = libc::pollfd {
                fd: sock.as_raw_fd(),
                events: if pending.is_empty() {
                    libc::POLLIN
                } else {
                    libc::POLLIN | libc::POLLOUT
                },
                revents: 0,
            };
            // SAFETY: one valid pollfd, for the duration of the call.
            let _ = unsafe { libc::poll(&mut pfd, 1, wait_ms) };
            let t = now_us(Instant::now());
            loop {
                match sock.receive() {
                    Ok(f) => {
                        let id = match f.id() {
                            embedded_can::Id::Standard(s) => s.as_raw(),
                            embedded_can::Id::Extended(_) => continue,
                        };
                        if let Some(fr) = Frame::new(id, f.data()) {
                            for n in &mut nodes {
                                n.receive(t, &fr);
                            }
                        }
                    }
                    Err(nb::Error::WouldBlock) => break,
                    Err(nb::Error::Other(_)) => {}
                }
            }
            let now = Instant::now();
            if now >= next {
                let dt = step.as_secs_f64();
                let elapsed = now.duration_since(start).as_secs_f64();
                switches.retain(|s| {
                    if elapsed < s.at_s {
                        return true;
                    }
                    if let Some(n) = nodes.iter_mut().find(|n| n.id().raw() == s.node) {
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
                for n in &mut nodes {
                    n.tick(now_us(now), dt);
                }
                next += step;
                if next < now {
                    next = now + step;
                }
            }
            let t_s = Instant::now().duration_since(start).as_secs_f64();
            for (i, n) in nodes.iter_mut().enumerate() {
                let id = n.id().raw();
                let out: Vec<Frame> = n.drain_outbox().collect();
                for f in out {
                    if let Ok(Message::Emcy { emcy, .. }) = Message::parse(&f) {
                        println!(
                            "valve-node: t={t_s:.3} s node {id}: EMCY 0x{:04X} ({}), outputs {:?}",
                            emcy.code,
                            emcy.text(),
                            n.outputs()
                        );
                    }
                    if let Some(frame) = embedded_can::StandardId::new(f.id())
                        .and_then(|sid| CanFrame::new(sid, f.data()))
                    {
                        pending.push_back(frame);
                    }
                }
                if n.state() != last_states[i] {
                    println!(
                        "valve-node: t={t_s:.3} s node {id}: {} -> {}, outputs {:?}",
                        last_states[i],
                        n.state(),
                        n.outputs()
                    );
                    last_states[i] = n.state();
                }
            }
            // Send in order; what the socket cannot take now waits (like a controller's
            // transmit queue) instead of being lost, up to a bound.
            while let Some(f) = pending.front() {
                match sock.transmit(f) {
                    Ok(_) => {
                        pending.pop_front();
                    }
                    Err(nb::Error::WouldBlock) => break,
                    Err(nb::Error::Other(socketcan::Error::Io(e)))
                        if e.raw_os_error() == Some(libc::ENOBUFS) =>
                    {
                        break;
                    }
                    Err(nb::Error::Other(_)) => {
                        pending.pop_front();
                        lost_tx += 1;
                    }
                }
            }
            while pending.len() > MAX_PENDING {
                pending.pop_front();
                lost_tx += 1;
            }
        }
        println!("valve-node: done, {lost_tx} frame(s) not sent");
        Ok(())
    }
}
