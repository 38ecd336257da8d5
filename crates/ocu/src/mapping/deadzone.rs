//! Radial deadzone with rescaling.
//!
//! Inside the deadzone radius the stick reads zero. Outside it, the magnitude is rescaled
//! linearly from `[radius, 1]` to `[0, 1]`, keeping the direction, so the output is
//! continuous at the deadzone edge (no jump from 0 to `radius`) and still reaches full
//! deflection. Magnitudes above 1 (the corners of a square gate) saturate at 1. Non-finite
//! inputs read as zero.

/// Largest accepted deadzone radius (anything larger leaves almost no usable travel).
pub const MAX_DEADZONE: f32 = 0.9;

/// A validated radial deadzone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deadzone {
    radius: f32,
}

/// Why a deadzone radius was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeadzoneError;

impl core::fmt::Display for DeadzoneError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "deadzone must be a number in [0, {MAX_DEADZONE}]")
    }
}

impl std::error::Error for DeadzoneError {}

impl Default for Deadzone {
    fn default() -> Self {
        Self { radius: 0.1 }
    }
}

impl Deadzone {
    /// A deadzone of `radius` (0 disables it), in `[0, MAX_DEADZONE]`.
    pub fn new(radius: f32) -> Result<Self, DeadzoneError> {
        if radius.is_finite() && (0.0..=MAX_DEADZONE).contains(&radius) {
            Ok(Self { radius })
        } else {
            Err(DeadzoneError)
        }
    }

    /// The radius.
    #[must_use]
    pub fn radius(self) -> f32 {
        self.radius
    }

    /// Apply the deadzone to a stick position; the result has magnitude ≤ 1.
    #[must_use]
    pub fn apply(self, x: f32, y: f32) -> (f32, f32) {
        let x = if x.is_finite() { x } else { 0.0 };
        let y = if y.is_finite() { y } else { 0.0 };
        let r = x.hypot(y);
        if r <= self.radius || r == 0.0 {
            return (0.0, 0.0);
        }
        let scaled = ((r - self.radius) / (1.0 - self.radius)).min(1.0);
        let k = scaled / r;
        ((x * k).clamp(-1.0, 1.0), (y * k).clamp(-1.0, 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_bad_radius() {
        assert!(Deadzone::new(-0.1).is_err());
        assert!(Deadzone::new(0.95).is_err());
        assert!(Deadzone::new(f32::NAN).is_err());
        assert!(Deadzone::new(0.0).is_ok());
    }

    #[test]
    fn examples() {
        let dz = Deadzone::new(0.1).unwrap();
        assert_eq!(dz.apply(0.05, 0.05), (0.0, 0.0));
        let (x, y) = dz.apply(1.0, 0.0);
        assert!((x - 1.0).abs() < 1e-6 && y == 0.0);
        let (x, _) = dz.apply(0.55, 0.0);
        assert!((x - 0.5).abs() < 1e-6);
        let (x, y) = dz.apply(1.0, 1.0);
        assert!((x.hypot(y) - 1.0).abs() < 1e-6);
        assert_eq!(dz.apply(f32::NAN, 0.5), dz.apply(0.0, 0.5));
    }
}
