//! [`failure_cases`]: the small synthetic scenes where approximations break, each
//! measured against its target and checked against a stated bound — one code path for the
//! tests (`tests/it/failure_cases.rs`, `quick`) and the evaluation report (full sizes).
//!
//! Every scene is written as a temporary VDB fixture (`vdb::write_fixture`, removed afterwards)
//! and rendered by [`render_frame`] exactly as a user's scene file would be. The target is the
//! `reference` method (every emissive voxel a light, exact shadows). Emission is a constant
//! 3000 K colour times the flame grid (`linear` Kelvin with scale 0, `intensity_grid = flame`),
//! so a voxel's light is proportional to its flame value. Scattering errors are measured on the
//! `scattering` AOV (the emission is the same march in both methods). Owns no rendering code.
//!
//! Bounds: the stated goal where there is one (1.5× for the brightest pixel, the background
//! exactly, and the lattices' accuracy goals: the light behind the thin sheet at most 1.5× the
//! reference's, the bright voxel and the dim far field within 5%), else the value measured at
//! the quick sizes with ~25% headroom: those guard against regressions, they do not bless the
//! value. Each goal is also the case's `goal`, reported beside the bound; the cases take
//! overrides (`*_with`) so that the report and the tests can show which settings meet it. The
//! other sizes (`quick = false`) use the same bounds. Values measured at both sizes
//! (`cargo test --test it failure_cases -- --nocapture`): `benches/RESULTS.md`, "Failure
//! cases".

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::image_metrics::{luminance, ImageMetrics};
use crate::error::Error;
use crate::render::{render_frame, FrameImage, Observer, Silent};
use crate::scene::SceneFile;
use crate::vdb::fixtures::{write_fixture, FixtureGrid};
use crate::vdb::CacheFile;

/// One measured case: a row of the report and an assertion of the tests.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    pub name: String,
    pub what_is_measured: String,
    pub value: f64,
    /// The case passes when `value ≤ bound` (the regression guard).
    pub bound: f64,
    pub passed: bool,
    /// The quality the method should reach (`value ≤ goal`), where it differs from the bound.
    pub goal: Option<f64>,
}

impl CaseResult {
    fn new(name: &str, what: &str, value: f64, bound: f64) -> Self {
        CaseResult {
            name: name.into(),
            what_is_measured: what.into(),
            value,
            bound,
            passed: value <= bound,
            goal: None,
        }
    }

    fn with_goal(self, goal: f64) -> Self {
        CaseResult { goal: Some(goal), ..self }
    }

    /// Whether the value reaches the goal (the bound where there is none).
    pub fn meets_goal(&self) -> bool {
        self.value <= self.goal.unwrap_or(self.bound)
    }
}

/// Voxel size of every fixture (world units).
const VOXEL: f64 = 0.05;

type Voxels = Vec<([i32; 3], f32)>;

/// A temporary directory holding one case's fixtures; removed when dropped.
struct Fixture {
    dir: PathBuf,
}

impl Fixture {
    fn new(name: &str) -> Result<Self, Error> {
        let dir = std::env::temp_dir().join(format!("pyrolight-failure-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir)
            .map_err(|e| Error::Output { path: dir.display().to_string(), detail: e.to_string() })?;
        Ok(Fixture { dir })
    }

    /// Writes `density` and `flame` (index coordinates, voxel [`VOXEL`]) as `file`.
    fn cache(&self, file: &str, density: Voxels, flame: Voxels) -> Result<PathBuf, Error> {
        let path = self.dir.join(file);
        let grid =
            |name: &str, voxels| FixtureGrid { name: name.into(), voxel_size: VOXEL, voxels, ..Default::default() };
        write_fixture(&CacheFile::new(&path), &[grid("density", density), grid("flame", flame)])?;
        Ok(path)
    }

    /// A scene of `cache` seen from `eye` toward `look_at` (index coordinates), with `extra`
    /// key overrides; single scattering (`lighting.bounces = 0`), as the `reference` target.
    fn scene(&self, cache: &Path, eye: [f32; 3], look_at: [f32; 3], res: [u32; 2], extra: &[&str]) -> CaseScene {
        let w = |p: [f32; 3]| p.map(|c| c * VOXEL as f32);
        let text = format!(
            "[camera]\nposition = {:?}\nlook_at = {:?}\nup = [0.0, 0.0, 1.0]\nfov = 50.0\nresolution = {res:?}\n\n\
             [volume]\npath = {:?}\nvoxel_centers = \"index\"\ndensity_scale = 4.0\nalbedo = [0.8, 0.8, 0.8]\n\n\
             [volume.emission]\nkelvin = {{ mode = \"linear\", grid = \"flame\", scale = 0.0, offset = 3000.0 }}\n\
             intensity_grid = \"flame\"\n\n[lighting]\nbounces = 0\n\n[render]\nspp = 4\ntime_limit = 0.0\nmemory_limit = 0.0\n\n\
             [output]\npath = \"unused.exr\"\nhalf = false\n",
            w(eye),
            w(look_at),
            cache.display().to_string()
        );
        let overrides = extra.iter().map(|s| s.to_string()).collect();
        CaseScene { text, path: self.dir.join("scene.toml"), overrides }
    }
}

/// A case's scene file text, where it would sit, and the case's own overrides.
struct CaseScene {
    text: String,
    path: PathBuf,
    overrides: Vec<String>,
}

impl CaseScene {
    /// The scene with the overrides `o` on top of the case's.
    fn load(&self, o: &[&str]) -> Result<SceneFile, Error> {
        let overrides: Vec<String> = self.overrides.iter().cloned().chain(o.iter().map(|s| s.to_string())).collect();
        SceneFile::parse(&self.text, &self.path, &overrides)
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// `scene` rendered with the overrides `o` applied on top.
fn render(scene: &CaseScene, o: &[&str], observer: &dyn Observer) -> Result<FrameImage, Error> {
    Ok(render_frame(&scene.load(o)?, observer)?.image)
}

const REFERENCE: &str = "render.method=reference";

fn max_luminance(px: &[[f32; 3]]) -> f64 {
    px.iter().map(|p| luminance(*p)).fold(0.0, f64::max)
}

fn mean_luminance(px: &[[f32; 3]]) -> f64 {
    px.iter().map(|p| luminance(*p)).sum::<f64>() / px.len().max(1) as f64
}

/// A ball of radius `r` voxels about `c`: value `f(distance)` where positive.
fn ball(c: [f32; 3], r: f32, f: impl Fn(f32) -> f32) -> Voxels {
    let mut v = Vec::new();
    let n = r.ceil() as i32 + 1;
    let base = c.map(|x| x.round() as i32);
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let p = [base[0] + i, base[1] + j, base[2] + k];
                let d =
                    ((p[0] as f32 - c[0]).powi(2) + (p[1] as f32 - c[1]).powi(2) + (p[2] as f32 - c[2]).powi(2)).sqrt();
                let value = f(d);
                if d <= r && value > 0.0 {
                    v.push((p, value));
                }
            }
        }
    }
    v
}

/// A box of voxels `lo..hi` (exclusive) of one value.
fn boxed(lo: [i32; 3], hi: [i32; 3], value: f32) -> Voxels {
    let mut v = Vec::new();
    for i in lo[0]..hi[0] {
        for j in lo[1]..hi[1] {
            for k in lo[2]..hi[2] {
                v.push(([i, j, k], value));
            }
        }
    }
    v
}

/// Case 1: Camera and shading points inside the fire: a smoky fireball seen from its centre. The
/// near field of the lights around the camera (lgh.md §1) must not turn into fireflies: LGH's
/// brightest scattering pixel within 1.5× of the reference's.
pub fn camera_inside_fire(quick: bool) -> Result<CaseResult, Error> {
    let fx = Fixture::new("inside")?;
    let r = if quick { 8.0 } else { 12.0 };
    let density = ball([0.0; 3], r, |d| 0.8 * (1.0 - d / (r + 1.0)));
    let flame = ball([0.0; 3], r - 2.0, |d| 0.9 * (1.0 - d / (r - 1.0)));
    let cache = fx.cache("inside.vdb", density, flame)?;
    let res = if quick { [24, 16] } else { [64, 48] };
    let scene = fx.scene(&cache, [0.3, 0.2, 0.1], [0.3, 10.0, 0.1], res, &[]);
    let lgh = render(&scene, &[], &Silent)?;
    let reference = render(&scene, &[REFERENCE], &Silent)?;
    let ratio = max_luminance(&lgh.scattering) / max_luminance(&reference.scattering);
    Ok(CaseResult::new(
        "camera inside the fire",
        "brightest single-scattering pixel, LGH / reference (or its inverse, the larger)",
        ratio.max(1.0 / ratio),
        1.5,
    ))
}

/// Case 2: A thin dense sheet (one voxel, optical depth 4) between a fireball and a smoke slab,
/// seen from the smoke's side: the light the slab receives through the sheet, where filtered
/// shadows can leak. Measured: mean single scattering of the image, LGH / reference − 1.
pub fn thin_sheet(quick: bool) -> Result<CaseResult, Error> {
    thin_sheet_with(quick, &[])
}

/// [`thin_sheet`] with LGH rendered with the overrides `lgh` (the reference as always).
pub fn thin_sheet_with(quick: bool, lgh: &[&str]) -> Result<CaseResult, Error> {
    let fx = Fixture::new("sheet")?;
    let (r, half) = if quick { (4.0, 10) } else { (6.0, 16) };
    let fire_x = -(r + 3.0);
    let mut density = boxed([0, -half, -half], [1, half + 1, half + 1], 20.0);
    density.extend(boxed([2, -half + 2, -half + 2], [6, half - 1, half - 1], 1.0));
    let flame = ball([fire_x, 0.0, 0.0], r, |d| 1.0 - 0.5 * d / r);
    let cache = fx.cache("sheet.vdb", density, flame)?;
    let res = if quick { [24, 24] } else { [64, 64] };
    let scene = fx.scene(&cache, [40.0, 0.1, 0.2], [0.0, 0.1, 0.2], res, &[]);
    let lgh = render(&scene, lgh, &Silent)?;
    let reference = render(&scene, &[REFERENCE], &Silent)?;
    let leak = mean_luminance(&lgh.scattering) / mean_luminance(&reference.scattering) - 1.0;
    Ok(CaseResult::new(
        "thin dense sheet",
        "mean single scattering behind a 1-voxel sheet of optical depth 4, LGH / reference − 1 (light leaking through filtered shadows)",
        leak.abs(),
        0.5,
    )
    .with_goal(0.5))
}

/// Case 3: A block of dim emissive voxels (100 000 at full size, 8 000 quick) lighting a smoke slab
/// one block-width away; `bright` adds one voxel as bright as all the others together at the
/// block's centre. Measured: luminance relative RMSE of the scattering AOV against the
/// reference.
pub fn dim_far_field(quick: bool, bright: bool) -> Result<CaseResult, Error> {
    dim_far_field_with(quick, bright, &[])
}

/// [`dim_far_field`] with LGH rendered with the overrides `lgh` (the reference as always).
pub fn dim_far_field_with(quick: bool, bright: bool, lgh: &[&str]) -> Result<CaseResult, Error> {
    Ok(dim_far_field_each(quick, bright, &[lgh])?.remove(0))
}

/// [`dim_far_field_with`] for each set of overrides in `variants`, against one reference
/// render (the reference does not depend on them).
pub fn dim_far_field_each(quick: bool, bright: bool, variants: &[&[&str]]) -> Result<Vec<CaseResult>, Error> {
    let fx = Fixture::new(if bright { "bright" } else { "dim" })?;
    let n = if quick { [20, 20, 20] } else { [50, 50, 40] };
    let count = (n[0] * n[1] * n[2]) as f32;
    let mut flame = boxed([0, 0, 0], n, 1.0);
    if bright {
        let c = [n[0] / 2, n[1] / 2, n[2] / 2];
        let i = flame.iter().position(|(p, _)| *p == c).expect("the centre is in the block");
        flame[i].1 = count;
    }
    let (slab_x, side) = (2 * n[0], if quick { 16 } else { 30 });
    let (cy, cz) = (n[1] / 2, n[2] / 2);
    let density = boxed([slab_x, cy - side / 2, cz - side / 2], [slab_x + 2, cy + side / 2, cz + side / 2], 1.0);
    let cache = fx.cache("block.vdb", density, flame)?;
    let res = if quick { [24, 24] } else { [48, 48] };
    let eye = [slab_x as f32 + side as f32 * 1.1, cy as f32 + 0.1, cz as f32 + 0.2];
    let scene = fx.scene(&cache, eye, [slab_x as f32, cy as f32 + 0.1, cz as f32 + 0.2], res, &[]);
    let reference = render(&scene, &[REFERENCE], &Silent)?;
    let (name, what, bound) = if bright {
        (
            "one bright voxel among dim ones",
            "single-scattering luminance relative RMSE vs reference: one voxel as bright as all the others",
            0.05,
        )
    } else {
        (
            "many dim voxels, bright far field",
            "single-scattering luminance relative RMSE vs reference of a slab lit by a block of dim voxels",
            0.05,
        )
    };
    variants
        .iter()
        .map(|lgh| {
            let image = render(&scene, lgh, &Silent)?;
            let error = ImageMetrics::of_rgb(&image.scattering, &reference.scattering).rel_rmse_lum;
            Ok(CaseResult::new(&format!("{name} ({} dim)", count as u64), what, error, bound).with_goal(0.05))
        })
        .collect()
}

/// Case 4: A small Gaussian emitter (σ = 1 voxel) moving 8 voxels along x over 30 frames, across
/// the level-1 and level-2 cell boundaries of the hierarchy (x = 2, 4, 6, 8 and 4, 8), beside a
/// static smoke wall; the top level fixed for the shot. Popping: per frame pair, the RMS over
/// pixels of (ΔLGH − Δreference) of the scattering luminance, relative to the mean over pairs
/// of the RMS of Δreference; the value is its maximum over the pairs.
pub fn moving_emitter(quick: bool) -> Result<CaseResult, Error> {
    let fx = Fixture::new("moving")?;
    let frames = 30;
    let res = if quick { [24, 16] } else { [64, 40] };
    let wall = boxed([-6, 5, -6], [17, 8, 7], 1.0);
    let mut lgh = Vec::new();
    let mut reference = Vec::new();
    for f in 0..frames {
        let x = 1.3 + 8.0 * f as f32 / (frames - 1) as f32;
        let flame = ball([x, 0.0, 0.0], 3.0, |d| (-0.5 * d * d).exp());
        let cache = fx.cache(&format!("moving.{f:04}.vdb"), wall.clone(), flame)?;
        let scene = fx.scene(&cache, [5.3, -30.0, 0.2], [5.3, 6.0, 0.2], res, &["lighting.top_level=4"]);
        let lum = |im: FrameImage| im.scattering.iter().map(|p| luminance(*p)).collect::<Vec<f64>>();
        lgh.push(lum(render(&scene, &[], &Silent)?));
        reference.push(lum(render(&scene, &[REFERENCE], &Silent)?));
    }
    let rms = |v: &mut dyn Iterator<Item = f64>| {
        let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
        (s / n.max(1) as f64).sqrt()
    };
    let mut worst = 0.0f64;
    let mut mean_change = 0.0;
    for f in 0..frames - 1 {
        let d_ref = reference[f + 1].iter().zip(&reference[f]).map(|(a, b)| a - b);
        mean_change += rms(&mut d_ref.into_iter()) / (frames - 1) as f64;
        let diff = (0..lgh[f].len()).map(|i| (lgh[f + 1][i] - lgh[f][i]) - (reference[f + 1][i] - reference[f][i]));
        worst = worst.max(rms(&mut diff.into_iter()));
    }
    Ok(CaseResult::new(
        "emitter crossing level-1/2 cells (30 frames)",
        "max over frame pairs of RMS(ΔLGH − Δreference) of scattering luminance / mean RMS(Δreference)",
        worst / mean_change.max(1e-300),
        0.25,
    ))
}

/// Records warnings (the ℓmin clamp announces itself).
#[derive(Default)]
struct Warnings(std::sync::Mutex<Vec<String>>);

impl Observer for Warnings {
    fn progress(&self, _: &str, _: usize, _: usize) {}
    fn warning(&self, message: &str) {
        self.0.lock().expect("warnings").push(message.to_string());
    }
}

/// Case 5: Extreme settings: α < 1 (a scene error naming the key), ℓmin beyond the levels (a
/// warning, then the top level alone: its error against the reference), a one-voxel grid (its
/// error against the reference) and an empty grid (the background everywhere, finite).
pub fn extreme_settings(quick: bool) -> Result<Vec<CaseResult>, Error> {
    let fx = Fixture::new("extreme")?;
    let r = if quick { 6.0 } else { 10.0 };
    let density = ball([0.0; 3], r, |d| 0.8 * (1.0 - d / (r + 1.0)));
    let flame = ball([0.0; 3], r - 2.0, |d| 0.9 * (1.0 - d / (r - 1.0)));
    let cache = fx.cache("ball.vdb", density, flame)?;
    let res = [16, 12];
    let eye = [0.3, -3.0 * r, 0.2];
    let scene = fx.scene(&cache, eye, [0.3, 0.0, 0.2], res, &[]);
    let mut out = Vec::new();

    let refused = match scene.load(&["lighting.alpha=0.5"]) {
        Err(e) => !e.to_string().contains("lighting.alpha"),
        Ok(_) => true,
    };
    out.push(CaseResult::new(
        "α = 0.5",
        "1 unless the scene is refused with an error naming lighting.alpha",
        refused as u8 as f64,
        0.0,
    ));

    let warnings = Warnings::default();
    let clamped = render(&scene, &["lighting.l_min=20"], &warnings)?;
    let reference = render(&scene, &[REFERENCE], &Silent)?;
    let warned = warnings.0.lock().expect("warnings").iter().any(|w| w.contains("l_min"));
    let error = ImageMetrics::of_rgb(&clamped.scattering, &reference.scattering).rel_rmse_lum;
    out.push(CaseResult::new(
        "ℓmin = 20, beyond the levels",
        "scattering luminance relative RMSE vs reference with the top level alone (∞ without the clamp warning)",
        if warned && error.is_finite() { error } else { f64::INFINITY },
        0.8,
    ));

    let one = fx.cache("one.vdb", vec![([0, 0, 0], 1.0)], vec![([0, 0, 0], 1.0)])?;
    let scene = fx.scene(&one, [0.3, -6.0, 0.2], [0.0, 0.0, 0.0], res, &[]);
    let lgh = render(&scene, &[], &Silent)?;
    let reference = render(&scene, &[REFERENCE], &Silent)?;
    let error = ImageMetrics::of_rgb(&lgh.scattering, &reference.scattering).rel_rmse_lum;
    out.push(CaseResult::new(
        "one-voxel grid",
        "scattering luminance relative RMSE vs reference (∞ if not finite)",
        if error.is_finite() { error } else { f64::INFINITY },
        0.05,
    ));

    let empty = fx.cache("empty.vdb", Vec::new(), Vec::new())?;
    let background = [0.1f32, 0.2, 0.3];
    let scene = fx.scene(&empty, [0.3, -6.0, 0.2], [0.0, 0.0, 0.0], res, &["render.background=[0.1, 0.2, 0.3]"]);
    let worst = match render(&scene, &[], &Silent) {
        Ok(im) => im
            .rgb()
            .iter()
            .flat_map(|p| (0..3).map(move |c| (p[c] - background[c]).abs() as f64))
            .fold(0.0, |m, d| if d.is_nan() { f64::INFINITY } else { m.max(d) }),
        Err(_) => f64::INFINITY,
    };
    out.push(CaseResult::new("empty grids", "largest |pixel − background| (∞ on an error or NaN)", worst, 1e-6));
    Ok(out)
}

/// Every case, in the report's order; `quick` uses the smaller sizes of the tests.
pub fn failure_cases(quick: bool) -> Result<Vec<CaseResult>, Error> {
    let mut out = vec![
        camera_inside_fire(quick)?,
        thin_sheet(quick)?,
        dim_far_field(quick, true)?,
        dim_far_field(quick, false)?,
        moving_emitter(quick)?,
    ];
    out.extend(extreme_settings(quick)?);
    Ok(out)
}
