//! [`KeyOrigin`]: where the value of a dotted scene key (`render.spp`) came from: a typed flag
//! (`--spp`), a `--set` override or a line of the scene file, so that range errors can point at it.

use std::fmt;

use toml::de::{DeTable, DeValue};

/// Where a key's value was set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyOrigin {
    /// A typed command-line flag (`--spp`; they win over `--set` and the file).
    Flag(&'static str),
    /// A `--set` override (they win over the file).
    Override,
    /// This line (1-based) of the scene file.
    Line(usize),
    /// Neither: the default, or a value the file sets only as part of a larger one.
    Unknown,
}

impl KeyOrigin {
    /// Where `key` was set, given the scene text, the `--set key=value` overrides and the
    /// `(key, flag)` pairs the typed flags set.
    pub fn find(text: &str, overrides: &[String], flags: &[(&'static str, &'static str)], key: &str) -> Self {
        if let Some(&(_, flag)) = flags.iter().find(|(k, _)| *k == key) {
            KeyOrigin::Flag(flag)
        } else if overrides.iter().any(|o| overrides_key(o, key)) {
            KeyOrigin::Override
        } else {
            key_line(text, key).map_or(KeyOrigin::Unknown, KeyOrigin::Line)
        }
    }

    /// `message` prefixed with the line (`line 5: …`) or followed by `(from --set)` or the flag
    /// (`(from --spp)`).
    pub fn locate(self, message: impl fmt::Display) -> String {
        match self {
            KeyOrigin::Flag(flag) => format!("{message} (from {flag})"),
            KeyOrigin::Override => format!("{message} (from --set)"),
            KeyOrigin::Line(n) => format!("line {n}: {message}"),
            KeyOrigin::Unknown => message.to_string(),
        }
    }
}

/// Whether override `assignment` (`a.b=value`) sets `key` or a table holding it, or a part of it.
fn overrides_key(assignment: &str, key: &str) -> bool {
    let Some((set, _)) = assignment.split_once('=') else { return false };
    let set: Vec<&str> = set.trim().split('.').map(str::trim).collect();
    let key: Vec<&str> = key.split('.').collect();
    let n = set.len().min(key.len());
    set[..n] == key[..n]
}

/// The 1-based line of `key` in TOML `text`: where its last component is written, whether under
/// a `[table]` header, as a dotted key or inside an inline table.
pub fn key_line(text: &str, key: &str) -> Option<usize> {
    let doc = DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let mut parts = key.split('.').peekable();
    while let Some(part) = parts.next() {
        let (k, v) = table.get_key_value(part)?;
        if parts.peek().is_none() {
            return Some(text[..k.span().start].matches('\n').count() + 1);
        }
        match v.get_ref() {
            DeValue::Table(t) => table = t,
            _ => return None,
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_of_keys_however_they_are_written() {
        let text = "# a scene\n\
                    [volume]\n\
                    path = \"x.vdb\"\n\
                    emission.intensity = 2\n\
                    \n\
                    [volume.emission.kelvin]\n\
                    mode = \"linear\"\n\
                    scale = 0\n\
                    [render]\n\
                    spp = 0\n\
                    background = [0, -1,\n    0]\n\
                    [camera]\n\
                    fov = 30 # spp = 3\n\
                    lens = { focal_length = 0,\n  aperture = 36 }\n";
        assert_eq!(key_line(text, "volume.path"), Some(3));
        assert_eq!(key_line(text, "volume.emission.intensity"), Some(4));
        assert_eq!(key_line(text, "volume.emission.kelvin.scale"), Some(8));
        assert_eq!(key_line(text, "render.spp"), Some(10));
        assert_eq!(key_line(text, "render.background"), Some(11));
        assert_eq!(key_line(text, "camera.fov"), Some(14));
        assert_eq!(key_line(text, "camera.lens.aperture"), Some(16));
        assert_eq!(key_line(text, "camera.lens.focal_length"), Some(15));
        assert_eq!(key_line(text, "render.seed"), None);
        assert_eq!(key_line(text, "volume.path.x"), None);
        assert_eq!(key_line("not = [toml", "not"), None);
    }

    #[test]
    fn overrides_win_over_the_file() {
        let text = "[render]\nspp = 0\n";
        let set = |o: &[&str]| o.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(KeyOrigin::find(text, &[], &[], "render.spp"), KeyOrigin::Line(2));
        assert_eq!(KeyOrigin::find(text, &set(&["render.spp=0"]), &[], "render.spp"), KeyOrigin::Override);
        assert_eq!(KeyOrigin::find(text, &set(&[" render . spp = 0"]), &[], "render.spp"), KeyOrigin::Override);
        assert_eq!(KeyOrigin::find(text, &set(&["render={spp=0}"]), &[], "render.spp"), KeyOrigin::Override);
        assert_eq!(KeyOrigin::find(text, &set(&["render.sppx=1"]), &[], "render.spp"), KeyOrigin::Line(2));
        assert_eq!(KeyOrigin::find(text, &set(&["render.seed=1"]), &[], "render.step"), KeyOrigin::Unknown);
        assert_eq!(KeyOrigin::Line(2).locate("render.spp: 0 must be ≥ 1"), "line 2: render.spp: 0 must be ≥ 1");
        assert_eq!(KeyOrigin::Override.locate("x: bad"), "x: bad (from --set)");
        // A typed flag wins over a `--set` of its key.
        let flags = [("render.spp", "--spp")];
        assert_eq!(KeyOrigin::find(text, &set(&["render.spp=0"]), &flags, "render.spp"), KeyOrigin::Flag("--spp"));
        assert_eq!(KeyOrigin::find(text, &[], &flags, "render.seed"), KeyOrigin::Unknown);
        assert_eq!(
            KeyOrigin::Flag("--spp").locate("render.spp: 0 must be ≥ 1"),
            "render.spp: 0 must be ≥ 1 (from --spp)"
        );
    }
}
