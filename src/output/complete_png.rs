//! [`check_complete_png`]: whether an existing PNG preview is a whole image (for
//! `--skip-existing`): it decodes to its last row and its end chunk.

use std::path::Path;

/// `Ok` if `path` is a PNG whose header, every row and the chunks after them decode; else why
/// not.
pub fn check_complete_png(path: &Path) -> Result<(), String> {
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    if !file.metadata().map_err(|e| e.to_string())?.is_file() {
        return Err("not a regular file".into());
    }
    let decode = || -> Result<(), png::DecodingError> {
        let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info()?;
        let mut buf = vec![0u8; reader.output_buffer_size().unwrap_or(0)];
        reader.next_frame(&mut buf)?;
        reader.finish()
    };
    decode().map_err(|e| format!("incomplete or unreadable PNG: {e}"))
}
