//! Foxglove well-known schemas (JSON encoding) so Foxglove's 3D panel draws the arm without
//! plugins: `foxglove.FrameTransforms` (one frame per section end) and `foxglove.SceneUpdate`
//! (an entity whose line primitives draw the backbone, one colour per section).
//!
//! The schema texts are subsets of Foxglove's published JSON schemas
//! (`foxglove/schemas`, `schemas/jsonschema/*.json`): same titles, field names and JSON types,
//! with the scene primitives this crate never fills (arrows, cubes, …) declared only as arrays.
//! Foxglove recognises the types by schema name; the messages here always carry every field.
//!
//! Builders take plain data — poses as translation + unit quaternion, points as `[f64; 3]` in
//! metres — so this crate needs neither nalgebra nor octarm-kin. They allocate (frame names,
//! point vectors), so call them in the writer thread from a [`crate::Record`]'s
//! `encode_json`, not in the control tick.

use serde::Serialize;

/// Frame names `section_0` … `section_15` (section 0 = base … N-1 = tip), without formatting.
pub const SECTION_FRAMES: [&str; 16] = [
    "section_0",
    "section_1",
    "section_2",
    "section_3",
    "section_4",
    "section_5",
    "section_6",
    "section_7",
    "section_8",
    "section_9",
    "section_10",
    "section_11",
    "section_12",
    "section_13",
    "section_14",
    "section_15",
];

/// The default root frame of the arm.
pub const BASE_FRAME: &str = "base";

/// The Foxglove well-known schemas this crate provides.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WellKnown {
    /// `foxglove.FrameTransforms`.
    FrameTransforms,
    /// `foxglove.SceneUpdate`.
    SceneUpdate,
}

impl WellKnown {
    /// The schema name Foxglove recognises.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::FrameTransforms => "foxglove.FrameTransforms",
            Self::SceneUpdate => "foxglove.SceneUpdate",
        }
    }

    /// The JSON schema text.
    #[must_use]
    pub const fn json_schema(self) -> &'static str {
        match self {
            Self::FrameTransforms => FRAME_TRANSFORMS_SCHEMA,
            Self::SceneUpdate => SCENE_UPDATE_SCHEMA,
        }
    }
}

/// JSON schema of `foxglove.FrameTransforms`.
pub const FRAME_TRANSFORMS_SCHEMA: &str = r#"{
  "title": "foxglove.FrameTransforms",
  "description": "An array of FrameTransform messages",
  "type": "object",
  "properties": {
    "transforms": {
      "type": "array",
      "description": "Array of transforms",
      "items": {
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space",
        "type": "object",
        "properties": {
          "timestamp": {
            "title": "time", "type": "object", "description": "Timestamp of transform",
            "properties": {
              "sec": { "type": "integer", "minimum": 0 },
              "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 }
            }
          },
          "parent_frame_id": { "type": "string", "description": "Name of the parent frame" },
          "child_frame_id": { "type": "string", "description": "Name of the child frame" },
          "translation": {
            "title": "foxglove.Vector3", "type": "object", "description": "Translation component of the transform",
            "properties": {
              "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" }
            }
          },
          "rotation": {
            "title": "foxglove.Quaternion", "type": "object", "description": "Rotation component of the transform",
            "properties": {
              "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" }, "w": { "type": "number" }
            }
          }
        }
      }
    }
  }
}"#;

/// JSON schema of `foxglove.SceneUpdate` (subset: line primitives in full, the other primitive
/// arrays declared as arrays only).
pub const SCENE_UPDATE_SCHEMA: &str = r#"{
  "title": "foxglove.SceneUpdate",
  "description": "An update to the entities displayed in a 3D scene",
  "type": "object",
  "properties": {
    "deletions": {
      "type": "array",
      "description": "Scene entities to delete",
      "items": {
        "title": "foxglove.SceneEntityDeletion",
        "type": "object",
        "properties": {
          "timestamp": {
            "title": "time", "type": "object",
            "properties": {
              "sec": { "type": "integer", "minimum": 0 },
              "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 }
            }
          },
          "type": {
            "title": "foxglove.SceneEntityDeletionType",
            "oneOf": [
              { "title": "MATCHING_ID", "const": 0 },
              { "title": "ALL", "const": 1 }
            ]
          },
          "id": { "type": "string" }
        }
      }
    },
    "entities": {
      "type": "array",
      "description": "Scene entities to add or replace",
      "items": {
        "title": "foxglove.SceneEntity",
        "type": "object",
        "properties": {
          "timestamp": {
            "title": "time", "type": "object",
            "properties": {
              "sec": { "type": "integer", "minimum": 0 },
              "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 }
            }
          },
          "frame_id": { "type": "string", "description": "Frame of reference" },
          "id": { "type": "string", "description": "Identifier for the entity" },
          "lifetime": {
            "title": "duration", "type": "object",
            "properties": {
              "sec": { "type": "integer" },
              "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 }
            }
          },
          "frame_locked": { "type": "boolean" },
          "metadata": {
            "type": "array",
            "items": {
              "title": "foxglove.KeyValuePair", "type": "object",
              "properties": { "key": { "type": "string" }, "value": { "type": "string" } }
            }
          },
          "arrows": { "type": "array", "description": "Arrow primitives (unused by octarm)" },
          "cubes": { "type": "array", "description": "Cube primitives (unused by octarm)" },
          "spheres": { "type": "array", "description": "Sphere primitives (unused by octarm)" },
          "cylinders": { "type": "array", "description": "Cylinder primitives (unused by octarm)" },
          "lines": {
            "type": "array",
            "description": "Line primitives",
            "items": {
              "title": "foxglove.LinePrimitive",
              "type": "object",
              "properties": {
                "type": {
                  "title": "foxglove.LineType",
                  "oneOf": [
                    { "title": "LINE_STRIP", "const": 0 },
                    { "title": "LINE_LOOP", "const": 1 },
                    { "title": "LINE_LIST", "const": 2 }
                  ]
                },
                "pose": {
                  "title": "foxglove.Pose", "type": "object",
                  "properties": {
                    "position": {
                      "title": "foxglove.Vector3", "type": "object",
                      "properties": { "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" } }
                    },
                    "orientation": {
                      "title": "foxglove.Quaternion", "type": "object",
                      "properties": { "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" }, "w": { "type": "number" } }
                    }
                  }
                },
                "thickness": { "type": "number" },
                "scale_invariant": { "type": "boolean" },
                "points": {
                  "type": "array",
                  "items": {
                    "title": "foxglove.Point3", "type": "object",
                    "properties": { "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" } }
                  }
                },
                "color": {
                  "title": "foxglove.Color", "type": "object",
                  "properties": { "r": { "type": "number" }, "g": { "type": "number" }, "b": { "type": "number" }, "a": { "type": "number" } }
                },
                "colors": {
                  "type": "array",
                  "items": {
                    "title": "foxglove.Color", "type": "object",
                    "properties": { "r": { "type": "number" }, "g": { "type": "number" }, "b": { "type": "number" }, "a": { "type": "number" } }
                  }
                },
                "indices": { "type": "array", "items": { "type": "integer", "minimum": 0 } }
              }
            }
          },
          "triangles": { "type": "array", "description": "Triangle list primitives (unused by octarm)" },
          "texts": { "type": "array", "description": "Text primitives (unused by octarm)" },
          "models": { "type": "array", "description": "Model primitives (unused by octarm)" }
        }
      }
    }
  }
}"#;

/// A rigid pose: translation in metres and a unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Translation `[x, y, z]` in metres.
    pub translation_m: [f64; 3],
    /// Rotation as a unit quaternion `[x, y, z, w]`.
    pub rotation_xyzw: [f64; 4],
}

impl Pose {
    /// The identity pose.
    pub const IDENTITY: Self = Self {
        translation_m: [0.0; 3],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// A Foxglove `time` (also used for `duration` with `sec` ≥ 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: u64,
    /// Nanoseconds, 0..=999 999 999.
    pub nsec: u32,
}

impl Time {
    /// From nanoseconds (e.g. since the UNIX epoch).
    #[must_use]
    pub const fn from_ns(ns: u64) -> Self {
        Self {
            sec: ns / 1_000_000_000,
            // The remainder is below 1e9, so it fits.
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `foxglove.Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

impl From<[f64; 3]> for Vector3 {
    fn from([x, y, z]: [f64; 3]) -> Self {
        Self { x, y, z }
    }
}

/// `foxglove.Point3`.
pub type Point3 = Vector3;

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl From<[f64; 4]> for Quaternion {
    fn from([x, y, z, w]: [f64; 4]) -> Self {
        Self { x, y, z, w }
    }
}

/// `foxglove.Color`, components in 0..=1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha (1 = opaque).
    pub a: f64,
}

/// A palette of 8 distinct opaque colours; section `i` gets `section_color(i)`.
#[must_use]
pub fn section_color(section: usize) -> Color {
    const PALETTE: [[f64; 3]; 8] = [
        [0.90, 0.30, 0.24], // red
        [0.95, 0.61, 0.07], // orange
        [0.95, 0.85, 0.20], // yellow
        [0.18, 0.80, 0.44], // green
        [0.10, 0.74, 0.61], // teal
        [0.20, 0.60, 0.86], // blue
        [0.61, 0.35, 0.71], // purple
        [0.91, 0.45, 0.68], // pink
    ];
    let [r, g, b] = PALETTE[section % PALETTE.len()];
    Color { r, g, b, a: 1.0 }
}

/// `foxglove.FrameTransform`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameTransform {
    /// Time of the transform.
    pub timestamp: Time,
    /// Parent frame name.
    pub parent_frame_id: String,
    /// Child frame name.
    pub child_frame_id: String,
    /// Translation of the child origin in the parent frame (metres).
    pub translation: Vector3,
    /// Rotation of the child frame in the parent frame.
    pub rotation: Quaternion,
}

/// `foxglove.FrameTransforms`.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct FrameTransforms {
    /// The transforms.
    pub transforms: Vec<FrameTransform>,
}

impl FrameTransforms {
    /// Appends one transform.
    pub fn push(&mut self, timestamp_ns: u64, parent: &str, child: &str, pose: &Pose) {
        self.transforms.push(FrameTransform {
            timestamp: Time::from_ns(timestamp_ns),
            parent_frame_id: parent.to_owned(),
            child_frame_id: child.to_owned(),
            translation: pose.translation_m.into(),
            rotation: pose.rotation_xyzw.into(),
        });
    }

    /// One transform per section end, each from `base_frame` to `section_i`; `poses[i]` is the
    /// pose of section `i`'s distal end in the base frame (e.g. octarm-kin's
    /// `forward::section_end_poses`). At most 16 sections are used.
    #[must_use]
    pub fn section_ends_from_base(timestamp_ns: u64, base_frame: &str, poses: &[Pose]) -> Self {
        let mut out = Self::default();
        for (pose, child) in poses.iter().zip(SECTION_FRAMES) {
            out.push(timestamp_ns, base_frame, child, pose);
        }
        out
    }

    /// Chained transforms `base_frame → section_0 → section_1 → …`; `relative[i]` is section
    /// `i`'s end pose in the frame of the previous section's end (the base for `i = 0`).
    #[must_use]
    pub fn section_ends_chained(timestamp_ns: u64, base_frame: &str, relative: &[Pose]) -> Self {
        let mut out = Self::default();
        let mut parent = base_frame;
        for (pose, child) in relative.iter().zip(SECTION_FRAMES) {
            out.push(timestamp_ns, parent, child, pose);
            parent = child;
        }
        out
    }

    /// Appends the JSON encoding to `out`.
    ///
    /// # Errors
    /// Only on a serialiser failure (none expected for these types).
    pub fn write_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        serde_json::to_writer(out, self)
    }
}

/// `foxglove.LineType`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineType {
    /// Connected segments 0-1, 1-2, …
    LineStrip = 0,
    /// Closed polygon.
    LineLoop = 1,
    /// Separate segments 0-1, 2-3, …
    LineList = 2,
}

impl Serialize for LineType {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

/// `foxglove.Pose` (message form of [`Pose`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseMsg {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl From<Pose> for PoseMsg {
    fn from(p: Pose) -> Self {
        Self {
            position: p.translation_m.into(),
            orientation: p.rotation_xyzw.into(),
        }
    }
}

/// `foxglove.LinePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinePrimitive {
    /// Drawing primitive.
    #[serde(rename = "type")]
    pub line_type: LineType,
    /// Origin of the points in the entity's frame.
    pub pose: PoseMsg,
    /// Line thickness (metres unless `scale_invariant`).
    pub thickness: f64,
    /// Thickness in screen pixels (true) or world units (false).
    pub scale_invariant: bool,
    /// The points.
    pub points: Vec<Point3>,
    /// Colour of the whole line.
    pub color: Color,
    /// Per-point colours (empty: use `color`).
    pub colors: Vec<Color>,
    /// Indices into `points` (empty: no indexing).
    pub indices: Vec<u32>,
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// An always-empty primitive array (the primitive kinds octarm does not draw).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Unused;

impl Serialize for Unused {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        s.serialize_seq(Some(0))?.end()
    }
}

/// `foxglove.SceneEntity` (with line primitives only).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntity {
    /// Time of the entity.
    pub timestamp: Time,
    /// Frame the primitives are given in.
    pub frame_id: String,
    /// Entity id; an entity replaces any earlier one with the same id on the topic.
    pub id: String,
    /// Time after which it disappears (zero: until replaced).
    pub lifetime: Time,
    /// Follow `frame_id` as it moves (true) or stay fixed in the fixed frame (false).
    pub frame_locked: bool,
    /// User metadata.
    pub metadata: Vec<KeyValuePair>,
    /// Unused (always empty).
    pub arrows: Unused,
    /// Unused (always empty).
    pub cubes: Unused,
    /// Unused (always empty).
    pub spheres: Unused,
    /// Unused (always empty).
    pub cylinders: Unused,
    /// Line primitives.
    pub lines: Vec<LinePrimitive>,
    /// Unused (always empty).
    pub triangles: Unused,
    /// Unused (always empty).
    pub texts: Unused,
    /// Unused (always empty).
    pub models: Unused,
}

/// `foxglove.SceneEntityDeletion`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SceneEntityDeletion {
    /// Only entities older than this are deleted.
    pub timestamp: Time,
    /// 0 = the entity with `id`, 1 = all entities on the topic.
    #[serde(rename = "type")]
    pub deletion_type: u8,
    /// The entity id for `deletion_type` 0.
    pub id: String,
}

/// `foxglove.SceneUpdate`.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct SceneUpdate {
    /// Deletions.
    pub deletions: Vec<SceneEntityDeletion>,
    /// Entities to add or replace.
    pub entities: Vec<SceneEntity>,
}

impl SceneUpdate {
    /// One entity `entity_id` in `frame_id` drawing the backbone: one line strip per section in
    /// [`section_color`]`(i)`, `thickness_m` wide. `sections[i]` are the backbone points of
    /// section `i`, base to tip, in metres (include the section's start point so the strips
    /// join). Non-finite coordinates are written as JSON `null` by serde_json; pass finite
    /// points.
    #[must_use]
    pub fn backbone<I>(
        timestamp_ns: u64,
        frame_id: &str,
        entity_id: &str,
        sections: I,
        thickness_m: f64,
    ) -> Self
    where
        I: IntoIterator,
        I::Item: AsRef<[[f64; 3]]>,
    {
        let lines = sections
            .into_iter()
            .enumerate()
            .map(|(i, pts)| LinePrimitive {
                line_type: LineType::LineStrip,
                pose: Pose::IDENTITY.into(),
                thickness: thickness_m,
                scale_invariant: false,
                points: pts.as_ref().iter().map(|&p| p.into()).collect(),
                color: section_color(i),
                colors: Vec::new(),
                indices: Vec::new(),
            })
            .collect();
        Self {
            deletions: Vec::new(),
            entities: vec![SceneEntity {
                timestamp: Time::from_ns(timestamp_ns),
                frame_id: frame_id.to_owned(),
                id: entity_id.to_owned(),
                lifetime: Time::default(),
                frame_locked: true,
                metadata: Vec::new(),
                arrows: Unused,
                cubes: Unused,
                spheres: Unused,
                cylinders: Unused,
                lines,
                triangles: Unused,
                texts: Unused,
                models: Unused,
            }],
        }
    }

    /// Appends the JSON encoding to `out`.
    ///
    /// # Errors
    /// Only on a serialiser failure (none expected for these types).
    pub fn write_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        serde_json::to_writer(out, self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    /// A small structural JSON-schema check: every key of `v` must be a declared property of
    /// the schema with a matching JSON type, recursively (objects, arrays, `oneOf` consts).
    fn conforms(v: &Value, schema: &Value, at: &str) -> Result<(), String> {
        if let Some(one_of) = schema.get("oneOf").and_then(Value::as_array) {
            return if one_of.iter().any(|c| c.get("const") == Some(v)) {
                Ok(())
            } else {
                Err(format!("{at}: {v} matches no oneOf const"))
            };
        }
        let ty = schema.get("type").and_then(Value::as_str);
        let ok = match ty {
            Some("object") => v.is_object(),
            Some("array") => v.is_array(),
            Some("number") => v.is_number(),
            Some("integer") => v.is_u64() || v.is_i64(),
            Some("string") => v.is_string(),
            Some("boolean") => v.is_boolean(),
            _ => return Err(format!("{at}: schema has no type")),
        };
        if !ok {
            return Err(format!("{at}: {v} is not {ty:?}"));
        }
        if let Some(min) = schema.get("minimum").and_then(Value::as_f64)
            && v.as_f64().is_some_and(|x| x < min)
        {
            return Err(format!("{at}: {v} below minimum"));
        }
        if let Some(max) = schema.get("maximum").and_then(Value::as_f64)
            && v.as_f64().is_some_and(|x| x > max)
        {
            return Err(format!("{at}: {v} above maximum"));
        }
        if let (Some(obj), Some(props)) = (v.as_object(), schema.get("properties")) {
            for (k, child) in obj {
                let sub = props
                    .get(k)
                    .ok_or_else(|| format!("{at}.{k}: not in the schema"))?;
                conforms(child, sub, &format!("{at}.{k}"))?;
            }
        }
        if let (Some(arr), Some(items)) = (v.as_array(), schema.get("items")) {
            for (i, child) in arr.iter().enumerate() {
                conforms(child, items, &format!("{at}[{i}]"))?;
            }
        }
        Ok(())
    }

    fn schema(w: WellKnown) -> Value {
        serde_json::from_str(w.json_schema()).expect("schema is JSON")
    }

    #[test]
    fn schemas_are_json_with_matching_titles() {
        for w in [WellKnown::FrameTransforms, WellKnown::SceneUpdate] {
            assert_eq!(schema(w)["title"], w.name());
        }
    }

    #[test]
    fn checker_rejects_unknown_fields_and_wrong_types() {
        let s = schema(WellKnown::FrameTransforms);
        let bad_key = serde_json::json!({"transforms": [{"parent": "base"}]});
        assert!(conforms(&bad_key, &s, "$").is_err());
        let bad_type = serde_json::json!({"transforms": [{"parent_frame_id": 3}]});
        assert!(conforms(&bad_type, &s, "$").is_err());
        let bad_nsec = serde_json::json!({"transforms": [{"timestamp": {"sec": 1, "nsec": 1_000_000_000u64}}]});
        assert!(conforms(&bad_nsec, &s, "$").is_err());
    }

    #[test]
    fn frame_transforms_conform_and_name_frames() {
        let poses = [
            Pose {
                translation_m: [0.0, 0.0, 0.2],
                rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
            },
            Pose {
                translation_m: [0.05, 0.0, 0.38],
                rotation_xyzw: [0.0, 0.2588, 0.0, 0.9659],
            },
        ];
        let ft = FrameTransforms::section_ends_from_base(1_500_000_000_123, BASE_FRAME, &poses);
        let mut buf = Vec::new();
        ft.write_json(&mut buf).expect("encodes");
        let v: Value = serde_json::from_slice(&buf).expect("JSON");
        conforms(&v, &schema(WellKnown::FrameTransforms), "$").expect("conforms");
        let t = &v["transforms"];
        assert_eq!(t.as_array().map(Vec::len), Some(2));
        assert_eq!(t[0]["parent_frame_id"], "base");
        assert_eq!(t[1]["child_frame_id"], "section_1");
        assert_eq!(t[1]["translation"]["x"], 0.05);
        assert_eq!(t[1]["rotation"]["w"], 0.9659);
        assert_eq!(t[0]["timestamp"]["sec"], 1500);
        assert_eq!(t[0]["timestamp"]["nsec"], 123);

        let chained = FrameTransforms::section_ends_chained(0, BASE_FRAME, &poses);
        assert_eq!(chained.transforms[0].parent_frame_id, "base");
        assert_eq!(chained.transforms[1].parent_frame_id, "section_0");
        assert_eq!(chained.transforms[1].child_frame_id, "section_1");
    }

    #[test]
    fn more_than_sixteen_sections_are_cut_at_sixteen() {
        let poses = [Pose::IDENTITY; 20];
        let ft = FrameTransforms::section_ends_from_base(0, BASE_FRAME, &poses);
        assert_eq!(ft.transforms.len(), 16);
        assert_eq!(ft.transforms[15].child_frame_id, "section_15");
    }

    #[test]
    fn backbone_scene_conforms_with_a_colour_per_section() {
        let s0: Vec<[f64; 3]> = (0..5).map(|i| [0.0, 0.0, 0.05 * f64::from(i)]).collect();
        let s1: Vec<[f64; 3]> = (4..9)
            .map(|i| [0.01 * f64::from(i - 4), 0.0, 0.05 * f64::from(i)])
            .collect();
        let su = SceneUpdate::backbone(2_000_000_000, BASE_FRAME, "backbone", [&s0, &s1], 0.01);
        let mut buf = Vec::new();
        su.write_json(&mut buf).expect("encodes");
        let v: Value = serde_json::from_slice(&buf).expect("JSON");
        conforms(&v, &schema(WellKnown::SceneUpdate), "$").expect("conforms");
        let e = &v["entities"][0];
        assert_eq!(e["frame_id"], "base");
        assert_eq!(e["id"], "backbone");
        assert_eq!(e["arrows"], serde_json::json!([]));
        let lines = e["lines"].as_array().expect("lines");
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0]["type"], 0);
        assert_eq!(lines[0]["points"].as_array().map(Vec::len), Some(5));
        assert_eq!(lines[1]["points"][0]["z"], 0.2);
        assert_ne!(lines[0]["color"], lines[1]["color"]);
    }

    #[test]
    fn palette_colours_are_distinct_and_valid() {
        for i in 0..8 {
            let c = section_color(i);
            for x in [c.r, c.g, c.b, c.a] {
                assert!((0.0..=1.0).contains(&x));
            }
            for j in 0..i {
                assert_ne!(section_color(j), c);
            }
        }
    }

    #[test]
    fn time_splits_ns() {
        assert_eq!(
            Time::from_ns(3_999_999_999),
            Time {
                sec: 3,
                nsec: 999_999_999
            }
        );
    }
}
