//! The crate-wide error and the process exit codes (documented in the README).

use crate::vdb::VdbError;

/// A setting's value as an error message shows it: an infinity says where it came from (TOML
/// reads numbers beyond a 32-bit float's range, such as `1e300`, as infinite), so that
/// `memory_limit = 1e300` is not reported as "inf must be ≥ 0". Every validation of f32
/// settings (scene, emission, Kelvin mapping) formats its values through it.
pub fn shown(x: f32) -> String {
    if x.is_infinite() {
        format!("a number beyond ±{:.1e} (read as {x})", f32::MAX)
    } else {
        x.to_string()
    }
}

/// A vector setting as an error message shows it, each component through [`shown`].
pub fn shown3(v: &[f32]) -> String {
    let parts: Vec<String> = v.iter().map(|&x| shown(x)).collect();
    format!("[{}]", parts.join(", "))
}

/// What a message about a zero vector adds: TOML numbers below f32's smallest (`1e-300`) read
/// as 0, so that `[0, 0, 1e-300]` is not reported as zero without why.
pub fn zero_note(v: &[f32]) -> String {
    if v.iter().all(|&x| x == 0.0) {
        format!(" (numbers below ±{:.1e} read as 0 in 32-bit floats)", f32::MIN_POSITIVE)
    } else {
        String::new()
    }
}

/// A measured magnitude as a message shows it: as Rust prints it up to a million, in
/// scientific notation beyond (a velocity of 3e38 is not a 39-digit run).
pub fn shown_f64(x: f64) -> String {
    if x.abs() < 1e6 {
        x.to_string()
    } else {
        format!("{x:.3e}")
    }
}

/// Process exit codes. Stable: pipelines test them.
pub mod exit_code {
    /// Success.
    pub const OK: i32 = 0;
    /// An internal error (a bug): please report it.
    pub const INTERNAL: i32 = 1;
    /// Bad command line (clap's own code).
    pub const USAGE: i32 = 2;
    /// An input cache could not be used: missing, not a VDB, truncated or corrupt, a grid
    /// missing or of the wrong type, a non-linear transform, NaN or negative values; or an
    /// image `pyrolight compare` cannot read or compare.
    pub const INPUT: i32 = 3;
    /// The scene file (or a `--set` override) is invalid.
    pub const SCENE: i32 = 4;
    /// An output could not be written, or would have replaced an input, a device or another
    /// output.
    pub const OUTPUT: i32 = 5;
    /// Refused before any work: the estimated memory or time exceeds the limits.
    pub const REFUSED: i32 = 6;
    /// The render overflowed 32-bit floats (a non-finite pixel); nothing was written.
    pub const OVERFLOW: i32 = 7;
    /// Some frames of a batch failed (each named on its own error line); the others were
    /// written. A batch whose every frame failed the same way exits with that failure's code.
    pub const FRAMES_FAILED: i32 = 8;
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Vdb(#[from] VdbError),
    #[error("scene {path}: {detail}")]
    Scene { path: String, detail: String },
    /// An image (`pyrolight compare`) could not be read or used.
    #[error("image {path}: {detail}")]
    Image { path: String, detail: String },
    #[error("cannot write {path}: {detail}")]
    Output { path: String, detail: String },
    #[error("{0}")]
    Usage(String),
    #[error("refused: {0}")]
    Refused(String),
    #[error("{0}")]
    Overflow(String),
    #[error("{} of {total} frames failed: {}", failed.len(), failed.iter().map(|f| f.to_string()).collect::<Vec<_>>().join(", "))]
    FramesFailed { failed: Vec<i64>, total: usize, code: i32 },
    #[error("internal error: {0}")]
    Internal(String),
}

impl Error {
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Vdb(VdbError::Write { .. }) => exit_code::OUTPUT,
            Error::Vdb(_) => exit_code::INPUT,
            Error::Scene { .. } => exit_code::SCENE,
            Error::Image { .. } => exit_code::INPUT,
            Error::Output { .. } => exit_code::OUTPUT,
            Error::Usage(_) => exit_code::USAGE,
            Error::Refused(_) => exit_code::REFUSED,
            Error::Overflow(_) => exit_code::OVERFLOW,
            Error::FramesFailed { code, .. } => *code,
            Error::Internal(_) => exit_code::INTERNAL,
        }
    }
}
