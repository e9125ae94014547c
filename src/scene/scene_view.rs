//! Views of a lit frame: the frame's scene with overrides on the keys that change only what the
//! camera sees ([`SceneFile::view`]), for a frame lit once and rendered from many cameras
//! (`render::render_views`). A key that would change the light (the volume, the lighting, the
//! method, the motion blur, the surfaces) is refused: the view would reuse a lighting that no
//! longer matches it.

use super::scene_file::SceneFile;
use crate::error::Error;

/// The keys a view may set: the camera's, the film's samples and background, the outputs'.
/// Motion vectors are not among them (the velocity is loaded only for a frame that asks).
const VIEW_KEYS: &[&str] = &[
    "camera.",
    "render.spp",
    "render.seed",
    "render.adaptive_threshold",
    "render.background",
    "output.path",
    "output.png",
    "output.exposure",
    "output.half",
    "output.compression",
    "output.aovs",
    "output.deep_samples",
];

/// Whether `key` (`camera.fov`, `render.spp`, …) is one a view may set.
pub fn is_view_key(key: &str) -> bool {
    VIEW_KEYS.iter().any(|k| if k.ends_with('.') { key.starts_with(k) } else { key == *k })
}

impl SceneFile {
    /// This scene seen as `overrides` (`key=value`, as `--set`) say, which may only set
    /// [view keys](is_view_key): the scene written as a scene file, overridden and read back
    /// (validated by the same rules), with what is not a key (its paths, frame, camera file,
    /// shot levels) kept.
    pub fn view(&self, overrides: &[String]) -> Result<SceneFile, Error> {
        for o in overrides {
            let key = o.split_once('=').map_or(o.as_str(), |(k, _)| k).trim();
            if !is_view_key(key) {
                return Err(Error::Usage(format!(
                    "'{key}' changes the frame's light, which a view reuses: a view sets only the camera (camera.*), \
                     render.spp, seed, adaptive_threshold, background and the output keys; light the frame again for it"
                )));
            }
        }
        let text = toml::to_string(self).map_err(|e| Error::Internal(format!("the scene as TOML: {e}")))?;
        let mut view = SceneFile::parse(&text, &self.source, overrides)?;
        view.base_dir = self.base_dir.clone();
        view.frame = self.frame;
        view.cache_frame = self.cache_frame;
        view.memory_grids = self.memory_grids.clone();
        view.lighting.shot_fire_level = self.lighting.shot_fire_level;
        view.lighting.shot_fire_depth = self.lighting.shot_fire_depth;
        if self.camera_track.is_some() {
            view.camera_track = self.camera_track.clone();
        }
        Ok(view)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_view_sets_camera_and_film_keys_and_refuses_the_light() {
        let scene = SceneFile::parse("[volume]\npath = \"x.vdb\"\n", std::path::Path::new("s.toml"), &[]).unwrap();
        let view = scene.view(&["camera.fov=20".into(), "render.spp=3".into()]).unwrap();
        assert_eq!((view.camera.fov, view.render.spp), (Some(20.0), 3));
        assert_eq!(view.volume, scene.volume);
        assert_eq!(scene.view(&[]).unwrap(), scene);
        for key in ["volume.density_scale=2", "lighting.bounces=0", "render.method=\"reference\"", "render.step=2"] {
            let e = scene.view(&[key.into()]).unwrap_err();
            assert!(matches!(e, Error::Usage(_)) && e.to_string().contains("light"), "{key}: {e}");
        }
        assert!(scene.view(&["camera.fov=-1".into()]).is_err());
    }
}
