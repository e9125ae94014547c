//! The crate's errors as the Python package's exceptions: one class per CLI exit code
//! (`pyrolight.SceneError` for exit 4, …), defined in `pyrolight/__init__.py` with the code as
//! `code`, so that a script and a shell see the same failure by the same number.

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyrolight::error::exit_code;
use pyrolight::Error;

use crate::py_observer::Stopped;

/// The exception class of the package for an exit code.
fn class_name(code: i32) -> &'static str {
    match code {
        exit_code::USAGE => "UsageError",
        exit_code::INPUT => "InputError",
        exit_code::SCENE => "SceneError",
        exit_code::OUTPUT => "OutputError",
        exit_code::REFUSED => "RefusedError",
        exit_code::OVERFLOW => "RenderOverflowError",
        exit_code::FRAMES_FAILED => "FramesFailedError",
        _ => "InternalError",
    }
}

/// `e` as the package's exception of its exit code, its message the CLI's.
pub fn to_py(e: Error) -> PyErr {
    let message = e.to_string();
    let name = class_name(e.exit_code());
    Python::attach(|py| {
        let class = py.import("pyrolight").and_then(|m| m.getattr(name));
        match class {
            Ok(class) => match class.call1((message.clone(),)) {
                Ok(instance) => PyErr::from_value(instance),
                Err(err) => err,
            },
            // Only when the extension is imported without its package.
            Err(_) => PyRuntimeError::new_err(format!("{name}: {message}")),
        }
    })
}

/// What stopped a job as the exception to raise.
pub fn stopped_to_py(s: Stopped) -> PyErr {
    match s {
        Stopped::Failed(e) => to_py(e),
        Stopped::Python(e) => e,
    }
}
