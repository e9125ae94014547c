//! `pyrolight._native`: the extension module under the Python package `pyrolight`
//! (`python/pyrolight/__init__.py`, which turns its bytes into numpy arrays and its JSON into
//! dicts). Each function is one CLI command on the library's own code paths — the scene read by
//! the scene file's loader, frames planned by the batch, images written by the batch's writer —
//! so that a script gets the CLI's images bit for bit and its errors by the same exit codes.
//! Long work runs with the GIL released ([`py_observer::run_detached`]).

mod error_map;
mod grid_arrays;
mod lit_frame_handle;
mod py_observer;
mod rendered_image;
mod scene_source;

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyBytes;
use pyrolight::batch::{plan_frames, ShotPlan, ShotRequest};
use pyrolight::cli::bake::{bake_scene, BakeArgs};
use pyrolight::cli::lights_args::LightsArgs;
use pyrolight::cli::render::{render_scene, RenderArgs};
use pyrolight::cli::{run_flags, thread_pool, FarmArgs};
use pyrolight::output::RgbImage;
use pyrolight::render::{render_frame, RenderedFrame};
use pyrolight::scene::{Method, SceneFile, SceneFlags};
use pyrolight::vdb::CacheFile;
use pyrolight::Error;

use error_map::{stopped_to_py, to_py};
use py_observer::{run_detached, PyObserver};
use rendered_image::RenderedImage;
use scene_source::SceneSource;

/// `render.method` from its name (`lgh`, `reference`, `pathtrace`, `manylight`).
fn method_named(name: &str) -> Result<Method, Error> {
    serde_json::from_value(serde_json::Value::String(name.to_string()))
        .map_err(|_| Error::Usage(format!("method '{name}': expected lgh, reference, pathtrace or manylight")))
}

/// Plans one frame of `base` as `pyrolight render [--frames N]` does: the frame's scene (cache
/// and camera of frame `frame`) and the thread pool its work runs on.
pub(crate) fn plan_one(
    base: &mut SceneFile,
    frame: Option<i64>,
    observer: &PyObserver,
) -> Result<(SceneFile, rayon::ThreadPool), Error> {
    if frame.is_some() {
        // The outputs are named at `write`; a pattern here lets the frame's paths expand.
        base.output.path = "pyrolight.{frame:04}.exr".into();
        base.output.png = None;
    }
    let pool = thread_pool(base)?;
    let spec = frame.map(|f| f.to_string());
    let request = ShotRequest { frames: spec.as_deref(), shot_frames: None, frame_offset: None, skip_existing: false };
    let ShotPlan { scenes, .. } = plan_frames(request, base, &[], &pool, observer, &mut |_| {})?;
    for w in base.warnings() {
        pyrolight::render::Observer::warning(observer, &w);
    }
    let scene = scenes.into_iter().next().ok_or_else(|| Error::Internal("no frame was planned".into()))?;
    Ok((scene, pool))
}

/// Plans and renders one frame of `base`: the frame's scene and the rendered frame.
fn render_one(
    base: &mut SceneFile,
    frame: Option<i64>,
    observer: &PyObserver,
) -> Result<(SceneFile, RenderedFrame), Error> {
    let (scene, pool) = plan_one(base, frame, observer)?;
    let rendered = pool.install(|| render_frame(&scene, observer))?;
    Ok((scene, rendered))
}

/// Renders one frame (see the package's `render`).
#[pyfunction]
#[pyo3(signature = (kind, scene, *, frame=None, overrides=Vec::new(), method=None, threads=None, force=false, progress=None, grids=Vec::new()))]
#[allow(clippy::too_many_arguments)]
fn render(
    py: Python<'_>,
    kind: &str,
    scene: String,
    frame: Option<i64>,
    overrides: Vec<String>,
    method: Option<String>,
    threads: Option<usize>,
    force: bool,
    progress: Option<Py<PyAny>>,
    grids: Vec<grid_arrays::GridArray<'_>>,
) -> PyResult<RenderedImage> {
    let source = SceneSource::new(kind, scene).map_err(to_py)?;
    let memory = grid_arrays::memory_source(&grids, "<grids>").map_err(to_py)?;
    let method = method.as_deref().map(method_named).transpose().map_err(to_py)?;
    let flags = SceneFlags { method, ..run_flags(threads, force) };
    let observer = PyObserver::new(progress);
    let (scene, rendered) = run_detached(py, &observer, || {
        let mut base = source.load(&overrides, &flags)?;
        base.memory_grids = memory;
        render_one(&mut base, frame, &observer)
    })
    .map_err(stopped_to_py)?;
    Ok(RenderedImage::new(scene, rendered, observer.take_warnings()))
}

/// Renders frames to EXR and PNG as a batch (see the package's `render_frames`); returns the
/// warnings.
#[pyfunction]
#[pyo3(signature = (kind, scene, output, *, frames=None, shot_frames=None, frame_offset=None, skip_existing=false, stats=None, overrides=Vec::new(), method=None, threads=None, force=false, progress=None))]
#[allow(clippy::too_many_arguments)]
fn render_frames(
    py: Python<'_>,
    kind: &str,
    scene: String,
    output: String,
    frames: Option<String>,
    shot_frames: Option<String>,
    frame_offset: Option<i64>,
    skip_existing: bool,
    stats: Option<String>,
    overrides: Vec<String>,
    method: Option<String>,
    threads: Option<usize>,
    force: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<Vec<String>> {
    let source = SceneSource::new(kind, scene).map_err(to_py)?;
    let method = method.as_deref().map(method_named).transpose().map_err(to_py)?;
    let flags = SceneFlags { method, ..run_flags(threads, force) };
    let farm = farm_args(frames, shot_frames, frame_offset, skip_existing, stats);
    let args = RenderArgs {
        scene: PathBuf::new(),
        set: Vec::new(),
        output: Some(PathBuf::from(output)),
        res: None,
        spp: None,
        threads,
        method: None,
        placement: None,
        farm,
        force,
    };
    let observer = PyObserver::new(progress);
    run_detached(py, &observer, || {
        let base = source.load(&overrides, &flags)?;
        render_scene(&args, base, &observer)
    })
    .map_err(stopped_to_py)?;
    Ok(observer.take_warnings())
}

/// The farm flags of a Python batch (progress and the per-frame lines are the caller's).
fn farm_args(
    frames: Option<String>,
    shot_frames: Option<String>,
    frame_offset: Option<i64>,
    skip_existing: bool,
    stats: Option<String>,
) -> FarmArgs {
    FarmArgs {
        frames,
        shot_frames,
        frame_offset,
        skip_existing,
        stats: stats.map(PathBuf::from),
        progress: Some("none".into()),
        quiet: true,
    }
}

/// Bakes frames to VDB (see the package's `bake`); returns the warnings.
#[pyfunction]
#[pyo3(signature = (kind, scene, output, *, frames=None, shot_frames=None, frame_offset=None, skip_existing=false, stats=None, overrides=Vec::new(), half=false, threads=None, force=false, progress=None))]
#[allow(clippy::too_many_arguments)]
fn bake(
    py: Python<'_>,
    kind: &str,
    scene: String,
    output: String,
    frames: Option<String>,
    shot_frames: Option<String>,
    frame_offset: Option<i64>,
    skip_existing: bool,
    stats: Option<String>,
    overrides: Vec<String>,
    half: bool,
    threads: Option<usize>,
    force: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<Vec<String>> {
    let source = SceneSource::new(kind, scene).map_err(to_py)?;
    let farm = farm_args(frames, shot_frames, frame_offset, skip_existing, stats);
    let args =
        BakeArgs { scene: PathBuf::new(), output: PathBuf::from(output), set: overrides, half, threads, force, farm };
    let observer = PyObserver::new(progress);
    run_detached(py, &observer, || {
        let base = source.load(&args.set, &run_flags(threads, force))?;
        bake_scene(&args, base, &observer)
    })
    .map_err(stopped_to_py)?;
    Ok(observer.take_warnings())
}

/// Writes the fire as a UsdLux light rig and its JSON (see the package's `light_rig`).
#[pyfunction]
#[pyo3(signature = (kind, scene, usd, *, frames=None, max_lights=256, shadowed=false, overrides=Vec::new(), threads=None))]
#[allow(clippy::too_many_arguments)]
fn light_rig(
    py: Python<'_>,
    kind: &str,
    scene: String,
    usd: String,
    frames: Option<String>,
    max_lights: usize,
    shadowed: bool,
    overrides: Vec<String>,
    threads: Option<usize>,
) -> PyResult<Vec<String>> {
    let source = SceneSource::new(kind, scene).map_err(to_py)?;
    let usd = PathBuf::from(usd);
    let args = LightsArgs {
        file: source.path(),
        alpha: None,
        top_level: None,
        grids: Vec::new(),
        blackbody: None,
        intensity: None,
        shadows: false,
        density_scale: None,
        map_from_level: None,
        json: true,
        usd: Some(usd.clone()),
        frames,
        max_lights,
        shadowed,
    };
    let observer = PyObserver::new(None);
    run_detached(py, &observer, || {
        let scene = source.load(&overrides, &run_flags(threads, false))?;
        thread_pool(&scene)?.install(|| pyrolight::cli::light_rig::run(&args, &scene, &usd))
    })
    .map_err(stopped_to_py)?;
    Ok(observer.take_warnings())
}

/// `pyrolight info --json` of `paths`: the grid rows as JSON.
#[pyfunction]
#[pyo3(signature = (paths, voxel_centers="auto"))]
fn info(py: Python<'_>, paths: Vec<String>, voxel_centers: &str) -> PyResult<String> {
    let centers = serde_json::from_value(serde_json::Value::String(voxel_centers.to_string()))
        .map_err(|_| to_py(Error::Usage(format!("voxel_centers '{voxel_centers}': expected auto, index or cell"))))?;
    py.detach(|| {
        let mut rows = Vec::new();
        for p in &paths {
            rows.extend(pyrolight::cli::info::describe(&CacheFile::new(p), centers)?);
        }
        serde_json::to_string(&rows).map_err(|e| Error::Internal(e.to_string()))
    })
    .map_err(to_py)
}

/// `pyrolight compare --json REFERENCE IMAGES…`: the rows as JSON.
#[pyfunction]
fn compare(py: Python<'_>, reference: String, images: Vec<String>) -> PyResult<String> {
    let images: Vec<PathBuf> = images.into_iter().map(PathBuf::from).collect();
    py.detach(|| {
        let rows = pyrolight::cli::compare::compare_files(reference.as_ref(), &images)?;
        serde_json::to_string(&rows).map_err(|e| Error::Internal(e.to_string()))
    })
    .map_err(to_py)
}

/// An EXR's RGB (its first RGBA layer) as `(width, height, float32 bytes)`, top row first.
#[pyfunction]
fn read_exr<'py>(py: Python<'py>, path: String) -> PyResult<(usize, usize, Bound<'py, PyBytes>)> {
    let image = py
        .detach(|| RgbImage::read_exr(path.as_ref()))
        .map_err(|detail| to_py(Error::Image { path: path.clone(), detail }))?;
    let bytes: Vec<u8> = image.pixels.iter().flatten().flat_map(|v| v.to_ne_bytes()).collect();
    Ok((image.width, image.height, PyBytes::new(py, &bytes)))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<RenderedImage>()?;
    m.add_class::<lit_frame_handle::LitFrameHandle>()?;
    m.add_function(wrap_pyfunction!(lit_frame_handle::light_frame, m)?)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(render_frames, m)?)?;
    m.add_function(wrap_pyfunction!(bake, m)?)?;
    m.add_function(wrap_pyfunction!(light_rig, m)?)?;
    m.add_function(wrap_pyfunction!(info, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(read_exr, m)?)?;
    m.add_function(wrap_pyfunction!(grid_arrays::read_grids, m)?)?;
    Ok(())
}
