//! The 3D view in the log: the measured shape as Foxglove `FrameTransforms` (`/tf`) and a
//! `SceneUpdate` of backbone line strips (`/arm/scene`), computed in the writer thread.

use foxglove::messages as fg;
use octarm_kin::PlanarShape;
use octarm_kin::{forward, sample};

use super::{BASE_FRAME, POINTS_PER_SECTION, SECTION_FRAMES, SECTION_RGB, SceneRec};

fn timestamp(ns: u64) -> fg::Timestamp {
    // u32 seconds last until 2106.
    fg::Timestamp::new(
        u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
        (ns % 1_000_000_000) as u32,
    )
}

fn section_colour(section: usize) -> fg::Color {
    let [r, g, b] = SECTION_RGB[section % SECTION_RGB.len()];
    fg::Color { r, g, b, a: 1.0 }
}

impl SceneRec {
    fn planar(&self) -> Vec<PlanarShape> {
        self.shapes[..usize::from(self.sections).min(16)]
            .iter()
            .map(|s| PlanarShape {
                length_m: s[0],
                signed_curvature_per_m: s[1],
            })
            .collect()
    }

    /// `/tf`: `base` → `section_i` (each section's end) frames; none if the shape is refused.
    #[must_use]
    pub fn frames(&self) -> fg::FrameTransforms {
        let shapes = self.planar();
        let mut poses = vec![forward::Pose::identity(); shapes.len()];
        if forward::section_end_poses(&shapes, &mut poses).is_err() {
            return fg::FrameTransforms::default();
        }
        let transforms = poses
            .iter()
            .zip(SECTION_FRAMES)
            .map(|(p, child)| {
                let t = p.translation.vector;
                let q = p.rotation.coords; // nalgebra: [i, j, k, w]
                fg::FrameTransform {
                    timestamp: Some(timestamp(self.time_ns)),
                    parent_frame_id: BASE_FRAME.to_owned(),
                    child_frame_id: child.to_owned(),
                    translation: Some(fg::Vector3 {
                        x: t[0],
                        y: t[1],
                        z: t[2],
                    }),
                    rotation: Some(fg::Quaternion {
                        x: q[0],
                        y: q[1],
                        z: q[2],
                        w: q[3],
                    }),
                }
            })
            .collect();
        fg::FrameTransforms { transforms }
    }

    /// `/arm/scene`: entity `arm` in the base frame, one line strip per section.
    #[must_use]
    pub fn scene(&self) -> fg::SceneUpdate {
        let shapes = self.planar();
        let m = POINTS_PER_SECTION;
        // Sections up to the first refused shape are drawn (later ones hang off it).
        let valid = shapes
            .iter()
            .take_while(|s| s.to_spatial().check().is_ok())
            .count();
        let mut pts = vec![sample::Point::origin(); valid * (m + 1)];
        // Cannot fail: the length matches and every shape was checked above.
        let _ = sample::sample_sections(&shapes[..valid], m, &mut pts);
        let lines = pts
            .chunks(m + 1)
            .enumerate()
            .map(|(i, c)| fg::LinePrimitive {
                r#type: fg::line_primitive::Type::LineStrip as i32,
                pose: None,
                thickness: LINE_THICKNESS_M,
                scale_invariant: false,
                points: c
                    .iter()
                    .map(|p| fg::Point3 {
                        x: p.x,
                        y: p.y,
                        z: p.z,
                    })
                    .collect(),
                color: Some(section_colour(i)),
                colors: Vec::new(),
                indices: Vec::new(),
            })
            .collect();
        fg::SceneUpdate {
            deletions: Vec::new(),
            entities: vec![fg::SceneEntity {
                timestamp: Some(timestamp(self.time_ns)),
                frame_id: BASE_FRAME.to_owned(),
                id: "arm".to_owned(),
                frame_locked: true,
                lines,
                ..fg::SceneEntity::default()
            }],
        }
    }
}

/// Backbone line thickness in the 3D view (m).
const LINE_THICKNESS_M: f64 = 0.02;
