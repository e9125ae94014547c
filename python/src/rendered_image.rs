//! [`RenderedImage`]: a rendered frame held for Python — its planes as float32 bytes (the
//! package makes them H×W×C numpy arrays, top row first), its stats as JSON, and `write`, which
//! writes the EXR, PNG and deep EXR exactly as `pyrolight render` writes them.

use std::path::Path;

use pyo3::prelude::*;
use pyo3::types::PyBytes;
use pyrolight::batch::{rendered_outputs, write_rendered};
use pyrolight::output::check_outputs;
use pyrolight::render::RenderedFrame;
use pyrolight::scene::SceneFile;
use pyrolight::Error;

use crate::error_map::to_py;

#[pyclass(module = "pyrolight._native", frozen)]
pub struct RenderedImage {
    /// The frame's scene as rendered (every setting; its output paths are set at `write`).
    scene: SceneFile,
    frame: RenderedFrame,
    warnings: Vec<String>,
}

impl RenderedImage {
    pub fn new(scene: SceneFile, frame: RenderedFrame, warnings: Vec<String>) -> Self {
        RenderedImage { scene, frame, warnings }
    }
}

/// A plane's values as native-endian float32 bytes.
fn bytes_of<const C: usize>(plane: &[[f32; C]]) -> Vec<u8> {
    plane.iter().flatten().flat_map(|v| v.to_ne_bytes()).collect()
}

#[pymethods]
impl RenderedImage {
    #[getter]
    fn width(&self) -> u32 {
        self.frame.image.width
    }
    #[getter]
    fn height(&self) -> u32 {
        self.frame.image.height
    }
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }

    /// Every plane as `(name, channels, float32 bytes)`, in the EXR's layer order: `beauty`
    /// (RGBA), `emission`, `scattering`, `multiple_scattering` (RGB), `depth` (1), then
    /// `motion` (2) and the surfaces' `surface`, `fire_light`, `shadow_catcher` where the
    /// frame has them.
    fn planes<'py>(&self, py: Python<'py>) -> Vec<(String, usize, Bound<'py, PyBytes>)> {
        let img = &self.frame.image;
        let depth: Vec<[f32; 1]> = img.depth.iter().map(|&d| [d]).collect();
        let mut planes: Vec<(&str, usize, Vec<u8>)> = vec![
            ("beauty", 4, bytes_of(&img.beauty)),
            ("emission", 3, bytes_of(&img.emission)),
            ("scattering", 3, bytes_of(&img.scattering)),
            ("multiple_scattering", 3, bytes_of(&img.multiple_scattering)),
            ("depth", 1, bytes_of(&depth)),
        ];
        if let Some(m) = &img.motion {
            planes.push(("motion", 2, bytes_of(m)));
        }
        if let Some(s) = &img.surfaces {
            planes.push(("surface", 3, bytes_of(&s.surface)));
            planes.push(("fire_light", 3, bytes_of(&s.fire_light)));
            planes.push(("shadow_catcher", 3, bytes_of(&s.shadow_catcher)));
        }
        planes.into_iter().map(|(n, c, b)| (n.to_string(), c, PyBytes::new(py, &b))).collect()
    }

    /// The frame's stats as JSON: stage seconds, lights, cache voxels, the cache and frame, and
    /// every setting as rendered (the scene as a scene file would write it).
    fn stats_json(&self) -> PyResult<String> {
        let f = &self.frame;
        let stats = serde_json::json!({
            "timings": f.timings,
            "lights": f.lights,
            "cache_voxels": f.cache_voxels,
            "cache": f.file.path.display().to_string(),
            "frame": self.scene.frame.or(f.file.frame),
            "width": f.image.width,
            "height": f.image.height,
            "scene": self.scene.recorded_toml(),
        });
        serde_json::to_string(&stats).map_err(|e| to_py(Error::Internal(e.to_string())))
    }

    /// Writes the EXR at `path` and the preview at `png` (`None`: beside the EXR, `""`: none),
    /// and the deep EXR where the scene asks for one, as `pyrolight render -o path` does: each
    /// staged and renamed when all are complete; none may replace an input of the frame.
    #[pyo3(signature = (path, png=None))]
    fn write(&self, py: Python<'_>, path: String, png: Option<String>) -> PyResult<()> {
        let mut scene = self.scene.clone();
        let absolute = |p: &str| std::path::absolute(p).unwrap_or_else(|_| Path::new(p).to_path_buf());
        scene.output.path = absolute(&path).display().to_string();
        scene.output.png = png.map(|p| if p.is_empty() { p } else { absolute(&p).display().to_string() });
        let outputs = rendered_outputs(&scene);
        let frame = self.frame.clone();
        py.detach(|| {
            check_outputs(&outputs, &scene.input_files())?;
            write_rendered(&scene, frame).map(|_| ())
        })
        .map_err(to_py)
    }
}
