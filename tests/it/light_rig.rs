//! `pyrolight lights --usd`: the fire as a UsdLux light rig — its power is the
//! fire's, the irradiance it casts on a plane beside the fire is the fire's own (all voxel
//! lights, unshadowed) within a stated error at 64, 256 and 1024 lights, USD itself reads it
//! (with `usd-core`; skipped, saying so, without it), and bad requests write nothing.

use crate::common;

use std::path::Path;
use std::process::{Command, Output};

use glam::Vec3;
use pyrolight::lights::{emissive_lights, PointLight};
use pyrolight::render::FrameInputs;
use pyrolight::scene::SceneFile;

fn lights(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pyrolight")).arg("lights").args(args).output().unwrap()
}

/// The bundled frame as frames 1–3 of a sequence in `dir` (the same fire in each).
fn sequence(dir: &Path) -> String {
    for f in 1..=3 {
        std::fs::copy(common::bundled_frame(), dir.join(format!("fire.{f:04}.vdb"))).unwrap();
    }
    dir.join("fire.####.vdb").display().to_string()
}

#[derive(serde::Deserialize)]
struct Rig {
    level: usize,
    frames: Vec<i64>,
    lights: Vec<RigLight>,
}

#[derive(serde::Deserialize)]
struct RigLight {
    position: Vec<[f32; 3]>,
    intensity: Vec<[f32; 3]>,
}

fn rig_of(dir: &Path, pattern: &str, n: usize) -> Rig {
    let usd = dir.join(format!("rig{n}.usda"));
    let o = lights(&[pattern, "--usd", usd.to_str().unwrap(), "--frames", "1-3", "--max-lights", &n.to_string()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    serde_json::from_str(&std::fs::read_to_string(usd.with_extension("json")).unwrap()).unwrap()
}

/// The bundled frame's level-0 lights as `render` opens them.
fn fire_lights() -> Vec<PointLight> {
    let path = toml::Value::String(common::bundled_frame().display().to_string());
    let scene = SceneFile::parse(&format!("[volume]\npath = {path}\n"), Path::new("t"), &[]).unwrap();
    let inputs = FrameInputs::load_roles(&scene, &scene.volume.emission.roles()).unwrap();
    emissive_lights(&inputs.emission())
}

/// Irradiance Σ I·max(0, n·ω)/d² at `x` on a surface of normal `n`.
fn irradiance(lights: impl Iterator<Item = (Vec3, Vec3)>, x: Vec3, n: Vec3) -> Vec3 {
    lights.fold(Vec3::ZERO, |e, (p, i)| {
        let d = p - x;
        let d2 = d.length_squared();
        e + i * (n.dot(d) / d2.sqrt()).max(0.0) / d2
    })
}

#[test]
fn the_rig_emits_the_fires_power_and_lights_a_plane_as_the_fire_does() {
    let dir = common::scratch("rig_power");
    let pattern = sequence(&dir);
    let fire = fire_lights();
    // Each voxel's negative channels (Cycles' blackbody fit in blue) clamped: a light emits none.
    let total: Vec3 = fire.iter().map(|l| l.intensity.max(Vec3::ZERO).as_dvec3()).sum::<glam::DVec3>().as_vec3();
    // A plane beside the fire (x = 0.5, facing +x; the fire spans x ≈ 1.3–2.9), 12 × 12 points.
    let points: Vec<Vec3> =
        (0..144).map(|k| Vec3::new(0.5, 0.8 + 0.2 * (k % 12) as f32, 0.3 + 0.2 * (k / 12) as f32)).collect();
    let truth: Vec<Vec3> = points
        .iter()
        .map(|&x| irradiance(fire.iter().map(|l| (l.position, l.intensity.max(Vec3::ZERO))), x, Vec3::X))
        .collect();
    let mean_truth = truth.iter().map(|e| e.element_sum()).sum::<f32>() / truth.len() as f32;
    let mut errors = Vec::new();
    for n in [64, 256, 1024] {
        let rig = rig_of(&dir, &pattern, n);
        assert!(rig.lights.len() <= n && !rig.lights.is_empty(), "{} lights for {n}", rig.lights.len());
        assert_eq!(rig.frames, vec![1, 2, 3]);
        for f in 0..3 {
            let sum = rig.lights.iter().fold(Vec3::ZERO, |s, l| s + Vec3::from(l.intensity[f]));
            let rel = ((sum - total) / total).abs().max_element();
            assert!(rel < 1e-4, "N = {n}, frame {}: the rig's intensity {sum} vs the fire's {total}", f + 1);
        }
        let lit = rig.lights.iter().map(|l| (Vec3::from(l.position[0]), Vec3::from(l.intensity[0])));
        let lit: Vec<(Vec3, Vec3)> = lit.collect();
        let se: f32 = points
            .iter()
            .zip(&truth)
            .map(|(&x, t)| {
                let e = irradiance(lit.iter().copied(), x, Vec3::X);
                (e - *t).length_squared()
            })
            .sum();
        let rel_rmse = (se / points.len() as f32).sqrt() / mean_truth;
        eprintln!("N = {n}: level {}, {} lights, irradiance rel RMSE {rel_rmse:.4}", rig.level, rig.lights.len());
        errors.push(rel_rmse);
    }
    // Measured (against every voxel light, channels clamped at 0 as the rig's are): 0.70% at
    // 64 (36 lights of level 5), 0.22% at 256 (102 of level 4), 0.04% at 1024 (295 of level 3).
    assert!(errors[0] < 0.015 && errors[1] < 0.005 && errors[2] < 0.001, "{errors:?}");
    assert!(errors[2] <= errors[1] && errors[1] <= errors[0], "finer rigs light closer to the fire: {errors:?}");
}

#[test]
fn usd_reads_the_rig_and_sums_its_power() {
    let python = std::env::var("PYROLIGHT_USD_PYTHON").unwrap_or_else(|_| "python3".into());
    if !has_usd(&python) {
        return;
    }
    let dir = common::scratch("rig_usd");
    let pattern = sequence(&dir);
    let usd = dir.join("rig.usda");
    let o = lights(&[&pattern, "--usd", usd.to_str().unwrap(), "--frames", "1-3"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let fire: Vec3 =
        fire_lights().iter().map(|l| l.intensity.max(Vec3::ZERO).as_dvec3()).sum::<glam::DVec3>().as_vec3();
    // UsdLux: a sphere light's power is π·L·4πr², L = intensity · 2^exposure · color.
    let script = r#"
import math, sys
from pxr import Usd, UsdLux
stage = Usd.Stage.Open(sys.argv[1])
lights = [UsdLux.SphereLight(p) for p in stage.Traverse() if p.IsA(UsdLux.SphereLight)]
assert stage.GetStartTimeCode() == 1 and stage.GetEndTimeCode() == 3
for t in (1, 2, 3):
    power = [0.0, 0.0, 0.0]
    for l in lights:
        assert l.GetNormalizeAttr().Get(t) == False
        r, i, e, c = l.GetRadiusAttr().Get(t), l.GetIntensityAttr().Get(t), l.GetExposureAttr().Get(t), l.GetColorAttr().Get(t)
        for k in range(3):
            power[k] += math.pi * i * 2.0 ** e * c[k] * 4.0 * math.pi * r * r
    print(t, len(lights), *power)
"#;
    let o = Command::new(&python).args(["-c", script, usd.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    let expected = 4.0 * std::f32::consts::PI * fire;
    for line in text.lines() {
        let v: Vec<f64> = line.split_whitespace().map(|x| x.parse().unwrap()).collect();
        assert!(v[1] > 0.0 && v[1] <= 256.0, "{line}");
        for k in 0..3 {
            let rel = (v[2 + k] / expected[k] as f64 - 1.0).abs();
            assert!(rel < 1e-4, "frame {}: channel {k}: USD power {} vs the fire's {}", v[0], v[2 + k], expected[k]);
        }
    }
    assert_eq!(text.lines().count(), 3, "{text}");
}

#[test]
fn bad_rig_requests_write_nothing() {
    let dir = common::scratch("rig_refused");
    let pattern = sequence(&dir);
    let usd = dir.join("rig.usda");
    let usd = usd.to_str().unwrap();
    for (args, code, says) in [
        (vec![pattern.as_str(), "--usd", usd, "--frames", "1-3", "--max-lights", "0"], 2, "--max-lights"),
        (vec![pattern.as_str(), "--usd", usd], 2, "--frames"),
        (vec![pattern.as_str(), "--usd", &usd.replace(".usda", ".exr"), "--frames", "1"], 5, ".usda"),
    ] {
        let o = lights(&args);
        assert_eq!(o.status.code(), Some(code), "{args:?}: {}", common::stderr(&o));
        assert!(common::stderr(&o).contains(says), "{args:?}: {}", common::stderr(&o));
    }
    // A rig path that is an input (a cache named .usda is still a cache).
    let cache = dir.join("cache.usda");
    std::fs::copy(common::bundled_frame(), &cache).unwrap();
    let before = std::fs::read(&cache).unwrap();
    let o = lights(&[cache.to_str().unwrap(), "--usd", cache.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(5), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("never writes over its inputs"), "{}", common::stderr(&o));
    assert_eq!(std::fs::read(&cache).unwrap(), before);
    let left: Vec<String> =
        common::listing(&dir).into_iter().filter(|f| !f.starts_with("fire.") && f != "cache.usda").collect();
    assert!(left.is_empty(), "nothing written: {left:?}");
}

/// The irradiance a rig of `n` lights casts at `x` on a surface facing `normal` (frame 1).
fn rig_irradiance(rig: &Rig, x: Vec3, normal: Vec3) -> Vec3 {
    irradiance(rig.lights.iter().map(|l| (Vec3::from(l.position[0]), Vec3::from(l.intensity[0]))), x, normal)
}

#[test]
fn the_rig_lights_a_wall_as_pyrolights_own_surface_lighting_does() {
    use pyrolight::render::Camera;
    use pyrolight::surface::{nearest_hit, Surface};
    let dir = common::scratch("rig_wall");
    let pattern = sequence(&dir);
    // A wall beside the fire (x = 0.5, facing +x) seen from the other side through the fire;
    // no smoke shadowing (density ×0: the rig carries none unless --shadowed).
    let scene = dir.join("wall.toml");
    std::fs::write(
        &scene,
        format!(
            "[camera]\nposition = [4.5, 2.0, 1.5]\nlook_at = [0.5, 2.0, 1.3]\nup = [0.0, 0.0, 1.0]\nfov = 60.0\n\
             resolution = [48, 36]\n\n[volume]\npath = \"{}\"\ndensity_scale = 0.0\n\n[lighting]\nscattering = false\n\n\
             [render]\nspp = 4\n\n[[surface]]\nposition = [0.5, 2.0, 1.5]\nnormal = [1.0, 0.0, 0.0]\n",
            common::bundled_frame().display()
        ),
    )
    .unwrap();
    let scene = SceneFile::load(&scene, &[]).unwrap();
    let image = common::render_on(&scene, 2).image;
    let own = image.surfaces.as_ref().unwrap();
    let camera = Camera::new(&scene.camera);
    let wall = [Surface::new(&scene.surface[0])];
    // Pixels whose centre sees the wall, and where pyrolight lights it.
    let pixels: Vec<(usize, Vec3)> = (0..image.beauty.len())
        .filter_map(|i| {
            let (x, y) = ((i % 48) as f32 + 0.5, (i / 48) as f32 + 0.5);
            let hit = nearest_hit(&wall, camera.origin, camera.direction(x, y))?;
            (own.fire_light[i].iter().sum::<f32>() > 0.0).then_some((i, hit.point))
        })
        .collect();
    assert!(pixels.len() > 500, "the wall fills the image ({} pixels)", pixels.len());
    let mean =
        pixels.iter().map(|&(i, _)| Vec3::from(own.fire_light[i]).element_sum()).sum::<f32>() / pixels.len() as f32;
    let mut errors = Vec::new();
    for n in [64, 256, 1024] {
        let rig = rig_of(&dir, &pattern, n);
        let se: f32 = pixels
            .iter()
            .map(|&(i, x)| (rig_irradiance(&rig, x, Vec3::X) - Vec3::from(own.fire_light[i])).length_squared())
            .sum();
        let rel = (se / pixels.len() as f32).sqrt() / mean;
        eprintln!("N = {n}: rig against pyrolight's surface lighting of the wall: {rel:.4}");
        errors.push(rel);
    }
    // Measured: 1.73%, 1.40%, 1.32% at 64, 256, 1024 — the floor is pyrolight's own surface
    // lighting's error against every voxel light (the hierarchy's blend near the fire).
    assert!(errors.iter().all(|&e| e < 0.025), "{errors:?}");
}

#[test]
fn a_shadowed_rig_keeps_only_the_light_that_leaves_the_smoke() {
    let dir = common::scratch("rig_shadowed");
    let pattern = sequence(&dir);
    let plain = rig_of(&dir, &pattern, 256);
    let usd = dir.join("shadowed.usda");
    let o =
        lights(&[&pattern, "--usd", usd.to_str().unwrap(), "--frames", "1-3", "--shadowed", "--density-scale", "8"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let shadowed: Rig = serde_json::from_str(&std::fs::read_to_string(usd.with_extension("json")).unwrap()).unwrap();
    assert_eq!(shadowed.lights.len(), plain.lights.len(), "the same lights");
    let total = |r: &Rig| r.lights.iter().map(|l| Vec3::from(l.intensity[0]).element_sum()).sum::<f32>();
    let kept = total(&shadowed) / total(&plain);
    eprintln!("the dense smoke lets {kept:.3} of the fire's light out");
    assert!(kept > 0.05 && kept < 0.9, "{kept}");
    for (s, p) in shadowed.lights.iter().zip(&plain.lights) {
        for k in 0..3 {
            assert!(s.intensity[0][k] <= p.intensity[0][k] * (1.0 + 1e-5), "a light only loses light");
        }
    }
}

/// Whether `python` can import USD (usd-core); CI must.
fn has_usd(python: &str) -> bool {
    let ok = Command::new(python).args(["-c", "import pxr"]).output().is_ok_and(|o| o.status.success());
    if !ok {
        assert!(std::env::var_os("CI").is_none(), "CI must have usd-core (.ci/install-deps installs it)");
        eprintln!("skipping the USD part: {python} cannot import pxr (pip install usd-core to run it)");
    }
    ok
}

#[test]
fn the_rig_is_a_layer_usd_opens_whatever_the_scene_says() {
    let dir = common::scratch("rig_usd_edges");
    // A cache name with a newline and a quote, a frame rate beyond any integer literal.
    let odd = dir.join("fire \"one\"\nshot.vdb");
    std::fs::copy(common::bundled_frame(), &odd).unwrap();
    let path = toml::Value::String(odd.display().to_string());
    let scene = dir.join("rig.toml");
    let write_scene = |extra: &str| {
        std::fs::write(&scene, format!("[volume]\npath = {path}\n{extra}\n[motion_blur]\nfps = 1e30\n")).unwrap()
    };
    write_scene("");
    let usd = dir.join("rig.usda");
    let o = lights(&[scene.to_str().unwrap(), "--usd", usd.to_str().unwrap()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let text = std::fs::read_to_string(&usd).unwrap();
    let doc = text.lines().find(|l| l.trim_start().starts_with("doc = ")).expect("a doc line");
    assert!(doc.ends_with('"') && doc.contains("\\n") && doc.contains("\\\"one\\\""), "{doc}");
    assert!(text.contains("metersPerUnit = 1\n") && text.contains("timeCodesPerSecond = 1e30\n"), "{text:.400}");
    let python = std::env::var("PYROLIGHT_USD_PYTHON").unwrap_or_else(|_| "python3".into());
    if has_usd(&python) {
        let script = r#"
import sys
from pxr import Usd, UsdGeom
stage = Usd.Stage.Open(sys.argv[1])
assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0, UsdGeom.GetStageMetersPerUnit(stage)
assert UsdGeom.GetStageUpAxis(stage) == "Z"
assert stage.GetTimeCodesPerSecond() == 1e30, stage.GetTimeCodesPerSecond()
assert sys.argv[2] in stage.GetRootLayer().documentation
"#;
        let o = Command::new(&python).args(["-c", script, usd.to_str().unwrap(), &odd.display().to_string()]).output();
        let o = o.unwrap();
        assert!(o.status.success(), "USD cannot open the rig: {}", common::stderr(&o));
    }
    // A cache scaled beyond 32-bit floats: refused (exit 7), nothing written.
    std::fs::remove_file(&usd).unwrap();
    std::fs::remove_file(usd.with_extension("json")).unwrap();
    write_scene("[volume.transform]\nscale = 1e15\n");
    let o = lights(&[scene.to_str().unwrap(), "--usd", usd.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(7), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("beyond 32-bit floats"), "{}", common::stderr(&o));
    assert!(!usd.exists() && !usd.with_extension("json").exists());
    // A frame pattern in the rig's name (one rig holds every frame): a usage error.
    write_scene("");
    let o = lights(&[scene.to_str().unwrap(), "--usd", dir.join("rig.####.usda").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("frame pattern"), "{}", common::stderr(&o));
}

#[test]
fn a_dark_or_falsely_shadowed_rig_is_warned() {
    let dir = common::scratch("rig_warnings");
    let pattern = sequence(&dir);
    let usd = dir.join("rig.usda");
    let usd = usd.to_str().unwrap();
    // Smoke so dense that no light leaves it: the rig is dark.
    let o = lights(&[&pattern, "--usd", usd, "--frames", "1", "--shadowed", "--density-scale", "1e9"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("has no light"), "{}", common::stderr(&o));
    // Without a density grid nothing shadows the fire: the rig says unshadowed, and warns.
    let o = lights(&[&pattern, "--usd", usd, "--frames", "1", "--shadowed", "--grid", "density="]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("no density grid"), "{}", common::stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(Path::new(usd).with_extension("json")).unwrap()).unwrap();
    assert_eq!(json["shadowed"], false);
    assert!(std::fs::read_to_string(usd).unwrap().contains("unshadowed"));
}
