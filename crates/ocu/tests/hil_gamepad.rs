//! Real-kernel test of the OCU's gilrs gamepad input: a uinput virtual pad (one that
//! gilrs's SDL mapping database knows, 045e:028e "Xbox 360 Controller", and one it does
//! not), read through `GamepadSource` into the operator core. Run by `scripts/hil` in a VM
//! (or natively where /dev/uinput is writable) with `GILRS_DISABLE_UDEV=1` (no udevd:
//! gilrs watches /dev/input with inotify); ignored by default, since the build hosts have
//! no input devices. One gilrs instance sees every pad: run with `--test-threads=1`.
#![cfg(target_os = "linux")]

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::time::{Duration, Instant};

use ocu::gamepad::GamepadSource;
use ocu::input::InputEvent;
use ocu::operator::{CommandIntent, OperatorConfig, OperatorState};
use ocu::time::MonoTime;

const EV_SYN: u16 = 0;
const EV_KEY: u16 = 1;
const EV_ABS: u16 = 3;
// The buttons and axes of the xpad driver's Xbox 360 pad, in its order.
const KEYS: [u16; 11] = [
    0x130, 0x131, 0x133, 0x134, 0x136, 0x137, 0x13a, 0x13b, 0x13c, 0x13d, 0x13e,
];
const BTN_EAST: u16 = 0x131;
const BTN_TL: u16 = 0x136;
const BTN_START: u16 = 0x13b;
const ABS_X: u16 = 0;
const ABS_Y: u16 = 1;
const ABS_HAT0Y: u16 = 0x11;
// (code, min, max)
const AXES: [(u16, i32, i32); 8] = [
    (0, -32768, 32767),
    (1, -32768, 32767),
    (2, 0, 255),
    (3, -32768, 32767),
    (4, -32768, 32767),
    (5, 0, 255),
    (0x10, -1, 1),
    (0x11, -1, 1),
];

const fn iow(nr: u64, size: u64) -> u64 {
    (1 << 30) | (size << 16) | ((b'U' as u64) << 8) | nr
}
const UI_SET_EVBIT: u64 = iow(100, 4);
const UI_SET_KEYBIT: u64 = iow(101, 4);
const UI_SET_ABSBIT: u64 = iow(103, 4);
const UI_DEV_SETUP: u64 = iow(3, 92);
const UI_ABS_SETUP: u64 = iow(4, 28);
const UI_DEV_CREATE: u64 = (b'U' as u64) << 8 | 1;
const UI_DEV_DESTROY: u64 = (b'U' as u64) << 8 | 2;

/// A uinput virtual gamepad; destroyed (unplugged) on drop.
struct VirtualPad {
    f: File,
}

fn ioctl(f: &File, req: u64, arg: libc::c_ulong) {
    // SAFETY: uinput ioctls with an integer argument or a pointer to a live buffer of the
    // size encoded in `req`.
    let rc = unsafe { libc::ioctl(f.as_raw_fd(), req as libc::c_ulong, arg) };
    assert!(
        rc >= 0,
        "ioctl {req:#x}: {}",
        std::io::Error::last_os_error()
    );
}

impl VirtualPad {
    fn new(vendor: u16, product: u16, name: &str) -> Self {
        let f = OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open("/dev/uinput")
            .expect("open /dev/uinput");
        for ev in [EV_SYN, EV_KEY, EV_ABS] {
            ioctl(&f, UI_SET_EVBIT, ev.into());
        }
        for k in KEYS {
            ioctl(&f, UI_SET_KEYBIT, k.into());
        }
        for (code, min, max) in AXES {
            ioctl(&f, UI_SET_ABSBIT, code.into());
            // struct uinput_abs_setup { u16 code; (pad); struct input_absinfo { s32 value,
            // minimum, maximum, fuzz, flat, resolution } }
            let mut b = [0u8; 28];
            b[0..2].copy_from_slice(&code.to_ne_bytes());
            b[8..12].copy_from_slice(&min.to_ne_bytes());
            b[12..16].copy_from_slice(&max.to_ne_bytes());
            ioctl(&f, UI_ABS_SETUP, b.as_ptr() as libc::c_ulong);
        }
        // struct uinput_setup { struct input_id { u16 bustype, vendor, product, version };
        // char name[80]; u32 ff_effects_max }
        let mut s = [0u8; 92];
        s[0..2].copy_from_slice(&0x03u16.to_ne_bytes()); // BUS_USB
        s[2..4].copy_from_slice(&vendor.to_ne_bytes());
        s[4..6].copy_from_slice(&product.to_ne_bytes());
        s[6..8].copy_from_slice(&0x0114u16.to_ne_bytes());
        s[8..8 + name.len()].copy_from_slice(name.as_bytes());
        ioctl(&f, UI_DEV_SETUP, s.as_ptr() as libc::c_ulong);
        ioctl(&f, UI_DEV_CREATE, 0);
        Self { f }
    }

    fn emit(&mut self, ty: u16, code: u16, value: i32) {
        // struct input_event { struct timeval (16 bytes); u16 type; u16 code; s32 value }
        let mut b = [0u8; 24];
        b[16..18].copy_from_slice(&ty.to_ne_bytes());
        b[18..20].copy_from_slice(&code.to_ne_bytes());
        b[20..24].copy_from_slice(&value.to_ne_bytes());
        self.f.write_all(&b).expect("write event");
    }

    fn set(&mut self, ty: u16, code: u16, value: i32) {
        self.emit(ty, code, value);
        self.emit(EV_SYN, 0, 0);
    }
}

impl Drop for VirtualPad {
    fn drop(&mut self) {
        ioctl(&self.f, UI_DEV_DESTROY, 0);
    }
}

/// The operator core fed from the real gilrs source.
struct Ocu {
    src: GamepadSource,
    cfg: OperatorConfig,
    state: OperatorState,
    t0: Instant,
    connected: Vec<String>,
    disconnected: usize,
}

impl Ocu {
    fn new() -> Self {
        let cfg = OperatorConfig::default();
        let state = OperatorState::new(&cfg, 3, MonoTime::ZERO);
        let src = GamepadSource::new(None);
        assert_eq!(src.unavailable_reason(), None, "gilrs must start");
        Self {
            src,
            cfg,
            state,
            t0: Instant::now(),
            connected: Vec::new(),
            disconnected: 0,
        }
    }
    fn now(&self) -> MonoTime {
        MonoTime::ZERO.saturating_add(self.t0.elapsed())
    }
    /// Polls for `ms`, applying every event; returns the intent after.
    fn pump(&mut self, ms: u64) -> CommandIntent {
        let end = Instant::now() + Duration::from_millis(ms);
        while Instant::now() < end {
            for e in self.src.poll() {
                match &e {
                    InputEvent::PadConnected { name } => self.connected.push(name.clone()),
                    InputEvent::PadDisconnected => self.disconnected += 1,
                    _ => {}
                }
                let now = self.now();
                self.state = self.state.apply(&self.cfg, &e, now);
            }
            let now = self.now();
            self.state = self.state.tick(&self.cfg, now);
            std::thread::sleep(Duration::from_millis(5));
        }
        self.state.intent(self.now())
    }
    fn until_connected(&mut self) -> String {
        let t = Instant::now();
        while self.connected.is_empty() && t.elapsed() < Duration::from_secs(10) {
            self.pump(50);
        }
        self.connected
            .last()
            .cloned()
            .expect("the virtual pad was never connected")
    }
}

fn exercise(vendor: u16, product: u16, name: &str, expect_name: &str) {
    let mut pad = VirtualPad::new(vendor, product, name);
    let mut ocu = Ocu::new();
    let seen = ocu.until_connected();
    println!("{vendor:04x}:{product:04x} {name:?} connected as {seen:?}");
    assert_eq!(seen, expect_name);
    ocu.pump(100);

    // Stick right without the deadman: no motion, enable false.
    pad.set(EV_ABS, ABS_X, 32767);
    let i = ocu.pump(100);
    assert_eq!((i.stick_x, i.enable), (0.0, false), "enable gating: {i:?}");
    // Deadman (LB) held: full right, and up is +y (evdev's y grows downwards).
    pad.set(EV_KEY, BTN_TL, 1);
    pad.set(EV_ABS, ABS_Y, -32768);
    let i = ocu.pump(150);
    assert!(i.enable, "{i:?}");
    assert!(
        i.stick_x > 0.6 && i.stick_y > 0.6,
        "stick right and up: {i:?}"
    );
    // Inside the 0.1 radial deadzone: zero.
    pad.set(EV_ABS, ABS_X, 1500);
    pad.set(EV_ABS, ABS_Y, -1500);
    let i = ocu.pump(150);
    assert_eq!((i.stick_x, i.stick_y), (0.0, 0.0), "deadzone: {i:?}");
    // Hat up: alpha one step up.
    let alpha0 = i.alpha;
    pad.set(EV_ABS, ABS_HAT0Y, -1);
    pad.set(EV_ABS, ABS_HAT0Y, 0);
    let i = ocu.pump(150);
    assert!(
        i.alpha > alpha0,
        "hat up raises alpha: {alpha0} -> {}",
        i.alpha
    );
    // Stick right again, then unplug: zero stick, enable dropped.
    pad.set(EV_ABS, ABS_X, 32767);
    let i = ocu.pump(150);
    assert!(i.enable && i.stick_x > 0.6, "{i:?}");
    drop(pad);
    let i = ocu.pump(400);
    assert_eq!(ocu.disconnected, 1, "one disconnect");
    assert_eq!(
        (i.stick_x, i.stick_y, i.enable),
        (0.0, 0.0, false),
        "unplugged: {i:?}"
    );
    println!("{expect_name}: gating, stick, deadzone, hat and unplug as configured");
}

#[test]
#[ignore = "needs /dev/uinput and a kernel with evdev: run by scripts/hil"]
fn known_pad_through_gilrs_sdl_mapping() {
    exercise(
        0x045e,
        0x028e,
        "Microsoft X-Box 360 pad",
        "Xbox 360 Controller",
    );
}

#[test]
#[ignore = "needs /dev/uinput and a kernel with evdev: run by scripts/hil"]
fn unknown_pad_through_gilrs_default_mapping() {
    exercise(0x1209, 0x0a7e, "octarm test pad", "octarm test pad");
}

#[test]
#[ignore = "needs /dev/uinput and a kernel with evdev: run by scripts/hil"]
fn estop_button_latches() {
    let mut pad = VirtualPad::new(0x045e, 0x028e, "Microsoft X-Box 360 pad");
    let mut ocu = Ocu::new();
    ocu.until_connected();
    pad.set(EV_KEY, BTN_TL, 1);
    pad.set(EV_ABS, ABS_X, 32767);
    assert!(ocu.pump(150).enable);
    pad.set(EV_KEY, BTN_EAST, 1);
    pad.set(EV_KEY, BTN_EAST, 0);
    let i = ocu.pump(150);
    assert!(
        i.estop && !i.enable && i.stick_x == 0.0,
        "B latches e-stop: {i:?}"
    );
    pad.set(EV_KEY, BTN_START, 1);
    pad.set(EV_KEY, BTN_START, 0);
    let i = ocu.pump(150);
    assert!(!i.estop, "Start re-arms: {i:?}");
}
