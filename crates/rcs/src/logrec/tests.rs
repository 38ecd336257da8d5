//! The command conversions' round trip and the counts' exactness.
use super::{applied_command, command_of_applied};

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}
use link::{Command, CommandFlags, Mode};
use proptest::prelude::*;

proptest! {
    /// A reading the emulator quantised (or a CAN count times its scaling) is always
    /// written as counts, and `count as f64 * resolution` gives back the same f64, bit
    /// for bit; any value `as_counts` accepts comes back exact (else it is left a double).
    #[test]
    fn quantised_readings_round_trip_as_counts(
        raw in prop::collection::vec(-2000.0f64..2000.0, 1..48),
        res in prop_oneof![Just(0.1), Just(0.0001), Just(0.05), 1e-6f64..10.0],
        any_bits in prop::collection::vec(any::<u64>(), 1..8),
    ) {
        let q: Vec<f64> = raw.iter().map(|&v| crate::plant::emulated::quantise(v, res)).collect();
        let c = super::as_counts(&q, res).expect("quantised values are counts");
        let back = super::from_counts(&[], &c, res);
        prop_assert_eq!(bits(&back), bits(&q));
        let counts: Vec<i32> = raw.iter().map(|&v| (v * 7.0).round() as i32).collect();
        let can: Vec<f64> = counts.iter().map(|&k| f64::from(k) * res).collect();
        prop_assert_eq!(super::as_counts(&can, res), Some(counts));
        let odd: Vec<f64> = any_bits.iter().map(|&b| f64::from_bits(b)).collect();
        if let Some(c) = super::as_counts(&odd, res) {
            prop_assert_eq!(bits(&super::from_counts(&[], &c, res)), bits(&odd));
        }
    }

    /// What `/rcs/arm` stores of a command comes back as the same command (less the
    /// session and send time, which it does not store), bit for bit.
    #[test]
    fn applied_command_round_trips(
        mode in 0u8..5, flags in 0u8..16, direct in any::<u8>(), seq in any::<u64>(),
        x in any::<f32>(), y in any::<f32>(), masks in any::<[u32; 3]>(),
        alpha in any::<f32>(), rates in any::<[f32; 2]>(),
    ) {
        let c = Command {
            sequence: seq,
            mode: Mode::from_code(mode).unwrap(),
            flags: CommandFlags::from_bits(flags).unwrap(),
            direct_section: direct,
            stick_x: x,
            stick_y: y,
            active_sections: masks[0],
            tuned_sections: masks[1],
            wrapping_sections: masks[2],
            alpha,
            max_curvature_rate_per_m_s: rates[0],
            max_length_rate_m_s: rates[1],
            ..Command::default()
        };
        let back = command_of_applied(&applied_command(&c)).unwrap();
        prop_assert_eq!(format!("{back:?}"), format!("{c:?}"));
        prop_assert_eq!(back.stick_x.to_bits(), c.stick_x.to_bits());
    }
}

#[test]
fn bad_applied_commands_name_the_field() {
    let mut a = applied_command(&Command::default());
    a.mode = 9;
    assert!(command_of_applied(&a).unwrap_err().starts_with("mode 9"));
    a.mode = 0;
    a.direct_section = 300;
    assert!(
        command_of_applied(&a)
            .unwrap_err()
            .starts_with("direct_section 300")
    );
}
