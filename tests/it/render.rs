//! Rendering a frame (issue: render): determinism, the emission closed form, LGH against the
//! reference on a real frame, scene-file and output errors, and the EXR as OpenEXR sees it.

use crate::common;

use std::path::Path;
use std::process::Command;

use pyrolight::render::FrameImage;
use pyrolight::scene::SceneFile;
use pyrolight::vdb::{write_fixture, CacheFile, FixtureGrid};

fn pyrolight() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pyrolight"))
}

fn render(scene: &SceneFile, threads: usize) -> FrameImage {
    common::render_on(scene, threads).image
}

#[test]
fn one_and_two_threads_give_bit_identical_pixels() {
    let dir = common::scratch("determinism");
    for placement in ["cache", "sample"] {
        let path = common::small_scene(&dir, "");
        let scene =
            SceneFile::load(&path, &[format!("lighting.placement={placement}"), "volume.g=0.3".into()]).unwrap();
        let (a, b) = (render(&scene, 1), render(&scene, 2));
        let bits = |im: &FrameImage| {
            im.beauty
                .iter()
                .flat_map(|p| p.map(f32::to_bits))
                .chain(im.depth.iter().map(|d| d.to_bits()))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&a), bits(&b), "{placement}");
        assert!(a.beauty.iter().any(|p| p[0] > 0.0) && a.scattering.iter().any(|p| p[0] > 0.0));
    }
    // Through the CLI as well: identical EXR files with --threads 1 and 2.
    let scene = common::small_scene(&dir, "");
    let mut files = Vec::new();
    for t in ["1", "2"] {
        let out = dir.join(format!("t{t}.exr"));
        let st = pyrolight().args(["render", "-q", "--threads", t, "-o"]).arg(&out).arg(&scene).status().unwrap();
        assert!(st.success());
        files.push(std::fs::read(&out).unwrap());
    }
    // The files differ only in the timing attributes, which precede the pixels: the pixel
    // chunks (the last kilobytes) are byte-identical.
    let tail = |f: &Vec<u8>| f[f.len() - 2048..].to_vec();
    assert_eq!(tail(&files[0]), tail(&files[1]));
}

#[test]
fn emission_only_cube_matches_the_closed_form() {
    // lgh.md §0: through a homogeneous emitting cube of side L, L = E (1 − e^(−σt L)) / σt.
    // pbrt-style emission (ε = σa·Le) at a constant 3000 K keeps ε/σt constant up to the cube's
    // faces, where trilinear interpolation ramps both together.
    let dir = common::scratch("cube");
    let n = 32;
    let h = 0.05f64;
    let rho = 0.6f32;
    let mut voxels = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                voxels.push(([i, j, k], rho));
            }
        }
    }
    let cube = dir.join("cube.vdb");
    write_fixture(
        &CacheFile::new(&cube),
        &[
            FixtureGrid { name: "density".into(), voxel_size: h, voxels: voxels.clone(), ..Default::default() },
            FixtureGrid {
                name: "temperature".into(),
                voxel_size: h,
                voxels: voxels.iter().map(|(c, _)| (*c, 1.0)).collect(),
                ..Default::default()
            },
        ],
    )
    .unwrap();
    let centre = (n as f64 - 1.0) * h / 2.0;
    let scene_text = format!(
        "[camera]\nposition = [{c}, -3.0, {c}]\nlook_at = [{c}, {c}, {c}]\nfov = 2.0\nresolution = [5, 5]\n\n\
         [volume]\npath = \"cube.vdb\"\ndensity_scale = 2.5\nalbedo = [0.0, 0.0, 0.0]\n\n\
         [volume.emission]\nkelvin = {{ mode = \"linear\", grid = \"temperature\", scale = 0.0, offset = 3000.0 }}\n\
         blackbody = \"normalized\"\nintensity = 1.0\nscale_by_sigma_a = true\n\n[render]\nspp = 1\nstep = 0.25\n",
        c = centre
    );
    let path = dir.join("cube.toml");
    std::fs::write(&path, scene_text).unwrap();
    let scene = SceneFile::load(&path, &[]).unwrap();
    let image = render(&scene, 2);
    let sigma_t = rho * 2.5;
    let length = n as f32 * h as f32;
    let le = pyrolight::emission::Blackbody::new(
        pyrolight::emission::BlackbodyMode::Normalized,
        pyrolight::emission::ColorSpace::Rec709,
    )
    .radiance(3000.0);
    let e = le * sigma_t; // ε = σa · Le with σa = σt (albedo 0)
    let expect = e * (1.0 - (-sigma_t * length).exp()) / sigma_t;
    let got = image.beauty[12];
    for c in 0..3 {
        let rel = (got[c] / expect[c] - 1.0).abs();
        assert!(rel < 0.005, "channel {c}: {} vs {} ({rel})", got[c], expect[c]);
    }
    assert_eq!(image.scattering[12], [0.0; 3]);
    let alpha = 1.0 - (-sigma_t * length).exp();
    assert!((image.beauty[12][3] - alpha).abs() < 0.005 * alpha);
}

/// LGH against the reference, each with the per-voxel illumination cache, on the res-64 frame
/// 12 (4 256 lights): the default look at 64×48, the dense look at 64×36 (its reference shared
/// with the stability test's, `common::dense_m64_reference`).
#[test]
fn lgh_matches_the_reference_on_a_real_frame() {
    let Some(data) = common::shared_data() else { return };
    let dir = common::scratch("lgh_vs_reference");
    let default_text = format!(
        "[camera]\nresolution = [64, 48]\n\n[volume]\npath = \"{}\"\n\n[lighting]\nbounces = 0\n\n[render]\nspp = 2\n",
        data.join("mantaflow64/explosion.0012.vdb").display()
    );
    let scene = |name: &str, text: &str| {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        SceneFile::load(&path, &[]).unwrap()
    };
    let default = scene("default", &default_text);
    let dense = scene("dense", &common::dense_m64_text(&data, "0012"));
    let default_reference = {
        let mut r = default.clone();
        r.render.method = pyrolight::scene::Method::Reference;
        std::sync::Arc::new(render(&r, 2))
    };
    // (look, scene, its reference, max relative RMSE). Measured: default 0.04%, dense 0.28%, with
    // scattering 7% and 28% of the image.
    let looks = [
        ("default", default, default_reference, 0.002f32),
        ("dense", dense, common::dense_m64_reference(&data, 12), 0.01),
    ];
    for (name, scene, reference, max_rmse) in looks {
        let lgh = render(&scene, 2);
        let rmse = lgh.relative_rmse(&reference);
        let scattering: f32 = reference.scattering.iter().map(|p| p[0] + p[1] + p[2]).sum();
        let total: f32 = reference.beauty.iter().map(|p| p[0] + p[1] + p[2]).sum();
        eprintln!("{name}: relative RMSE {rmse:.4}, scattering share {:.3}", scattering / total);
        assert!(rmse < max_rmse, "{name}: relative RMSE {rmse}");
        assert!(scattering > 0.05 * total, "{name}: scattering must matter in this comparison");
    }
}

fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|d| d.map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect())
        .unwrap_or_default()
}

#[test]
fn scene_and_output_errors_exit_cleanly_without_output() {
    let dir = common::scratch("errors");
    let scene = common::small_scene(&dir, "");
    let out = dir.join("out");
    let cases: [(&str, Vec<String>, i32, &str); 4] = [
        ("unknown key", vec!["--set".into(), "render.samples=3".into()], 4, "samples"),
        ("wrong type", vec!["--set".into(), "render.spp=\"many\"".into()], 4, "spp"),
        ("missing cache", vec!["--set".into(), "volume.path=nowhere.0009.vdb".into()], 3, "nowhere.0009.vdb (frame 9)"),
        ("unwritable output", vec!["-o".into(), "/nonexistent-dir/x.exr".into()], 5, "/nonexistent-dir"),
    ];
    for (name, args, code, needle) in cases {
        let o = pyrolight().args(["render", "-q"]).args(&args).arg(&scene).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "{name}: {err}");
        assert!(err.contains(needle), "{name}: {err}");
        assert!(leftovers(&out).is_empty(), "{name}: left {:?}", leftovers(&out));
    }
    // An unknown key in the file itself names the key and its line.
    std::fs::write(&scene, std::fs::read_to_string(&scene).unwrap() + "\n[camera.lens]\nkind = 1\n").unwrap();
    let o = pyrolight().args(["render", "-q"]).arg(&scene).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(4), "{err}");
    assert!(err.contains("lens") && err.contains("line"), "{err}");
    assert!(leftovers(&out).is_empty());
    // A corrupt cache: exit 3, nothing written.
    let scene = common::small_scene(&dir, "");
    let cache = dir.join("small.0007.vdb");
    let bytes = std::fs::read(&cache).unwrap();
    std::fs::write(&cache, &bytes[..bytes.len() / 2]).unwrap();
    let o = pyrolight().args(["render", "-q"]).arg(&scene).output().unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("truncated"));
    assert!(leftovers(&out).is_empty());
}

#[test]
fn the_exr_opens_in_openexr_with_layers_and_metadata() {
    let dir = common::scratch("exrheader");
    let scene = common::small_scene(&dir, "");
    let o = pyrolight().args(["render", "-q"]).arg(&scene).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let exr = dir.join("out/small.exr");
    assert!(dir.join("out/small.png").is_file());
    let header = match Command::new("exrheader").arg(&exr).output() {
        Ok(h) => h,
        Err(_) if std::env::var_os("CI").is_none() => {
            eprintln!("skipping: exrheader (Debian package openexr) is not installed");
            return;
        }
        Err(e) => panic!("exrheader is required under CI: {e}"),
    };
    assert!(header.status.success(), "{}", String::from_utf8_lossy(&header.stderr));
    let text = String::from_utf8_lossy(&header.stdout);
    for needle in [
        "R, 16-bit floating-point",
        "A, 16-bit floating-point",
        "emission.R",
        "scattering.B",
        "Z, 32-bit floating-point",
        "chromaticities",
        "pyrolight/version",
        "pyrolight/frame",
        "pyrolight/method",
        "pyrolight/alpha",
        "pyrolight/time/render",
        "pyrolight/scene",
        "[lighting.shadows]",
        "zip",
    ] {
        assert!(text.contains(needle), "exrheader lacks {needle}:\n{text}");
    }
}

#[test]
fn frame_ranges_render_every_frame_with_patterns() {
    let dir = common::scratch("frames");
    let scene = common::small_scene(&dir, "");
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(
        &scene,
        text.replace("small.0007.vdb", "small.{frame:04}.vdb").replace("out/small.exr", "out/small.####.exr"),
    )
    .unwrap();
    std::fs::copy(dir.join("small.0007.vdb"), dir.join("small.0008.vdb")).unwrap();
    let o = pyrolight().args(["render", "-q", "--frames", "7-8"]).arg(&scene).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    for f in ["small.0007.exr", "small.0007.png", "small.0008.exr", "small.0008.png"] {
        assert!(dir.join("out").join(f).is_file(), "{f} missing: {err}");
    }
    assert!(err.contains("frame 8: wrote"), "{err}");
    // A missing frame fails only itself (the others render): exit 8, naming it.
    std::fs::remove_dir_all(dir.join("out")).unwrap();
    std::fs::create_dir_all(dir.join("out")).unwrap();
    let o = pyrolight().args(["render", "-q", "--frames", "7-9"]).arg(&scene).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(8), "{err}");
    assert!(err.contains("small.0009.vdb (frame 9)") && err.contains("1 of 3 frames failed: 9"), "{err}");
    assert!(dir.join("out/small.0007.exr").is_file() && dir.join("out/small.0008.exr").is_file());
    // Without a pattern a range is a scene error.
    let plain = common::small_scene(&common::scratch("frames_plain"), "");
    let o = pyrolight().args(["render", "-q", "--frames", "7-8"]).arg(&plain).output().unwrap();
    assert_eq!(o.status.code(), Some(4));
    assert!(String::from_utf8_lossy(&o.stderr).contains("volume.path"));
}

/// `render.footprint`: where a pixel is larger than a voxel where the ray enters the volume, the
/// march steps at the pixel's footprint, keeping the energy; where pixels are smaller than
/// voxels, nothing changes. The bundled res-128 frame at 24×18 (steps of ~4 voxels, reading
/// full-resolution detail: aliasing, the reason it is off by default): measured 8.3% luminance
/// relative RMSE and a mean ratio of 0.9989 against the march at `step`; at 320×240
/// bit-identical.
#[test]
fn the_march_steps_at_the_pixel_footprint_where_pixels_are_larger_than_voxels() {
    let dir = common::scratch("footprint");
    let frame = common::bundled_frame();
    let scene = |res: [u32; 2], footprint: f32| {
        let extra = format!("[lighting]\nbounces = 0\n\n[render]\nspp = 4\nfootprint = {footprint:.1}\n");
        SceneFile::load(&common::example_view_scene(&dir, &frame, res, 4.0, &extra), &[]).unwrap()
    };
    let bits =
        |im: &pyrolight::render::FrameImage| im.beauty.iter().flat_map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    let (small, small_step) =
        (common::render_on(&scene([24, 18], 1.0), 2).image, common::render_on(&scene([24, 18], 0.0), 2).image);
    let m = pyrolight::eval::ImageMetrics::of(&small, &small_step);
    eprintln!("24×18, footprint against step: {m:?}");
    assert!(bits(&small) != bits(&small_step), "the footprint rule did not engage");
    assert!(m.rel_rmse_lum < 0.15 && (m.mean_lum_ratio - 1.0).abs() < 0.01, "{m:?}");
    let (large, large_step) =
        (common::render_on(&scene([320, 240], 1.0), 2).image, common::render_on(&scene([320, 240], 0.0), 2).image);
    assert_eq!(bits(&large), bits(&large_step), "pixels smaller than voxels keep the step");
}

/// Opaque smoke: no march step is thicker than a mean free path at the densest smoke its ray
/// can meet, neither grown to the footprint nor at `render.step` (`render::opaque_steps`), or
/// its one sample stands for the skin it skips. The bundled frame at density ×1000 (σt·h ≈ 21 at the
/// densest voxel), emission only, 24×18 (steps grown to ~4 voxels), 16 spp, against the march
/// at step 0.1 without the footprint: before, measured 0.759 of its mean luminance (89%
/// luminance relative RMSE); now 0.998 (4.0%).
#[test]
fn opaque_smoke_is_marched_at_steps_a_mean_free_path_thin() {
    let dir = common::scratch("opaque_march");
    let frame = common::bundled_frame();
    let scene = |extra: &str| {
        let extra = format!("[lighting]\nscattering = false\n\n[render]\nspp = 16\n{extra}");
        SceneFile::load(&common::example_view_scene(&dir, &frame, [24, 18], 1000.0, &extra), &[]).unwrap()
    };
    let (image, fine) = (render(&scene(""), 2), render(&scene("step = 0.1\nfootprint = 0.0\n"), 2));
    let m = pyrolight::eval::ImageMetrics::of(&image, &fine);
    eprintln!("density ×1000, 24×18, against step 0.1: {m:?}");
    assert!((m.mean_lum_ratio - 1.0).abs() < 0.02 && m.rel_rmse_lum < 0.1, "{m:?}");

    // The time estimate counts the thinner steps: at ×1000 (σt·h ≈ 21 at the densest voxel,
    // steps of ¼) four times the march of the same frame at ×1, at ×100 (σt·h ≈ 2.1) about
    // twice.
    let march_seconds = |scale: f32| {
        let s = SceneFile::load(&common::example_view_scene(&dir, &frame, [24, 18], scale, ""), &[]).unwrap();
        let inputs = pyrolight::render::FrameInputs::load(&s).unwrap();
        let cost = common::frame_cost(&inputs);
        cost.seconds.iter().find(|r| r.0 == "render").map(|r| r.1).unwrap()
    };
    let (thin, hundred, opaque) = (march_seconds(1.0), march_seconds(100.0), march_seconds(1000.0));
    assert!((opaque / thin - 4.0).abs() < 1e-3, "{thin} {opaque}");
    assert!((1.8..2.4).contains(&(hundred / thin)), "{thin} {hundred}");
}

/// `render.footprint_filter`: where a pixel spans enough voxels where the ray enters the volume
/// (8 at `footprint_bias` 0, 4 at 1), the march reads the footprint pyramid's level of its size
/// — less noise from the voxel detail a few samples alias, the energy kept to a few per cent
/// (filtered extinction is not filtered transmittance) — and where pixels are smaller it
/// changes nothing. The bundled frame at 24×18 (pixels of 4–8 voxels), 4 spp, bias 1 (level 1,
/// with multiple scattering): measured seed-to-seed luminance relative RMSE 25.8% without,
/// 19.0% with, mean luminance 0.988 of the march at the voxels; at bias 0 (no level) and at
/// 96×54 with bias 1 (pixels of about 2 voxels) bit-identical; 1 and 2 threads agree.
#[test]
fn the_footprint_pyramid_lowers_the_noise_of_pixels_larger_than_voxels() {
    let dir = common::scratch("footprint_pyramid");
    let frame = common::bundled_frame();
    let image_at = |res: [u32; 2], filter: bool, seed: u32, threads: usize, bias: f32| {
        let extra =
            format!("[render]\nspp = 4\nseed = {seed}\nfootprint_filter = {filter}\nfootprint_bias = {bias:.1}\n");
        let scene = SceneFile::load(&common::example_view_scene(&dir, &frame, res, 4.0, &extra), &[]).unwrap();
        common::render_on(&scene, threads).image
    };
    let image = |res: [u32; 2], filter: bool, seed: u32, threads: usize| image_at(res, filter, seed, threads, 1.0);
    let bits =
        |im: &pyrolight::render::FrameImage| im.beauty.iter().flat_map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    // Each image rendered once: (filter, seed) at 24×18 on two threads.
    let (with_0, with_1) = (image([24, 18], true, 0, 2), image([24, 18], true, 1, 2));
    let (without_0, without_1) = (image([24, 18], false, 0, 2), image([24, 18], false, 1, 2));
    let with = pyrolight::eval::ImageMetrics::of(&with_1, &with_0).rel_rmse_lum;
    let without = pyrolight::eval::ImageMetrics::of(&without_1, &without_0).rel_rmse_lum;
    let m = pyrolight::eval::ImageMetrics::of(&with_0, &without_0);
    eprintln!("24×18 seed-to-seed: with {with:.4}, without {without:.4}; with against without {m:?}");
    assert!(with < 0.85 * without, "the pyramid did not lower the noise: {with} against {without}");
    assert!((m.mean_lum_ratio - 1.0).abs() < 0.03, "{m:?}");
    assert_eq!(bits(&image([24, 18], true, 0, 1)), bits(&with_0), "threads");
    assert_eq!(bits(&image([96, 54], true, 0, 2)), bits(&image([96, 54], false, 0, 2)), "pixels under 4 voxels");
    assert_eq!(bits(&image_at([24, 18], true, 0, 2, 0.0)), bits(&without_0), "under 8 voxels");
}

/// Adaptive sampling (`render.adaptive_threshold`): a threshold no pixel can miss stops every
/// pixel at its first check (8 samples of the progressive set), the same image as 8 samples
/// with the threshold; a threshold no pixel meets takes `spp` samples, unlike the
/// non-adaptive set (which is stratified only as a whole); 1 and 2 threads agree.
#[test]
fn adaptive_sampling_stops_pixels_by_their_own_samples_deterministically() {
    let dir = common::scratch("adaptive");
    // Single scattering: the passes light every pixel the same whatever its samples.
    let scene = common::example_view_scene(&dir, &common::bundled_frame(), [48, 27], 4.0, "[lighting]\nbounces = 0\n");
    let with = |o: &[&str], threads: usize| {
        let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
        render(&SceneFile::load(&scene, &o).unwrap(), threads)
    };
    let bits = |im: &FrameImage| im.beauty.iter().flat_map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    let early = with(&["render.spp=64", "render.adaptive_threshold=1e9"], 2);
    let eight = with(&["render.spp=8", "render.adaptive_threshold=1e9"], 2);
    assert_eq!(bits(&early), bits(&eight));
    let strict = with(&["render.spp=16", "render.adaptive_threshold=1e-9"], 2);
    assert_ne!(bits(&strict), bits(&with(&["render.spp=16"], 2)), "the progressive set, not Hammersley's");
    assert_ne!(bits(&strict), bits(&with(&["render.spp=8", "render.adaptive_threshold=1e-9"], 2)));
    let some = ["render.spp=32", "render.adaptive_threshold=0.02"];
    assert_eq!(bits(&with(&some, 1)), bits(&with(&some, 2)));
}

/// The march reads its density, emission source and cached lighting (single scattering and the
/// passes) from packed grids (`Integrator::with_packed_fields`, one block look-up and one set of
/// trilinear weights a sample): every ray returns what reading each grid on its own returns,
/// bit for bit, on the bundled frame — with the caches on the density's grid (one packed grid)
/// and on a coarse grid of their own, as `lighting.coarse_cache` puts them (the medium packed
/// on the density's grid, the caches on theirs).
/// `n` rays from 6 units away through points spread over the box [`lo`, `hi`]: (index,
/// origin, direction, march offset), the same for every call.
fn rays_through(lo: glam::Vec3, hi: glam::Vec3, n: u32) -> impl Iterator<Item = (u32, glam::Vec3, glam::Vec3, f32)> {
    (0..n).map(move |n| {
        let u = |k: u32| ((n.wrapping_mul(2654435761).wrapping_add(k * 40503) >> 8) % 1000) as f32 / 1000.0;
        let target = lo + (hi - lo) * glam::Vec3::new(u(1), u(2), u(3));
        let origin = target - glam::Vec3::new(u(4) - 0.5, -3.0, u(5) - 0.5).normalize() * 6.0;
        (n, origin, (target - origin).normalize(), u(6))
    })
}

#[test]
fn the_packed_march_returns_what_the_grids_read_alone_return_bit_for_bit() {
    use glam::Vec3;
    use pyrolight::grid::{SparseGrid, BLOCK_VOXELS};
    use pyrolight::medium::Medium;
    use pyrolight::render::{
        FrameInputs, IlluminationCache, Integrator, Lighting, MultipleScattering, MultipleScatteringSettings,
    };
    use pyrolight::shadow::{FilterResolution, FilteredDensity};

    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/example.toml");
    let scene = SceneFile::load(&example, &[]).unwrap();
    let inputs = FrameInputs::load(&scene).unwrap();
    let medium = inputs.medium();
    let model = inputs.emission();
    let density = medium.density().unwrap();
    let filtered = FilteredDensity::build(density, 2, FilterResolution::Reduced);
    // The caches on the density's grid, then on the density filtered to level 2 (a grid of
    // twice the spacing), as a coarse cache is.
    for cache_grid in [density, filtered.level_grid(2)] {
        let cache_medium = Medium::new(Some(cache_grid), medium.settings);
        // A single-scattering cache of made-up fluence on the cache grid's blocks (what it
        // holds does not matter, only that every channel differs), and real passes from it.
        let mut blocks = Vec::new();
        cache_grid.for_each_block(|o, _| {
            let planes = (0..3)
                .map(|c| {
                    (0..BLOCK_VOXELS)
                        .map(|i| ((i * 7 + c * 131 + (o.x + 3 * o.y + 5 * o.z) as usize) % 97) as f32)
                        .collect()
                })
                .collect();
            blocks.push((o, planes));
        });
        let single = IlluminationCache::from_fluence(*cache_grid.transform(), blocks);
        let settings = MultipleScatteringSettings {
            bounces: 1,
            l_min_ms: 1,
            alpha: 2.0,
            top_level: None,
            luminance: Vec3::new(0.2126, 0.7152, 0.0722),
            lattice: 2.0,
            near_shadow: None,
            tail: true,
            vertex_lights: true,
            balance: true,
            diffusion: true,
            order_bound: true,
            shadows: Default::default(),
        };
        let passes = MultipleScattering::build(cache_grid, &cache_medium, &single, &settings, &|_, _, _| {});
        assert!(passes.fluence_planes().is_some(), "no pass ran: the test shows nothing");
        let on_density = std::ptr::eq::<SparseGrid>(cache_grid, density);

        let march = || {
            let mut m =
                Integrator::new(medium, &model, Lighting::Cache(&single), 0.5 * medium.voxel_size(), Vec3::ZERO);
            m.multiple = Some(&passes);
            m
        };
        let (plain, packed) = (march(), march().with_packed_fields());
        assert_eq!(plain.packed_bytes(), 0);
        assert!(packed.packed_bytes() > 0, "the fields were not packed");
        assert!(packed.reads_packed_caches(), "the caches were not packed (on the density's grid: {on_density})");

        let (lo, hi) = density.world_bounds().unwrap();
        let mut seen = 0;
        for (n, origin, d, jitter) in rays_through(lo, hi, 4000) {
            let (a, b) = (plain.trace(origin, d, jitter, 0.0), packed.trace(origin, d, jitter, 0.0));
            let bits = |s: &pyrolight::render::RaySample| {
                [s.radiance, s.emission, s.scattering, s.multiple].map(|v| v.to_array().map(f32::to_bits))
            };
            assert_eq!(bits(&a), bits(&b), "ray {n} (caches on the density's grid: {on_density})");
            assert_eq!((a.alpha.to_bits(), a.depth.to_bits()), (b.alpha.to_bits(), b.depth.to_bits()), "ray {n}");
            seen += (a.scattering.max_element() > 0.0 && a.multiple.max_element() > 0.0) as usize;
        }
        assert!(seen > 100, "only {seen} rays scattered: the test shows little");
    }
}

/// An emission-only frame (no cache to read) packs the medium's two fields, not the eight
/// channels of a lit march, and returns the same rays bit for bit; the pipeline makes no
/// lights for it (nothing reads them), and its estimate counts the packed fields.
#[test]
fn an_emission_only_march_packs_two_fields_and_makes_no_lights() {
    use glam::Vec3;
    use pyrolight::render::{FrameInputs, Integrator, Lighting};

    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/example.toml");
    let scene = SceneFile::load(&example, &["lighting.scattering=false".into(), "render.spp=1".into()]).unwrap();
    let inputs = FrameInputs::load(&scene).unwrap();
    let medium = inputs.medium();
    let model = inputs.emission();
    let density = medium.density().unwrap();
    let march = || Integrator::new(medium, &model, Lighting::None, medium.voxel_size(), Vec3::ZERO);
    let (plain, packed) = (march(), march().with_packed_fields());
    // Two floats a voxel of the 9³ bricks over the density's blocks and the blocks whose apron
    // reaches one (1.73× as many here: 3.46 × `bricks` bytes); eight (a lit march's packing,
    // and this one's before) hold at least 8 × `bricks`.
    let bricks = density.block_count() as usize * 729 * 4;
    assert!(packed.packed_bytes() > 0 && packed.packed_bytes() < 4 * bricks, "{} of {bricks}", packed.packed_bytes());
    let (lo, hi) = density.world_bounds().unwrap();
    let mut lit = 0;
    for (n, origin, d, jitter) in rays_through(lo, hi, 2000) {
        let (a, b) = (plain.trace(origin, d, jitter, 0.0), packed.trace(origin, d, jitter, 0.0));
        assert_eq!(a.radiance.to_array().map(f32::to_bits), b.radiance.to_array().map(f32::to_bits), "ray {n}");
        assert_eq!((a.alpha.to_bits(), a.depth.to_bits()), (b.alpha.to_bits(), b.depth.to_bits()), "ray {n}");
        lit += (a.emission.max_element() > 0.0) as usize;
    }
    assert!(lit > 100, "only {lit} rays saw the fire: the test shows little");

    let row = |rows: &[(&'static str, f64)], name: &str| rows.iter().find(|r| r.0 == name).map(|r| r.1);
    let cost = common::frame_cost(&inputs);
    assert!(row(&cost.memory, "march fields").unwrap() >= 2.0 * bricks as f64, "{:?}", cost.memory);
    assert_eq!(row(&cost.memory, "lights"), None, "{:?}", cost.memory);
    assert_eq!(common::render_on(&scene, 2).lights, 0);
    let lit_scene = SceneFile::load(&example, &["render.spp=1".into()]).unwrap();
    assert!(common::render_on(&lit_scene, 2).lights > 0);
}
