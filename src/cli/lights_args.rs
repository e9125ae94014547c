//! [`LightsArgs`]: the flags of `pyrolight lights`, read by the description of a cache's
//! hierarchy (`lights.rs`) and by the light rig (`light_rig.rs`).

use std::path::PathBuf;

use clap::Args;

#[derive(Args, Debug)]
pub struct LightsArgs {
    /// The VDB cache, or a scene file (`.toml`) whose cache, grids, emission and placement are
    /// used (the flags below override it).
    pub file: PathBuf,
    /// Accuracy knob α (r_ℓ = α·h_ℓ), reported as each level's query radius. Default 2.
    #[arg(long)]
    pub alpha: Option<f32>,
    /// Fix the top level ℓmax (default: from the emissive extent).
    #[arg(long)]
    pub top_level: Option<usize>,
    /// Bind a grid explicitly, ROLE=NAME (density, temperature or flame; an empty NAME unbinds).
    #[arg(long = "grid", value_name = "ROLE=NAME")]
    pub grids: Vec<String>,
    /// Blackbody mode: planck, cycles or normalized. Default cycles.
    #[arg(long)]
    pub blackbody: Option<String>,
    /// Emission intensity multiplier. Default 1.
    #[arg(long)]
    pub intensity: Option<f32>,
    /// Also build the shadows (filtered densities and shadow maps) and report them per level.
    #[arg(long)]
    pub shadows: bool,
    /// Density multiplier (σt = density × scale), for --shadows and --shadowed. Default 1.
    #[arg(long)]
    pub density_scale: Option<f32>,
    /// First level with precomputed shadow maps (finer levels march on the fly).
    #[arg(long)]
    pub map_from_level: Option<usize>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write the fire as a UsdLux light rig (`.usda`, one SphereLight per light of one level,
    /// time-sampled per frame) and the same data as JSON beside it (`RIG.json`).
    #[arg(long, value_name = "RIG.usda")]
    pub usd: Option<PathBuf>,
    /// The frames of the rig (the cache path carries a frame pattern): N, A-B, lists.
    #[arg(long, allow_hyphen_values = true, requires = "usd")]
    pub frames: Option<String>,
    /// The rig's budget: the finest level whose lights over all frames number at most N.
    #[arg(long, default_value_t = 256, requires = "usd")]
    pub max_lights: usize,
    /// Fold the smoke's shadowing toward the outside into each rig light's intensity (the mean
    /// exact transmittance over 64 directions to the edge of the density).
    #[arg(long, requires = "usd")]
    pub shadowed: bool,
}
