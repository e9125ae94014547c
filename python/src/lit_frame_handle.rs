//! [`LitFrameHandle`]: a frame lit once and kept for Python (the package's `Frame`). A worker
//! thread of its own loads and lights the frame (`render_views`: hierarchy, shadows,
//! illumination cache, passes) and then renders views of it on request, in march time, until
//! the handle is dropped; the lit frame borrows its grids and plan, so it lives on that thread's
//! stack rather than in the handle. Requests are served one at a time.

use std::panic::AssertUnwindSafe;
use std::sync::{mpsc, Arc};

use pyo3::prelude::*;
use pyrolight::cli::run_flags;
use pyrolight::render::{render_views, RenderedFrame, StageTimings, ViewRenderer};
use pyrolight::scene::SceneFile;
use pyrolight::Error;

use crate::error_map::{stopped_to_py, to_py};
use crate::py_observer::{settle, wait_for, Outcome, PyObserver};
use crate::rendered_image::RenderedImage;
use crate::scene_source::SceneSource;

/// One view to render: its scene, who hears of its progress, where its frame goes.
struct ViewRequest {
    scene: SceneFile,
    observer: Arc<PyObserver>,
    reply: mpsc::Sender<Outcome<RenderedFrame>>,
}

#[pyclass(module = "pyrolight._native", frozen)]
pub struct LitFrameHandle {
    /// The frame's scene as lit (views are made from it).
    scene: SceneFile,
    requests: mpsc::Sender<ViewRequest>,
    /// The lighting's stage times (JSON) and its warnings.
    timings: String,
    warnings: Vec<String>,
}

/// Serves view requests with `view` until every sender is gone. A view that unwinds (cancelled,
/// or a bug) answers its request and leaves the lit frame as it was.
fn serve(view: &ViewRenderer<'_>, requests: mpsc::Receiver<ViewRequest>) {
    for r in requests {
        let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| view(&r.scene, &*r.observer)));
        let _ = r.reply.send(outcome);
    }
}

/// Lights a frame on a new worker thread (see the package's `Frame`).
#[pyfunction]
#[pyo3(signature = (kind, scene, *, frame=None, overrides=Vec::new(), threads=None, force=false, progress=None, grids=Vec::new()))]
#[allow(clippy::too_many_arguments)]
pub fn light_frame(
    py: Python<'_>,
    kind: &str,
    scene: String,
    frame: Option<i64>,
    overrides: Vec<String>,
    threads: Option<usize>,
    force: bool,
    progress: Option<Py<PyAny>>,
    grids: Vec<crate::grid_arrays::GridArray<'_>>,
) -> PyResult<LitFrameHandle> {
    let source = SceneSource::new(kind, scene).map_err(to_py)?;
    let memory = crate::grid_arrays::memory_source(&grids, "<grids>").map_err(to_py)?;
    let flags = run_flags(threads, force);
    let observer = Arc::new(PyObserver::new(progress));
    let (ready_tx, ready_rx) = mpsc::channel::<Outcome<(SceneFile, StageTimings)>>();
    let (requests, request_rx) = mpsc::channel::<ViewRequest>();
    let worker_observer = observer.clone();
    let worker = move || {
        let lit = ready_tx.clone();
        let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| -> Result<(), Error> {
            let observer = &*worker_observer;
            let mut base = source.load(&overrides, &flags)?;
            base.memory_grids = memory;
            let (scene, pool) = crate::plan_one(&mut base, frame, observer)?;
            pool.install(|| {
                render_views(&scene, observer, |view, timings| {
                    let _ = lit.send(Ok(Ok((scene.clone(), timings.clone()))));
                    serve(view, request_rx);
                })
            })
        }));
        // A frame that could not be lit says why (once lit, the sender above was used).
        match outcome {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                let _ = ready_tx.send(Ok(Err(e)));
            }
            Err(panic) => {
                let _ = ready_tx.send(Err(panic));
            }
        }
    };
    std::thread::Builder::new()
        .name("pyrolight frame".into())
        .spawn(worker)
        .map_err(|e| to_py(Error::Internal(format!("cannot start the frame's thread: {e}"))))?;
    let waiting = observer.clone();
    let (interrupt, outcome) = py.detach(move || wait_for(&waiting, &ready_rx));
    let (scene, timings) = settle(&observer, interrupt, outcome).map_err(stopped_to_py)?;
    let timings = serde_json::to_string(&timings).map_err(|e| to_py(Error::Internal(e.to_string())))?;
    Ok(LitFrameHandle { scene, requests, timings, warnings: observer.take_warnings() })
}

#[pymethods]
impl LitFrameHandle {
    /// The lighting's stage times as JSON (load, lights, hierarchy, shadows, illumination,
    /// multiple scattering).
    fn timings_json(&self) -> String {
        self.timings.clone()
    }
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }

    /// Renders the frame seen as `overrides` (view keys only, `SceneFile::view`) say.
    #[pyo3(signature = (overrides=Vec::new(), progress=None))]
    fn render(&self, py: Python<'_>, overrides: Vec<String>, progress: Option<Py<PyAny>>) -> PyResult<RenderedImage> {
        let view = self.scene.view(&overrides).map_err(to_py)?;
        let observer = Arc::new(PyObserver::new(progress));
        let (reply, done) = mpsc::channel();
        let request = ViewRequest { scene: view.clone(), observer: observer.clone(), reply };
        self.requests.send(request).map_err(|_| to_py(Error::Internal("the frame's thread has stopped".into())))?;
        let waiting = observer.clone();
        let (interrupt, outcome) = py.detach(move || wait_for(&waiting, &done));
        let frame = settle(&observer, interrupt, outcome).map_err(stopped_to_py)?;
        Ok(RenderedImage::new(view, frame, observer.take_warnings()))
    }
}
