//! [`FrameImage`]: the rendered planes of a frame (row-major, top row first).

use glam::Vec3;

#[derive(Debug, Clone, PartialEq)]
pub struct FrameImage {
    pub width: u32,
    pub height: u32,
    /// Linear RGB (over the background) and alpha = 1 − transmittance.
    pub beauty: Vec<[f32; 4]>,
    /// Emission reaching the camera (AOV).
    pub emission: Vec<[f32; 3]>,
    /// Single scattering reaching the camera (AOV).
    pub scattering: Vec<[f32; 3]>,
    /// Multiple scattering (orders ≥ 2) reaching the camera (AOV).
    pub multiple_scattering: Vec<[f32; 3]>,
    /// Distance at which the transmittance falls below ½ (+∞ where it never does).
    pub depth: Vec<f32>,
    /// Screen-space motion (pixels per frame, x right, y up: Nuke's forward vectors) of what
    /// each pixel sees, when asked for (`output.motion_vectors`).
    pub motion: Option<Vec<[f32; 2]>>,
    /// The surfaces' AOVs, when the scene has surfaces (`[[surface]]`).
    pub surfaces: Option<SurfacePlanes>,
    /// Per pixel its deep samples `[R, G, B, A, Z, ZBack]`, front to back
    /// (`output.deep_samples`).
    pub deep: Option<Vec<Vec<[f32; 6]>>>,
}

/// The AOVs of the scene's surfaces, per pixel (0 where no surface is seen; the shadow
/// catcher 1).
#[derive(Debug, Clone, PartialEq)]
pub struct SurfacePlanes {
    /// The radiance the surfaces reflect, unattenuated by the smoke in front (`surface`).
    pub surface: Vec<[f32; 3]>,
    /// The fire's irradiance on them, shadowed by the smoke (`fire_light`).
    pub fire_light: Vec<[f32; 3]>,
    /// Shadowed over unshadowed irradiance (`shadow_catcher`).
    pub shadow_catcher: Vec<[f32; 3]>,
}

impl SurfacePlanes {
    pub fn new(n: usize) -> Self {
        SurfacePlanes { surface: vec![[0.0; 3]; n], fire_light: vec![[0.0; 3]; n], shadow_catcher: vec![[1.0; 3]; n] }
    }
}

impl FrameImage {
    pub fn new(width: u32, height: u32) -> Self {
        let n = (width * height) as usize;
        FrameImage {
            width,
            height,
            beauty: vec![[0.0; 4]; n],
            emission: vec![[0.0; 3]; n],
            scattering: vec![[0.0; 3]; n],
            multiple_scattering: vec![[0.0; 3]; n],
            depth: vec![f32::INFINITY; n],
            motion: None,
            surfaces: None,
            deep: None,
        }
    }

    pub fn rgb(&self) -> Vec<[f32; 3]> {
        self.beauty.iter().map(|p| [p[0], p[1], p[2]]).collect()
    }

    /// Relative RMSE of the beauty RGB against a reference: sqrt(Σ|a − b|²) / sqrt(Σ|b|²).
    pub fn relative_rmse(&self, reference: &FrameImage) -> f32 {
        let (mut num, mut den) = (0.0f64, 0.0f64);
        for (a, b) in self.beauty.iter().zip(&reference.beauty) {
            let (va, vb) = (Vec3::new(a[0], a[1], a[2]), Vec3::new(b[0], b[1], b[2]));
            num += (va - vb).length_squared() as f64;
            den += vb.length_squared() as f64;
        }
        (num / den.max(1e-30)).sqrt() as f32
    }
}
