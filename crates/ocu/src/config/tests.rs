//! Tests of the OCU config: the shipped file, and errors that name key and line.

use super::*;

fn parse(s: &str) -> Result<OcuConfig, ConfigError> {
    OcuConfig::parse(s, Path::new("test.toml"))
}

#[test]
fn embedded_default_is_valid_and_equals_empty_file() {
    let shipped = parse(DEFAULT_CONFIG_TOML).expect("shipped config valid");
    let empty = parse("").expect("empty config valid");
    assert_eq!(shipped.source_text, DEFAULT_CONFIG_TOML);
    let strip = |c: OcuConfig| OcuConfig {
        source_text: String::new(),
        ..c
    };
    let shipped = strip(shipped);
    assert_eq!(
        shipped,
        strip(empty),
        "every shipped value must equal the built-in default"
    );
    assert_eq!(shipped.operator.mapping, PadMapping::default());
    assert_eq!(shipped.command_period, Duration::from_millis(20));
    assert_eq!(shipped.min_command_interval, Duration::from_millis(1));
    assert_eq!(shipped.rcs_address.to_string(), "127.0.0.1:47800");
}

#[test]
fn unknown_button_names_key_and_line() {
    let e = parse("[link]\ncommand_rate_hz = 50.0\n\n[buttons]\nenable = \"trigger_of_doom\"\n")
        .unwrap_err();
    let msg = e.to_string();
    assert_eq!(e.key(), Some("buttons.enable"), "{msg}");
    assert_eq!(e.line(), Some(5), "{msg}");
    assert!(msg.starts_with("test.toml:5:"), "{msg}");
    assert!(msg.contains("trigger_of_doom"), "{msg}");
}

#[test]
fn duplicate_button_refused() {
    let e = parse("[buttons]\nenable = \"south\"\n").unwrap_err();
    assert_eq!(e.key(), Some("buttons.enable"));
    assert_eq!(e.line(), Some(2));
    assert!(
        e.to_string().contains("also bound to `section_toggle`"),
        "{e}"
    );
    let e = parse("[buttons]\nenable = \"south\"\nsection_toggle = \"south\"\n").unwrap_err();
    assert_eq!(
        (e.key(), e.line()),
        (Some("buttons.section_toggle"), Some(3)),
        "{e}"
    );
}

#[test]
fn unknown_key_and_syntax_errors_name_key_and_line() {
    let e = parse("[gamepad]\ndeadzone = 0.1\ndeadzon = 0.2\n").unwrap_err();
    assert_eq!(e.line(), Some(3), "{e}");
    assert_eq!(e.key(), Some("gamepad.deadzon"), "{e}");
    let e = parse("[gamepad]\n\ndeadzone = = 1\n").unwrap_err();
    assert_eq!(e.line(), Some(3), "{e}");
    let e = parse("[gamepad]\ninvert_x = \"yes\"\n").unwrap_err();
    assert_eq!(e.line(), Some(2), "{e}");
    assert_eq!(e.key(), Some("gamepad.invert_x"), "{e}");
}

#[test]
fn range_bounds_print_as_written() {
    let e = parse("[gamepad]\ndeadzone = 0.95\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("[0, 0.9]"), "{e}");
}

#[test]
fn out_of_range_values_refused() {
    for (text, key, line) in [
        ("[gamepad]\ndeadzone = 0.95\n", "gamepad.deadzone", 2),
        ("[gamepad]\naxis_x = 9\n", "gamepad.axis_x", 2),
        (
            "[gamepad]\naxis_x = \"left_stick_y\"\n",
            "gamepad.axis_y",
            1,
        ),
        ("[arm]\nsections = 17\n", "arm.sections", 2),
        ("[alpha]\nmin = 2.0\nmax = 1.0\n", "alpha.max", 3),
        (
            "[link]\nrcs_address = \"localhost\"\n",
            "link.rcs_address",
            2,
        ),
        ("[link]\ncommand_rate_hz = 1.0\n", "link.command_rate_hz", 2),
        (
            "[link]\ncommand_rate_hz = 50.0\nmin_command_interval_s = 0.03\n",
            "link.min_command_interval_s",
            3,
        ),
        (
            "[link]\nmin_command_interval_s = 0\n",
            "link.min_command_interval_s",
            2,
        ),
        (
            "[link]\n\nmin_command_interval_s = 0.00001\n",
            "link.min_command_interval_s",
            3,
        ),
        (
            "[speeds.tuned_sweep]\nmax_length_rate_m_s = 0.01\nlength_rate_m_s = 0.02\n",
            "speeds.tuned_sweep.length_rate_m_s",
            3,
        ),
        ("[speeds]\nstep_factor = 1.0\n", "speeds.step_factor", 2),
    ] {
        let e = parse(text).unwrap_err();
        assert_eq!(e.key(), Some(key), "{text}: {e}");
        assert_eq!(e.line(), Some(line), "{text}: {e}");
    }
}

#[test]
fn indices_and_inversion_accepted() {
    let c =
        parse("[gamepad]\naxis_x = 2\naxis_y = 3\ninvert_y = true\n[buttons]\nspeed_up = \"\"\n")
            .unwrap();
    assert_eq!(c.operator.mapping.axis_x, PadAxis::RightStickX);
    assert!(c.operator.mapping.invert_y);
    assert_eq!(c.operator.mapping.button_for(Action::SpeedUp), None);
}

#[test]
fn load_missing_file_names_path() {
    let e = OcuConfig::load(Path::new("/nonexistent/ocu.toml")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/ocu.toml"));
}
