//! [`VelocitySource`]: which grid(s) of a file hold the velocity — one vector grid (`velocity`,
//! `vel`, `v`) or three float grids split by component (`vel.x`, `vel_x`, `velx`, … as Blender
//! detects them) — from an explicit name (`volume.grids.velocity`) or those aliases.

use crate::vdb::{grid_list, CacheFile, GridMeta, VdbError};

/// Base names of a velocity, in order of preference (matched case-insensitively).
pub const VELOCITY_ALIASES: [&str; 3] = ["velocity", "vel", "v"];

/// Separators between a split velocity's base name and its component letter.
const SPLIT_SEPARATORS: [&str; 3] = [".", "_", ""];

/// Where a frame's velocity is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VelocitySource {
    /// One vec3 grid.
    Vector(String),
    /// Three float grids: x, y, z.
    Split([String; 3]),
}

impl VelocitySource {
    /// Where a frame without velocity looked for it, for messages: an explicit name, else the
    /// aliases; `""` looked nowhere (the scene unbinds it).
    pub fn looked_for(explicit: Option<&str>) -> String {
        let bases: Vec<&str> = match explicit {
            Some("") => return "volume.grids.velocity = \"\" reads none".into(),
            Some(n) => vec![n],
            None => VELOCITY_ALIASES.to_vec(),
        };
        let mut names = Vec::new();
        for b in &bases {
            names.push(format!("'{b}'"));
        }
        for b in &bases {
            names.push(format!("'{b}.x/.y/.z'"));
        }
        format!("{} (or _x/_y/_z, x/y/z components)", names.join(", "))
    }

    /// The velocity of a file with these grids: `explicit` (a vector grid of that name, or its
    /// split components), else the first alias found. `Ok(None)`: no velocity (or `explicit`
    /// is "", unbound). A grid with a velocity name but a type that cannot be one (a float
    /// grid alone, a vec3 integer grid) is an error naming it; an explicit name not found is
    /// an error listing the file's grids.
    pub fn resolve(file: &CacheFile, grids: &[GridMeta], explicit: Option<&str>) -> Result<Option<Self>, VdbError> {
        let bases: Vec<&str> = match explicit {
            Some("") => return Ok(None),
            Some(n) => vec![n],
            None => VELOCITY_ALIASES.to_vec(),
        };
        let find = |name: &str| grids.iter().find(|g| g.name.eq_ignore_ascii_case(name));
        for base in &bases {
            if let Some(g) = find(base) {
                if matches!(g.value_type.as_str(), "vec3s" | "vec3d") {
                    return Ok(Some(VelocitySource::Vector(g.name.clone())));
                }
                // A float grid named like the velocity may be one component's base (`v`
                // beside `vx`): only an error when no split components follow.
                if g.value_type != "float" {
                    return Err(wrong_type(file, g));
                }
            }
            for sep in SPLIT_SEPARATORS {
                let parts = ["x", "y", "z"].map(|c| find(&format!("{base}{sep}{c}")));
                if let [Some(x), Some(y), Some(z)] = parts {
                    for g in [x, y, z] {
                        if g.value_type != "float" {
                            return Err(wrong_type(file, g));
                        }
                    }
                    return Ok(Some(VelocitySource::Split([x.name.clone(), y.name.clone(), z.name.clone()])));
                }
            }
            if let Some(g) = find(base) {
                return Err(wrong_type(file, g));
            }
        }
        match explicit {
            Some(name) => {
                Err(VdbError::GridMissing { file: file.clone(), grid: name.to_string(), available: grid_list(grids) })
            }
            None => Ok(None),
        }
    }
}

fn wrong_type(file: &CacheFile, g: &GridMeta) -> VdbError {
    VdbError::NotVector {
        file: file.clone(),
        grid: g.name.clone(),
        detail: format!(
            "value type {}; a velocity is a vec3s or vec3d grid or three float grids (.x/.y/.z); bind another \
             with volume.grids.velocity, or \"\" for none",
            g.value_type
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta(name: &str, ty: &str) -> GridMeta {
        crate::volume::voxel_centers::tests::meta(name, ty, "fog volume", &[])
    }

    #[test]
    fn vector_split_and_explicit_velocities_are_found() {
        let f = CacheFile::new("x.vdb");
        let resolve = |grids: &[GridMeta], e: Option<&str>| VelocitySource::resolve(&f, grids, e);
        let mantaflow = [meta("density", "float"), meta("velocity", "vec3s")];
        assert_eq!(resolve(&mantaflow, None).unwrap(), Some(VelocitySource::Vector("velocity".into())));
        let pyro = [meta("density", "float"), meta("vel.x", "float"), meta("vel.y", "float"), meta("vel.z", "float")];
        let split = VelocitySource::Split(["vel.x", "vel.y", "vel.z"].map(String::from));
        assert_eq!(resolve(&pyro, None).unwrap(), Some(split));
        let bare = [meta("v", "float"), meta("vx", "float"), meta("vy", "float"), meta("vz", "float")];
        assert_eq!(resolve(&bare, None).unwrap(), Some(VelocitySource::Split(["vx", "vy", "vz"].map(String::from))));
        let under = [meta("Vel_X", "float"), meta("Vel_Y", "float"), meta("Vel_Z", "float")];
        assert!(matches!(resolve(&under, None).unwrap(), Some(VelocitySource::Split(_))));
        // None found: no velocity; unbound: none even where one exists.
        assert_eq!(resolve(&[meta("density", "float")], None).unwrap(), None);
        assert_eq!(resolve(&mantaflow, Some("")).unwrap(), None);
        // Explicit: that grid or an error listing the file's grids.
        let custom = [meta("motion", "vec3d"), meta("velocity", "vec3s")];
        assert_eq!(resolve(&custom, Some("motion")).unwrap(), Some(VelocitySource::Vector("motion".into())));
        let err = resolve(&custom, Some("speed")).unwrap_err().to_string();
        assert!(err.contains("'speed'") && err.contains("motion (vec3d)"), "{err}");
        // A velocity of the wrong type is an error naming it, not silence.
        let err = resolve(&[meta("vel", "float")], None).unwrap_err();
        assert!(matches!(err, VdbError::NotVector { ref grid, .. } if grid == "vel"), "{err}");
        let err = resolve(&[meta("velocity", "vec3i")], None).unwrap_err();
        assert!(matches!(err, VdbError::NotVector { ref grid, .. } if grid == "velocity"), "{err}");
        assert!(VelocitySource::looked_for(None).contains("'vel.x/.y/.z'"));
    }
}
