//! Rendering a frame: the camera, the ray marcher with emission and single scattering, the
//! unbiased path tracer (any number of scattering orders), many-light Monte Carlo, the two
//! placements of lighting (per march sample, or the per-voxel illumination cache of lgh.md §9),
//! motion blur (a shutter time per camera sample, the medium read advected by the velocity),
//! the footprint pyramid of what the march integrates (for pixels larger than voxels),
//! the image buffers and the pipeline that turns a scene file into an image with per-stage
//! timings. Consumes the hierarchy, shadows and medium; writes no files (that is `output`).
//!
//! Five wings, in the order a frame flows through them: `frame` (inputs, plan, pipeline, cost)
//! → `lighting` (single scattering: light source, lattices, illumination cache, surfaces) →
//! `scattering` (multiple scattering: passes, energy balance, thick-smoke rules) → `march` (what
//! a camera ray integrates, and its twins) → `film` (camera, shutter, pixels, image).

mod film;
mod frame;
mod lighting;
mod march;
mod observer;
mod scattering;

pub use film::camera::Camera;
pub use film::deep_pixels::{flatten, DeepPixel};
pub use film::film_plan::FilmPlan;
pub use film::frame_image::{FrameImage, SurfacePlanes};
pub use film::pixel_samples::PixelSamples;
pub use film::shutter_camera::ShutterCamera;
pub use film::tiled_film::{render_deep, render_image, shadow_catcher, CameraRay, CameraSample};
pub use frame::frame_cost::{
    available_memory_bytes, default_memory_limit, emissive_voxel_bound, estimate_frame_cost, estimate_reference_cost,
    format_bytes, format_seconds, lights_memory_bytes, parse_bytes, peak_memory_bytes, shadow_map_bytes, FrameCost,
    Limits,
};
pub use frame::frame_inputs::{
    advection, frame_emission, frame_medium, hierarchy_settings, velocity_units, FrameInputs,
};
pub use frame::frame_plan::{
    film_plan, lgh_plan, LghPlan, MarchPlan, MethodPlan, PassesPlan, Purpose, RenderPlan, SurfacePlan,
};
pub use frame::level_policy::{fire_optical_depth, LevelPolicy};
pub use frame::lit_frame::{lattice_plan, Levels};
pub use frame::pipeline::{
    bake_frame, check_bake_method, render_frame, render_views, BakedFrame, RenderedFrame, StageTimings, ViewRenderer,
};
pub use frame::shutter_energy::ShutterEnergy;
pub use lighting::illumination_cache::IlluminationCache;
pub use lighting::lattice_plan::{
    lattice_spacing, LatticeFractions, LatticeGroup, LatticePlan, Refinement, MAX_LATTICE_SPACING,
};
pub use lighting::light_source::{LightSource, SurfaceQuery};
pub use lighting::scatter_field::{scattered_emission, ScatterField};
pub use lighting::surface_lighting::SurfaceLighting;
pub use march::footprint_pyramid::{footprint_level, footprint_levels_needed, FootprintPyramid, MAX_FOOTPRINT_LEVEL};
pub use march::integrator::{Integrator, Lighting, MarchStep, RaySample};
pub use march::many_light::ManyLight;
pub use march::path_tracer::{PathTracer, EMISSION_SAMPLES_PER_VOXEL};
pub use observer::{Observer, Progress, Silent};
pub use scattering::multiple_scattering::{MultipleScattering, MultipleScatteringSettings, ScatteringPass};
pub use scattering::thick_smoke::thick_smoke_shortfall;
