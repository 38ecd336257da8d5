//! Choosing what a filmstrip shows: the frame nearest each requested time, and the
//! operator's stick direction over the interval that led to it (the paper's captions read
//! "(1) to (2) joystick up").

use std::fmt;

use crate::log_source::Frame;

/// A stick deflection below this (per axis, after the OCU's own deadzone) counts as centred.
pub const CENTRED_BELOW: f64 = 0.2;

/// Why times could not be matched to frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SelectError {
    /// No frames at all.
    NoFrames,
    /// No times were asked for.
    NoTimes,
    /// A time is not finite or is outside the log.
    OutOfRange {
        /// The requested time (s).
        t_s: f64,
        /// The log's first frame time (s).
        first_s: f64,
        /// The log's last frame time (s).
        last_s: f64,
    },
    /// Times must increase (a filmstrip reads in time order).
    NotIncreasing {
        /// The time that is not after its predecessor (s).
        t_s: f64,
    },
}

impl fmt::Display for SelectError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoFrames => write!(f, "the log has no frames"),
            Self::NoTimes => write!(f, "no times given"),
            Self::OutOfRange {
                t_s,
                first_s,
                last_s,
            } => write!(
                f,
                "time {t_s} s is outside the log ({first_s:.3} s to {last_s:.3} s)"
            ),
            Self::NotIncreasing { t_s } => {
                write!(f, "time {t_s} s is not after the time before it")
            }
        }
    }
}

impl std::error::Error for SelectError {}

/// The index of the frame nearest each time of `times_s` (increasing, within the log).
///
/// # Errors
/// [`SelectError`] for no frames, no times, a time outside the log or out of order.
pub fn frames_at(frames: &[Frame], times_s: &[f64]) -> Result<Vec<usize>, SelectError> {
    let (Some(first), Some(last)) = (frames.first(), frames.last()) else {
        return Err(SelectError::NoFrames);
    };
    if times_s.is_empty() {
        return Err(SelectError::NoTimes);
    }
    let mut out = Vec::with_capacity(times_s.len());
    let mut prev = f64::NEG_INFINITY;
    for &t_s in times_s {
        if !(t_s >= first.t_s && t_s <= last.t_s) {
            return Err(SelectError::OutOfRange {
                t_s,
                first_s: first.t_s,
                last_s: last.t_s,
            });
        }
        if !(t_s > prev) {
            return Err(SelectError::NotIncreasing { t_s });
        }
        prev = t_s;
        let after = frames.partition_point(|f| f.t_s < t_s);
        let i = match after {
            0 => 0,
            a if a == frames.len() => a - 1,
            a if t_s - frames[a - 1].t_s <= frames[a].t_s - t_s => a - 1,
            a => a,
        };
        out.push(i);
    }
    Ok(out)
}

/// Where the operator held the stick (the eight directions of a gamepad hat, or centred).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StickDirection {
    /// No deflection (or the deadman released).
    Centred,
    /// Up.
    Up,
    /// Up and right.
    UpRight,
    /// Right.
    Right,
    /// Down and right.
    DownRight,
    /// Down.
    Down,
    /// Down and left.
    DownLeft,
    /// Left.
    Left,
    /// Up and left.
    UpLeft,
}

impl StickDirection {
    /// Every direction, `Centred` first.
    pub const ALL: [Self; 9] = [
        Self::Centred,
        Self::Up,
        Self::UpRight,
        Self::Right,
        Self::DownRight,
        Self::Down,
        Self::DownLeft,
        Self::Left,
        Self::UpLeft,
    ];

    /// The direction of a stick deflection with the deadman `enable`d.
    #[must_use]
    pub fn of(stick_x: f64, stick_y: f64, enable: bool) -> Self {
        let axis = |v: f64| {
            if v >= CENTRED_BELOW {
                1
            } else if v <= -CENTRED_BELOW {
                -1
            } else {
                0
            }
        };
        if !enable {
            return Self::Centred;
        }
        match (axis(stick_x), axis(stick_y)) {
            (0, 1) => Self::Up,
            (1, 1) => Self::UpRight,
            (1, 0) => Self::Right,
            (1, -1) => Self::DownRight,
            (0, -1) => Self::Down,
            (-1, -1) => Self::DownLeft,
            (-1, 0) => Self::Left,
            (-1, 1) => Self::UpLeft,
            _ => Self::Centred,
        }
    }

    /// Unit vector (x right, y up) of the direction; zero when centred.
    #[must_use]
    pub fn unit(self) -> (f64, f64) {
        let d = core::f64::consts::FRAC_1_SQRT_2;
        match self {
            Self::Centred => (0.0, 0.0),
            Self::Up => (0.0, 1.0),
            Self::UpRight => (d, d),
            Self::Right => (1.0, 0.0),
            Self::DownRight => (d, -d),
            Self::Down => (0.0, -1.0),
            Self::DownLeft => (-d, -d),
            Self::Left => (-1.0, 0.0),
            Self::UpLeft => (-d, d),
        }
    }

    /// Its name in the paper's words ("up", "right", ...).
    #[must_use]
    pub fn words(self) -> &'static str {
        match self {
            Self::Centred => "centred",
            Self::Up => "up",
            Self::UpRight => "up-right",
            Self::Right => "right",
            Self::DownRight => "down-right",
            Self::Down => "down",
            Self::DownLeft => "down-left",
            Self::Left => "left",
            Self::UpLeft => "up-left",
        }
    }
}

/// The direction the operator held for most of `frames` (ties to the earliest one seen);
/// `Centred` if the stick was never deflected with the deadman held.
#[must_use]
pub fn dominant_stick(frames: &[Frame]) -> StickDirection {
    let mut counts = [0usize; 9];
    let mut first_seen = [usize::MAX; 9];
    for (i, f) in frames.iter().enumerate() {
        let d = f.command.as_ref().map_or(StickDirection::Centred, |c| {
            StickDirection::of(c.stick_x, c.stick_y, c.enable)
        });
        let k = StickDirection::ALL
            .iter()
            .position(|x| *x == d)
            .unwrap_or(0);
        counts[k] += 1;
        first_seen[k] = first_seen[k].min(i);
    }
    (1..9)
        .filter(|&k| counts[k] > 0)
        .max_by(|&a, &b| {
            counts[a]
                .cmp(&counts[b])
                .then(first_seen[b].cmp(&first_seen[a]))
        })
        .map_or(StickDirection::Centred, |k| StickDirection::ALL[k])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log_source::CommandSample;
    use proptest::prelude::*;

    fn frame(t_s: f64, stick: Option<(f64, f64, bool)>) -> Frame {
        Frame {
            t_s,
            shape: Vec::new(),
            state: String::new(),
            command: stick.map(|(x, y, enable)| CommandSample {
                mode: "m".into(),
                stick_x: x,
                stick_y: y,
                enable,
                alpha: 1.0,
            }),
        }
    }

    proptest! {
        #[test]
        fn the_frame_picked_is_the_nearest(
            mut ts in prop::collection::vec(0.0f64..100.0, 1..50),
            q in 0.0f64..1.0,
        ) {
            ts.sort_by(f64::total_cmp);
            let frames: Vec<Frame> = ts.iter().map(|&t| frame(t, None)).collect();
            let t = ts[0] + q * (ts[ts.len() - 1] - ts[0]);
            let i = frames_at(&frames, &[t]).unwrap()[0];
            let best = ts.iter().map(|x| (x - t).abs()).fold(f64::INFINITY, f64::min);
            prop_assert_eq!((ts[i] - t).abs(), best);
        }

        #[test]
        fn a_direction_needs_the_deadman_and_a_deflection(
            x in -1.0f64..1.0, y in -1.0f64..1.0, enable: bool,
        ) {
            let d = StickDirection::of(x, y, enable);
            let centred = !enable || (x.abs() < CENTRED_BELOW && y.abs() < CENTRED_BELOW);
            prop_assert_eq!(d == StickDirection::Centred, centred);
            let (ux, uy) = d.unit();
            // The arrow points the way the stick was pushed.
            prop_assert!(ux * x >= 0.0 && uy * y >= 0.0);
        }
    }

    #[test]
    fn the_stick_held_longest_wins_and_a_released_deadman_is_centred() {
        let frames = vec![
            frame(0.0, Some((0.0, 1.0, true))),
            frame(0.1, Some((1.0, 0.0, true))),
            frame(0.2, Some((1.0, 0.0, true))),
            frame(0.3, Some((0.0, -1.0, false))),
            frame(0.4, None),
            frame(0.5, None),
            frame(0.6, None),
        ];
        assert_eq!(dominant_stick(&frames), StickDirection::Right);
        assert_eq!(dominant_stick(&frames[3..]), StickDirection::Centred);
        assert_eq!(dominant_stick(&frames[..1]), StickDirection::Up);
    }
}
