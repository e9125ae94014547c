//! `pyrolight bake`: the baked VDB's grids (the cache's copied as read, the
//! `scatter` grid with its unit), the bake closing on the lit render when pyrolight renders it
//! back as emission with scattering off, and its farm and bad-input behaviour. Runs on the
//! bundled example frame (mantaflow128 frame 16), at small frames.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use pyrolight::eval::{mean_luminance_ratio, relative_rmse};
use pyrolight::scene::SceneFile;
use pyrolight::vdb::{
    list_grids, read_float_grids, read_vector_grid, write_fixture_with_vectors, CacheFile, FixtureGrid,
    VectorFixtureGrid,
};

fn pyrolight() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pyrolight"))
}

fn bake(scene: &Path, args: &[&str]) -> Output {
    pyrolight().arg("bake").arg(scene).arg("-q").args(args).output().unwrap()
}

fn example_scene(name: &str, res: [u32; 2], density_scale: f32) -> (PathBuf, PathBuf) {
    let dir = common::scratch(name);
    let scene = common::example_view_scene(&dir, &common::bundled_frame(), res, density_scale, "[render]\nspp = 4\n");
    (dir, scene)
}

fn sum(a: &[[f32; 3]], b: &[[f32; 3]]) -> Vec<[f32; 3]> {
    a.iter().zip(b).map(|(x, y)| [x[0] + y[0], x[1] + y[1], x[2] + y[2]]).collect()
}

fn difference(a: &[[f32; 3]], b: &[[f32; 3]]) -> Vec<[f32; 3]> {
    a.iter().zip(b).map(|(x, y)| [x[0] - y[0], x[1] - y[1], x[2] - y[2]]).collect()
}

/// Bakes the example at `density_scale`, renders it back with `lighting.scattering = false`
/// and the `scatter` grid as emission, and returns (image error, error of the scattered light
/// alone, its mean ratio) against the lit render: the scattered light the camera sees in the
/// re-render is its emission minus the fire's (the same grids, samples and transmittance).
fn closure(name: &str, density_scale: f32) -> (f64, f64, f64) {
    let (dir, scene) = example_scene(name, [80, 60], density_scale);
    let baked = dir.join("baked.vdb");
    let o = bake(&scene, &["-o", baked.to_str().unwrap()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let lit = SceneFile::load(&scene, &[]).unwrap();
    let back = SceneFile::load(
        &scene,
        &[
            format!("volume.path=\"{}\"", baked.display()),
            "lighting.scattering=false".into(),
            "volume.emission.scatter_grid=\"scatter\"".into(),
        ],
    )
    .unwrap();
    let (lit, back) = (common::render_on(&lit, 2).image, common::render_on(&back, 2).image);
    let scattered = sum(&lit.scattering, &lit.multiple_scattering);
    let seen = difference(&back.emission, &lit.emission);
    assert!(back.scattering.iter().chain(&back.multiple_scattering).all(|p| p == &[0.0; 3]), "nothing scatters");
    (relative_rmse(&back.rgb(), &lit.rgb()), relative_rmse(&seen, &scattered), mean_luminance_ratio(&seen, &scattered))
}

#[test]
fn a_bake_rendered_back_as_emission_closes_on_the_lit_render() {
    // The difference is the interpolation: the host (and this re-render) interpolates the
    // product σs·L baked at the voxels, the march multiplies σs and L each interpolated.
    // Measured at 80×60, 4 spp: default look (density ×1) 0.18% image, 2.0% of the scattered
    // light; dense (×8) 0.93% image, 2.3% of the scattered light.
    for (density, image_bound, scattered_bound) in [(1.0, 0.01, 0.05), (8.0, 0.02, 0.05)] {
        let (image, scattered, ratio) = closure(&format!("bake_closure_{density}"), density);
        eprintln!("density x{density}: image {image:.4}, scattered light {scattered:.4}, mean ratio {ratio:.4}");
        assert!(image < image_bound, "density x{density}: image error {image}");
        assert!(scattered < scattered_bound, "density x{density}: scattered-light error {scattered}");
        assert!((ratio - 1.0).abs() < 0.02, "density x{density}: scattered light mean ratio {ratio}");
    }
}

#[test]
fn the_baked_file_holds_the_cache_as_read_and_the_scatter_grid() {
    let (dir, scene) = example_scene("bake_contents", [16, 12], 8.0);
    let baked = dir.join("baked.vdb");
    let o = bake(&scene, &["-o", baked.to_str().unwrap(), "--half"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let input = list_grids(&CacheFile::new(common::bundled_frame())).unwrap();
    let output = list_grids(&CacheFile::new(&baked)).unwrap();
    for g in &input {
        let copy = output.iter().find(|o| o.name == g.name).unwrap_or_else(|| panic!("grid {} copied", g.name));
        assert_eq!(
            (&copy.value_type, copy.file_voxel_count, copy.world_from_index, copy.saved_as_half),
            (&g.value_type, g.file_voxel_count, g.world_from_index, g.saved_as_half),
            "{} as read",
            g.name
        );
    }
    let scatter = output.iter().find(|o| o.name == "scatter").expect("a scatter grid");
    let density = input.iter().find(|g| g.name == "density").unwrap();
    assert_eq!(scatter.value_type, "vec3s");
    assert!(scatter.saved_as_half, "--half");
    assert_eq!(scatter.world_from_index, density.world_from_index, "on the density's index space");
    assert!(scatter.meta_names.iter().any(|m| m == "unit"), "{:?}", scatter.meta_names);
    // Sparse where the light is: no more voxels than the density holds, and light in them.
    let [r, g, b] = read_vector_grid(&CacheFile::new(&baked), "scatter").unwrap();
    assert!(r.active_voxel_count > 0 && r.active_voxel_count <= density.file_voxel_count as u64);
    assert!(r.value_min >= 0.0 && g.value_max > 0.0 && b.value_mean > 0.0);
}

#[test]
fn bad_bakes_are_refused_and_write_nothing() {
    let (dir, scene) = example_scene("bake_refused", [16, 12], 1.0);
    // Over its own input.
    let cache = dir.join("explosion.0016.vdb");
    std::fs::copy(common::bundled_frame(), &cache).unwrap();
    let text = std::fs::read_to_string(&scene)
        .unwrap()
        .replace(&common::bundled_frame().display().to_string(), "explosion.0016.vdb");
    std::fs::write(&scene, text).unwrap();
    let before = std::fs::read(&cache).unwrap();
    let o = bake(&scene, &["-o", cache.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(5), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("never writes over its inputs"), "{}", common::stderr(&o));
    assert_eq!(std::fs::read(&cache).unwrap(), before, "the input is untouched");
    // Not a .vdb name; a method with no hierarchy; a missing cache.
    let out = dir.join("out.vdb");
    let o = bake(&scene, &["-o", dir.join("out.exr").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(5), "{}", common::stderr(&o));
    let o = bake(&scene, &["-o", out.to_str().unwrap(), "--set", "render.method=\"pathtrace\""]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("render.method must be \"lgh\""), "{}", common::stderr(&o));
    let o = bake(&scene, &["-o", out.to_str().unwrap(), "--set", "volume.path=\"gone.vdb\""]);
    assert_eq!(o.status.code(), Some(3), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("gone.vdb"), "{}", common::stderr(&o));
    let left: Vec<String> =
        common::listing(&dir).into_iter().filter(|f| f != "scene.toml" && f != "explosion.0016.vdb").collect();
    assert!(left.is_empty(), "nothing written: {left:?}");
}

#[test]
fn a_bake_batch_skips_complete_frames_and_remakes_cut_ones() {
    let dir = common::scratch("bake_batch");
    for f in [1, 2] {
        std::fs::copy(common::bundled_frame(), dir.join(format!("explosion.{f:04}.vdb"))).unwrap();
    }
    let scene = common::example_view_scene(&dir, Path::new("explosion.{frame:04}.vdb"), [8, 6], 1.0, "");
    let pattern = dir.join("baked.####.vdb");
    let stats = dir.join("stats.jsonl");
    let args = ["-o", pattern.to_str().unwrap(), "--frames", "1-2", "--stats", stats.to_str().unwrap()];
    let o = bake(&scene, &args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let lines = std::fs::read_to_string(&stats).unwrap();
    assert_eq!(lines.lines().filter(|l| l.contains("\"status\":\"ok\"")).count(), 2, "{lines}");
    // Frame 2 cut short: it is baked again; frame 1 is skipped.
    let two = dir.join("baked.0002.vdb");
    let bytes = std::fs::read(&two).unwrap();
    std::fs::write(&two, &bytes[..bytes.len() / 2]).unwrap();
    let o = bake(&scene, &[&args[..], &["--skip-existing"]].concat());
    assert!(o.status.success(), "{}", common::stderr(&o));
    let lines = std::fs::read_to_string(&stats).unwrap();
    assert!(lines.lines().next().unwrap().contains("\"status\":\"skipped\""), "{lines}");
    assert!(lines.lines().nth(1).unwrap().contains("\"status\":\"ok\""), "{lines}");
    assert_eq!(std::fs::read(&two).unwrap().len(), bytes.len(), "remade whole");
}

/// The small explosion (density and flame, bound) with `extra` grids beside them, at `path`.
fn small_explosion_with(path: &Path, extra: &[FixtureGrid], vectors: &[VectorFixtureGrid]) {
    let small = path.with_extension("base.vdb");
    common::write_small_explosion(&small);
    let file = CacheFile::new(&small);
    let mut grids: Vec<FixtureGrid> = read_float_grids(&file, &["density".into(), "flame".into()])
        .unwrap()
        .into_iter()
        .map(|g| {
            let mut voxels = Vec::new();
            for (l, o) in g.leaf_origins.iter().enumerate() {
                for i in 0..512 {
                    let v = g.leaf_values[l * 512 + i];
                    let c = [o[0] + (i as i32 >> 6), o[1] + ((i as i32 >> 3) & 7), o[2] + (i as i32 & 7)];
                    if v != 0.0 {
                        voxels.push((c, v));
                    }
                }
            }
            FixtureGrid { name: g.name, voxel_size: 0.05, voxels, ..Default::default() }
        })
        .collect();
    std::fs::remove_file(&small).unwrap();
    grids.extend_from_slice(extra);
    write_fixture_with_vectors(&CacheFile::new(path), &grids, vectors).unwrap();
}

fn small_bake_scene(dir: &Path) -> PathBuf {
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "[camera]\nposition = [2.0, -1.0, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nfov = 30.0\nresolution = [24, 16]\n\n\
         [volume]\npath = \"small.0007.vdb\"\ndensity_scale = 4.0\nalbedo = [0.8, 0.8, 0.8]\n\n[render]\nspp = 1\n",
    )
    .unwrap();
    scene
}

/// `pyrolight info FILE` as a process.
fn info(file: &Path) -> Output {
    pyrolight().arg("info").arg(file).output().unwrap()
}

#[test]
fn a_bake_refuses_grids_it_cannot_copy_whole_and_its_output_passes_info() {
    let dir = common::scratch("bake_copies_checked");
    let scene = small_bake_scene(&dir);
    let junk = |name: &str, values: &[f32]| FixtureGrid {
        name: name.into(),
        voxel_size: 0.05,
        voxels: values.iter().enumerate().map(|(i, &v)| ([40 + i as i32, 40, 30], v)).collect(),
        ..Default::default()
    };
    // Unbound grids the render never reads: NaN and infinite voxels beside huge finite ones; a
    // NaN velocity (bound only with motion blur).
    small_explosion_with(&dir.join("nan.0007.vdb"), &[junk("junk", &[f32::NAN, 1.7e38, -1.7e38, f32::INFINITY])], &[]);
    let velocity = VectorFixtureGrid {
        name: "vel".into(),
        voxel_size: 0.05,
        voxels: vec![([40, 40, 30], [f32::NAN, 0.0, 0.0])],
        ..Default::default()
    };
    small_explosion_with(&dir.join("nanvel.0007.vdb"), &[], &[velocity]);
    // An unbound grid whose active voxels disagree with its metadata (OpenVDB reads a cut grid
    // as a partial tree): its `file_voxel_count` raised by one.
    let shadow: Vec<f32> = vec![-1.0; 20];
    small_explosion_with(&dir.join("count.0007.vdb"), &[junk("shadow", &shadow)], &[]);
    let mut bytes = std::fs::read(dir.join("count.0007.vdb")).unwrap();
    let key = b"file_voxel_count";
    let at: Vec<usize> = bytes.windows(key.len()).enumerate().filter(|(_, w)| *w == key).map(|(i, _)| i).collect();
    assert_eq!(at.len(), 3, "one count per grid");
    // The key, then the type name ("int64", length-prefixed), the value's size (8), the value.
    let value = at[2] + key.len() + 4 + 5 + 4;
    assert_eq!(&bytes[at[2] + key.len() + 4..value - 4], b"int64");
    assert_eq!(i64::from_le_bytes(bytes[value..value + 8].try_into().unwrap()), 20, "the shadow grid's count");
    bytes[value..value + 8].copy_from_slice(&21i64.to_le_bytes());
    std::fs::write(dir.join("count.0007.vdb"), &bytes).unwrap();
    let o = info(&dir.join("count.0007.vdb"));
    assert_eq!(o.status.code(), Some(3), "info calls it truncated: {}", common::stderr(&o));
    for (cache, words) in [
        (
            "nan.0007.vdb",
            &["nan.0007.vdb", "(frame 7)", "grid 'junk'", "2 of its 4 active voxels are NaN or infinite"][..],
        ),
        ("nanvel.0007.vdb", &["nanvel.0007.vdb", "(frame 7)", "grid 'vel'", "1 of its 1 active voxels"][..]),
        (
            "count.0007.vdb",
            &["count.0007.vdb", "(frame 7)", "truncated", "grid 'shadow' has 20 active voxels, its metadata says 21"][..],
        ),
    ] {
        let out = dir.join("baked.vdb");
        let o = bake(&scene, &["-o", out.to_str().unwrap(), "--set", &format!("volume.path=\"{cache}\"")]);
        let e = common::stderr(&o);
        assert_eq!(o.status.code(), Some(3), "{cache}: {e}");
        for w in words {
            assert!(e.contains(w), "{cache}: '{w}' not in: {e}");
        }
        assert!(!e.contains("illumination"), "{cache}: refused before the light is computed: {e}");
        let left: Vec<String> =
            common::listing(&dir).into_iter().filter(|f| f.starts_with("baked") || f.starts_with('.')).collect();
        assert!(left.is_empty(), "{cache}: nothing written: {left:?}");
    }
    // Huge finite values are copied as the file holds them, and the baked file passes `info`.
    small_explosion_with(&dir.join("small.0007.vdb"), &[junk("junk", &[1.7e38, -1.7e38])], &[]);
    let out = dir.join("baked.vdb");
    let o = bake(&scene, &["-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let o = info(&out);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}{}", common::stderr(&o));
    assert!(text.contains("junk") && text.contains("1.7000e38") && text.contains("scatter"), "{text}");
    assert!(!text.contains("NaN/inf"), "{text}");
}

#[test]
fn a_half_bake_beyond_the_half_range_is_refused_and_a_float_one_bakes() {
    let dir = common::scratch("bake_half_overflow");
    let scene = small_bake_scene(&dir);
    common::write_small_explosion(&dir.join("small.0007.vdb"));
    let out = dir.join("baked.vdb");
    let hot = ["--set", "volume.emission.intensity=1e8"];
    let o = bake(&scene, &[&["-o", out.to_str().unwrap(), "--half"][..], &hot].concat());
    let e = common::stderr(&o);
    assert_eq!(o.status.code(), Some(7), "{e}");
    for w in ["small.0007.vdb", "scatter voxel", "half-float range", "without --half", "nothing was written"] {
        assert!(e.contains(w), "'{w}' not in: {e}");
    }
    assert_eq!(common::listing(&dir), ["scene.toml", "small.0007.vdb"], "nothing written");
    // In 32-bit floats it bakes, finite.
    let o = bake(&scene, &[&["-o", out.to_str().unwrap()][..], &hot].concat());
    assert!(o.status.success(), "{}", common::stderr(&o));
    let [r, g, b] = read_vector_grid(&CacheFile::new(&out), "scatter").unwrap();
    assert!(r.non_finite_count + g.non_finite_count + b.non_finite_count == 0);
    assert!(r.value_max > 65504.0, "beyond half: {}", r.value_max);
    // The default intensity fits in half.
    let o = bake(&scene, &["-o", out.to_str().unwrap(), "--half"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
}

#[test]
fn a_bake_is_not_priced_for_a_camera_image_it_never_makes() {
    let dir = common::scratch("bake_no_film");
    let scene = common::small_scene(&dir, "");
    let out = dir.join("baked.vdb");
    // A 16384² image with deep samples would be refused by a 1 GiB limit; a bake makes none.
    let big = ["--set", "camera.resolution=[16384, 16384]", "--set", "output.deep_samples=64"];
    let o = bake(&scene, &[&["-o", out.to_str().unwrap(), "--set", "render.memory_limit=1"][..], &big[..]].concat());
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(out.is_file());
    // The render of the same scene is refused before any work.
    let o = pyrolight()
        .args(["render", scene.to_str().unwrap(), "-q", "--set", "render.memory_limit=1"])
        .args(big)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(6), "{}", common::stderr(&o));
}
