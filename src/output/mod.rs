//! Writing images: the production EXR (half RGBA beauty, AOV channels, metadata) and the 8-bit
//! sRGB PNG preview. Every file is written to a temporary name beside the target and renamed
//! into place, so a failed or interrupted write never leaves a partial file. Knows nothing of
//! how the image was rendered.

mod exr_output;
mod png_preview;

pub use exr_output::{compression_by_name, write_exr, ExrMetadata, ExrPlanes};
pub use png_preview::{srgb_encode, write_png};

use std::path::{Path, PathBuf};

use crate::error::Error;

/// Writes `path` through a temporary file in the same directory: `write` fills the temporary
/// file, which is renamed onto `path` only if it succeeds (and removed otherwise).
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), Error> {
    let fail = |detail: String| Error::Output { path: path.display().to_string(), detail };
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(fail(format!("directory {} does not exist", dir.display())));
    }
    let name = path.file_name().ok_or_else(|| fail("no file name".into()))?.to_string_lossy();
    let tmp: PathBuf = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    match write(&tmp) {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            fail(e.to_string())
        }),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(fail(e))
        }
    }
}
