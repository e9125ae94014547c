//! [`FrameSpec`]: frame lists as render farms write them: `7`, `1001-1100`, `1001-1100:2` or
//! `1001-1100x2` (every second frame), comma-separated lists `1,5,10-20`, negative frames
//! (`-3`, `-5--1`). Frames come out in the order given, duplicates removed (the first kept).
//! A reversed range, a step below 1 or anything else is an error naming the spec.

/// A parsed frame spec: the frames, in order, each once.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameSpec {
    frames: Vec<i64>,
}

/// Ranges larger than this are refused (a typo such as `1-10000000000`).
const MAX_FRAMES: u64 = 1_000_000;

impl FrameSpec {
    /// Parses a spec; `what` names it in errors (e.g. `--frames`).
    pub fn parse(what: &str, spec: &str) -> Result<Self, String> {
        let bad = |why: &str| format!("{what} '{spec}': {why} (expected e.g. 7, 1001-1100, 1001-1100:2, 1,5,10-20)");
        if spec.trim().is_empty() {
            return Err(bad("empty"));
        }
        let mut frames = Vec::new();
        let mut seen = rustc_hash::FxHashSet::default();
        for part in spec.split(',') {
            let part = part.trim();
            let (a, b, step) = parse_part(part).ok_or_else(|| bad(&format!("'{part}' is not a frame or range")))?;
            if b < a {
                return Err(bad(&format!("range {a}-{b} is reversed")));
            }
            if step < 1 {
                return Err(bad(&format!("step {step} must be ≥ 1")));
            }
            if (b - a) as u64 / step as u64 >= MAX_FRAMES {
                return Err(bad(&format!("range {a}-{b} has more than {MAX_FRAMES} frames")));
            }
            for f in (a..=b).step_by(step as usize) {
                if seen.insert(f) {
                    frames.push(f);
                }
            }
        }
        Ok(FrameSpec { frames })
    }

    pub fn frames(&self) -> &[i64] {
        &self.frames
    }
}

/// `N`, `A-B`, `A-B:S` or `A-BxS`, with signed numbers: (first, last, step).
fn parse_part(s: &str) -> Option<(i64, i64, i64)> {
    let (a, rest) = signed(s)?;
    if rest.is_empty() {
        return Some((a, a, 1));
    }
    let rest = rest.strip_prefix('-')?;
    let (b, rest) = signed(rest)?;
    if rest.is_empty() {
        return Some((a, b, 1));
    }
    let step = rest.strip_prefix([':', 'x'])?;
    if step.is_empty() || !step.bytes().all(|c| c.is_ascii_digit() || c == b'-') {
        return None;
    }
    Some((a, b, step.parse().ok()?))
}

/// A leading `-?digits` and what follows it.
fn signed(s: &str) -> Option<(i64, &str)> {
    let digits_from = usize::from(s.starts_with('-'));
    let len = s[digits_from..].bytes().take_while(u8::is_ascii_digit).count();
    if len == 0 {
        return None;
    }
    let end = digits_from + len;
    Some((s[..end].parse().ok()?, &s[end..]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(s: &str) -> Vec<i64> {
        FrameSpec::parse("--frames", s).unwrap().frames().to_vec()
    }

    fn error(s: &str) -> String {
        FrameSpec::parse("--frames", s).unwrap_err()
    }

    #[test]
    fn ranges_steps_lists_and_negatives() {
        assert_eq!(frames("7"), vec![7]);
        assert_eq!(frames("10-13"), vec![10, 11, 12, 13]);
        assert_eq!(frames("1001-1100").len(), 100);
        assert_eq!(frames("1-9:4"), vec![1, 5, 9]);
        assert_eq!(frames("1-10x3"), vec![1, 4, 7, 10]);
        assert_eq!(frames("1,5,10-12"), vec![1, 5, 10, 11, 12]);
        assert_eq!(frames(" 3 , 1 "), vec![3, 1]);
        assert_eq!(frames("-3"), vec![-3]);
        assert_eq!(frames("-5--1"), vec![-5, -4, -3, -2, -1]);
        assert_eq!(frames("-2-2:2"), vec![-2, 0, 2]);
        assert_eq!(frames("5,1-6,5"), vec![5, 1, 2, 3, 4, 6]);
    }

    #[test]
    fn bad_specs_are_named() {
        for (spec, why) in [
            ("9-1", "reversed"),
            ("-1--5", "reversed"),
            ("1-5:0", "step 0"),
            ("1-5x0", "step 0"),
            ("1-5:-1", "step -1"),
            ("a-b", "not a frame"),
            ("", "empty"),
            ("1,,2", "not a frame"),
            ("1-", "not a frame"),
            ("1-5:", "not a frame"),
            ("1-5y2", "not a frame"),
            ("1.5", "not a frame"),
            ("0-99999999999", "more than"),
        ] {
            let e = error(spec);
            assert!(e.contains(&format!("--frames '{spec}'")) && e.contains(why), "{spec}: {e}");
        }
    }
}
