//! The Lighting Grid Hierarchy (`../shared/design/lgh.md` §2–3): levels of lights built from
//! the level-0 lights by the trilinear splat of Eq. 1 ([`LightHierarchy`]), the distance blend
//! of Eq. 2–4 ([`blend`]), the per-point query that hands each light and its weight to a
//! callback, its brute-force twin ([`BruteForce`]), and one level as a light rig for another
//! renderer ([`LightRig`]). Knows nothing of shadows or phase
//! functions: they plug into the query's callback.

pub mod blend;
mod brute_force;
mod dim_light_merge;
mod fire_extent;
mod hierarchy;
mod light_level;
mod light_rig;

pub use brute_force::BruteForce;
pub use dim_light_merge::merge_dim_lights;
pub use hierarchy::{HierarchySettings, LevelStats, LightHierarchy, LightVisit, QueryParams, MAX_TOP_LEVEL};
pub use light_level::LightLevel;
pub use light_rig::{LightRig, RigLevels, RigLight, RigSample};
