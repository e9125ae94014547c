//! [`GridBinding`]: maps roles (density, temperature, flame) to grid names, by an alias table
//! with explicit overrides.

use serde::{Deserialize, Serialize};

use crate::vdb::{grid_list, CacheFile, GridMeta, VdbError};

/// What a grid is used for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum GridRole {
    /// Smoke density (extinction = density × scale).
    Density,
    /// A temperature-like grid mapped to Kelvin.
    Temperature,
    /// Burning-fuel / flame / emission-intensity grid.
    Flame,
}

impl GridRole {
    pub const ALL: [GridRole; 3] = [GridRole::Density, GridRole::Temperature, GridRole::Flame];

    /// Grid names recognised for this role, in order of preference (matched case-insensitively).
    pub fn aliases(self) -> &'static [&'static str] {
        match self {
            GridRole::Density => &["density", "smoke"],
            GridRole::Temperature => &["temperature", "heat"],
            GridRole::Flame => &["flame", "flames", "fire"],
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            GridRole::Density => "density",
            GridRole::Temperature => "temperature",
            GridRole::Flame => "flame",
        }
    }
}

/// Grid names to look for per role (density, temperature, flame), in order of preference.
pub type AliasTable = [&'static [&'static str]; 3];

/// Which grid plays each role. `None` (the default) picks by the alias table; `Some(name)`
/// names the grid explicitly (an error if the file lacks it); `Some("")` leaves the role unbound.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridBinding {
    pub density: Option<String>,
    pub temperature: Option<String>,
    pub flame: Option<String>,
    /// The velocity (motion blur): a vec3 grid or the base name of three split float grids;
    /// `None` picks by [`VelocitySource`](super::VelocitySource)'s aliases, "" reads none.
    pub velocity: Option<String>,
    /// The alias table used for roles without a name (a host preset's); `None`: [`GridRole::aliases`].
    #[serde(skip)]
    pub aliases: Option<AliasTable>,
}

impl GridBinding {
    /// The names looked for when `role` has no explicit name.
    pub fn aliases_of(&self, role: GridRole) -> &'static [&'static str] {
        match (&self.aliases, role) {
            (Some(t), GridRole::Density) => t[0],
            (Some(t), GridRole::Temperature) => t[1],
            (Some(t), GridRole::Flame) => t[2],
            (None, r) => r.aliases(),
        }
    }

    /// The grid name explicitly bound to `role`, if any (`None` for the alias table or unbound).
    pub fn name_of(&self, role: GridRole) -> Option<&str> {
        self.explicit(role).filter(|n| !n.is_empty())
    }

    fn explicit(&self, role: GridRole) -> Option<&str> {
        match role {
            GridRole::Density => self.density.as_deref(),
            GridRole::Temperature => self.temperature.as_deref(),
            GridRole::Flame => self.flame.as_deref(),
        }
    }

    /// The grid name bound to `role` in a file with these grids, or `None` if unbound.
    pub fn resolve(&self, file: &CacheFile, grids: &[GridMeta], role: GridRole) -> Result<Option<String>, VdbError> {
        match self.explicit(role) {
            Some("") => Ok(None),
            Some(name) => {
                if grids.iter().any(|g| g.name == name) {
                    Ok(Some(name.to_string()))
                } else {
                    Err(VdbError::GridMissing {
                        file: file.clone(),
                        grid: name.to_string(),
                        available: grid_list(grids),
                    })
                }
            }
            None => {
                let named = |alias: &&str, float: bool| {
                    grids.iter().find(|g| (g.value_type == "float") == float && g.name.eq_ignore_ascii_case(alias))
                };
                if let Some(g) = self.aliases_of(role).iter().find_map(|a| named(a, true)) {
                    return Ok(Some(g.name.clone()));
                }
                // A grid with the role's name but another type is a mistake, not an absence.
                match self.aliases_of(role).iter().find_map(|a| named(a, false)) {
                    Some(g) => Err(VdbError::NotFloat {
                        file: file.clone(),
                        grid: g.name.clone(),
                        detail: format!(
                            "value type {}; the {} grid must be float (bind another with volume.grids.{})",
                            g.value_type,
                            role.as_str(),
                            role.as_str()
                        ),
                    }),
                    None => Ok(None),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta(name: &str, ty: &str) -> GridMeta {
        crate::volume::voxel_centers::tests::meta(name, ty, "fog volume", &[])
    }

    #[test]
    fn aliases_and_overrides() {
        let f = CacheFile::new("x.vdb");
        let grids = vec![meta("Smoke", "float"), meta("heat", "float"), meta("fire", "vec3s"), meta("flames", "float")];
        let auto = GridBinding::default();
        assert_eq!(auto.resolve(&f, &grids, GridRole::Density).unwrap().as_deref(), Some("Smoke"));
        assert_eq!(auto.resolve(&f, &grids, GridRole::Temperature).unwrap().as_deref(), Some("heat"));
        // `fire` is not float, so the next alias wins.
        assert_eq!(auto.resolve(&f, &grids, GridRole::Flame).unwrap().as_deref(), Some("flames"));
        let b = GridBinding {
            density: Some("heat".into()),
            temperature: Some(String::new()),
            flame: Some("nope".into()),
            velocity: None,
            aliases: None,
        };
        assert_eq!(b.resolve(&f, &grids, GridRole::Density).unwrap().as_deref(), Some("heat"));
        assert_eq!(b.resolve(&f, &grids, GridRole::Temperature).unwrap(), None);
        let err = b.resolve(&f, &grids, GridRole::Flame).unwrap_err().to_string();
        assert!(err.contains("'nope'") && err.contains("x.vdb"), "{err}");
        // A vec3 grid named `density` and no float alias: an error naming it, not silence.
        let vec_only = vec![meta("density", "vec3s"), meta("flame", "float")];
        let err = auto.resolve(&f, &vec_only, GridRole::Density).unwrap_err();
        assert!(matches!(err, VdbError::NotFloat { ref grid, .. } if grid == "density"), "{err}");
        assert_eq!(auto.resolve(&f, &vec_only, GridRole::Temperature).unwrap(), None);
        // A preset's alias table: `heat` is a flame here, not a temperature.
        let table: AliasTable = [&["density"], &["temperature"], &["flame", "heat"]];
        let preset = GridBinding { aliases: Some(table), ..Default::default() };
        assert_eq!(preset.resolve(&f, &grids, GridRole::Flame).unwrap().as_deref(), Some("heat"));
        assert_eq!(preset.resolve(&f, &grids, GridRole::Temperature).unwrap(), None);
        assert_eq!(preset.resolve(&f, &grids, GridRole::Density).unwrap(), None);
    }
}
