//! [`check_complete_exr`] and [`check_complete_deep_exr`]: whether an existing EXR is a whole
//! image (for `--skip-existing`). A file cut short (a copy that died, a disk that filled, a
//! writer other than pyrolight's atomic one) is not complete.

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

/// The bytes before a deep scanline chunk's data: its y (i32) and three u64 sizes (the packed
/// sample-count table, the packed samples, the unpacked samples).
const DEEP_CHUNK_HEAD: u64 = 28;

/// `Ok` if `path` is a deep scanline EXR (one part or several) whose header parses and whose
/// offset table points, for every chunk, at a chunk of the right scanline that lies whole in
/// the file (its head and the sizes it gives); else why not. A structural check: the samples
/// are not decompressed (the `exr` crate reads no deep data). OpenEXR fills the offset table
/// last, so a writer that died leaves zeros there, and a file cut short ends inside a chunk:
/// both fail.
pub fn check_complete_deep_exr(path: &Path) -> Result<(), String> {
    use exr::meta::{BlockDescription, MetaData};
    use std::io::{BufReader, Seek};
    use std::os::unix::fs::FileExt;

    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let meta = file.metadata().map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file".into());
    }
    let len = meta.len();
    let mut read = BufReader::new(file);
    let exr_meta =
        MetaData::read_from_buffered(&mut read, false).map_err(|e| format!("unreadable deep EXR header: {e}"))?;
    // The header ends with a consumed zero byte: the reader's position is the table's start.
    let table_start = read.stream_position().map_err(|e| e.to_string())?;
    let file = read.into_inner();
    let chunks: u64 = exr_meta.headers.iter().map(|h| h.chunk_count as u64).sum();
    let table_end = table_start + 8 * chunks;
    if table_end > len {
        return Err(format!("cut short: the offset table ends at byte {table_end}, the file has {len} bytes"));
    }
    let mut table = vec![0u8; (8 * chunks) as usize];
    file.read_exact_at(&mut table, table_start).map_err(|e| e.to_string())?;
    let mut offsets = table.chunks_exact(8).map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")));
    let multipart = exr_meta.requirements.is_multilayer();
    let part_prefix = if multipart { 4 } else { 0 };
    for (part, header) in exr_meta.headers.iter().enumerate() {
        if !header.deep || !matches!(header.blocks, BlockDescription::ScanLines) {
            return Err(format!("part {part} is not a deep scanline image"));
        }
        let lines = header.compression.scan_lines_per_block() as i64;
        let first_y = header.own_attributes.layer_position.y() as i64;
        let n = header.chunk_count;
        for i in 0..n {
            let offset = offsets.next().expect("one offset per chunk");
            let head_end = offset.saturating_add(part_prefix + DEEP_CHUNK_HEAD);
            if offset < table_end || head_end > len {
                return Err(format!(
                    "cut short or unfinished: chunk {} of {n} is at byte {offset}, outside the file's {len} bytes of chunks",
                    i + 1
                ));
            }
            let mut head = [0u8; 32];
            let head = &mut head[..(part_prefix + DEEP_CHUNK_HEAD) as usize];
            file.read_exact_at(head, offset).map_err(|e| e.to_string())?;
            let (prefix, rest) = head.split_at(part_prefix as usize);
            if multipart && i32::from_le_bytes(prefix.try_into().expect("4 bytes")) as usize != part {
                return Err(format!("chunk {} of {n} at byte {offset} is not of part {part}", i + 1));
            }
            let y = i32::from_le_bytes(rest[0..4].try_into().expect("4 bytes")) as i64;
            let sizes = [&rest[4..12], &rest[12..20]].map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")));
            let expected_y = first_y + i as i64 * lines;
            if y != expected_y {
                return Err(format!("chunk {} of {n} at byte {offset} holds scanline {y}, not {expected_y}", i + 1));
            }
            let end = head_end.saturating_add(sizes[0]).saturating_add(sizes[1]);
            if end > len {
                return Err(format!("cut short: chunk {} of {n} ends at byte {end}, the file has {len} bytes", i + 1));
            }
        }
    }
    Ok(())
}
