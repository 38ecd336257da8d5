//! The arm file: sections (geometry, limits, full-stroke pressure, the static
//! pressure↔length map), supply pressure, and the `[[disc]]` objects the contact model
//! and the rod plant use; [`ArmConfig::parse`] validates it with file:line:col errors.

use std::path::Path;

use config_error::{Ctx, pos, read};
use octarm_kin::contact::Disc;
use octarm_kin::{LengthRange, SectionGeometry};
use toml::Spanned;

use super::{ConfigError, raw};

/// Largest number of sections (the wire format's limit).
pub const MAX_SECTIONS: usize = 16;

/// One section of the arm.
#[derive(Debug, Clone, PartialEq)]
pub struct SectionConfig {
    /// Human name ("base", "mid", "tip", …).
    pub name: String,
    /// Geometry and limits (validated by octarm-kin).
    pub geometry: SectionGeometry,
    /// Pressure (kPa) at which an actuator of this section reaches its full stroke
    /// `length_max_m` in the static map; the controller never commands more.
    pub full_stroke_pressure_kpa: f64,
}

impl SectionConfig {
    /// Static map of an actuator of this section: steady length (m) at pressure (kPa).
    /// Linear from `length_min_m` at 0 kPa to `length_max_m` at full stroke.
    #[must_use]
    pub fn static_length_m(&self, pressure_kpa: f64) -> f64 {
        let r = self.geometry.length_limits();
        r.min_m + (r.max_m - r.min_m) * pressure_kpa / self.full_stroke_pressure_kpa
    }

    /// Inverse static map: pressure (kPa) that holds an actuator at `length_m`.
    #[must_use]
    pub fn static_pressure_kpa(&self, length_m: f64) -> f64 {
        let r = self.geometry.length_limits();
        (length_m - r.min_m) / (r.max_m - r.min_m) * self.full_stroke_pressure_kpa
    }
}

/// The arm: sections from base (index 0) to tip.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmConfig {
    /// Name of the arm.
    pub name: String,
    /// Pressure (kPa) behind a fully open valve: valve command 1.0 → this pressure.
    pub supply_pressure_kpa: f64,
    /// Sections, base first; 1..=16.
    pub sections: Vec<SectionConfig>,
    /// The arm file's text as read (written to the run log, so a log says which arm ran).
    pub source_text: String,
    /// Objects in the bend plane whose contact with the arm is computed each tick
    /// (`[[disc]]`, at most [`MAX_DISCS`]; `docs/grasp.md`).
    pub discs: Vec<Disc>,
    /// Per disc (same order), how the rod plant moves it: `mass_kg` and ground `friction`
    /// (absent mass: fixed). The other plants ignore it.
    pub disc_bodies: Vec<DiscBody>,
    /// Contact tolerance (m, `contact_tolerance_m`, default [`DEFAULT_CONTACT_TOLERANCE_M`]).
    pub contact_tolerance_m: f64,
}

/// A disc's body for the rod plant (`mass_kg`, `friction` of a `[[disc]]`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DiscBody {
    /// Mass (kg); `None`: the disc is fixed.
    pub mass_kg: Option<f64>,
    /// Coulomb friction coefficient against the ground plane (default 0).
    pub friction: f64,
}

/// Most `[[disc]]` tables an arm file may have.
pub const MAX_DISCS: usize = 8;
/// Contact tolerance when the arm file gives none (m).
pub const DEFAULT_CONTACT_TOLERANCE_M: f64 = 0.005;

impl ArmConfig {
    /// Number of sections.
    #[must_use]
    pub fn section_count(&self) -> usize {
        self.sections.len()
    }

    /// Number of actuators (valves): three per section.
    #[must_use]
    pub fn actuator_count(&self) -> usize {
        3 * self.sections.len()
    }

    /// Section geometries, base first.
    #[must_use]
    pub fn geometries(&self) -> Vec<SectionGeometry> {
        self.sections.iter().map(|s| s.geometry).collect()
    }
}

impl ArmConfig {
    /// Loads an arm file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let src = read(path)?;
        Self::parse(path, &src)
    }

    /// Parses and validates arm-file text; `file` is used in errors.
    pub fn parse(file: &Path, src: &str) -> Result<Self, ConfigError> {
        let raw: raw::RawArm = super::parse(file, src)?;
        let ctx = Ctx { file, src };
        let name = raw.name.get_ref().trim().to_string();
        if name.is_empty() {
            return Err(ctx.at("name", raw.name.span(), "must not be empty"));
        }
        let supply = pos(ctx, "supply_pressure_kpa", &raw.supply_pressure_kpa)?;
        let list = raw.section.get_ref();
        if list.is_empty() || list.len() > MAX_SECTIONS {
            return Err(ctx.at(
                "section",
                raw.section.span(),
                format!(
                    "need 1..={MAX_SECTIONS} [[section]] tables, found {}",
                    list.len()
                ),
            ));
        }
        let mut sections = Vec::with_capacity(list.len());
        for (i, s) in list.iter().enumerate() {
            let k = |f: &str| format!("section[{i}].{f}");
            let radius = pos(ctx, &k("actuator_radius_m"), &s.actuator_radius_m)?;
            let lmin = pos(ctx, &k("length_min_m"), &s.length_min_m)?;
            let lmax = pos(ctx, &k("length_max_m"), &s.length_max_m)?;
            if lmin > lmax {
                return Err(ctx.at(
                    &k("length_min_m"),
                    s.length_min_m.span(),
                    format!("length_min_m ({lmin}) is greater than length_max_m ({lmax})"),
                ));
            }
            let range = LengthRange::new(lmin, lmax)
                .map_err(|e| ctx.at(&k("length_min_m"), s.length_min_m.span(), e.to_string()))?;
            let mut geometry = SectionGeometry::new(radius, range).map_err(|e| {
                ctx.at(
                    &k("actuator_radius_m"),
                    s.actuator_radius_m.span(),
                    e.to_string(),
                )
            })?;
            if let Some(cap) = &s.curvature_cap_per_m {
                let c = pos(ctx, &k("curvature_cap_per_m"), cap)?;
                geometry = geometry
                    .with_curvature_cap(c)
                    .map_err(|e| ctx.at(&k("curvature_cap_per_m"), cap.span(), e.to_string()))?;
            }
            let fsp = pos(
                ctx,
                &k("full_stroke_pressure_kpa"),
                &s.full_stroke_pressure_kpa,
            )?;
            if fsp > supply {
                return Err(ctx.at(
                    &k("full_stroke_pressure_kpa"),
                    s.full_stroke_pressure_kpa.span(),
                    format!("{fsp} kPa exceeds supply_pressure_kpa ({supply} kPa): full stroke unreachable"),
                ));
            }
            let name = s
                .name
                .as_ref()
                .map_or_else(|| format!("section {i}"), |n| n.get_ref().clone());
            sections.push(SectionConfig {
                name,
                geometry,
                full_stroke_pressure_kpa: fsp,
            });
        }
        let contact_tolerance_m = match &raw.contact_tolerance_m {
            Some(t) if !(t.get_ref().is_finite() && *t.get_ref() >= 0.0) => {
                return Err(ctx.at(
                    "contact_tolerance_m",
                    t.span(),
                    "must be a finite number >= 0 (m)",
                ));
            }
            Some(t) => *t.get_ref(),
            None => DEFAULT_CONTACT_TOLERANCE_M,
        };
        let mut discs = Vec::new();
        let mut disc_bodies = Vec::new();
        if let Some(list) = &raw.disc {
            if list.get_ref().len() > MAX_DISCS {
                return Err(ctx.at(
                    "disc",
                    list.span(),
                    format!(
                        "at most {MAX_DISCS} [[disc]] tables, found {}",
                        list.get_ref().len()
                    ),
                ));
            }
            for (i, d) in list.get_ref().iter().enumerate() {
                let k = |f: &str| format!("disc[{i}].{f}");
                let finite = |key: &str, v: &Spanned<f64>| {
                    if v.get_ref().is_finite() {
                        Ok(*v.get_ref())
                    } else {
                        Err(ctx.at(key, v.span(), "must be finite"))
                    }
                };
                let x = finite(&k("centre_x_m"), &d.centre_x_m)?;
                let z = finite(&k("centre_z_m"), &d.centre_z_m)?;
                let r = pos(ctx, &k("radius_m"), &d.radius_m)?;
                discs.push(
                    Disc::new(x, z, r)
                        .map_err(|e| ctx.at(&k("radius_m"), d.radius_m.span(), e.to_string()))?,
                );
                let mass_kg = match &d.mass_kg {
                    Some(m) => Some(pos(ctx, &k("mass_kg"), m)?),
                    None => None,
                };
                let friction =
                    config_error::opt_in(ctx, &k("friction"), d.friction.as_ref(), 0.0, 0.0, 10.0)?;
                disc_bodies.push(DiscBody { mass_kg, friction });
            }
        }
        Ok(Self {
            name,
            supply_pressure_kpa: supply,
            sections,
            source_text: src.to_string(),
            discs,
            disc_bodies,
            contact_tolerance_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_section_file_is_valid() {
        let src = include_str!("../../../../config/six-section.toml");
        let arm = ArmConfig::parse(Path::new("six-section.toml"), src).expect("valid");
        assert_eq!(arm.section_count(), 6);
    }

    fn arm_err(src: &str) -> ConfigError {
        ArmConfig::parse(Path::new("arm.toml"), src).expect_err("must be refused")
    }

    const SECTION: &str = "[[section]]\nactuator_radius_m = 0.03\nlength_min_m = 0.3\nlength_max_m = 0.4\nfull_stroke_pressure_kpa = 400\n";

    #[test]
    fn discs_are_parsed_and_bad_ones_named_with_key_and_line() {
        let base = include_str!("../../../../config/octarm-v.toml");
        let ok = format!(
            "contact_tolerance_m = 0.01\n{base}\n[[disc]]\ncentre_x_m = 0.2\ncentre_z_m = 0.6\nradius_m = 0.15\n"
        );
        let arm = ArmConfig::parse("arm.toml".as_ref(), &ok).expect("valid");
        assert_eq!(arm.discs.len(), 1);
        assert_eq!(arm.contact_tolerance_m, 0.01);
        assert_eq!(
            ArmConfig::parse("arm.toml".as_ref(), base)
                .expect("valid")
                .discs
                .len(),
            0
        );
        let bad =
            format!("{base}\n[[disc]]\ncentre_x_m = 0.2\ncentre_z_m = 0.6\nradius_m = -0.15\n");
        let e = ArmConfig::parse("arm.toml".as_ref(), &bad).expect_err("negative radius");
        assert_eq!(e.key(), Some("disc[0].radius_m"));
        assert_eq!(e.line(), Some(bad.lines().count()));
        assert!(e.to_string().starts_with("arm.toml:"), "{e}");
        let tol = format!("contact_tolerance_m = -1.0\n{base}");
        let e = ArmConfig::parse("arm.toml".as_ref(), &tol).expect_err("tolerance");
        assert_eq!((e.key(), e.line()), (Some("contact_tolerance_m"), Some(1)));
    }

    #[test]
    fn min_above_max_names_key_and_line() {
        let src = format!(
            "name = \"a\"\nsupply_pressure_kpa = 450\n{SECTION}[[section]]\nactuator_radius_m = 0.03\nlength_min_m = 0.5\nlength_max_m = 0.4\nfull_stroke_pressure_kpa = 400\n"
        );
        let e = arm_err(&src);
        assert_eq!(e.key(), Some("section[1].length_min_m"));
        assert_eq!(e.line(), Some(10));
        let text = e.to_string();
        assert!(text.starts_with("arm.toml:10:"), "{text}");
    }

    #[test]
    fn type_error_names_key_and_line() {
        let src = format!("name = \"a\"\nsupply_pressure_kpa = \"lots\"\n{SECTION}");
        let e = arm_err(&src);
        assert_eq!(e.key(), Some("supply_pressure_kpa"));
        assert_eq!(e.line(), Some(2));
    }

    #[test]
    fn unknown_key_is_refused() {
        let src = format!("name = \"a\"\nsupply_pressure_kpa = 450\n{SECTION}radius_typo = 1\n");
        let e = arm_err(&src);
        assert_eq!(e.key(), Some("section[0].radius_typo"));
        assert_eq!(e.line(), Some(8));
    }

    #[test]
    fn missing_key_is_named() {
        let src = "name = \"a\"\nsupply_pressure_kpa = 450\n[[section]]\nactuator_radius_m = 0.03\nlength_min_m = 0.3\nfull_stroke_pressure_kpa = 400\n";
        let e = arm_err(src);
        assert!(e.key().is_some_and(|k| k.ends_with("length_max_m")), "{e}");
    }
}
