//! Frame patterns in scene paths, as render farms and simulation tools name caches: `{frame}`,
//! `{frame:04}` (zero-padded to 4), runs of `#` (`####` = zero-padded to 4), Houdini's `$F` and
//! `$F4` (padded to 4), and printf's `%d` and `%04d`. A negative frame keeps its sign in front
//! of the padding (`-003`).

/// The widest padding a frame pattern may ask for: a file name holds at most 255 bytes.
pub const MAX_FRAME_PAD: usize = 255;

/// What is wrong with the frame patterns of `s`, if anything: a `{frame:…}` whose width is not
/// digits (`{frame:x}`, `{frame:-4}`), or a padding wider than [`MAX_FRAME_PAD`] (`####…`,
/// `{frame:0999999999}`, `%0999999999d`, `$F99999`), which no file system can name.
pub fn frame_pattern_problem(s: &str) -> Option<String> {
    let mut rest = s;
    while let Some(at) = rest.find(['{', '#', '$', '%']) {
        rest = &rest[at..];
        let (width, len, token): (Option<usize>, usize, &str) = if let Some(after) = rest.strip_prefix("{frame") {
            match after.find('}') {
                Some(close) if after[..close].is_empty() => (Some(0), close + 7, ""),
                Some(close) => {
                    let spec = &after[..close];
                    let digits =
                        spec.strip_prefix(':').filter(|w| !w.is_empty() && w.bytes().all(|b| b.is_ascii_digit()));
                    match digits {
                        Some(w) => (Some(parse_width(w)), close + 7, &rest[..close + 7]),
                        None if spec.starts_with(':') => {
                            return Some(format!(
                                "'{}': the padding after ':' must be digits, e.g. {{frame:04}}",
                                &rest[..close + 7]
                            ))
                        }
                        None => (None, 1, ""),
                    }
                }
                None => (None, 1, ""),
            }
        } else if rest.starts_with('#') {
            let n = rest.bytes().take_while(|&b| b == b'#').count();
            (Some(n), n, "#…#")
        } else if let Some(after) = rest.strip_prefix("$F") {
            let n = after.bytes().take_while(u8::is_ascii_digit).count();
            (Some(parse_width(&after[..n])), n + 2, &rest[..n + 2])
        } else if let Some((w, len)) = printf_int(rest) {
            (Some(w), len, &rest[..len])
        } else {
            (None, 1, "")
        };
        if let Some(w) = width.filter(|&w| w > MAX_FRAME_PAD) {
            let shown = if token.len() > 24 { format!("{}…", &token[..24]) } else { token.to_string() };
            return Some(format!(
                "frame pattern '{shown}' pads to {w} digits: a file name holds at most {MAX_FRAME_PAD}"
            ));
        }
        rest = &rest[len..];
    }
    None
}

/// A padding width in digits, saturating (a width past `usize` is as impossible as any above
/// [`MAX_FRAME_PAD`]).
fn parse_width(digits: &str) -> usize {
    digits.trim_start_matches('0').parse().unwrap_or(if digits.bytes().all(|b| b == b'0') { 0 } else { usize::MAX })
}

/// `s` with every frame pattern replaced by `frame`, or `None` if `s` has no pattern. Paddings
/// are capped at [`MAX_FRAME_PAD`] (scenes refuse wider ones, [`frame_pattern_problem`]).
pub fn expand_frame_pattern(s: &str, frame: i64) -> Option<String> {
    let mut out = String::with_capacity(s.len() + 8);
    let mut found = false;
    let mut rest = s;
    while !rest.is_empty() {
        if let Some(after) = rest.strip_prefix("{frame") {
            if let Some(close) = after.find('}') {
                let spec = &after[..close];
                let width = spec
                    .strip_prefix(':')
                    .filter(|w| !w.is_empty() && w.bytes().all(|b| b.is_ascii_digit()))
                    .map(parse_width);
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
            out.push_str(&pad(frame, parse_width(&after[..n])));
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
    after[n..].starts_with('d').then(|| (parse_width(&after[..n]), n + 2))
}

fn pad(frame: i64, width: usize) -> String {
    let width = width.min(MAX_FRAME_PAD);
    if frame < 0 {
        format!("-{:0width$}", frame.unsigned_abs(), width = width.saturating_sub(1))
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

    /// Issue 24: paddings no file system can name and widths that are not digits are scene
    /// errors; the most negative frame keeps one sign.
    #[test]
    fn impossible_patterns_are_named() {
        let p = frame_pattern_problem;
        assert_eq!(p("explosion.{frame:04}.vdb"), None);
        assert_eq!(p("a.####.$F4.%04d.{frame}.exr"), None);
        assert_eq!(p("100%.vdb"), None);
        assert_eq!(p("odd{frames}.vdb"), None);
        for bad in ["out.{frame:0999999999}.exr", "out.%0999999999d.exr", "out.$F99999999999999999999999.exr"] {
            let e = p(bad).unwrap_or_else(|| panic!("{bad}"));
            assert!(e.contains("a file name holds at most 255"), "{e}");
        }
        let hashes = format!("out.{}.exr", "#".repeat(70_000));
        assert!(p(&hashes).unwrap().contains("pads to 70000 digits"));
        assert!(p("o.{frame:x}.exr").unwrap().contains("must be digits"));
        assert!(p("o.{frame:-4}.exr").unwrap().contains("must be digits"));
        // Expansion never panics, whatever it is given.
        assert_eq!(expand_frame_pattern(&hashes, 1).unwrap().len(), 4 + 255 + 4);
        assert_eq!(expand_frame_pattern("f.{frame}.exr", i64::MIN).as_deref(), Some("f.-9223372036854775808.exr"));
        assert_eq!(expand_frame_pattern("o.{frame:x}.exr", 3), None);
    }
}
