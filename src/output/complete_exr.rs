//! [`check_complete_exr`]: whether an existing EXR is a whole image (for `--skip-existing`): its
//! header parses and every pixel chunk decodes. A file cut short (a copy that died, a disk that
//! filled, a writer other than pyrolight's atomic one) is not complete.

use std::path::Path;

/// `Ok` if `path` is an EXR whose header and every chunk read; else why not.
pub fn check_complete_exr(path: &Path) -> Result<(), String> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file".into());
    }
    use exr::prelude::*;
    // Pedantic: a chunk missing, out of the file or undecodable is an error, not a hole.
    read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .non_parallel()
        .pedantic()
        .from_file(path)
        .map(|_| ())
        .map_err(|e| format!("incomplete or unreadable EXR: {e}"))
}
