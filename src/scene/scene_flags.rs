//! [`SceneFlags`]: the command line's typed settings of scene keys (`--res`, `--spp`,
//! `--method`, `--placement`, `--threads`, `--force`), which win over the scene file and over
//! its `--set` overrides.

use std::path::Path;

use super::{Method, Placement, SceneFile};
use crate::error::Error;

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
    /// The flags as `key=value` assignments, in the order the scene loader applies them after
    /// the `--set`s: each value is read, validated and, when bad, named "(from --set)" as a
    /// `--set` of the same key would be.
    pub fn assignments(&self) -> Vec<String> {
        let mut o = Vec::new();
        let mut set = |key: &str, value: toml::Value| o.push(format!("{key}={value}"));
        if let Some([w, h]) = self.resolution {
            set(
                "camera.resolution",
                toml::Value::Array(vec![toml::Value::Integer(w.into()), toml::Value::Integer(h.into())]),
            );
        }
        if let Some(n) = self.spp {
            set("render.spp", toml::Value::Integer(n.into()));
        }
        if let Some(m) = self.method {
            set("render.method", toml::Value::try_from(m).expect("a name"));
        }
        if let Some(p) = self.placement {
            set("lighting.placement", toml::Value::try_from(p).expect("a name"));
        }
        if let Some(n) = self.threads {
            set("render.threads", toml::Value::Integer(n as i64));
        }
        if self.lift_limits {
            set("render.memory_limit", toml::Value::Integer(0));
            set("render.time_limit", toml::Value::Integer(0));
        }
        o
    }

    /// Sets the keys the flags give in `scene` (a scene the loader has read and validated
    /// without them; [`assignments`](Self::assignments) is what the loader applies).
    pub fn apply(&self, scene: &mut SceneFile) {
        if let Some(r) = self.resolution {
            scene.camera.resolution = r;
        }
        if let Some(n) = self.spp {
            scene.render.spp = n;
        }
        if let Some(m) = self.method {
            scene.render.method = m;
        }
        if let Some(p) = self.placement {
            scene.lighting.placement = p;
        }
        if let Some(n) = self.threads {
            scene.render.threads = n;
        }
        if self.lift_limits {
            scene.render.memory_limit = Some(0.0);
            scene.render.time_limit = 0.0;
        }
    }
}

impl SceneFile {
    /// [`SceneFile::load`] with the `--set` overrides `sets` and then `flags`.
    pub fn load_with_flags(path: &Path, sets: &[String], flags: &SceneFlags) -> Result<Self, Error> {
        SceneFile::load(path, &[sets, &flags.assignments()].concat())
    }

    /// [`SceneFile::parse`] with the `--set` overrides `sets` and then `flags`.
    pub fn parse_with_flags(text: &str, path: &Path, sets: &[String], flags: &SceneFlags) -> Result<Self, Error> {
        SceneFile::parse(text, path, &[sets, &flags.assignments()].concat())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "[volume]\npath = \"x.vdb\"\n";

    /// The assignments are the ones the command line wrote before, in the same order.
    #[test]
    fn flags_are_the_assignments_they_were() {
        let all = SceneFlags {
            resolution: Some([64, 48]),
            spp: Some(16),
            method: Some(Method::Manylight),
            placement: Some(Placement::Sample),
            threads: Some(2),
            lift_limits: true,
        };
        assert_eq!(
            all.assignments(),
            [
                "camera.resolution=[64, 48]",
                "render.spp=16",
                "render.method=\"manylight\"",
                "lighting.placement=\"sample\"",
                "render.threads=2",
                "render.memory_limit=0",
                "render.time_limit=0",
            ]
        );
        assert!(SceneFlags::default().assignments().is_empty());
        // Applied to the scene they give what the loader gives with them.
        let path = Path::new("s.toml");
        let mut applied = SceneFile::parse(MINIMAL, path, &[]).unwrap();
        all.apply(&mut applied);
        assert_eq!(applied, SceneFile::parse_with_flags(MINIMAL, path, &[], &all).unwrap());
    }

    /// Flags win over the file and `--set`, and a bad value is named as a `--set` one is.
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
        assert_eq!(e.to_string(), "scene s.toml: render.spp: 0 must be ≥ 1 (from --set)");
    }
}
