//! pyrolight's integration tests as one binary: every module below used to be its own test
//! binary, each linking OpenVDB on its own (22 links, most of the tests' build time). The
//! modules follow the data flow, each named for what it tests; `common` holds the helpers
//! (scratch directories, the small synthetic explosion, `../shared/data` with its skip rule).
//! Run one module with `cargo test --test it farm::`.

mod common;

// The cache: loading through the shim, corrupt copies, placement in the world, host presets.
mod fuzz_caches;
mod placement;
mod presets;
mod vdb_loading;

// Lights and the hierarchy.
mod fire_level;
mod lgh_unshadowed;

// Shadows and the illumination stage.
mod illumination;
mod shadows;

// The integrators and their twins, against each other and against Cycles.
mod cycles;
mod failure_cases;
mod many_light;
mod motion_blur;
mod multiple_scattering;
mod pathtrace;
mod reference;
mod render;
mod stability;
mod surface;

// The scene file, the camera file and the command line.
mod camera_file;
mod cli;
mod hardening;
mod job_inputs;
mod messages;
mod readme_keys;
mod scene_validation;

// Outputs for other renderers.
mod bake;
mod deep;
mod light_rig;

// Render farms.
mod farm;
mod openjd;
