//! Motion blur from the simulation's velocity: blur off or zero velocity changes no
//! bit; 1 and 2 threads agree; a uniformly translating emitter — or a camera translating past a
//! still one — blurs into the analytic streak (the static image convolved with a box of the
//! shutter's travel: its energy kept, its horizontal variance grown by L²/12); Mantaflow's
//! velocity unit holds on the shared bakes; bad velocity input is refused or warned.

use crate::common;

use std::path::{Path, PathBuf};

use pyrolight::eval::luminance;
use pyrolight::motion::{advected_grid, Advection};
use pyrolight::render::{velocity_units, FrameImage, FrameInputs};
use pyrolight::scene::SceneFile;
use pyrolight::vdb::{write_fixture, write_fixture_with_vectors, CacheFile, FixtureGrid, VectorFixtureGrid};

fn load(path: &Path, o: &[&str]) -> SceneFile {
    SceneFile::load(path, &o.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap()
}

fn bits(im: &FrameImage) -> Vec<u32> {
    im.beauty.iter().flat_map(|p| p.map(f32::to_bits)).chain(im.depth.iter().map(|d| d.to_bits())).collect()
}

const VOXEL: f64 = 0.1;

/// A 4³-voxel emitter (flame 1, no smoke) at voxels 14…17 of a 32³ domain (voxel 0.1) with a
/// uniform velocity (`u` world units per frame along x) over the whole domain: a vec3 grid.
fn write_blob(path: &Path, u: f32) {
    let mut blob = Vec::new();
    for i in 14..18 {
        for j in 14..18 {
            for k in 14..18 {
                blob.push(([i, j, k], 1.0));
            }
        }
    }
    let grids = [
        FixtureGrid { name: "density".into(), voxel_size: VOXEL, voxels: blob.clone(), ..Default::default() },
        FixtureGrid { name: "flame".into(), voxel_size: VOXEL, voxels: blob, ..Default::default() },
    ];
    let mut voxels = Vec::new();
    for i in 0..32 {
        for j in 0..32 {
            for k in 0..32 {
                voxels.push(([i, j, k], [u, 0.0, 0.0]));
            }
        }
    }
    let v = VectorFixtureGrid { name: "velocity".into(), voxel_size: VOXEL, staggered: false, voxels };
    write_fixture_with_vectors(&CacheFile::new(path), &grids, &[v]).unwrap();
}

/// The blob's scene: seen from 20 units along −y through a 4° lens (rays within 2° of the axis,
/// so the emitter's path length barely changes across the streak), emission only (σt = 0),
/// 96×48 pixels.
fn blob_scene(dir: &Path, cache: &str, extra: &str) -> PathBuf {
    let path = dir.join("scene.toml");
    std::fs::write(
        &path,
        format!(
            "[camera]\nposition = [1.6, -18.4, 1.6]\nlook_at = [1.6, 1.6, 1.6]\nfov = 4.0\nresolution = [96, 48]\n\n\
             [volume]\npath = \"{cache}\"\ndensity_scale = 0.0\nvelocity_unit = \"frame\"\nvelocity_scale = 1.0\n\n\
             [lighting]\nscattering = false\n\n[render]\nspp = 64\n\n[output]\npath = \"out.####.exr\"\n{extra}"
        ),
    )
    .unwrap();
    path
}

/// Energy (sum of luminance) and horizontal mean and variance (pixels) of an image.
fn moments(im: &FrameImage) -> (f64, f64, f64) {
    let (mut e, mut m1, mut m2) = (0.0, 0.0, 0.0);
    for (i, p) in im.beauty.iter().enumerate() {
        let l = luminance([p[0], p[1], p[2]]);
        let x = (i as u32 % im.width) as f64 + 0.5;
        e += l;
        m1 += l * x;
        m2 += l * x * x;
    }
    let mean = m1 / e;
    (e, mean, m2 / e - mean * mean)
}

/// The squared streak length in pixels of a travel `d` (world) across a 4° field of view
/// `width` pixels wide, for an emitter spanning depths `near`…`far` from the camera: the mean
/// of 1/depth² over a uniform depth is 1/(near·far).
fn streak_squared(d: f64, near: f64, far: f64, width: f64) -> f64 {
    (d * width / (2.0 * 2f64.to_radians().tan())).powi(2) / (near * far)
}

/// The blob's voxel centres lie 19.8 to 20.1 from the camera.
const NEAR: f64 = 19.8;
const FAR: f64 = 20.1;

#[test]
fn a_translating_emitter_blurs_into_the_analytic_streak() {
    let dir = common::scratch("mb_streak");
    write_blob(&dir.join("blob.0010.vdb"), 0.8);
    let scene = blob_scene(&dir, "blob.0010.vdb", "");
    let still = common::render_on(&load(&scene, &[]), 2).image;
    let blurred = load(&scene, &["motion_blur.enabled=true", "motion_blur.shutter=1.0"]);
    let moving = common::render_on(&blurred, 2).image;
    let (e0, c0, v0) = moments(&still);
    let (e1, c1, v1) = moments(&moving);
    // 0.8 world units over the shutter.
    let l2 = streak_squared(0.8, NEAR, FAR, 96.0);
    let grown = v1 - v0;
    eprintln!("energy {e0:.4} -> {e1:.4}; centre {c0:.3} -> {c1:.3}; variance {v0:.3} -> {v1:.3} (+{grown:.3}, L²/12 = {:.3})", l2 / 12.0);
    assert!((e1 / e0 - 1.0).abs() < 0.005, "energy {e0} -> {e1}");
    assert!((c1 - c0).abs() < 0.05, "the centred shutter keeps the centre: {c0} -> {c1}");
    assert!((grown / (l2 / 12.0) - 1.0).abs() < 0.02, "variance grew {grown}, expected {}", l2 / 12.0);
    let l = l2.sqrt();
    // A half-frame shutter opening at the frame moves the centre by a quarter of the streak.
    let start = load(&scene, &["motion_blur.enabled=true", "motion_blur.shutter=0.5", "motion_blur.position=start"]);
    let (_, c2, _) = moments(&common::render_on(&start, 2).image);
    assert!(((c2 - c0) / (l / 4.0) - 1.0).abs() < 0.02, "start: centre {c0} -> {c2}, expected +{}", l / 4.0);
    // 1 and 2 threads agree bit for bit.
    assert_eq!(bits(&common::render_on(&blurred, 1).image), bits(&moving));
    // The path tracer reads every point of a path at its time: the same streak.
    let traced = load(
        &scene,
        &["motion_blur.enabled=true", "motion_blur.shutter=1.0", "render.method=pathtrace", "render.spp=256"],
    );
    let (e3, c3, v3) = moments(&common::render_on(&traced, 2).image);
    eprintln!("path tracer: energy {e3:.4}, centre {c3:.3}, variance {v3:.3}");
    assert!((e3 / e1 - 1.0).abs() < 0.02 && (c3 - c1).abs() < 0.3, "path tracer: {e3} at {c3}; march {e1} at {c1}");
    assert!((v3 / v1 - 1.0).abs() < 0.03, "path tracer variance {v3}, march {v1}");
}

/// A camera file whose camera translates by −0.8 per frame past a still emitter: the same
/// streak as the emitter moving (the camera keeps its orientation).
#[test]
fn a_moving_camera_blurs_a_still_emitter_by_its_travel() {
    let dir = common::scratch("mb_camera");
    write_blob(&dir.join("blob.0010.vdb"), 0.0);
    let key = |f: i64| {
        let x = 1.6 - 0.8 * (f - 10) as f64;
        format!("{{\"frame\": {f}, \"position\": [{x}, -18.4, 1.6], \"look_at\": [{x}, 1.6, 1.6]}}")
    };
    std::fs::write(dir.join("cam.json"), format!("{{\"frames\": [{}, {}, {}]}}", key(9), key(10), key(11))).unwrap();
    let scene = blob_scene(&dir, "blob.####.vdb", "");
    let with = |o: &[&str]| {
        let mut all = vec!["camera.file=\"cam.json\""];
        all.extend_from_slice(o);
        common::render_on(&load(&scene, &all).for_frame(10).unwrap(), 2).image
    };
    let still = with(&[]);
    let moving = with(&["motion_blur.enabled=true", "motion_blur.shutter=1.0"]);
    // The motion vectors carry the camera's motion: the still emitter moves right on screen as
    // the camera moves left, 0.8 units per frame.
    let vectors = with(&["output.motion_vectors=true"]);
    let expect = (0.8 * 96.0 / (2.0 * 2f64.to_radians().tan() * 19.95)) as f32;
    let brightest = vectors.beauty.iter().map(|p| p[0]).fold(0.0f32, f32::max);
    for (p, m) in vectors.beauty.iter().zip(vectors.motion.as_ref().unwrap()) {
        if p[0] > 0.1 * brightest {
            assert!((m[0] / expect - 1.0).abs() < 0.02 && m[1].abs() < 0.01 * expect, "{m:?}, expected [{expect}, 0]");
        }
    }
    let (e0, _, v0) = moments(&still);
    let (e1, _, v1) = moments(&moving);
    let l2 = streak_squared(0.8, NEAR, FAR, 96.0);
    eprintln!("camera: energy {e0:.4} -> {e1:.4}; variance {v0:.3} -> {v1:.3} (L²/12 = {:.3})", l2 / 12.0);
    assert!((e1 / e0 - 1.0).abs() < 0.01, "energy {e0} -> {e1}");
    assert!(((v1 - v0) / (l2 / 12.0) - 1.0).abs() < 0.02, "variance {v0} -> {v1}");
}

#[test]
fn blur_off_or_zero_velocity_changes_no_bit() {
    let dir = common::scratch("mb_identity");
    let scene = common::example_view_scene(&dir, &common::bundled_frame(), [48, 27], 4.0, "[render]\nspp = 2\n");
    let plain = common::render_on(&load(&scene, &[]), 2).image;
    let off = common::render_on(&load(&scene, &["motion_blur.enabled=false", "motion_blur.shutter=2.0"]), 2).image;
    assert_eq!(bits(&off), bits(&plain), "blur off");
    let zero = load(&scene, &["motion_blur.enabled=true", "volume.velocity_scale=0.0"]);
    assert_eq!(bits(&common::render_on(&zero, 2).image), bits(&plain), "zero velocity");
    // On, the real velocity changes the image, the same on 1 and 2 threads.
    let on = load(&scene, &["motion_blur.enabled=true"]);
    let two = common::render_on(&on, 2).image;
    assert_ne!(bits(&two), bits(&plain));
    assert_eq!(bits(&common::render_on(&on, 1).image), bits(&two));
}

/// The Blender Mantaflow preset's velocity unit (0.08 voxels per frame per unit) carries a
/// frame's smoke (its density-weighted centroid) onto the next frame's better than half or
/// twice it does, on the rising plume of mantaflow64 (frames 30 → 31 and 40 → 41) and the
/// fireball of mantaflow128 (16 → 17).
#[test]
fn the_mantaflow_velocity_unit_moves_the_smoke_as_the_next_frame_shows() {
    let Some(data) = common::shared_data() else { return };
    let dir = common::scratch("mb_unit");
    for (res, frame) in [("mantaflow64", 30), ("mantaflow64", 40), ("mantaflow128", 16)] {
        let path = |f: i64| data.join(format!("{res}/explosion.{f:04}.vdb"));
        let scene_at = |f: i64, scale: f32| {
            let s = common::example_view_scene(
                &dir,
                &path(f),
                [8, 8],
                1.0,
                "[motion_blur]\nenabled = true\nshutter = 2.0\n",
            );
            let mut s = load(&s, &[]);
            s.volume.velocity_scale = Some(scale);
            s
        };
        let next = scene_at(frame + 1, 0.08);
        let next = FrameInputs::load(&next).unwrap();
        let target = next.grids.density().unwrap();
        // The density-weighted centroid of a grid (world): the smoke's mass moves with the
        // velocity, whatever diffuses or dissipates about it.
        let centroid = |g: &pyrolight::grid::SparseGrid| {
            let (mut m, mut c) = (0.0f64, glam::DVec3::ZERO);
            g.for_each_voxel(|ijk, v| {
                m += v as f64;
                c += g.transform().voxel_centre(ijk).as_dvec3() * v as f64;
            });
            c / m
        };
        let goal = centroid(target);
        let error = |scale: f32| {
            let scene = scene_at(frame, scale);
            let inputs = FrameInputs::load(&scene).unwrap();
            let advection = Advection::new(inputs.grids.velocity().unwrap(), velocity_units(&scene), 1.0);
            let moved = advected_grid(inputs.grids.density().unwrap(), &advection, 1.0, 1);
            (centroid(&moved) - goal).length()
        };
        let (still, half, unit, double) = (error(0.0), error(0.04), error(0.08), error(0.16));
        eprintln!(
            "{res} {frame} -> {}: centroid off by {still:.5} still, {half:.5} at 0.04, {unit:.5} at 0.08, {double:.5} at 0.16",
            frame + 1
        );
        assert!(unit < half && unit < double && unit < 0.7 * still, "{res} {frame}: {still} {half} {unit} {double}");
    }
}

#[test]
fn bad_velocity_input_is_refused_or_warned() {
    let dir = common::scratch("mb_bad");
    let run = |scene: &Path, o: &[&str]| {
        let mut args = vec!["render".to_string(), scene.display().to_string()];
        for s in o {
            args.push("--set".into());
            args.push(s.to_string());
        }
        std::process::Command::new(env!("CARGO_BIN_EXE_pyrolight")).args(&args).output().unwrap()
    };
    // No velocity in the file: a warning naming what was looked for, then no blur.
    let mut blob = Vec::new();
    for i in 14..18 {
        blob.push(([i, 15, 15], 1.0));
    }
    let fixture = |name: &str, voxels: Vec<([i32; 3], f32)>| FixtureGrid {
        name: name.into(),
        voxel_size: VOXEL,
        voxels,
        ..Default::default()
    };
    write_fixture(
        &CacheFile::new(dir.join("plain.0010.vdb")),
        &[fixture("density", blob.clone()), fixture("flame", blob.clone())],
    )
    .unwrap();
    let scene = blob_scene(&dir, "plain.0010.vdb", "");
    let o = run(&scene, &["motion_blur.enabled=true", "render.spp=1", "output.path=\"out.exr\""]);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("no velocity") && err.contains("'vel.x/.y/.z'") && err.contains("without blur"), "{err}");
    // A float grid named like the velocity, without components: an input error naming it.
    write_fixture(
        &CacheFile::new(dir.join("wrong.0010.vdb")),
        &[fixture("density", blob.clone()), fixture("flame", blob.clone()), fixture("vel", blob.clone())],
    )
    .unwrap();
    let o = run(&blob_scene(&dir, "wrong.0010.vdb", ""), &["motion_blur.enabled=true", "output.path=\"out.exr\""]);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("wrong.0010.vdb") && err.contains("'vel'") && err.contains("vec3"), "{err}");
    // NaN in a split velocity: refused, naming the grid.
    let mut nan = blob.clone();
    nan[1].1 = f32::NAN;
    write_fixture(
        &CacheFile::new(dir.join("nan.0010.vdb")),
        &[
            fixture("density", blob.clone()),
            fixture("flame", blob.clone()),
            fixture("vel.x", nan),
            fixture("vel.y", blob.clone()),
            fixture("vel.z", blob.clone()),
        ],
    )
    .unwrap();
    let o = run(&blob_scene(&dir, "nan.0010.vdb", ""), &["motion_blur.enabled=true", "output.path=\"out.exr\""]);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("'vel.x'") && err.contains("NaN"), "{err}");
    // A velocity spike that would carry the smoke across the world: shortened, with a warning,
    // in the time of an ordinary frame.
    write_blob(&dir.join("spike.0010.vdb"), 1.0e6);
    let o = run(
        &blob_scene(&dir, "spike.0010.vdb", ""),
        &["motion_blur.enabled=true", "render.spp=2", "output.path=\"spike.exr\""],
    );
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("shortened") && err.contains("velocity_outlier_threshold"), "{err}");
    // A negative shutter: a scene error naming the key.
    let o = run(&scene, &["motion_blur.shutter=-1"]);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(4), "{err}");
    assert!(err.contains("motion_blur.shutter") && err.contains("≥ 0"), "{err}");
}

/// `output.motion_vectors`: every pixel that sees the emitter moving 0.8 world units per frame
/// along x holds its screen motion, 0.8 × (pixels per world unit at its depth) right and none
/// up; pixels that see nothing hold 0; the beauty does not change; the EXR has `motion.u/.v`.
#[test]
fn motion_vectors_give_the_screen_motion_of_what_a_pixel_sees() {
    let dir = common::scratch("mb_vectors");
    write_blob(&dir.join("blob.0010.vdb"), 0.8);
    let scene = blob_scene(&dir, "blob.0010.vdb", "");
    let plain = common::render_on(&load(&scene, &[]), 2).image;
    let with = common::render_on(&load(&scene, &["output.motion_vectors=true"]), 2).image;
    assert_eq!(bits(&with), bits(&plain), "the vectors change no pixel of the beauty");
    assert!(plain.motion.is_none());
    let motion = with.motion.as_ref().unwrap();
    // The blob's centre lies 19.95 from the camera.
    let expect = (0.8 * 96.0 / (2.0 * 2f64.to_radians().tan() * 19.95)) as f32;
    let brightest = with.beauty.iter().map(|p| p[0]).fold(0.0f32, f32::max);
    let mut seen = 0;
    for (p, m) in with.beauty.iter().zip(motion) {
        if p[0] > 0.1 * brightest {
            seen += 1;
            assert!((m[0] / expect - 1.0).abs() < 0.02 && m[1].abs() < 0.01 * expect, "{m:?}, expected [{expect}, 0]");
        } else if p[0] == 0.0 {
            assert_eq!(*m, [0.0, 0.0]);
        }
    }
    assert!(seen > 20, "{seen} pixels see the blob");
    // The EXR carries them as motion.u and motion.v.
    let out = dir.join("vectors.exr");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_pyrolight"))
        .args(["render", scene.to_str().unwrap(), "-q", "-o", out.to_str().unwrap()])
        .args(["--set", "output.motion_vectors=true", "--set", "render.spp=1", "--set", "output.png=\"\""])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let image = exr::prelude::read_all_data_from_file(&out).unwrap();
    let names: Vec<String> = image.layer_data[0].channel_data.list.iter().map(|c| c.name.to_string()).collect();
    assert!(names.contains(&"motion.u".to_string()) && names.contains(&"motion.v".to_string()), "{names:?}");
}

/// The frame estimate that refuses frames counts the velocity grid and the blurred march.
#[test]
fn the_frame_estimate_counts_the_velocity_and_the_blurred_march() {
    let dir = common::scratch("mb_estimate");
    let scene = common::example_view_scene(&dir, &common::bundled_frame(), [64, 36], 4.0, "");
    let cost = |o: &[&str]| {
        let s = load(&scene, o);
        let inputs = FrameInputs::load(&s).unwrap();
        common::frame_cost(&inputs)
    };
    let row = |rows: &[(&'static str, f64)], name: &str| rows.iter().find(|r| r.0 == name).map(|r| r.1);
    let (off, on) = (cost(&[]), cost(&["motion_blur.enabled=true"]));
    assert_eq!(row(&off.memory, "velocity"), None);
    assert!(row(&on.memory, "velocity").unwrap() > 60447.0 * 12.0, "{:?}", on.memory);
    let ratio = row(&on.seconds, "render").unwrap() / row(&off.seconds, "render").unwrap();
    assert!((ratio - 1.5).abs() < 1e-9, "{ratio}");
}

/// Mean luminance of an image's beauty.
fn mean_luminance(im: &FrameImage) -> f64 {
    im.beauty.iter().map(|p| luminance([p[0], p[1], p[2]])).sum::<f64>() / im.beauty.len() as f64
}

/// Reading the expanding fireball of mantaflow64 frame 12 at x − τ·v over the shutter adds
/// light no smoke emitted: a 2-frame shutter keeps the unblurred frame's mean luminance within
/// a few per cent (emission only and lit) and does not warn; a 100-frame shutter warns, naming
/// the frame and what the advection does to the smoke's light.
#[test]
fn a_long_shutter_that_adds_light_warns() {
    let Some(data) = common::shared_data() else { return };
    let dir = common::scratch("mb_energy");
    let cache = data.join("mantaflow64/explosion.0012.vdb");
    let scene = common::example_view_scene(&dir, &cache, [64, 48], 4.0, "[render]\nspp = 4\n");
    let mean = |o: &[&str]| mean_luminance(&common::render_on(&load(&scene, o), 2).image);
    for lit in ["false", "true"] {
        let scattering = format!("lighting.scattering={lit}");
        let gain = mean(&[&scattering, "motion_blur.enabled=true", "motion_blur.shutter=2"]) / mean(&[&scattering]);
        eprintln!("scattering {lit}, a 2-frame shutter: mean luminance × {gain:.4} of the unblurred frame's");
        assert!((gain - 1.0).abs() < 0.04, "{scattering}: × {gain}");
    }
    let run = |shutter: &str| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_pyrolight"))
            .args(["render", scene.to_str().unwrap(), "-q", "-o", dir.join("long.exr").to_str().unwrap()])
            .args(["--set", "motion_blur.enabled=true", "--set", &format!("motion_blur.shutter={shutter}")])
            .args(["--set", "output.png="])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", common::stderr(&o));
        common::stderr(&o)
    };
    assert!(!run("2").contains("emitted light"), "a 2-frame shutter warns");
    let err = run("100");
    assert!(err.contains("frame 12") && err.contains("emitted light by +") && err.contains("shutter"), "{err}");
}

/// A `camera.file` whose next frame's camera sits inside the moved smoke: the points the
/// pixels see lie about its camera plane, where the projection divides by ~0 or a negative
/// depth. Every motion vector stays finite and no longer than the image's diagonal, and a
/// warning names the frame.
#[test]
fn motion_vectors_stay_finite_where_the_next_camera_is_inside_the_smoke() {
    let dir = common::scratch("mb_vectors_inside");
    write_blob(&dir.join("blob.0010.vdb"), 0.8);
    // Frame 11's camera at the moved blob's centre (1.6 + 0.8 along x), looking along +y.
    std::fs::write(
        dir.join("cam.json"),
        r#"{ "frames": [
  { "frame": 10, "position": [1.6, -18.4, 1.6], "look_at": [1.6, 1.6, 1.6], "fov": 4 },
  { "frame": 11, "position": [2.4, 1.6, 1.6], "look_at": [2.4, 2.6, 1.6], "fov": 90 }
] }"#,
    )
    .unwrap();
    let scene = blob_scene(&dir, "blob.0010.vdb", "");
    let set = ["output.motion_vectors=true", "camera.file=cam.json", "render.spp=4"];
    let image = common::render_on(&load(&scene, &set), 2).image;
    let motion = image.motion.as_ref().unwrap();
    let diagonal = (96f32 * 96.0 + 48.0 * 48.0).sqrt();
    let moving = motion.iter().filter(|m| m[0] != 0.0 || m[1] != 0.0).count();
    assert!(moving > 20, "{moving} pixels move");
    for m in motion {
        assert!(m[0].is_finite() && m[1].is_finite() && m[0].hypot(m[1]) <= diagonal * 1.0001, "{m:?}");
    }
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_pyrolight"))
        .args(["render", scene.to_str().unwrap(), "-q", "-o", dir.join("inside.exr").to_str().unwrap()])
        .args(set.iter().flat_map(|s| ["--set", s]))
        .args(["--set", "output.png="])
        .output()
        .unwrap();
    let err = common::stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("frame 11") && err.contains("motion vectors are clamped"), "{err}");
}
