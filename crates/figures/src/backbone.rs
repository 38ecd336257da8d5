//! The arm's backbone in the drawing plane, from `octarm_kin` (never a copy of its
//! kinematics): every section bends in the base frame's x–z plane (`octarm_kin::planar`),
//! so a point `(x, y = 0, z)` is drawn at `(x, z)`: x to the right (the paper's "right",
//! positive curvature), z up from the base.

use octarm_kin::{KinError, PlanarShape, sample};

/// Arc steps per section of a drawn backbone: about 1 cm on the arms of `config/`.
pub const STEPS_PER_SECTION: usize = 24;

/// A point of the drawing plane (m): `(x, z)` of the base frame.
pub type PlanePoint = (f64, f64);

/// One polyline per section, base first, from its base to its tip in
/// [`STEPS_PER_SECTION`] equal arc steps (`octarm_kin::sample::sample_sections`; section
/// ends exact). The last point of the last section is the tip.
///
/// # Errors
/// The first [`KinError`] of a shape the kinematics refuses.
pub fn section_polylines(shape: &[PlanarShape]) -> Result<Vec<Vec<PlanePoint>>, KinError> {
    for s in shape {
        s.to_spatial().check()?;
    }
    let m = STEPS_PER_SECTION;
    let mut pts = vec![sample::Point::origin(); shape.len() * (m + 1)];
    sample::sample_sections(shape, m, &mut pts)?;
    Ok(pts
        .chunks(m + 1)
        .map(|c| c.iter().map(|p| (p.x, p.z)).collect())
        .collect())
}

/// The last point of `polylines` (the tip), or the base for an arm of no sections.
#[must_use]
pub fn tip(polylines: &[Vec<PlanePoint>]) -> PlanePoint {
    polylines
        .last()
        .and_then(|p| p.last())
        .copied()
        .unwrap_or((0.0, 0.0))
}
