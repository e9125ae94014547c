//! [`settle_vdb_uuid`]: a written VDB's file identifier derived from its contents. OpenVDB's
//! writer stamps every file with a random UUID (its header, after the magic number and the
//! versions), so two bakes of the same frame would differ byte for byte; a UUID hashed from
//! the bytes that follow it makes the same grids the same file, and other grids another one,
//! which is all a reader uses it for (telling files apart).

use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

/// OpenVDB's magic number, the file's first 8 bytes (little-endian int64).
const MAGIC: [u8; 8] = [0x20, 0x42, 0x44, 0x56, 0, 0, 0, 0];
/// Where the UUID's 36 ASCII characters start: magic (8), file version (4), library major and
/// minor version (4 + 4), the grid-offsets flag (1).
const UUID_OFFSET: u64 = 21;
const UUID_LEN: usize = 36;

/// Two FNV-1a 64-bit hashes of different offsets: 128 bits, stable across builds and
/// platforms (std's hasher is not promised to be).
fn content_hash(mut read: impl Read) -> std::io::Result<[u64; 2]> {
    let mut h = [0xcbf2_9ce4_8422_2325u64, 0x6c62_272e_07bb_0142u64];
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = read.read(&mut buf)?;
        if n == 0 {
            return Ok(h);
        }
        for &b in &buf[..n] {
            for x in &mut h {
                *x = (*x ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
}

/// The UUID text of a 128-bit hash: 8-4-4-4-12 lowercase hex digits.
fn uuid_text(h: [u64; 2]) -> String {
    let hex = format!("{:016x}{:016x}", h[0], h[1]);
    format!("{}-{}-{}-{}-{}", &hex[0..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..32])
}

/// Replaces the UUID of the VDB at `path` by one hashed from the bytes after it. A file that
/// does not start as an OpenVDB file with a UUID where OpenVDB writes it is an error.
pub fn settle_vdb_uuid(path: &Path) -> Result<(), String> {
    let mut f = std::fs::OpenOptions::new().read(true).write(true).open(path).map_err(|e| e.to_string())?;
    let mut head = [0u8; UUID_OFFSET as usize + UUID_LEN];
    f.read_exact(&mut head).map_err(|e| format!("reading the header: {e}"))?;
    let uuid = &head[UUID_OFFSET as usize..];
    let looks_like_uuid =
        uuid.iter()
            .enumerate()
            .all(|(i, &c)| if [8, 13, 18, 23].contains(&i) { c == b'-' } else { c.is_ascii_hexdigit() });
    if head[..8] != MAGIC || !looks_like_uuid {
        return Err("not an OpenVDB file with a UUID in its header".into());
    }
    let hash = content_hash(std::io::BufReader::new(&mut f)).map_err(|e| e.to_string())?;
    f.seek(SeekFrom::Start(UUID_OFFSET)).map_err(|e| e.to_string())?;
    f.write_all(uuid_text(hash).as_bytes()).map_err(|e| e.to_string())?;
    f.sync_data().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_uuid_follows_the_contents() {
        let dir = std::env::temp_dir().join(format!("pyrolight-uuid-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = |name: &str, uuid: &str, body: &[u8]| {
            let p = dir.join(name);
            let mut bytes = MAGIC.to_vec();
            bytes.extend([0u8; 13]);
            bytes.extend(uuid.as_bytes());
            bytes.extend(body);
            std::fs::write(&p, bytes).unwrap();
            p
        };
        let a = file("a.vdb", "895e6ba5-4cff-46f0-bfe5-94d159f42708", b"grids");
        let b = file("b.vdb", "0d2c4e1a-7f31-4a5b-9c0e-123456789abc", b"grids");
        let c = file("c.vdb", "0d2c4e1a-7f31-4a5b-9c0e-123456789abc", b"other");
        for p in [&a, &b, &c] {
            settle_vdb_uuid(p).unwrap();
        }
        let (a, b, c) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), std::fs::read(&c).unwrap());
        assert_eq!(a, b, "the same grids are the same file");
        assert_ne!(a[21..57], c[21..57], "other grids another UUID");
        assert!(a.ends_with(b"grids") && a.len() == 21 + 36 + 5);
        let not_vdb = dir.join("x.vdb");
        std::fs::write(&not_vdb, [0u8; 80]).unwrap();
        assert!(settle_vdb_uuid(&not_vdb).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
