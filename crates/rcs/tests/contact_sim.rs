//! Contact in the RCS core: discs from the arm file, computed every tick from the
//! measured shape (`Core::contacts`), in simulated time over the emulated plant. A disc
//! beside the tip goes from no contact to touching and wrapping as direct mode curls
//! the tip toward it, and the core's figures are exactly `octarm_kin::contact` applied
//! to the measured shape of the same tick.

use link::{Authenticator, Command, CommandFlags, Key, MAX_DATAGRAM_LEN, Mode, Telemetry};
use octarm_kin::contact::{SectionContact, disc_contact};
use rcs::config::{BUILTIN_RCS_TOML, PlantConfig, RcsConfig};
use rcs::core::Core;
use rcs::net::LinkCounters;
use rcs::plant::emulated::EmulatedPlant;
use rcs::run::fill_telemetry;
use rcs::timing::{StatsSnapshot, Timestamp};

fn arm_with_disc() -> String {
    // Right of the tip section (its base at z = 0.645 m at mid-stroke), radius 0.17 m.
    include_str!("../../../config/octarm-v.toml").replacen(
        "[[section]]",
        "contact_tolerance_m = 0.006\n\n[[disc]]\ncentre_x_m = 0.25\ncentre_z_m = 0.75\nradius_m = 0.17\n\n[[section]]",
        1,
    )
}

#[test]
fn contact_follows_the_measured_shape_every_tick() {
    let cfg = RcsConfig::from_strs(BUILTIN_RCS_TOML, &arm_with_disc()).expect("config");
    assert_eq!(cfg.arm.discs.len(), 1);
    assert_eq!(cfg.arm.contact_tolerance_m, 0.006);
    let PlantConfig::Emulated(e) = cfg.plant else {
        panic!("emulated")
    };
    let mut core = Core::new(&cfg, EmulatedPlant::new(&cfg.arm, e)).expect("core");
    let mut seq = 0;
    let mut cmd = |x: f32, enable: bool| {
        seq += 1;
        Command {
            sequence: seq,
            mode: Mode::Direct,
            stick_x: x,
            active_sections: 0b111,
            direct_section: 2,
            alpha: 1.0,
            max_curvature_rate_per_m_s: 1.0,
            max_length_rate_m_s: 0.05,
            flags: CommandFlags {
                enable,
                ..CommandFlags::default()
            },
            ..Command::default()
        }
    };
    let mut per = [SectionContact::default(); 3];
    let auth = Authenticator::new(&Key::from_bytes([7; 32]));
    let mut telemetry = Telemetry::default();
    let mut buf = [0u8; MAX_DATAGRAM_LEN];
    let mut max_wrap: f64 = 0.0;
    let mut first_touch = None;
    // 6 s of motion after the estimate's 0.5 s of settling (motion waits for it).
    for k in 1..=3250u64 {
        let c = (k % 10 == 1).then(|| cmd(if k < 20 { 0.0 } else { 1.0 }, k >= 20));
        core.tick(
            Timestamp::from_nanos(k * 2_000_000),
            0.002,
            0.002,
            c.as_ref(),
        );
        let expect =
            disc_contact(core.measured(), &cfg.arm.discs[0], 0.006, &mut per).expect("contact");
        assert_eq!(core.contacts()[0], expect, "tick {k}");
        assert_eq!(core.section_contacts(0).expect("disc 0"), &per[..]);
        // Telemetry carries the disc and the same contact, and a receiver accepts it.
        fill_telemetry(
            &mut telemetry,
            &core,
            k * 2000,
            &StatsSnapshot::default(),
            &LinkCounters::default(),
        );
        let n = telemetry.emit(&auth, &mut buf).expect("telemetry emits");
        let got = Telemetry::parse(&buf[..n], &auth).expect("and parses");
        assert_eq!(got.disc_count, 1);
        let d = got.discs[0];
        assert_eq!((d.centre_x_m, d.centre_z_m, d.radius_m), (0.25, 0.75, 0.17));
        assert_eq!(
            (d.touching, d.penetrating),
            (expect.touching, expect.penetrating)
        );
        assert_eq!(d.min_clearance_m, expect.min_clearance_m as f32, "tick {k}");
        assert_eq!(d.wrap_rad, expect.wrap_rad as f32, "tick {k}");
        if k == 10 {
            assert_eq!(
                expect.touching, 0,
                "straight arm is 0.08 m from the disc: {expect:?}"
            );
        }
        if expect.touching & 0b100 != 0 && first_touch.is_none() {
            first_touch = Some(k);
        }
        max_wrap = max_wrap.max(expect.wrap_rad);
    }
    assert!(
        first_touch.is_some(),
        "curling the tip right reaches the disc"
    );
    assert!(
        max_wrap > 0.3,
        "and wraps it (right = positive): {max_wrap}"
    );
    assert!(core.section_contacts(1).is_none());
}
