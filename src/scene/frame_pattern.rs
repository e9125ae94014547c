//! Frame patterns in scene paths: `{frame}`, `{frame:04}` (zero-padded to 4) and runs of `#`
//! (`####` = zero-padded to 4), as render farms and simulation tools name caches.

/// `s` with every frame pattern replaced by `frame`, or `None` if `s` has no pattern.
pub fn expand_frame_pattern(s: &str, frame: i64) -> Option<String> {
    let mut out = String::with_capacity(s.len() + 8);
    let mut found = false;
    let mut rest = s;
    while !rest.is_empty() {
        if let Some(after) = rest.strip_prefix("{frame") {
            if let Some(close) = after.find('}') {
                let spec = &after[..close];
                let width =
                    spec.strip_prefix(':').and_then(|w| w.trim_start_matches('0').parse::<usize>().ok().or(Some(0)));
                if spec.is_empty() || width.is_some() {
                    out.push_str(&pad(frame, width.unwrap_or(0)));
                    rest = &after[close + 1..];
                    found = true;
                    continue;
                }
            }
        }
        if rest.starts_with('#') {
            let n = rest.chars().take_while(|&c| c == '#').count();
            out.push_str(&pad(frame, n));
            rest = &rest[n..];
            found = true;
            continue;
        }
        let c = rest.chars().next().unwrap();
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    found.then_some(out)
}

fn pad(frame: i64, width: usize) -> String {
    if frame < 0 {
        format!("-{:0width$}", -frame, width = width.saturating_sub(1))
    } else {
        format!("{frame:0width$}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns() {
        assert_eq!(expand_frame_pattern("explosion.{frame:04}.vdb", 16).as_deref(), Some("explosion.0016.vdb"));
        assert_eq!(expand_frame_pattern("fire_{frame}.vdb", 7).as_deref(), Some("fire_7.vdb"));
        assert_eq!(expand_frame_pattern("out/beauty.####.exr", 123).as_deref(), Some("out/beauty.0123.exr"));
        assert_eq!(expand_frame_pattern("a.#.b.{frame:3}", 5).as_deref(), Some("a.5.b.005"));
        assert_eq!(expand_frame_pattern("plain.vdb", 5), None);
        assert_eq!(expand_frame_pattern("odd{frames}.vdb", 5), None);
        assert_eq!(expand_frame_pattern("neg.####.vdb", -3).as_deref(), Some("neg.-003.vdb"));
    }
}
