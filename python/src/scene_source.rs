//! [`SceneSource`]: the scene a Python call names — a scene file's path, TOML text, or a table
//! (a Python dict, handed over as JSON) — read by the scene file's own loader, so that a scene
//! is validated by the same rules with the same messages whichever way it came.

use std::path::{Path, PathBuf};

use pyrolight::scene::{SceneFile, SceneFlags};
use pyrolight::Error;

/// Where a scene's text comes from.
pub enum SceneSource {
    /// A scene file: relative paths in it resolve against its folder.
    Path(PathBuf),
    /// Scene text (TOML): relative paths resolve against the current directory.
    Toml(String),
    /// A table as JSON text (what the Python package makes of a dict): as `Toml`.
    Json(String),
}

/// The name messages give a scene that is not a file.
const TEXT_NAME: &str = "<scene text>";
const TABLE_NAME: &str = "<scene dict>";

impl SceneSource {
    /// `kind` is `path`, `toml` or `json` (the Python package decides which).
    pub fn new(kind: &str, value: String) -> Result<Self, Error> {
        match kind {
            "path" => Ok(SceneSource::Path(PathBuf::from(value))),
            "toml" => Ok(SceneSource::Toml(value)),
            "json" => Ok(SceneSource::Json(value)),
            _ => Err(Error::Internal(format!("unknown scene kind '{kind}'"))),
        }
    }

    /// The path messages and input checks name the scene by: the file, or a placeholder.
    pub fn path(&self) -> PathBuf {
        match self {
            SceneSource::Path(p) => p.clone(),
            SceneSource::Toml(_) => PathBuf::from(TEXT_NAME),
            SceneSource::Json(_) => PathBuf::from(TABLE_NAME),
        }
    }

    /// The scene with `overrides` (`key=value`, as `--set` takes them) and `flags` applied, then
    /// validated.
    pub fn load(&self, overrides: &[String], flags: &SceneFlags) -> Result<SceneFile, Error> {
        match self {
            SceneSource::Path(p) => SceneFile::load_with_flags(p, overrides, flags),
            SceneSource::Toml(text) => SceneFile::parse_with_flags(text, Path::new(TEXT_NAME), overrides, flags),
            SceneSource::Json(json) => {
                let fail = |detail: String| Error::Scene { path: TABLE_NAME.into(), detail };
                let table: toml::Table = serde_json::from_str(json).map_err(|e| fail(e.to_string()))?;
                let text = toml::to_string(&table).map_err(|e| fail(e.to_string()))?;
                SceneFile::parse_with_flags(&text, Path::new(TABLE_NAME), overrides, flags)
            }
        }
    }
}
