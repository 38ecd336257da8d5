//! Wall-clock helpers: UTC file-name stamps and nanoseconds since the UNIX epoch.
//!
//! These are the only clock reads in the crate besides the writer thread's flush timer and
//! its stats records; binaries use [`unix_time_ns`] for MCAP log times so Foxglove shows
//! wall-clock times.

use std::time::{SystemTime, UNIX_EPOCH};

/// Nanoseconds since the UNIX epoch of `t` (0 before the epoch, saturating far in the future).
#[must_use]
pub fn unix_time_ns_of(t: SystemTime) -> u64 {
    match t.duration_since(UNIX_EPOCH) {
        Ok(d) => u64::try_from(d.as_nanos()).unwrap_or(u64::MAX),
        Err(_) => 0,
    }
}

/// Nanoseconds since the UNIX epoch, now (the recommended MCAP `log_time`).
#[must_use]
pub fn unix_time_ns() -> u64 {
    unix_time_ns_of(SystemTime::now())
}

/// The compact ISO 8601 UTC stamp used in log file names, e.g. `20261212T071400Z`.
///
/// Times before the epoch are written as the epoch.
#[must_use]
pub fn utc_stamp(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    utc_stamp_from_unix_secs(secs)
}

/// [`utc_stamp`] from whole seconds since the UNIX epoch.
#[must_use]
pub fn utc_stamp_from_unix_secs(secs: u64) -> String {
    let days = secs / 86_400;
    let rem = secs % 86_400;
    let (y, m, d) = civil_from_days(days);
    format!(
        "{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        (rem % 3600) / 60,
        rem % 60
    )
}

/// Proleptic Gregorian (year, month 1..=12, day 1..=31) of a day count since 1970-01-01
/// (H. Hinnant's `civil_from_days`, restricted to non-negative days).
pub(crate) fn civil_from_days(days: u64) -> (u64, u64, u64) {
    let z = days + 719_468;
    let era = z / 146_097;
    let doe = z - era * 146_097; // [0, 146096]
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365; // [0, 399]
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100); // [0, 365]
    let mp = (5 * doy + 2) / 153; // [0, 11]
    let d = doy - (153 * mp + 2) / 5 + 1; // [1, 31]
    let m = if mp < 10 { mp + 3 } else { mp - 9 }; // [1, 12]
    let y = yoe + era * 400 + u64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Inverse of `civil_from_days` (Hinnant's `days_from_civil`), for the round-trip property.
    fn days_from_civil(y: u64, m: u64, d: u64) -> u64 {
        let y = if m <= 2 { y - 1 } else { y };
        let era = y / 400;
        let yoe = y - era * 400;
        let mp = if m > 2 { m - 3 } else { m + 9 };
        let doy = (153 * mp + 2) / 5 + d - 1;
        let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
        era * 146_097 + doe - 719_468
    }

    #[test]
    fn known_stamps() {
        // Vectors from `date -u -d @SECS +%Y%m%dT%H%M%SZ`.
        assert_eq!(utc_stamp_from_unix_secs(0), "19700101T000000Z");
        assert_eq!(utc_stamp_from_unix_secs(951_782_400), "20000229T000000Z");
        assert_eq!(utc_stamp_from_unix_secs(1_800_000_000), "20270115T080000Z");
        assert_eq!(utc_stamp_from_unix_secs(4_102_444_799), "20991231T235959Z");
    }

    #[test]
    fn before_epoch_is_epoch() {
        let t = UNIX_EPOCH - std::time::Duration::from_secs(10);
        assert_eq!(utc_stamp(t), "19700101T000000Z");
        assert_eq!(unix_time_ns_of(t), 0);
    }

    proptest! {
        #[test]
        fn civil_round_trips(days in 0u64..3_000_000) {
            let (y, m, d) = civil_from_days(days);
            prop_assert!((1..=12).contains(&m));
            prop_assert!((1..=31).contains(&d));
            prop_assert_eq!(days_from_civil(y, m, d), days);
        }

        #[test]
        fn stamp_shape(secs in 0u64..253_402_300_799) {
            let s = utc_stamp_from_unix_secs(secs);
            prop_assert_eq!(s.len(), 16);
            prop_assert_eq!(&s[8..9], "T");
            prop_assert!(s.ends_with('Z'));
            // Lexicographic order of stamps is time order (to the second).
            let later = utc_stamp_from_unix_secs(secs + 1);
            prop_assert!(later > s);
        }
    }
}
