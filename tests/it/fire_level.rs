//! The first level that lights the medium follows the fire, not the hierarchy's top level
//! `lighting.levels` counts down from the level the fire's luminance spans
//! (`LightHierarchy::fire_top_level`), so a top level raised by the scene, by a shot, or by a
//! stray emissive voxel far from the fire leaves the fire's lighting as it was.

use crate::common;

use std::path::Path;

use pyrolight::eval::ImageMetrics;
use pyrolight::lgh::LightHierarchy;
use pyrolight::lights::emissive_lights;
use pyrolight::render::FrameImage;
use pyrolight::scene::SceneFile;

/// The fire's own top level and the lights' natural one, for the cache a scene names.
fn levels(scene: &SceneFile) -> (usize, usize) {
    let inputs = pyrolight::render::FrameInputs::load_roles(scene, &scene.volume.emission.roles()).unwrap();
    let model = inputs.emission();
    let lights = emissive_lights(&model);
    let h0 = model.voxel_size().unwrap();
    let lum = scene.volume.emission.color_space.luminance_weights();
    (LightHierarchy::fire_top_level(&lights, h0, lum), LightHierarchy::natural_top_level(&lights, h0))
}

fn scene_for(dir: &Path, cache: &Path, extra: &str) -> SceneFile {
    let path = dir.join("scene.toml");
    std::fs::write(
        &path,
        format!(
            "[camera]\nposition = [2.0, -1.0, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nfov = 30.0\nresolution = [48, 32]\n\n\
             [volume]\npath = \"{}\"\ndensity_scale = 4.0\nalbedo = [0.8, 0.8, 0.8]\n\n[lighting]\nbounces = 0\n\
             levels = 2\n{extra}\n[render]\nspp = 2\n",
            cache.display()
        ),
    )
    .unwrap();
    SceneFile::load(&path, &[]).unwrap()
}

fn render(scene: &SceneFile) -> FrameImage {
    common::render_on(scene, 2).image
}

/// Every frame of the shared caches: the fire spans the levels all its lights span, so the
/// trimmed extent changes no image of theirs.
#[test]
fn the_fire_level_of_every_shared_frame_is_its_natural_top_level() {
    let Some(data) = common::shared_data() else { return };
    let dir = common::scratch("fire_level_frames");
    let mut frames: Vec<String> = (1..=48).map(|f| format!("mantaflow64/explosion.{f:04}.vdb")).collect();
    frames.extend((8..=20).map(|f| format!("mantaflow128/explosion.{f:04}.vdb")));
    frames.push("mantaflow256/explosion.0016.vdb".into());
    let mut checked = 0;
    for f in &frames {
        let scene = scene_for(&dir, &data.join(f), "");
        let (fire, natural) = levels(&scene);
        if natural > 0 {
            assert_eq!(fire, natural, "{f}");
            checked += 1;
        }
    }
    assert!(checked > 30, "{checked} frames with fire");
}

/// The small explosion (fire top level 3) lit from 2 levels: a `top_level` raised to 6, 10
/// or 30, or one stray emissive voxel 300 voxels away (natural top level 8), each against the
/// `reference` of its own cache: the error stays within 0.3 points of the plain frame's.
/// Before the fire level, the first level climbed with the top (10: −21% mean).
#[test]
fn a_raised_top_level_or_a_stray_voxel_keeps_the_fires_lighting() {
    let dir = common::scratch("fire_level_stray");
    let plain = dir.join("plain.0001.vdb");
    let stray = dir.join("stray.0001.vdb");
    common::write_small_explosion(&plain);
    common::write_small_explosion_with(&stray, [0; 3], &[([340, 40, 30], 0.9)]);
    let base = scene_for(&dir, &plain, "");
    assert_eq!(levels(&base), (3, 3));
    let reference_of = |s: &SceneFile| {
        let mut r = s.clone();
        r.render.method = pyrolight::scene::Method::Reference;
        render(&r)
    };
    let error = |s: &SceneFile, reference: &FrameImage| {
        let m = ImageMetrics::of(&render(s), reference);
        eprintln!(
            "{} top level {:?}: luminance relative RMSE {:.4}, mean {:.4}",
            s.volume.path, s.lighting.top_level, m.rel_rmse_lum, m.mean_lum_ratio
        );
        m
    };
    // The reference has no hierarchy: `lighting.top_level` does not change it.
    let plain_reference = reference_of(&base);
    let today = error(&base, &plain_reference);
    for top in [6, 10, 30] {
        let mut s = base.clone();
        s.lighting.top_level = Some(top);
        let m = error(&s, &plain_reference);
        assert!(m.rel_rmse_lum <= today.rel_rmse_lum + 0.003, "top level {top}: {m:?} against {today:?}");
        assert!((m.mean_lum_ratio - today.mean_lum_ratio).abs() < 0.003, "top level {top}: {m:?}");
    }
    let s = scene_for(&dir, &stray, "");
    let (fire, natural) = levels(&s);
    assert_eq!((fire, natural), (3, 8), "the stray voxel raises the lights' top level, not the fire's");
    let m = error(&s, &reference_of(&s));
    assert!(m.rel_rmse_lum <= today.rel_rmse_lum + 0.003, "stray voxel: {m:?} against {today:?}");
}

/// The shot scene of the small explosion's frames `e.####.vdb` in `dir` (24×16, `levels` 2).
fn shot_scene(dir: &Path) -> std::path::PathBuf {
    let scene = dir.join("shot.toml");
    std::fs::write(
        &scene,
        "[camera]\nposition = [2.0, -1.0, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nfov = 30.0\nresolution = [24, 16]\n\n\
         [volume]\npath = \"e.####.vdb\"\ndensity_scale = 4.0\nalbedo = [0.8, 0.8, 0.8]\n\n[lighting]\nlevels = 2\n\n\
         [render]\nspp = 1\n\n[output]\npath = \"OUT/e.####.exr\"\npng = \"\"\nhalf = false\n",
    )
    .unwrap();
    scene
}

/// `pyrolight render SCENE ARGS -o DIR/OUT/e.####.exr`, asserted to succeed; its stderr.
fn run_shot(dir: &Path, scene: &Path, out: &str, args: &[&str]) -> String {
    std::fs::create_dir_all(dir.join(out)).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_pyrolight"))
        .arg("render")
        .arg(scene)
        .args(args)
        .arg("-o")
        .arg(dir.join(out).join("e.####.exr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    common::stderr(&o)
}

/// A shot whose middle frame holds the stray voxel: every chunk (with `--shot-frames`) renders
/// the frames bit for bit as the whole batch does, and the `shot:` line names the fire level
/// (the plain frames' 3) beside the raised top level.
#[test]
fn a_shot_with_a_stray_voxel_renders_the_same_in_every_chunk() {
    let dir = common::scratch("fire_level_shot");
    common::write_small_explosion(&dir.join("e.0001.vdb"));
    common::write_small_explosion_with(&dir.join("e.0002.vdb"), [0; 3], &[([340, 40, 30], 0.9)]);
    common::write_small_explosion(&dir.join("e.0003.vdb"));
    let scene = shot_scene(&dir);
    let run = |out: &str, frames: &str| run_shot(&dir, &scene, out, &["--frames", frames, "--shot-frames", "1-3"]);
    let whole = run("whole", "1-3");
    assert!(whole.contains("hierarchy top level 8 and fire level 3"), "{whole}");
    run("chunks", "1");
    run("chunks", "2-3");
    for f in 1..=3 {
        let name = format!("e.{f:04}.exr");
        let bits = |d: &str| {
            let (_, _, px) = common::read_exr_rgb(&dir.join(d).join(&name));
            px.iter().flat_map(|p| p.map(f32::to_bits)).collect::<Vec<u32>>()
        };
        assert!(bits("whole") == bits("chunks"), "frame {f}: the chunk's pixels differ from the whole shot's");
    }
}

/// A shot whose second frame's light is split between two voxels a million voxels apart (two
/// fires, each one voxel): the shot's fire level stays the first frame's 3 (the span between
/// the two gave 19, and every frame lit from level 14 came out 37% darker), the hierarchy's
/// top level rises to 19, and the first frame renders within 1% of its mean alone.
#[test]
fn two_far_apart_fires_leave_the_shots_first_level_to_each_fire() {
    let dir = common::scratch("fire_level_two_fires");
    common::write_small_explosion(&dir.join("e.0001.vdb"));
    common::write_small_smoke_with_flame(&dir.join("e.0002.vdb"), &[([40, 40, 30], 0.9), ([1_000_040, 40, 30], 0.9)]);
    let split = scene_for(&dir, &dir.join("e.0002.vdb"), "");
    let (fire, natural) = levels(&split);
    assert_eq!((fire, natural), (0, 19), "each fire is one voxel; together they span 19 levels");
    let path = dir.join("shot.toml");
    std::fs::write(
        &path,
        "[camera]\nposition = [2.0, -1.0, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nfov = 30.0\nresolution = [48, 32]\n\n\
         [volume]\npath = \"e.####.vdb\"\ndensity_scale = 4.0\nalbedo = [0.8, 0.8, 0.8]\n\n[render]\nspp = 2\n\n[output]\npath = \"f.####.exr\"\n",
    )
    .unwrap();
    let mut shot = SceneFile::load(&path, &[]).unwrap();
    let alone = render(&shot.for_frame(1).unwrap());
    let levels = pyrolight::batch::shot_levels(&shot, &[1, 2], 0, &pyrolight::render::Silent).unwrap();
    assert_eq!((levels.fire, levels.top), (3, 19), "{levels:?}");
    (shot.lighting.top_level, shot.lighting.shot_fire_level) = (Some(levels.top), Some(levels.fire));
    let in_shot = render(&shot.for_frame(1).unwrap());
    let mean = |im: &FrameImage| im.rgb().iter().map(|p| pyrolight::eval::luminance(*p)).sum::<f64>();
    let ratio = mean(&in_shot) / mean(&alone);
    eprintln!("frame 1 in the shot against alone: mean {ratio:.4}");
    assert!((ratio - 1.0).abs() < 0.01, "{ratio}");
}

/// Settings with no meaning: `lighting.l_min_ms` above the level the smoke spans
/// warns and starts the passes a level below it (before, multiple scattering dropped out
/// silently, −11.5%),
/// a march step over a quarter of the volume warns, and a step beyond 64 voxels is refused
/// (exit 4) naming the key.
#[test]
fn meaningless_settings_are_warned_or_refused() {
    let dir = common::scratch("fire_level_settings");
    let scene = common::small_scene(&dir, "");
    let run = |set: &[&str]| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_pyrolight"));
        c.arg("render").arg(&scene).args(["--res", "12x8", "--spp", "1", "-o"]).arg(dir.join("out/x.exr"));
        for s in set {
            c.args(["--set", s]);
        }
        c.output().unwrap()
    };
    let base = run(&[]);
    assert!(base.status.success(), "{}", common::stderr(&base));
    assert!(!common::stderr(&base).contains("warning"), "{}", common::stderr(&base));
    let o = run(&["lighting.l_min_ms=12"]);
    assert!(o.status.success());
    let e = common::stderr(&o);
    assert!(
        e.contains("lighting.l_min_ms 12 is at or above the level the smoke spans (4); the passes start at level 3"),
        "{e}"
    );
    let o = run(&["render.step=8"]);
    assert!(o.status.success());
    assert!(common::stderr(&o).contains("render.step 8 voxels is over a quarter"), "{}", common::stderr(&o));
    let o = run(&["render.step=1000"]);
    assert_eq!(o.status.code(), Some(4), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("render.step: 1000 must be ≤ 64"), "{}", common::stderr(&o));
}

/// The levels cap raises the first level only where its cells stay optically thin where the
/// fire is (`level_policy::thin_level`). The bundled frame (res-128 frame 16; fire top level 5)
/// with `lighting.levels = 5` would light from level 1: at density ×40 (σt·h 1.3 across the
/// densest voxel) the fire's cells two voxels wide are thick, so it lights from level 0, the
/// same image bit for bit as the default 6 levels, and its single scattering is within 3.5% of
/// the path tracer's first order (0.975 at 32×24: the rest is the point light at the centre of
/// a voxel that thick; light from level 1 was 0.95 of it); at density ×1 the cap still raises
/// it (another image).
#[test]
fn the_levels_cap_keeps_the_first_level_where_the_fires_cells_are_thick() {
    let dir = common::scratch("fire_level_thick_cells");
    let frame = common::bundled_frame();
    let scene = |density: f32, extra: &str| {
        let text = format!("[lighting]\nbounces = 0\n{extra}\n[render]\nspp = 16\n\n[output]\nhalf = false\n");
        SceneFile::load(&common::example_view_scene(&dir, &frame, [32, 24], density, &text), &[]).unwrap()
    };
    let (capped, default) = (render(&scene(40.0, "levels = 5")), render(&scene(40.0, "")));
    assert!(capped.beauty == default.beauty, "×40: the capped levels light from level 0 as the defaults do");
    let traced = {
        let mut s = scene(40.0, "");
        s.render.method = pyrolight::scene::Method::Pathtrace;
        s.render.max_bounces = 0;
        s.render.spp = 512;
        render(&s)
    };
    let m = ImageMetrics::of(&default, &traced);
    assert!((m.mean_lum_ratio - 1.0).abs() < 0.035, "×40 single scattering against the first order: {m:?}");
    let (thin_capped, thin_default) = (render(&scene(1.0, "levels = 5")), render(&scene(1.0, "")));
    assert!(thin_capped.beauty != thin_default.beauty, "×1: the cap still raises the first level in thin smoke");
}

/// A shot lights every frame from the same first level: the levels cap stops where the shot's
/// thickest frame needs it (`ShotLevels::fire_depth`), or a frame whose smoke crosses the
/// thin-cell depth would pop to another level. The small explosion (fire top level 3, `levels`
/// 2: the cap's level 2) in its own smoke lights from level 1 alone; beside a frame of the same
/// fire in smoke twenty times as dense, the shot lights it from level 0, bit for bit as the
/// frame alone with the cap lifted (`levels` 4).
#[test]
fn a_shot_stops_the_levels_cap_where_its_thickest_frame_needs() {
    let dir = common::scratch("fire_level_shot_depth");
    common::write_small_explosion(&dir.join("e.0001.vdb"));
    common::write_small_explosion_scaled(&dir.join("e.0002.vdb"), 20.0);
    let scene = shot_scene(&dir);
    let run = |out: &str, frames: &str, extra: &[&str]| {
        run_shot(&dir, &scene, out, &[&["--frames", frames, "-q"], extra].concat());
        pyrolight::output::RgbImage::read_exr(&dir.join(out).join("e.0001.exr")).unwrap().pixels
    };
    let shot = run("shot", "1-2", &[]);
    let alone = run("alone", "1", &[]);
    let lifted = run("lifted", "1", &["--set", "lighting.levels=4"]);
    assert!(shot == lifted, "in the shot, frame 1 lights from level 0 as with the cap lifted");
    assert!(alone != shot, "alone, frame 1's thin smoke lets the cap raise its first level");
}
