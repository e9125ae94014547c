//! [`SceneFile::validate`]: the ranges, required keys and combinations serde cannot check. Each
//! failure is an [`Invalid`] that names its key, so that the loader can point at the key's line
//! in the scene file (or at the `--set` override that gave it).

use std::fmt;

use super::SceneFile;
use crate::error::{shown, shown3, zero_note};
use crate::lgh::MAX_TOP_LEVEL;

/// The longest camera march step a scene may ask for, in voxels: a march of 64-voxel steps
/// samples a 128³ cache twice along a ray.
pub const MAX_STEP_VOXELS: f32 = 64.0;

/// A scene value out of range: the dotted key it is about (`render.spp`) and the whole message,
/// which starts with that key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Invalid {
    pub key: String,
    pub message: String,
}

impl fmt::Display for Invalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Invalid {}

/// The largest `lighting.bounces` (each pass is a hierarchy of its own).
pub const MAX_BOUNCES: u32 = 1024;

/// The largest `render.max_bounces`: thick white smoke passes its light on through tens of
/// thousands of orders (a path's cost follows the orders it takes, not this cap).
pub const MAX_PATH_BOUNCES: u32 = 65536;

/// `key: why`.
fn invalid(key: &str, why: impl fmt::Display) -> Invalid {
    Invalid { key: key.to_string(), message: format!("{key}: {why}") }
}

/// Err naming `key` unless `ok`.
fn check(ok: bool, key: &str, why: impl FnOnce() -> String) -> Result<(), Invalid> {
    if ok {
        Ok(())
    } else {
        Err(invalid(key, why()))
    }
}

fn finite3(v: [f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The `[camera]` checks (also run on every frame of a camera file).
pub(super) fn validate_camera(c: &super::CameraSettings) -> Result<(), Invalid> {
    check(c.resolution.iter().all(|&r| (1..=16384).contains(&r)), "camera.resolution", || {
        format!("{:?} must be 1…16384 on each axis", c.resolution)
    })?;
    check(c.aperture.is_finite() && c.aperture > 0.0, "camera.aperture", || {
        format!("{} must be > 0 (mm)", shown(c.aperture))
    })?;
    if let Some(fl) = c.focal_length {
        check(fl.is_finite() && fl > 0.0, "camera.focal_length", || format!("{} must be > 0 (mm)", shown(fl)))?;
    }
    let fov = c.horizontal_fov();
    let fov_key = if c.fov.is_none() && c.focal_length.is_some() { "camera.focal_length" } else { "camera.fov" };
    check(fov > 0.0 && fov < 179.0, fov_key, || format!("a field of view of {fov}° must be in (0, 179)"))?;
    check(c.pixel_aspect.is_finite() && c.pixel_aspect > 0.0, "camera.pixel_aspect", || {
        format!("{} must be > 0", shown(c.pixel_aspect))
    })?;
    for (key, v) in [("camera.position", c.position), ("camera.look_at", c.look_at), ("camera.up", c.up)] {
        check(finite3(v), key, || format!("{} must be finite", shown3(&v)))?;
    }
    let fwd = glam::Vec3::from(c.look_at) - glam::Vec3::from(c.position);
    check(fwd.length() > 0.0, "camera.look_at", || "must differ from camera.position".into())?;
    check(fwd.cross(glam::Vec3::from(c.up)).length() >= 1e-6 * fwd.length(), "camera.up", || {
        format!("{} must not lie along the view direction (look_at − position){}", shown3(&c.up), zero_note(&c.up))
    })?;

    Ok(())
}

impl SceneFile {
    /// Settings that are valid but that the chosen method ignores, judged once per scene (a
    /// batch says each once, not once per frame): `lighting.bounces` with `manylight`, or with
    /// `lgh` at `lighting.placement = "sample"`.
    pub fn warnings(&self) -> Vec<String> {
        use super::{Method, Placement};
        let l = &self.lighting;
        let scatters = self.smoke_scatters();
        let mut out = Vec::new();
        if l.bounces > 0 && scatters {
            match (self.render.method, l.placement) {
                (Method::Manylight, _) => out.push(
                    "render.method = \"manylight\" renders single scattering; lighting.bounces is ignored".to_string(),
                ),
                (Method::Lgh, Placement::Sample) => out.push(
                    "lighting.bounces needs lighting.placement = \"cache\"; rendered with single scattering \
                     (render.method = \"pathtrace\" renders any number of orders)"
                        .to_string(),
                ),
                _ => {}
            }
        }
        if !self.surface.is_empty() && matches!(self.render.method, Method::Pathtrace | Method::Manylight) {
            out.push(format!(
                "render.method = \"{}\" does not render surfaces: the {} [[surface]] plane(s) are left out",
                format!("{:?}", self.render.method).to_lowercase(),
                self.surface.len()
            ));
        }
        if self.output.deep_samples > 0 && !matches!(self.render.method, Method::Lgh | Method::Reference) {
            out.push(format!(
                "output.deep_samples: render.method = \"{}\" writes no deep EXR",
                format!("{:?}", self.render.method).to_lowercase()
            ));
        }
        if let Some(name) = &self.volume.emission.scatter_grid {
            if scatters {
                out.push(format!(
                    "volume.emission.scatter_grid '{name}' adds baked scattered light while lighting.scattering is on: \
                     the smoke's light is counted twice (set lighting.scattering = false to render a bake)"
                ));
            }
        }
        out
    }

    /// Checks values serde cannot: ranges, required keys and combinations. The error names the
    /// key (the first bad one, in the order of the README's table).
    pub fn validate(&self) -> Result<(), Invalid> {
        check(!self.volume.path.is_empty(), "volume.path", || "required (the VDB cache to render)".into())?;
        let paths = [("volume.path", Some(&self.volume.path)), ("output.path", Some(&self.output.path))];
        for (key, path) in paths.into_iter().chain([("output.png", self.output.png.as_ref())]) {
            if let Some(problem) = path.and_then(|p| super::frame_pattern_problem(p)) {
                return Err(invalid(key, problem));
            }
        }
        validate_camera(&self.camera)?;
        self.validate_volume()?;
        self.validate_surfaces()?;
        self.validate_motion_blur()?;
        self.validate_lighting()?;
        self.validate_shadows()?;
        self.validate_render()?;
        self.validate_output()
    }

    /// The `[volume]` table's checks: its transform, density scale, albedo, g, emission and
    /// velocity.
    fn validate_volume(&self) -> Result<(), Invalid> {
        let v = &self.volume;
        v.transform.validate().map_err(|(key, why)| invalid(&format!("volume.transform.{key}"), why))?;
        check(v.density_scale >= 0.0 && v.density_scale.is_finite(), "volume.density_scale", || {
            format!("{} must be ≥ 0", shown(v.density_scale))
        })?;
        check(v.albedo.iter().all(|a| (0.0..=1.0).contains(a)), "volume.albedo", || {
            format!("{} must be within [0, 1]", shown3(&v.albedo))
        })?;
        check(v.g > -1.0 && v.g < 1.0, "volume.g", || format!("{} must be in (−1, 1)", shown(v.g)))?;
        v.emission.validate().map_err(|(key, why)| invalid(&format!("volume.emission.{key}"), why))?;
        if let Some(scale) = v.velocity_scale {
            check(scale.is_finite(), "volume.velocity_scale", || format!("{} must be finite", shown(scale)))?;
        }
        check(
            v.velocity_outlier_threshold >= 0.0 && v.velocity_outlier_threshold.is_finite(),
            "volume.velocity_outlier_threshold",
            || format!("{} must be ≥ 0 (0 = none)", shown(v.velocity_outlier_threshold)),
        )?;
        Ok(())
    }

    /// The surfaces' keys (`lighting.surface_*`, with `output.deep_samples` among them in the
    /// README's order) and every `[[surface]]` plane.
    fn validate_surfaces(&self) -> Result<(), Invalid> {
        check((1..=64).contains(&self.lighting.surface_stride), "lighting.surface_stride", || {
            format!("{} must be within 1..=64 (pixels)", self.lighting.surface_stride)
        })?;
        check(self.output.deep_samples <= 1024, "output.deep_samples", || {
            format!("{} must be at most 1024 (samples per pixel; 0 = no deep EXR)", self.output.deep_samples)
        })?;
        let near = self.lighting.surface_near_shadow;
        check(near.is_finite() && (0.0..=64.0).contains(&near), "lighting.surface_near_shadow", || {
            format!("{} must be within [0, 64] (level spacings)", shown(near))
        })?;
        let sa = self.lighting.surface_alpha;
        check(sa >= 1.0 && sa.is_finite(), "lighting.surface_alpha", || format!("{} must be ≥ 1", shown(sa)))?;
        for (i, surface) in self.surface.iter().enumerate() {
            surface.validate().map_err(|(field, why)| invalid(&format!("surface[{i}].{field}"), why))?;
        }
        Ok(())
    }

    /// The `[motion_blur]` table's checks: the shutter and the frame rate.
    fn validate_motion_blur(&self) -> Result<(), Invalid> {
        let mb = &self.motion_blur;
        check(mb.shutter >= 0.0 && mb.shutter.is_finite(), "motion_blur.shutter", || {
            format!("{} must be ≥ 0 (frames the shutter is open)", shown(mb.shutter))
        })?;
        check(mb.fps > 0.0 && mb.fps.is_finite(), "motion_blur.fps", || {
            format!("{} must be > 0 (frames per second)", shown(mb.fps))
        })?;
        Ok(())
    }

    /// The `[lighting]` table's checks, but for its shadows.
    fn validate_lighting(&self) -> Result<(), Invalid> {
        let l = &self.lighting;
        check(l.alpha >= 1.0 && l.alpha.is_finite(), "lighting.alpha", || format!("{} must be ≥ 1", shown(l.alpha)))?;
        check((0.0..1.0).contains(&l.merge_dim), "lighting.merge_dim", || {
            format!("{} must be ≥ 0 and < 1 (a fraction of the level's brightest light)", shown(l.merge_dim))
        })?;
        check(l.lattice >= 0.0 && l.lattice.is_finite(), "lighting.lattice", || {
            format!("{} must be ≥ 0 (a fraction of each level's spacing; 0 = every voxel)", shown(l.lattice))
        })?;
        check(l.top_lattice > 0.0 && l.top_lattice <= 1.0, "lighting.top_lattice", || {
            format!(
                "{} must be > 0 and ≤ 1 (the lattice of the fire's top level and those above, relative to lighting.lattice)",
                shown(l.top_lattice)
            )
        })?;
        check(l.refine_depth >= 0.0 && l.refine_depth.is_finite(), "lighting.refine_depth", || {
            format!("{} must be ≥ 0 (an optical depth across one voxel; 0 = off)", shown(l.refine_depth))
        })?;
        check(l.lattice_ms >= 0.0 && l.lattice_ms.is_finite(), "lighting.lattice_ms", || {
            format!("{} must be ≥ 0 (a fraction of each level's spacing; 0 = every voxel)", shown(l.lattice_ms))
        })?;
        check(l.bounces <= MAX_BOUNCES as usize, "lighting.bounces", || {
            format!("{} must be ≤ {MAX_BOUNCES} (scattering orders − 1)", l.bounces)
        })?;
        check(l.levels >= 1, "lighting.levels", || format!("{} must be ≥ 1 (levels that light the medium)", l.levels))?;
        check(l.l_min_ms <= MAX_TOP_LEVEL, "lighting.l_min_ms", || {
            format!("{} is above the limit of {MAX_TOP_LEVEL} levels", l.l_min_ms)
        })?;
        if let Some(top) = l.top_level {
            check(top <= MAX_TOP_LEVEL, "lighting.top_level", || {
                format!("{top} is above the limit of {MAX_TOP_LEVEL} levels")
            })?;
            check(l.l_min <= top, "lighting.l_min", || format!("{} is above lighting.top_level ({top})", l.l_min))?;
        }
        Ok(())
    }

    /// The `[lighting.shadows]` table's checks.
    fn validate_shadows(&self) -> Result<(), Invalid> {
        let s = &self.lighting.shadows;
        check(s.map_resolution >= 1, "lighting.shadows.map_resolution", || {
            format!("{} must be ≥ 1 (texels)", s.map_resolution)
        })?;
        check(s.depth_samples >= 2, "lighting.shadows.depth_samples", || format!("{} must be ≥ 2", s.depth_samples))?;
        check(s.map_narrowing >= 0.0 && s.map_narrowing.is_finite(), "lighting.shadows.map_narrowing", || {
            format!("{} must be ≥ 0", shown(s.map_narrowing))
        })?;
        check(s.step_factor > 0.0 && s.step_factor.is_finite(), "lighting.shadows.step_factor", || {
            format!("{} must be > 0", shown(s.step_factor))
        })?;
        Ok(())
    }

    /// The `[render]` table's checks.
    fn validate_render(&self) -> Result<(), Invalid> {
        let r = &self.render;
        check(r.step > 0.0 && r.step.is_finite(), "render.step", || format!("{} must be > 0 (voxels)", shown(r.step)))?;
        check(r.adaptive_threshold >= 0.0 && r.adaptive_threshold.is_finite(), "render.adaptive_threshold", || {
            format!("{} must be ≥ 0 (a fraction of the pixel's mean; 0 = off)", shown(r.adaptive_threshold))
        })?;
        check(r.footprint >= 0.0 && r.footprint <= MAX_STEP_VOXELS, "render.footprint", || {
            format!("{} must be ≥ 0 and ≤ {MAX_STEP_VOXELS} (pixels)", shown(r.footprint))
        })?;
        check(r.footprint_bias.abs() <= 8.0, "render.footprint_bias", || {
            format!("{} must be in [-8, 8] (levels)", shown(r.footprint_bias))
        })?;
        check(r.step <= MAX_STEP_VOXELS, "render.step", || {
            format!("{} must be ≤ {MAX_STEP_VOXELS} (voxels: a longer step skips the volume's detail)", shown(r.step))
        })?;
        check(r.spp >= 1, "render.spp", || format!("{} must be ≥ 1", r.spp))?;
        check(r.max_bounces <= MAX_PATH_BOUNCES, "render.max_bounces", || {
            format!("{} must be ≤ {MAX_PATH_BOUNCES} (scattering orders − 1)", r.max_bounces)
        })?;
        check(finite3(r.background) && r.background.iter().all(|&b| b >= 0.0), "render.background", || {
            format!("{} must be finite and ≥ 0 (linear RGB)", shown3(&r.background))
        })?;
        if let Some(m) = r.memory_limit {
            check(m >= 0.0 && m.is_finite(), "render.memory_limit", || {
                format!("{} must be ≥ 0 (GiB; 0 = none)", shown(m))
            })?;
        }
        check(r.time_limit >= 0.0 && r.time_limit.is_finite(), "render.time_limit", || {
            format!("{} must be ≥ 0 (hours; 0 = none)", shown(r.time_limit))
        })?;
        Ok(())
    }

    /// The `[output]` table's checks.
    fn validate_output(&self) -> Result<(), Invalid> {
        let o = &self.output;
        check(!o.path.is_empty(), "output.path", || "required".into())?;
        check(o.exposure.is_finite(), "output.exposure", || format!("{} must be finite (stops)", shown(o.exposure)))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> SceneFile {
        let mut s = SceneFile::default();
        s.volume.path = "x.vdb".into();
        s
    }

    /// The key `validate` names after `edit`.
    fn bad_key(edit: impl FnOnce(&mut SceneFile)) -> String {
        let mut s = scene();
        edit(&mut s);
        let e = s.validate().unwrap_err();
        assert!(e.message.starts_with(&e.key), "{e:?}");
        e.key
    }

    #[test]
    fn the_default_scene_is_valid() {
        assert_eq!(scene().validate(), Ok(()));
        let mut s = scene();
        s.lighting.top_level = Some(MAX_TOP_LEVEL);
        s.lighting.l_min = MAX_TOP_LEVEL;
        s.render.background = [0.0, 0.5, 2.0];
        s.render.max_bounces = MAX_PATH_BOUNCES;
        s.output.exposure = -3.0;
        s.camera.focal_length = Some(50.0);
        assert_eq!(s.validate(), Ok(()));
    }

    #[test]
    fn camera_keys_are_named_separately() {
        for fl in [0.0, -35.0, f32::NAN, f32::INFINITY] {
            let mut s = scene();
            s.camera.focal_length = Some(fl);
            let e = s.validate().unwrap_err();
            assert_eq!(e.key, "camera.focal_length", "{fl}");
            assert!(e.message.contains("must be > 0 (mm)"), "{e}");
        }
        // A focal length so short that the field of view reaches 179°.
        assert_eq!(bad_key(|s| s.camera.focal_length = Some(0.01)), "camera.focal_length");
        assert_eq!(bad_key(|s| s.camera.fov = Some(0.0)), "camera.fov");
        assert_eq!(bad_key(|s| s.camera.aperture = 0.0), "camera.aperture");
        assert_eq!(bad_key(|s| s.camera.aperture = f32::NAN), "camera.aperture");
        assert_eq!(bad_key(|s| s.camera.pixel_aspect = -1.0), "camera.pixel_aspect");
        assert_eq!(bad_key(|s| s.camera.pixel_aspect = f32::INFINITY), "camera.pixel_aspect");
        assert_eq!(bad_key(|s| s.camera.look_at = s.camera.position), "camera.look_at");
        assert_eq!(bad_key(|s| s.camera.up = [0.0, 1.0, 0.0]), "camera.up");
        assert_eq!(bad_key(|s| s.camera.position[1] = f32::NAN), "camera.position");
    }

    #[test]
    fn values_that_would_render_wrong_images_are_rejected() {
        assert_eq!(bad_key(|s| s.render.background = [0.1, -0.2, 0.0]), "render.background");
        assert_eq!(bad_key(|s| s.render.background = [f32::INFINITY, 0.0, 0.0]), "render.background");
        assert_eq!(bad_key(|s| s.render.memory_limit = Some(-1.0)), "render.memory_limit");
        assert_eq!(bad_key(|s| s.render.time_limit = f32::NAN), "render.time_limit");
        assert_eq!(bad_key(|s| s.output.exposure = f32::NAN), "output.exposure");
        assert_eq!(bad_key(|s| s.render.max_bounces = MAX_PATH_BOUNCES + 1), "render.max_bounces");
        assert_eq!(bad_key(|s| s.lighting.bounces = MAX_BOUNCES as usize + 1), "lighting.bounces");
        assert_eq!(bad_key(|s| s.lighting.l_min_ms = MAX_TOP_LEVEL + 1), "lighting.l_min_ms");
        assert_eq!(bad_key(|s| s.lighting.levels = 0), "lighting.levels");
        assert_eq!(bad_key(|s| s.render.step = 1000.0), "render.step");
        assert_eq!(bad_key(|s| s.render.footprint = -1.0), "render.footprint");
        assert_eq!(bad_key(|s| s.render.footprint = f32::NAN), "render.footprint");
        assert_eq!(bad_key(|s| s.render.footprint_bias = 9.0), "render.footprint_bias");
        assert_eq!(bad_key(|s| s.render.footprint_bias = f32::NAN), "render.footprint_bias");
        assert_eq!(bad_key(|s| s.output.path = "o.{frame:0999999999}.exr".into()), "output.path");
        assert_eq!(bad_key(|s| s.output.png = Some("o.{frame:x}.png".into())), "output.png");
        assert_eq!(bad_key(|s| s.volume.path = format!("c.{}.vdb", "#".repeat(300))), "volume.path");
        assert_eq!(bad_key(|s| s.lighting.lattice_ms = -1.0), "lighting.lattice_ms");
        assert_eq!(bad_key(|s| s.output.exposure = f32::NEG_INFINITY), "output.exposure");
        assert_eq!(bad_key(|s| s.volume.emission.intensity = 1e20), "volume.emission.intensity");
        assert_eq!(
            bad_key(|s| s.volume.emission.intensity_grid = Some("bogus".into())),
            "volume.emission.intensity_grid"
        );
        let linear = toml::from_str("mode = \"linear\"\nscale = -1.0").unwrap();
        assert_eq!(bad_key(|s| s.volume.emission.kelvin = linear), "volume.emission.kelvin.scale");
        assert_eq!(bad_key(|s| s.lighting.shadows.step_factor = f32::NAN), "lighting.shadows.step_factor");
        assert_eq!(bad_key(|s| s.lighting.shadows.depth_samples = 1), "lighting.shadows.depth_samples");
        assert_eq!(
            bad_key(|s| s.volume.transform.scale = crate::volume::Scale::Uniform(0.0)),
            "volume.transform.scale"
        );
    }

    #[test]
    fn hierarchy_levels_are_bounded() {
        let mut s = scene();
        s.lighting.top_level = Some(64);
        let e = s.validate().unwrap_err();
        assert_eq!(e.key, "lighting.top_level");
        assert!(e.message.contains("64") && e.message.contains(&MAX_TOP_LEVEL.to_string()), "{e}");
        assert_eq!(bad_key(|s| s.lighting.top_level = Some(MAX_TOP_LEVEL + 1)), "lighting.top_level");
        let mut s = scene();
        s.lighting.top_level = Some(3);
        s.lighting.l_min = 5;
        let e = s.validate().unwrap_err();
        assert_eq!(e.key, "lighting.l_min");
        assert!(e.message.contains('5') && e.message.contains('3'), "{e}");
        // With an automatic top level the render warns instead.
        s.lighting.top_level = None;
        assert_eq!(s.validate(), Ok(()));
    }
}
