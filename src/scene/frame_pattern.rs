//! Frame patterns in scene paths, as render farms and simulation tools name caches: `{frame}`,
//! `{frame:04}` (zero-padded to 4), runs of `#` (`####` = zero-padded to 4), Houdini's `$F` and
//! `$F4` (padded to 4), and printf's `%d` and `%04d`. A negative frame keeps its sign in front
//! of the padding (`-003`).

/// The widest padding a frame pattern may ask for: a file name holds at most 255 bytes.
pub const MAX_FRAME_PAD: usize = 255;

/// One piece of a path as frame patterns read it.
enum Token<'a> {
    /// A character outside any pattern.
    Literal(char),
    /// A frame pattern (`text`) padding to `width` digits (0: none).
    Frame { width: usize, text: &'a str },
    /// `{frame:…}` whose width is not digits (`text`, up to its `}`): not a pattern; only its
    /// `{` is consumed, the rest reads on as usual.
    BadWidth { text: &'a str },
}

/// Hands every token of `s` to `f`, in order.
fn scan<'a>(s: &'a str, mut f: impl FnMut(Token<'a>)) {
    let mut rest = s;
    while !rest.is_empty() {
        let (token, len) = next_token(rest);
        f(token);
        rest = &rest[len..];
    }
}

/// The token at the start of the non-empty `s` and its length in bytes.
fn next_token(s: &str) -> (Token<'_>, usize) {
    if let Some(after) = s.strip_prefix("{frame") {
        if let Some(close) = after.find('}') {
            let (spec, len) = (&after[..close], close + 7);
            if spec.is_empty() {
                return (Token::Frame { width: 0, text: &s[..len] }, len);
            }
            if let Some(w) = spec.strip_prefix(':') {
                if !w.is_empty() && w.bytes().all(|b| b.is_ascii_digit()) {
                    return (Token::Frame { width: parse_width(w), text: &s[..len] }, len);
                }
                return (Token::BadWidth { text: &s[..len] }, 1);
            }
        }
    }
    if s.starts_with('#') {
        let n = s.bytes().take_while(|&b| b == b'#').count();
        return (Token::Frame { width: n, text: &s[..n] }, n);
    }
    if let Some(after) = s.strip_prefix("$F") {
        let n = after.bytes().take_while(u8::is_ascii_digit).count();
        return (Token::Frame { width: parse_width(&after[..n]), text: &s[..n + 2] }, n + 2);
    }
    if let Some(after) = s.strip_prefix('%') {
        let n = after.bytes().take_while(u8::is_ascii_digit).count();
        if after[n..].starts_with('d') {
            return (Token::Frame { width: parse_width(&after[..n]), text: &s[..n + 2] }, n + 2);
        }
    }
    let c = s.chars().next().expect("non-empty");
    (Token::Literal(c), c.len_utf8())
}

/// What is wrong with the frame patterns of `s`, if anything: a `{frame:…}` whose width is not
/// digits (`{frame:x}`, `{frame:-4}`), or a padding wider than [`MAX_FRAME_PAD`] (`####…`,
/// `{frame:0999999999}`, `%0999999999d`, `$F99999`), which no file system can name.
pub fn frame_pattern_problem(s: &str) -> Option<String> {
    let mut problem = None;
    scan(s, |t| {
        if problem.is_some() {
            return;
        }
        problem = match t {
            Token::BadWidth { text } => {
                Some(format!("'{text}': the padding after ':' must be digits, e.g. {{frame:04}}"))
            }
            Token::Frame { width, text } if width > MAX_FRAME_PAD => {
                let shown = if text.len() > 24 { format!("{}…", &text[..24]) } else { text.to_string() };
                Some(format!(
                    "frame pattern '{shown}' pads to {width} digits: a file name holds at most {MAX_FRAME_PAD}"
                ))
            }
            _ => None,
        };
    });
    problem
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
    scan(s, |t| match t {
        Token::Literal(c) => out.push(c),
        Token::BadWidth { .. } => out.push('{'),
        Token::Frame { width, .. } => {
            out.push_str(&pad(frame, width));
            found = true;
        }
    });
    found.then_some(out)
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

    /// Paddings no file system can name and widths that are not digits are scene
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
