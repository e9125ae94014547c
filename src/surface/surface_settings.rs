//! [`SurfaceSettings`]: one `[[surface]]` table of the scene (a plane's position, normal, albedo
//! and optional size), lowered into a [`Surface`](super::Surface).

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::error::{shown3, zero_note};

/// One `[[surface]]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceSettings {
    /// A point on the plane, world units (with `size`, its centre). Required.
    pub position: [f32; 3],
    /// The side that reflects (any length but 0; normalised). Required.
    pub normal: [f32; 3],
    /// Diffuse reflectance per RGB channel, in [0, 1]. Default 0.5.
    #[serde(default = "default_albedo")]
    pub albedo: [f32; 3],
    /// Optional bounds: edge lengths (world units) of a rectangle centred at `position`, along
    /// the plane's axes u and v ([`Surface::axes`](super::Surface::axes)). Default: unbounded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<[f32; 2]>,
}

fn default_albedo() -> [f32; 3] {
    [0.5; 3]
}

impl SurfaceSettings {
    /// Checks what serde cannot: `Err((field, why))`.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        if !finite(&self.position) {
            return Err(("position", format!("{} must be finite", shown3(&self.position))));
        }
        let n = Vec3::from(self.normal);
        if !(finite(&self.normal) && n.length() > 1e-12) {
            return Err((
                "normal",
                format!("{} must be a finite, non-zero vector{}", shown3(&self.normal), zero_note(&self.normal)),
            ));
        }
        if !self.albedo.iter().all(|a| (0.0..=1.0).contains(a)) {
            return Err(("albedo", format!("{} must be within [0, 1] per channel", shown3(&self.albedo))));
        }
        if let Some(s) = self.size {
            if !s.iter().all(|x| x.is_finite() && *x > 0.0) {
                return Err(("size", format!("{} must be two lengths > 0", shown3(&s))));
            }
        }
        Ok(())
    }
}
