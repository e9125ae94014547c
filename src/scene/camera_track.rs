//! [`CameraTrack`]: per-frame camera values from a small JSON file a host application writes
//! (`camera.file`). Format:
//!
//! ```json
//! { "frames": [
//!     { "frame": 1001, "position": [2, -3.5, 1.5], "look_at": [2, 2, 1.5], "fov": 40 },
//!     { "frame": 1002, "position": [2.1, -3.4, 1.5], "rotation": [90, 0, 1.5],
//!       "focal_length": 50, "aperture": 36 } ] }
//! ```
//!
//! Each entry gives `frame` (integer) and `position` (world), then either `look_at` (with an
//! optional `up`) or `rotation` (Euler degrees about X, then Y, then Z, the convention of
//! `volume.transform`, of a camera that looks down its local −Z with +Y up, as Blender's and
//! Houdini's cameras do), and optionally `fov` (horizontal degrees) or `focal_length` and
//! `aperture` (mm). What an entry leaves out comes from the scene's `[camera]`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};
use serde::Deserialize;

use super::CameraSettings;

/// One frame of a camera file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraKey {
    pub frame: i64,
    pub position: [f64; 3],
    pub look_at: Option<[f64; 3]>,
    pub up: Option<[f64; 3]>,
    /// Degrees: X, then Y, then Z.
    pub rotation: Option<[f64; 3]>,
    pub fov: Option<f32>,
    pub focal_length: Option<f32>,
    pub aperture: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    frames: Vec<CameraKey>,
}

/// A camera file, by frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraTrack {
    pub path: PathBuf,
    keys: BTreeMap<i64, CameraKey>,
}

impl CameraTrack {
    /// Reads and checks a camera file: JSON errors with line and column, a frame given twice,
    /// an entry with both `look_at` and `rotation` (or neither), or `up` with `rotation`.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read: {e}"))?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self, String> {
        let file: CameraFile = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let mut keys = BTreeMap::new();
        for k in file.frames {
            let f = k.frame;
            match (k.look_at.is_some(), k.rotation.is_some()) {
                (true, true) => return Err(format!("frame {f}: give look_at or rotation, not both")),
                (false, false) => return Err(format!("frame {f}: needs look_at or rotation")),
                _ => {}
            }
            if k.rotation.is_some() && k.up.is_some() {
                return Err(format!("frame {f}: up goes with look_at (rotation sets the up direction)"));
            }
            if k.fov.is_some() && k.focal_length.is_some() {
                return Err(format!("frame {f}: give fov or focal_length, not both"));
            }
            if keys.insert(f, k).is_some() {
                return Err(format!("frame {f} is given twice"));
            }
        }
        if keys.is_empty() {
            return Err("no frames".into());
        }
        Ok(CameraTrack { path: path.to_path_buf(), keys })
    }

    /// The frames the file covers, in order.
    pub fn frames(&self) -> impl Iterator<Item = i64> + '_ {
        self.keys.keys().copied()
    }

    /// The camera of `frame`: `base` with the file's values of that frame, or an error naming
    /// the frame and the range the file covers.
    pub fn camera(&self, frame: i64, base: &CameraSettings) -> Result<CameraSettings, String> {
        let Some(k) = self.keys.get(&frame) else {
            let (first, last) = (self.keys.keys().next().unwrap(), self.keys.keys().next_back().unwrap());
            return Err(format!("has no frame {frame} (it has {} frames, {first} to {last})", self.keys.len()));
        };
        let f32s = |v: [f64; 3]| v.map(|x| x as f32);
        let mut c = base.clone();
        c.position = f32s(k.position);
        if let Some(l) = k.look_at {
            c.look_at = f32s(l);
            if let Some(u) = k.up {
                c.up = f32s(u);
            }
        }
        if let Some([rx, ry, rz]) = k.rotation {
            let r = DMat3::from_rotation_z(rz.to_radians())
                * DMat3::from_rotation_y(ry.to_radians())
                * DMat3::from_rotation_x(rx.to_radians());
            c.look_at = f32s((DVec3::from(k.position) + r * DVec3::NEG_Z).to_array());
            c.up = f32s((r * DVec3::Y).to_array());
        }
        if k.fov.is_some() || k.focal_length.is_some() {
            c.fov = k.fov;
            c.focal_length = k.focal_length;
        }
        if let Some(a) = k.aperture {
            c.aperture = a;
        }
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_looks_down_minus_z_and_leaves_unset_values() {
        // Blender's camera with rotation (90, 0, 0) looks along +Y with +Z up.
        let t = CameraTrack::parse(
            r#"{"frames": [{"frame": 3, "position": [1, 2, 3], "rotation": [90, 0, 0], "focal_length": 50},
                           {"frame": 4, "position": [0, 0, 0], "look_at": [0, 1, 0]}]}"#,
            Path::new("c.json"),
        )
        .unwrap();
        let base = CameraSettings { fov: Some(30.0), ..Default::default() };
        let c = t.camera(3, &base).unwrap();
        let fwd = glam::Vec3::from(c.look_at) - glam::Vec3::from(c.position);
        assert!((fwd - glam::Vec3::Y).length() < 1e-6 && (glam::Vec3::from(c.up) - glam::Vec3::Z).length() < 1e-6);
        assert_eq!((c.fov, c.focal_length, c.resolution), (None, Some(50.0), base.resolution));
        let c4 = t.camera(4, &base).unwrap();
        assert_eq!((c4.fov, c4.up), (Some(30.0), base.up));
        let e = t.camera(5, &base).unwrap_err();
        assert!(e.contains("no frame 5") && e.contains("3 to 4"), "{e}");
        assert_eq!(t.frames().collect::<Vec<_>>(), vec![3, 4]);
    }

    #[test]
    fn malformed_files_say_why() {
        let bad = |text: &str| CameraTrack::parse(text, Path::new("c.json")).unwrap_err();
        assert!(bad(r#"{"frames": [{"frame": 1, "position": [0,0,0]}]}"#).contains("needs look_at or rotation"));
        let both = r#"{"frames": [{"frame": 1, "position": [0,0,0], "look_at": [0,1,0], "rotation": [0,0,0]}]}"#;
        assert!(bad(both).contains("not both"));
        let twice = r#"{"frames": [{"frame": 1, "position": [0,0,0], "look_at": [0,1,0]},
                                   {"frame": 1, "position": [0,0,0], "look_at": [0,1,0]}]}"#;
        assert!(bad(twice).contains("frame 1 is given twice"));
        let e = bad("{\"frames\": [\n{\"frame\": 1, \"position\": [0,0,0], \"lookat\": [0,1,0]}]}");
        assert!(e.contains("lookat") && e.contains("line 2"), "{e}");
        assert!(bad(r#"{"frames": []}"#).contains("no frames"));
    }
}
