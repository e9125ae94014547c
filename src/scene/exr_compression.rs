//! `output.compression`: the OpenEXR compressions the production EXR may be written with, by
//! their scene-file names.

use std::fmt;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The EXR's compression (`output.compression`). Default `zip`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExrCompression {
    /// `none`: uncompressed.
    None,
    /// `rle`: run-length encoding.
    Rle,
    /// `zips`: zlib, one scan line per block.
    Zips,
    /// `zip`: zlib, 16 scan lines per block (default).
    #[default]
    Zip,
    /// `piz`: wavelet and Huffman.
    Piz,
    /// `pxr24`: 32-bit floats rounded to 24 bits, then zlib.
    Pxr24,
}

/// The names `output.compression` takes.
pub const EXR_COMPRESSIONS: [&str; 6] = ["none", "rle", "zips", "zip", "piz", "pxr24"];

impl ExrCompression {
    /// Every compression, in the order of [`EXR_COMPRESSIONS`].
    pub const ALL: [ExrCompression; 6] = [Self::None, Self::Rle, Self::Zips, Self::Zip, Self::Piz, Self::Pxr24];

    /// The scene-file name.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Rle => "rle",
            Self::Zips => "zips",
            Self::Zip => "zip",
            Self::Piz => "piz",
            Self::Pxr24 => "pxr24",
        }
    }

    /// The compression a scene-file name stands for.
    pub fn by_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }
}

impl fmt::Display for ExrCompression {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for ExrCompression {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// A name outside [`EXR_COMPRESSIONS`] is an error naming the key and the names it takes (a
/// derived enum would say "unknown variant").
impl<'de> Deserialize<'de> for ExrCompression {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        ExrCompression::by_name(&name).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "output.compression: '{name}' is not one of {}",
                EXR_COMPRESSIONS.join(", ")
            ))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for c in ExrCompression::ALL {
            assert_eq!(ExrCompression::by_name(c.name()), Some(c));
            assert!(EXR_COMPRESSIONS.contains(&c.name()));
            let t = toml::to_string(&std::collections::BTreeMap::from([("c", c)])).unwrap();
            assert_eq!(t, format!("c = \"{}\"\n", c.name()));
        }
        assert_eq!(ExrCompression::by_name("b44"), None);
        assert_eq!(ExrCompression::default().name(), "zip");
    }

    /// A name outside the list is a scene error (exit code 4) naming the key and the names,
    /// from the file (with its line) and from `--set`; a good one reaches the scene.
    #[test]
    fn bad_names_are_scene_errors_naming_the_key() {
        use crate::scene::SceneFile;
        use std::path::Path;
        let minimal = "[volume]\npath = \"x.vdb\"\n";
        let names = "'zipx' is not one of none, rle, zips, zip, piz, pxr24";
        let text = format!("{minimal}[output]\ncompression = \"zipx\"\n");
        let e = SceneFile::parse(&text, Path::new("s.toml"), &[]).unwrap_err();
        assert_eq!(e.exit_code(), crate::error::exit_code::SCENE);
        let m = e.to_string();
        assert!(m.contains("line 4") && m.contains(&format!("output.compression: {names}")), "{m}");
        let e = SceneFile::parse(minimal, Path::new("s.toml"), &["output.compression=zipx".into()]).unwrap_err();
        assert_eq!(e.exit_code(), crate::error::exit_code::SCENE);
        assert!(e.to_string().contains(&format!("output.compression: {names}")), "{e}");
        let s = SceneFile::parse(minimal, Path::new("s.toml"), &["output.compression=piz".into()]).unwrap();
        assert_eq!(s.output.compression, ExrCompression::Piz);
    }
}
