//! [`SceneFlags`]: the command line's typed settings of scene keys (`--res`, `--spp`,
//! `--method`, `--placement`, `--threads`, `--force`), which win over the scene file and over
//! its `--set` overrides. They are applied to the parsed scene as values, not as `--set` text.

use super::{Method, Placement, SceneFile};

/// Scene keys the command line sets, each `None` (or false) when its flag is absent.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SceneFlags {
    /// `camera.resolution` (`--res WIDTHxHEIGHT`), pixels.
    pub resolution: Option<[u32; 2]>,
    /// `render.spp` (`--spp`).
    pub spp: Option<u32>,
    /// `render.method` (`--method`).
    pub method: Option<Method>,
    /// `lighting.placement` (`--placement`).
    pub placement: Option<Placement>,
    /// `render.threads` (`--threads`; 0: every core).
    pub threads: Option<usize>,
    /// `--force`: `render.memory_limit` and `render.time_limit` 0 (no limit).
    pub lift_limits: bool,
}

impl SceneFlags {
    /// Sets the keys the flags give in `scene` and returns them as `(key, flag)` pairs, so that
    /// a bad value is named by its flag (`(from --spp)`). The loader applies them after the
    /// `--set` overrides and before it validates ([`SceneFile::parse_with_flags`]).
    pub fn apply(&self, scene: &mut SceneFile) -> Vec<(&'static str, &'static str)> {
        let mut set = Vec::new();
        if let Some(r) = self.resolution {
            scene.camera.resolution = r;
            set.push(("camera.resolution", "--res"));
        }
        if let Some(n) = self.spp {
            scene.render.spp = n;
            set.push(("render.spp", "--spp"));
        }
        if let Some(m) = self.method {
            scene.render.method = m;
            set.push(("render.method", "--method"));
        }
        if let Some(p) = self.placement {
            scene.lighting.placement = p;
            set.push(("lighting.placement", "--placement"));
        }
        if let Some(n) = self.threads {
            scene.render.threads = n;
            set.push(("render.threads", "--threads"));
        }
        if self.lift_limits {
            scene.render.memory_limit = Some(0.0);
            scene.render.time_limit = 0.0;
            set.extend([("render.memory_limit", "--force"), ("render.time_limit", "--force")]);
        }
        set
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    const MINIMAL: &str = "[volume]\npath = \"x.vdb\"\n";

    /// Each flag gives the scene its `--set` of the same key gives.
    #[test]
    fn flags_set_what_their_keys_set() {
        let all = SceneFlags {
            resolution: Some([64, 48]),
            spp: Some(16),
            method: Some(Method::Manylight),
            placement: Some(Placement::Sample),
            threads: Some(2),
            lift_limits: true,
        };
        let sets: Vec<String> = [
            "camera.resolution=[64, 48]",
            "render.spp=16",
            "render.method=\"manylight\"",
            "lighting.placement=\"sample\"",
            "render.threads=2",
            "render.memory_limit=0",
            "render.time_limit=0",
        ]
        .map(String::from)
        .into();
        let path = Path::new("s.toml");
        let by_sets = SceneFile::parse(MINIMAL, path, &sets).unwrap();
        assert_eq!(SceneFile::parse_with_flags(MINIMAL, path, &[], &all).unwrap(), by_sets);
        assert_ne!(SceneFile::parse(MINIMAL, path, &[]).unwrap(), by_sets);
        let mut scene = SceneFile::parse(MINIMAL, path, &[]).unwrap();
        assert_eq!(all.apply(&mut scene).len(), sets.len());
        assert!(SceneFlags::default().apply(&mut scene).is_empty());
    }

    /// Flags win over the file and `--set`, and a bad value is named by its flag.
    #[test]
    fn flags_win_and_are_validated_as_overrides() {
        let text = format!("{MINIMAL}[render]\nspp = 0\nthreads = 3\n");
        let sets = vec!["render.spp=0".to_string(), "camera.resolution=[8, 6]".into()];
        let flags = SceneFlags { spp: Some(5), resolution: Some([64, 48]), lift_limits: true, ..Default::default() };
        let s = SceneFile::parse_with_flags(&text, Path::new("s.toml"), &sets, &flags).unwrap();
        assert_eq!((s.render.spp, s.camera.resolution, s.render.threads), (5, [64, 48], 3));
        assert_eq!((s.render.memory_limit, s.render.time_limit), (Some(0.0), 0.0));
        let zero = SceneFlags { spp: Some(0), ..Default::default() };
        let e = SceneFile::parse_with_flags(MINIMAL, Path::new("s.toml"), &[], &zero).unwrap_err();
        assert_eq!(e.exit_code(), crate::error::exit_code::SCENE);
        assert_eq!(e.to_string(), "scene s.toml: render.spp: 0 must be ≥ 1 (from --spp)");
        // A flag's value is validated, and named, even where the file's own value is fine.
        let e = SceneFile::parse_with_flags(&text, Path::new("s.toml"), &[], &zero).unwrap_err().to_string();
        assert!(e.ends_with("(from --spp)") && !e.contains("line"), "{e}");
    }
}
