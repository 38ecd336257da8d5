//! Float functions for no_std (via `libm`) and the smooth forms that keep every formula
//! finite and continuous through zero curvature.

#[cfg(not(feature = "std"))]
pub(crate) use libm::{asin, atan2, ceil, cos, hypot, sin, sincos, sqrt};

// With `std`, the platform's float functions (usually faster than `libm`'s portable ones).
#[cfg(feature = "std")]
#[inline]
pub(crate) fn atan2(y: f64, x: f64) -> f64 {
    y.atan2(x)
}
#[cfg(feature = "std")]
#[inline]
pub(crate) fn asin(x: f64) -> f64 {
    x.asin()
}
#[cfg(feature = "std")]
#[inline]
pub(crate) fn ceil(x: f64) -> f64 {
    x.ceil()
}
#[cfg(feature = "std")]
#[inline]
pub(crate) fn cos(x: f64) -> f64 {
    x.cos()
}
#[cfg(feature = "std")]
#[inline]
pub(crate) fn sin(x: f64) -> f64 {
    x.sin()
}
#[cfg(feature = "std")]
#[inline]
pub(crate) fn sincos(x: f64) -> (f64, f64) {
    x.sin_cos()
}
#[cfg(feature = "std")]
#[inline]
pub(crate) fn hypot(x: f64, y: f64) -> f64 {
    x.hypot(y)
}
#[cfg(feature = "std")]
#[inline]
pub(crate) fn sqrt(x: f64) -> f64 {
    x.sqrt()
}

/// `sqrt(x² + y²)`, without `hypot`'s cost when the squares cannot overflow.
#[inline]
pub(crate) fn norm2(x: f64, y: f64) -> f64 {
    let r = sqrt(x * x + y * y);
    if r.is_finite() && r > 1e-150 {
        r
    } else {
        hypot(x, y)
    }
}

/// Below this |theta| the series forms are used; their truncation error is then below
/// 1e-19, far under f64 resolution of the leading term.
const SERIES_BELOW: f64 = 1e-3;

/// sin(x)/x, with sinc(0) = 1.
#[must_use]
pub fn sinc(x: f64) -> f64 {
    if x.abs() < SERIES_BELOW {
        let x2 = x * x;
        1.0 - x2 / 6.0 * (1.0 - x2 / 20.0)
    } else {
        sin(x) / x
    }
}

/// `sinc(x)` given `sin(x)` already computed (saves a second `sin`).
#[inline]
pub(crate) fn sinc_from_sin(x: f64, sin_x: f64) -> f64 {
    if x.abs() < SERIES_BELOW {
        let x2 = x * x;
        1.0 - x2 / 6.0 * (1.0 - x2 / 20.0)
    } else {
        sin_x / x
    }
}

/// (1 - cos x)/x², with value 1/2 at 0. Written as ½·sinc²(x/2): no cancellation.
#[must_use]
pub fn versinc(x: f64) -> f64 {
    let h = sinc(0.5 * x);
    0.5 * h * h
}

/// (x sin x - (1 - cos x))/x², the kappa-derivative of the in-plane offset divided by s².
/// Value 1/2 at 0.
#[must_use]
pub(crate) fn d_offset(x: f64) -> f64 {
    if x.abs() < SERIES_BELOW {
        let x2 = x * x;
        0.5 - x2 / 8.0 + x2 * x2 / 144.0
    } else {
        (x * sin(x) - (1.0 - cos(x))) / (x * x)
    }
}

/// (x cos x - sin x)/x², the kappa-derivative of the axial offset divided by s².
/// Value 0 at 0, slope -1/3.
#[must_use]
pub(crate) fn d_axial(x: f64) -> f64 {
    if x.abs() < SERIES_BELOW {
        let x2 = x * x;
        x * (-1.0 / 3.0 + x2 / 30.0)
    } else {
        (x * cos(x) - sin(x)) / (x * x)
    }
}
