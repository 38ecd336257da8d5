//! Pure layout of a filmstrip: one world window shared by every panel (so sizes compare
//! across panels), equal scale in x and z (so curvature looks like curvature), and the
//! world → pixel map a panel uses, written out so a test can check where a point landed.

use crate::backbone::PlanePoint;

/// Share of the window left empty around the drawn points, on each side.
pub const PAD_FRACTION: f64 = 0.08;

/// A world window (m) in the drawing plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// Left and right edges, x (m).
    pub x_m: (f64, f64),
    /// Bottom and top edges, z (m).
    pub z_m: (f64, f64),
}

impl Window {
    /// The smallest window holding `points` and the base `(0, 0)`, padded by
    /// [`PAD_FRACTION`] and then widened on the short axis (about its centre) to the aspect
    /// `width_px : height_px`, so one metre is as many pixels across as up.
    #[must_use]
    pub fn fitting(
        points: impl IntoIterator<Item = PlanePoint>,
        width_px: u32,
        height_px: u32,
    ) -> Self {
        let (mut x0, mut x1, mut z0, mut z1) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for (x, z) in points {
            if x.is_finite() && z.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                z0 = z0.min(z);
                z1 = z1.max(z);
            }
        }
        // A straight arm has no width: give it some, so the scale stays finite.
        let span = (x1 - x0).max(z1 - z0).max(0.05);
        let pad = PAD_FRACTION * span;
        let (mut x0, mut x1, mut z0, mut z1) = (x0 - pad, x1 + pad, z0 - pad, z1 + pad);
        let aspect = f64::from(width_px.max(1)) / f64::from(height_px.max(1));
        let (w, h) = (x1 - x0, z1 - z0);
        if w / h < aspect {
            let grow = 0.5 * (h * aspect - w);
            x0 -= grow;
            x1 += grow;
        } else {
            let grow = 0.5 * (w / aspect - h);
            z0 -= grow;
            z1 += grow;
        }
        Self {
            x_m: (x0, x1),
            z_m: (z0, z1),
        }
    }
}

/// Where a panel's world window lands in the image: the pixel rectangle of its plot area.
/// The mapping is the one plotters uses for `f64` Cartesian axes (the window's edges on the
/// first and last pixel column and row of the plot area), so a point drawn at `(x, z)` is at
/// [`Self::to_px`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelMap {
    /// The world window.
    pub window: Window,
    /// Left and right pixel columns of the plot area (both inside it).
    pub x_px: (i32, i32),
    /// Bottom and top pixel rows of the plot area, both inside it (bottom > top: image rows
    /// grow down).
    pub y_px: (i32, i32),
}

impl PixelMap {
    /// The pixel of world point `(x, z)`.
    #[must_use]
    pub fn to_px(&self, (x, z): PlanePoint) -> (i32, i32) {
        // plotters: `p + floor(f·(q − p) + 1e-3)` toward a larger pixel, `ceil(… − 1e-3)`
        // toward a smaller one (its image rows grow down, so z maps that way).
        let along = |v: f64, (a, b): (f64, f64), (p, q): (i32, i32)| {
            let f = (v - a) / (b - a) * f64::from(q - p);
            p + if q >= p {
                (f + 1e-3).floor()
            } else {
                (f - 1e-3).ceil()
            } as i32
        };
        (
            along(x, self.window.x_m, self.x_px),
            along(z, self.window.z_m, self.y_px),
        )
    }

    /// Pixels per metre (the same across and up, by construction of the window).
    #[must_use]
    pub fn px_per_m(&self) -> f64 {
        f64::from(self.x_px.1 - self.x_px.0) / (self.window.x_m.1 - self.window.x_m.0)
    }
}
