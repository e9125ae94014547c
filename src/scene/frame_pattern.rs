//! Frame patterns in scene paths, as render farms and simulation tools name caches: `{frame}`,
//! `{frame:04}` (zero-padded to 4), runs of `#` (`####` = zero-padded to 4), Houdini's `$F` and
//! `$F4` (padded to 4), and printf's `%d` and `%04d`. A negative frame keeps its sign in front
//! of the padding (`-003`).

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
        if let Some(after) = rest.strip_prefix("$F") {
            let n = after.bytes().take_while(u8::is_ascii_digit).count();
            out.push_str(&pad(frame, after[..n].parse().unwrap_or(0)));
            rest = &after[n..];
            found = true;
            continue;
        }
        if let Some((width, len)) = printf_int(rest) {
            out.push_str(&pad(frame, width));
            rest = &rest[len..];
            found = true;
            continue;
        }
        let c = rest.chars().next().unwrap();
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    found.then_some(out)
}

/// `%d`, `%4d` or `%04d` at the start of `s`: (width, length of the token).
fn printf_int(s: &str) -> Option<(usize, usize)> {
    let after = s.strip_prefix('%')?;
    let n = after.bytes().take_while(u8::is_ascii_digit).count();
    after[n..].starts_with('d').then(|| (after[..n].trim_start_matches('0').parse().unwrap_or(0), n + 2))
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
        assert_eq!(expand_frame_pattern("neg.{frame}.vdb", -3).as_deref(), Some("neg.-3.vdb"));
    }

    #[test]
    fn houdini_and_printf_tokens() {
        let e = |s: &str, f: i64| expand_frame_pattern(s, f);
        assert_eq!(e("fire.$F.vdb", 7).as_deref(), Some("fire.7.vdb"));
        assert_eq!(e("fire.$F4.vdb", 7).as_deref(), Some("fire.0007.vdb"));
        assert_eq!(e("fire.$F4.vdb", 12345).as_deref(), Some("fire.12345.vdb"));
        assert_eq!(e("fire.$F3.vdb", -7).as_deref(), Some("fire.-07.vdb"));
        assert_eq!(e("fire.%04d.vdb", 42).as_deref(), Some("fire.0042.vdb"));
        assert_eq!(e("fire.%d.vdb", 42).as_deref(), Some("fire.42.vdb"));
        assert_eq!(e("fire.%4d.vdb", 42).as_deref(), Some("fire.0042.vdb"));
        assert_eq!(e("/shots/$F4/%03d_{frame}.exr", 5).as_deref(), Some("/shots/0005/005_5.exr"));
        // Not tokens: a literal percent, a dollar without F, %s.
        assert_eq!(e("100%.vdb", 5), None);
        assert_eq!(e("$HOME/%s.vdb", 5), None);
        assert_eq!(e("a%0.vdb", 5), None);
    }
}
