//! The log records of a simulating plant (`docs/log-format.md`): `/rcs/objects` (every
//! tick: where the discs were when the core judged contact, so a replay on recorded
//! readings sees them too), `/rcs/physics` (at the scene rate: the rod's true centre line,
//! the discs' poses and velocities, the contact forces on them) and its 3D view
//! `/arm/physics` (Foxglove `SceneUpdate`: the true centre line in orange beside the
//! section-coloured constant-curvature estimate of `/arm/scene`, the discs as cylinders
//! where they are now, the normal and friction force on each as arrows from the contact
//! point). Apart from [`crate::logrec`] so that a plant without physics (the emulator,
//! hardware) writes exactly what it wrote before: none of these.

use foxglove::messages as fg;
use logschema::rcs;

use crate::config::MAX_DISCS;
use crate::core::Core;
use crate::plant::Plant;
use crate::plant::physics::PhysicsSnapshot;

/// The 3D view's fixed frame (`logrec::BASE_FRAME`).
const BASE_FRAME: &str = "base";

/// Per-tick disc positions (`/rcs/objects`).
#[derive(Debug, Clone, Copy)]
pub struct ObjectsRec {
    /// Tick number.
    pub tick: u64,
    /// Discs in use.
    pub discs: u8,
    /// `[x_m, z_m]` per disc.
    pub centres_m: [[f64; 2]; MAX_DISCS],
}

/// The plant's physics at a scene tick (`/rcs/physics`, `/arm/physics`).
#[derive(Debug, Clone, Copy)]
pub struct PhysicsRec {
    /// Tick number.
    pub tick: u64,
    /// Timestamp for the 3D view (ns, Unix).
    pub time_ns: u64,
    /// The snapshot.
    pub snapshot: PhysicsSnapshot,
}

/// The objects record of a core's discs (no allocation).
#[must_use]
pub fn objects_record(tick: u64, discs: &[octarm_kin::contact::Disc]) -> ObjectsRec {
    let mut rec = ObjectsRec {
        tick,
        discs: 0,
        centres_m: [[0.0; 2]; MAX_DISCS],
    };
    for (o, d) in rec.centres_m.iter_mut().zip(discs) {
        *o = [d.centre_x_m, d.centre_z_m];
        rec.discs += 1;
    }
    rec
}

/// The plant's physics record of this tick, if the plant simulates (no allocation).
#[must_use]
pub fn physics_record<P: Plant>(core: &Core<P>, tick: u64, time_ns: u64) -> Option<PhysicsRec> {
    let mut snapshot = PhysicsSnapshot::default();
    core.plant().physics(&mut snapshot).then_some(PhysicsRec {
        tick,
        time_ns,
        snapshot,
    })
}

/// `/rcs/objects`.
#[must_use]
pub fn objects_message(r: &ObjectsRec) -> rcs::Objects {
    let c = &r.centres_m[..usize::from(r.discs).min(MAX_DISCS)];
    rcs::Objects {
        tick: r.tick,
        centre_x_m: c.iter().map(|p| p[0]).collect(),
        centre_z_m: c.iter().map(|p| p[1]).collect(),
    }
}

/// `/rcs/physics`.
#[must_use]
pub fn physics_message(r: &PhysicsRec) -> rcs::Physics {
    let s = &r.snapshot;
    let line = s.centre_line();
    rcs::Physics {
        tick: r.tick,
        centre_line_x_m: line.iter().map(|p| p[0]).collect(),
        centre_line_z_m: line.iter().map(|p| p[1]).collect(),
        discs: s
            .discs()
            .iter()
            .map(|d| {
                let point = d.in_contact() && d.contact_point_m.iter().all(|v| v.is_finite());
                rcs::DiscPhysics {
                    centre_x_m: d.centre_m[0],
                    centre_z_m: d.centre_m[1],
                    radius_m: d.radius_m,
                    velocity_x_m_per_s: d.velocity_m_per_s[0],
                    velocity_z_m_per_s: d.velocity_m_per_s[1],
                    free: d.free,
                    normal_force_x_n: d.normal_force_n[0],
                    normal_force_z_n: d.normal_force_n[1],
                    friction_force_x_n: d.friction_force_n[0],
                    friction_force_z_n: d.friction_force_n[1],
                    normal_magnitude_n: d.normal_magnitude_n,
                    contact_x_m: point.then_some(d.contact_point_m[0]),
                    contact_z_m: point.then_some(d.contact_point_m[1]),
                    contact_elements: d.contact_elements,
                }
            })
            .collect(),
    }
}

/// Colour of the true centre line (orange: none of the section colours).
pub const TRUE_LINE_RGBA: [f64; 4] = [1.0, 0.55, 0.0, 1.0];
/// Colour of a fixed disc and of a free disc.
pub const DISC_RGBA: [[f64; 4]; 2] = [[0.5, 0.5, 0.5, 0.5], [0.3, 0.6, 1.0, 0.6]];
/// Colour of a normal-force arrow and of a friction-force arrow.
pub const FORCE_RGBA: [[f64; 4]; 2] = [[1.0, 0.1, 0.1, 1.0], [0.1, 0.9, 0.9, 1.0]];
/// Arrow length per newton (m/N) in the 3D view, and the longest arrow drawn (m).
pub const ARROW_M_PER_N: f64 = 0.005;
/// Longest force arrow drawn (m).
pub const ARROW_MAX_M: f64 = 0.5;
/// Thickness of the true centre line (m); the disc cylinders' height along y (m).
const LINE_THICKNESS_M: f64 = 0.012;
const DISC_HEIGHT_M: f64 = 0.04;

fn colour([r, g, b, a]: [f64; 4]) -> Option<fg::Color> {
    Some(fg::Color { r, g, b, a })
}

fn point(x: f64, z: f64) -> fg::Point3 {
    fg::Point3 { x, y: 0.0, z }
}

/// A force arrow from `at` along `f` (N) in the bend plane; none for a zero force.
fn arrow(at: [f64; 2], f: [f64; 2], rgba: [f64; 4]) -> Option<fg::ArrowPrimitive> {
    let mag = f[0].hypot(f[1]);
    if !(mag > 0.0 && mag.is_finite() && at.iter().all(|v| v.is_finite())) {
        return None;
    }
    let length = (mag * ARROW_M_PER_N).min(ARROW_MAX_M);
    // +x turned about +y by β takes x to (cos β, 0, −sin β): β = atan2(−f_z, f_x).
    let beta = (-f[1]).atan2(f[0]);
    let head = (0.25 * length).min(0.05);
    Some(fg::ArrowPrimitive {
        pose: Some(fg::Pose {
            position: Some(fg::Vector3 {
                x: at[0],
                y: 0.0,
                z: at[1],
            }),
            orientation: Some(fg::Quaternion {
                x: 0.0,
                y: (0.5 * beta).sin(),
                z: 0.0,
                w: (0.5 * beta).cos(),
            }),
        }),
        shaft_length: length - head,
        shaft_diameter: 0.008,
        head_length: head,
        head_diameter: 0.02,
        color: colour(rgba),
    })
}

impl PhysicsRec {
    /// `/arm/physics`: entity `rod` (the true centre line), entity `objects` (each disc
    /// where it is now, its axis along y; its normal and friction force as arrows from the
    /// contact point, [`ARROW_M_PER_N`]).
    #[must_use]
    pub fn scene(&self) -> fg::SceneUpdate {
        let s = &self.snapshot;
        let ts = Some(fg::Timestamp::new(
            u32::try_from(self.time_ns / 1_000_000_000).unwrap_or(u32::MAX),
            (self.time_ns % 1_000_000_000) as u32,
        ));
        let line = fg::LinePrimitive {
            r#type: fg::line_primitive::Type::LineStrip as i32,
            pose: None,
            thickness: LINE_THICKNESS_M,
            scale_invariant: false,
            points: s.centre_line().iter().map(|p| point(p[0], p[1])).collect(),
            color: colour(TRUE_LINE_RGBA),
            colors: Vec::new(),
            indices: Vec::new(),
        };
        let half = core::f64::consts::FRAC_1_SQRT_2;
        let mut cylinders = Vec::new();
        let mut arrows = Vec::new();
        for d in s.discs() {
            let r = d.radius_m;
            cylinders.push(fg::CylinderPrimitive {
                pose: Some(fg::Pose {
                    position: Some(fg::Vector3 {
                        x: d.centre_m[0],
                        y: 0.0,
                        z: d.centre_m[1],
                    }),
                    // The cylinder's axis (its z) turned onto y: 90° about x.
                    orientation: Some(fg::Quaternion {
                        x: half,
                        y: 0.0,
                        z: 0.0,
                        w: half,
                    }),
                }),
                size: Some(fg::Vector3 {
                    x: 2.0 * r,
                    y: 2.0 * r,
                    z: DISC_HEIGHT_M,
                }),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: colour(DISC_RGBA[usize::from(d.free)]),
            });
            if d.in_contact() {
                arrows.extend(arrow(d.contact_point_m, d.normal_force_n, FORCE_RGBA[0]));
                arrows.extend(arrow(d.contact_point_m, d.friction_force_n, FORCE_RGBA[1]));
            }
        }
        let entity = |id: &str| fg::SceneEntity {
            timestamp: ts,
            frame_id: BASE_FRAME.to_owned(),
            id: id.to_owned(),
            frame_locked: true,
            ..fg::SceneEntity::default()
        };
        fg::SceneUpdate {
            deletions: Vec::new(),
            entities: vec![
                fg::SceneEntity {
                    lines: vec![line],
                    ..entity("rod")
                },
                fg::SceneEntity {
                    cylinders,
                    arrows,
                    ..entity("objects")
                },
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::physics::DiscPhysics;

    #[test]
    fn the_scene_is_in_the_logs_base_frame() {
        assert_eq!(BASE_FRAME, crate::logrec::BASE_FRAME);
    }

    #[test]
    fn force_arrows_point_along_the_force_in_the_bend_plane() {
        for f in [[3.0, 0.0], [0.0, 2.0], [-1.0, -1.0], [2.0, -5.0]] {
            let a = arrow([0.1, 0.2], f, FORCE_RGBA[0]).expect("an arrow");
            let q = a.pose.and_then(|p| p.orientation).expect("orientation");
            // Rotate +x by q (about y only): (1 − 2y², 0, −2yw).
            let (x, z) = (1.0 - 2.0 * q.y * q.y, -2.0 * q.y * q.w);
            let m = f[0].hypot(f[1]);
            assert!(
                (x - f[0] / m).abs() < 1e-12 && (z - f[1] / m).abs() < 1e-12,
                "{f:?}"
            );
            let len = a.shaft_length + a.head_length;
            assert!((len - (m * ARROW_M_PER_N).min(ARROW_MAX_M)).abs() < 1e-12);
        }
        assert!(arrow([0.0, 0.0], [0.0, 0.0], FORCE_RGBA[0]).is_none());
        assert!(arrow([f64::NAN, 0.0], [1.0, 0.0], FORCE_RGBA[0]).is_none());
    }

    #[test]
    fn the_scene_draws_the_line_the_discs_and_the_forces_in_contact() {
        let mut snapshot = PhysicsSnapshot::default();
        snapshot.set_centre_line(3, [(0.0, 0.0), (0.0, 0.1), (0.01, 0.2)].into_iter());
        snapshot.discs = 2;
        snapshot.disc[0] = DiscPhysics {
            centre_m: [0.2, 0.3],
            radius_m: 0.08,
            free: true,
            normal_force_n: [4.0, 0.0],
            friction_force_n: [0.0, -1.0],
            normal_magnitude_n: 4.0,
            contact_point_m: [0.1, 0.3],
            contact_elements: 2,
            ..DiscPhysics::default()
        };
        snapshot.disc[1] = DiscPhysics {
            centre_m: [-0.5, 0.3],
            radius_m: 0.1,
            contact_point_m: [f64::NAN; 2],
            ..DiscPhysics::default()
        };
        let rec = PhysicsRec {
            tick: 7,
            time_ns: 1,
            snapshot,
        };
        let scene = rec.scene();
        assert_eq!(scene.entities.len(), 2);
        assert_eq!(scene.entities[0].lines[0].points.len(), 3);
        assert_eq!(scene.entities[1].cylinders.len(), 2);
        assert_eq!(scene.entities[1].arrows.len(), 2, "only disc 0 is touched");
        let m = physics_message(&rec);
        assert_eq!(m.centre_line_z_m, vec![0.0, 0.1, 0.2]);
        assert_eq!(m.discs[0].contact_x_m, Some(0.1));
        assert_eq!(m.discs[1].contact_x_m, None);
        let o = objects_message(&objects_record(
            3,
            &[octarm_kin::contact::Disc::new(0.2, 0.6, 0.1).expect("disc")],
        ));
        assert_eq!(
            (o.tick, o.centre_x_m, o.centre_z_m),
            (3, vec![0.2], vec![0.6])
        );
    }
}
