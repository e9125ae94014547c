//! The evaluation harness (issue 9): speed against accuracy for every method on one frame, the
//! peers, temporal stability and the cases where approximations fail — one command that
//! rewrites the committed report in `docs/eval/` (Markdown, CSV of every point, SVG and PNG
//! charts):
//!
//!     cargo bench --bench eval
//!
//! Every point is a `pyrolight render` process (runner.rs): stage times and peak memory from its
//! `--stats` line, its float EXR compared with the target by `pyrolight::eval` (metrics.md).
//! Targets — the `reference` method for single scattering, the converged path tracer for
//! multiple scattering, Cycles' ladder — are kept in `target/eval-cache/`, so a rerun costs only
//! the measured points (the first run takes about two CPU-hours; Cycles adds ~15 minutes
//! when `blender` is installed). Environment:
//! - `EVAL_PARTS=frame,ms,temporal,cases` (default) selects sections; `seq128` adds the res-128
//!   frames 8–20 sequence (its references cost ~6.5 CPU-hours, once: 2.1e10 light–voxel
//!   shadow rays over the 13 frames, ~1.1 µs each; frame 16 alone 2.8e9), e.g.
//!   `EVAL_PARTS=seq128 EVAL_REPORT=temporal_seq128` writes that section alone beside the report;
//!   `hd` measures the 1920×1080 rows alone (against Cycles' ladder), e.g. with `EVAL_REPORT=hd`
//!   (the `frame` section holds them: with it, `hd` adds nothing);
//! - `EVAL_REPORT=NAME` writes `docs/eval/NAME.md` and `points_NAME.csv` instead of the README;
//! - `EVAL_LOOKS=default,dense` (default both) selects the looks of the frame section;
//! - `EVAL_MAX_SECONDS` (default 150): a Monte Carlo ladder stops before a rung would take longer;
//! - `EVAL_SEQ128=1` is `seq128` added to the parts;
//! - `EVAL_CASES_FULL=1` runs the failure cases at full size (100 000 dim voxels, …) instead of
//!   the tests' sizes;
//! - `EVAL_SAMPLE_PLACEMENT=1` adds LGH with `lighting.placement = "sample"` (a query per march
//!   sample: several minutes a frame at 320×240 even at 1 spp).

#[path = "../support/mod.rs"]
mod support;

mod chart;
mod cycles;
mod report;
mod runner;

use std::path::{Path, PathBuf};

use pyrolight::eval::{temporal_error, ImageMetrics};
use pyrolight::output::RgbImage;

use report::{
    CasesSection, Destination, FrameSection, HdSection, MsSection, Point, Section, TemporalSection, TemporalSeries,
    CYCLES, DEFAULTS, LGH, MANY_LIGHT, PATH_TRACER_1, PATH_TRACER_ALL, SINGLE_ONLY,
};
use runner::{scene_text, Look, Run, Runner, LOOKS};

const RES: [u32; 2] = [320, 240];
/// The headline's second resolution, and its reference's samples per pixel.
const HD: [u32; 2] = [1920, 1080];
const HD_REFERENCE_SPP: u32 = 64;
/// Samples per pixel of the stochastic ladders.
const LADDER: [u32; 6] = [1, 4, 16, 64, 256, 1024];

/// What one point measures: the series it belongs to (section, method), its label and
/// samples per pixel, and the scene it renders (`pyrolight render` of `text` with `overrides`).
struct Measure<'m> {
    section: &'m str,
    method: &'m str,
    label: String,
    spp: u32,
    text: String,
    overrides: &'m [String],
}

/// Cycles' ladder: (spp, seconds, error against its own 4096-spp image) per rung.
struct CyclesSeries {
    version: String,
    rungs: Vec<(u32, f64, ImageMetrics)>,
    converged: Vec<[f32; 3]>,
}

/// The measuring side of the evaluation: every point measured so far. Each section measures
/// its points and returns what else the report says of it ([`Section`]); `report::write`
/// renders them once.
struct Eval {
    root: PathBuf,
    data: PathBuf,
    runner: Runner,
    points: Vec<Point>,
    max_seconds: f64,
}

fn main() {
    let data = support::shared_data().canonicalize().unwrap();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    // The sections asked for, parsed once: `wants("ms")` is that part named exactly.
    let parts_text = std::env::var("EVAL_PARTS").unwrap_or_else(|_| "frame,ms,temporal,cases".into());
    let parts: Vec<&str> = parts_text.split(',').map(str::trim).filter(|p| !p.is_empty()).collect();
    let wants = |part: &str| parts.contains(&part);
    let max_seconds = std::env::var("EVAL_MAX_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(150.0);
    chart::register_font();
    let docs = root.join("docs/eval");
    std::fs::create_dir_all(&docs).unwrap();
    let mut e = Eval { runner: Runner::new(&root), root, data, points: Vec::new(), max_seconds };
    let looks_text = std::env::var("EVAL_LOOKS").unwrap_or_else(|_| "default,dense".into());
    let looks: Vec<Look> =
        LOOKS.into_iter().filter(|l| looks_text.split(',').any(|name| name.trim() == l.name)).collect();
    let mut sections = Vec::new();
    if wants("frame") {
        for &look in &looks {
            sections.push(Section::Frame(e.frame_section(look)));
        }
    }
    // The frame section holds its 1080p rows: `hd` alone measures them without it.
    if wants("hd") && !wants("frame") {
        for &look in &looks {
            sections.push(Section::Hd(e.hd_section(look)));
        }
    }
    if wants("ms") {
        sections.push(Section::MultipleScattering(e.multiple_scattering_section()));
    }
    if wants("temporal") {
        sections.push(Section::Temporal(e.temporal_section("seq64", "mantaflow64", (1, 48), [160, 120])));
    }
    if wants("seq128") || std::env::var("EVAL_SEQ128").is_ok() {
        sections.push(Section::Temporal(e.temporal_section("seq128", "mantaflow128", (8, 20), RES)));
    }
    if wants("cases") {
        sections.push(Section::Cases(cases_section()));
    }
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .current_dir(&e.root)
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    // `EVAL_REPORT=NAME` writes NAME.md and points_NAME.csv instead (a partial run beside the
    // full report).
    let to = Destination { docs: &docs, commit, name: std::env::var("EVAL_REPORT").ok() };
    let text = report::write(&to, &e.points, &sections);
    support::write_report("eval", &text);
}

impl Eval {
    fn frame(&self, set: &str, frame: u32) -> PathBuf {
        self.data.join(set).join(format!("explosion.{frame:04}.vdb"))
    }

    /// Renders what `m` describes, measures it against `target` and records the point.
    fn measure(&mut self, m: Measure<'_>, target: &[[f32; 3]]) -> usize {
        let run = self.runner.render(&m.text, m.overrides);
        let metrics = ImageMetrics::of_rgb(&run.image, target);
        let seconds = run.seconds();
        eprintln!(
            "eval: {} {} {}: {seconds:.2} s, lum. rel. RMSE {:.2}%",
            m.section,
            m.method,
            m.label,
            100.0 * metrics.rel_rmse_lum
        );
        self.points.push(Point {
            section: m.section.into(),
            method: m.method.into(),
            label: m.label,
            spp: m.spp,
            run,
            metrics,
            seconds,
        });
        self.points.len() - 1
    }

    /// A Monte Carlo ladder over [`LADDER`], stopped before a rung would exceed the time cap.
    fn ladder(
        &mut self,
        section: &str,
        method: &str,
        text_at: &dyn Fn(u32) -> String,
        overrides: &[String],
        target: &[[f32; 3]],
    ) {
        for spp in LADDER {
            let m = Measure { section, method, label: format!("{spp} spp"), spp, text: text_at(spp), overrides };
            let i = self.measure(m, target);
            if self.points[i].seconds * 4.0 > self.max_seconds {
                break;
            }
        }
    }

    /// Res-128 frame 16 at 320×240 in one look: the target, LGH over its knobs, the stochastic
    /// ladders and Cycles, then its 1920×1080 rows.
    fn frame_section(&mut self, look: Look) -> FrameSection {
        let cache = self.frame("mantaflow128", 16);
        let section = format!("res-128 frame 16, {} look", look.name);
        let target = self.runner.target(
            &format!("res128_f16_{}_reference", look.name),
            &scene_text(&cache, look, RES, 256, "reference"),
            &[],
        );
        // The reference's time: its wall time, or — when it was rendered on a shared machine and
        // its CPU time was recorded — that CPU time over the 2 threads it ran on.
        let (reference_seconds, reference_timing) =
            match self.runner.target_cpu_seconds(&format!("res128_f16_{}_reference", look.name)) {
                Some(cpu) => (
                    cpu / 2.0,
                    format!(
                        "{:.0} s of CPU over 2 threads (it was rendered once while the machine was shared: {:.0} s wall then)",
                        cpu,
                        target.seconds()
                    ),
                ),
                None => (target.seconds(), "wall time".to_string()),
            };
        let t = target.image.clone();
        let s = |spp: u32, m: &str| scene_text(&cache, look, RES, spp, m);
        // Single scattering, as the target: the defaults with `lighting.bounces = 0`.
        let o = |v: &[&str]| {
            std::iter::once("lighting.bounces=0").chain(v.iter().copied()).map(String::from).collect::<Vec<String>>()
        };
        let mut knobs: Vec<(&str, u32, Vec<String>)> = vec![
            (DEFAULTS, 16, o(&[])),
            ("4 spp", 4, o(&[])),
            ("64 spp", 64, o(&[])),
            ("α 1", 16, o(&["lighting.alpha=1"])),
            ("α 4", 16, o(&["lighting.alpha=4"])),
            ("ℓmin 1", 16, o(&["lighting.l_min=1"])),
            ("ℓmin 2", 16, o(&["lighting.l_min=2"])),
            ("every level per voxel (lattice 0)", 16, o(&["lighting.lattice=0"])),
            ("coarse lattices ×2", 16, o(&["lighting.lattice=2"])),
            ("no near shadow", 16, o(&["lighting.near_shadow=false"])),
            ("shadow maps from level 3", 16, o(&["lighting.shadows.map_from_level=3"])),
            ("dim lights merged (0.2)", 16, o(&["lighting.merge_dim=0.2"])),
        ];
        if std::env::var("EVAL_SAMPLE_PLACEMENT").is_ok() {
            knobs.push(("placement sample, 1 spp", 1, o(&["lighting.placement=sample"])));
        }
        for (label, spp, ov) in &knobs {
            let m = Measure {
                section: &section,
                method: LGH,
                label: label.to_string(),
                spp: *spp,
                text: s(*spp, "lgh"),
                overrides: ov,
            };
            self.measure(m, &t);
        }
        self.ladder(&section, MANY_LIGHT, &|n| s(n, "manylight"), &[], &t);
        self.ladder(&section, PATH_TRACER_1, &|n| s(n, "pathtrace"), &["render.max_bounces=0".into()], &t);
        let cycles =
            self.cycles_points(look, &cache, &section).map(|c| (c.version, ImageMetrics::of_rgb(&c.converged, &t)));
        let hd = self.hd_points(look, &cache, &section);
        FrameSection {
            look: look.name,
            section,
            resolution: RES,
            reference_seconds,
            reference_timing,
            reference_peak_mib: target.peak_mib,
            cycles,
            hd,
        }
    }

    /// Cycles' ladder for `look` at 320×240, each rung against Cycles' own 4096-spp image
    /// (its colour and placement conventions differ from pyrolight's, so its error against
    /// pyrolight's target is not only noise); `None` without Blender.
    fn cycles_ladder(&self, look: Look, cache: &Path) -> Option<CyclesSeries> {
        let name = format!("cycles_res128_f16_{}", look.name);
        let converged = cycles::ladder(&self.root, &format!("{name}_converged"), cache, look, RES, 0, &[4096])?;
        let ladder = cycles::ladder(&self.root, &name, cache, look, RES, 0, &LADDER)?;
        let converged = converged.rungs.into_iter().next()?.2;
        let rungs =
            ladder.rungs.iter().map(|(spp, secs, img)| (*spp, *secs, ImageMetrics::of_rgb(img, &converged))).collect();
        Some(CyclesSeries { version: ladder.version, rungs, converged })
    }

    /// Cycles' rungs as points of `section` (series [`CYCLES`]); `None` without Blender.
    fn cycles_points(&mut self, look: Look, cache: &Path, section: &str) -> Option<CyclesSeries> {
        let c = self.cycles_ladder(look, cache)?;
        for (spp, secs, m) in &c.rungs {
            let run = Run { image: Vec::new(), stages: vec![("cycles render".into(), *secs)], peak_mib: 0.0 };
            self.points.push(Point {
                section: section.into(),
                method: CYCLES.into(),
                label: format!("{spp} spp"),
                spp: *spp,
                run,
                metrics: *m,
                seconds: *secs,
            });
        }
        Some(c)
    }

    /// LGH at 1920×1080 (16 spp, the defaults, and 4 spp), single scattering, against the
    /// `reference` method rendered there, as points of the section's 1080p series. The ladders
    /// of `ladders_of` (error against time at 320×240) give the time ratios at LGH's error: LGH's
    /// error at 320×240 is mostly the variation within a pixel, which shrinks with the pixel;
    /// the stochastic methods' is mostly their light sampling noise, which does not, so their
    /// time at an error is the 320×240 one scaled by the pixel count.
    fn hd_points(&mut self, look: Look, cache: &Path, ladders_of: &str) -> HdSection {
        let target = self.runner.target(
            &format!("res128_f16_{}_reference_1080p", look.name),
            &scene_text(cache, look, HD, HD_REFERENCE_SPP, "reference"),
            &[],
        );
        let section = format!("{ladders_of}, 1920×1080");
        for (label, spp) in [(DEFAULTS, 16), ("4 spp", 4)] {
            let m = Measure {
                section: &section,
                method: LGH,
                label: label.into(),
                spp,
                text: scene_text(cache, look, HD, spp, "lgh"),
                overrides: &["lighting.bounces=0".into()],
            };
            self.measure(m, &target.image);
        }
        HdSection {
            look: look.name,
            section,
            ladders_of: ladders_of.into(),
            reference_spp: HD_REFERENCE_SPP,
            reference_seconds: target.seconds(),
            pixels: (HD[0] as f64 * HD[1] as f64) / (RES[0] as f64 * RES[1] as f64),
        }
    }

    /// `EVAL_PARTS=hd`: the 1920×1080 rows of each look alone, against Cycles' ladder (the
    /// fastest stochastic method at 320×240), without re-measuring the 320×240 frame.
    fn hd_section(&mut self, look: Look) -> HdSection {
        let cache = self.frame("mantaflow128", 16);
        let ladders_of = format!("res-128 frame 16, {} look", look.name);
        self.cycles_points(look, &cache, &ladders_of);
        self.hd_points(look, &cache, &ladders_of)
    }

    /// Multiple scattering on the dense look against the converged path tracer (all orders).
    /// Errors are measured at 64×48, where a converged path-traced image is affordable; times are
    /// those of the 320×240 frame: LGH's measured there (its precompute does not depend on the
    /// image size), the path tracer's scaled from 64×48 by the pixel count (25×) — generous to
    /// the path tracer, whose per-pixel noise at equal spp only grows as pixels shrink.
    fn multiple_scattering_section(&mut self) -> MsSection {
        let look = LOOKS[1];
        let cache = self.frame("mantaflow128", 16);
        let small = [64, 48];
        let scale = (RES[0] * RES[1]) as f64 / (small[0] * small[1]) as f64;
        let section = "res-128 frame 16, dense look, multiple scattering".to_string();
        let target_spp = 32768;
        let runs: Vec<Run> = (0..2)
            .map(|seed| {
                self.runner.target(
                    &format!("res128_f16_dense_pathtrace_64x48_seed{seed}"),
                    &scene_text(&cache, look, small, target_spp, "pathtrace"),
                    &[format!("render.seed={seed}")],
                )
            })
            .collect();
        let t = Run::mean_image(&runs);
        // metrics.md noise floor: two seeds differ by √2 σ; their mean has σ/√2.
        let floor = ImageMetrics::of_rgb(&runs[0].image, &runs[1].image).rel_rmse_lum / 2.0;
        let o = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<String>>();
        let knobs = [
            (DEFAULTS, o(&[])),
            (SINGLE_ONLY, o(&["lighting.bounces=0"])),
            ("8 bounces, no tail", o(&["lighting.bounces=8", "lighting.tail_ms=false"])),
            ("4 bounces + tail", o(&["lighting.bounces=4"])),
            ("1 bounce + tail", o(&["lighting.bounces=1"])),
            ("ℓmin_ms 0", o(&["lighting.l_min_ms=0"])),
            ("ℓmin_ms 2", o(&["lighting.l_min_ms=2"])),
            ("per-voxel passes (lattice_ms 1)", o(&["lighting.lattice_ms=1"])),
        ];
        let factor = (RES[0] / small[0]) as usize;
        for (label, ov) in &knobs {
            // One 320×240 frame gives both the time and, box-averaged to 64×48 (the pixels the
            // target has), the error.
            let full = self.runner.render(&scene_text(&cache, look, RES, 16, "lgh"), ov);
            let coarse = RgbImage { width: RES[0] as usize, height: RES[1] as usize, pixels: full.image.clone() }
                .box_downsampled(factor)
                .expect("320×240 is 5 × 64×48");
            let metrics = ImageMetrics::of_rgb(&coarse.pixels, &t);
            let seconds = full.seconds();
            eprintln!(
                "eval: {section} LGH {label}: {seconds:.2} s, lum. rel. RMSE {:.2}%",
                100.0 * metrics.rel_rmse_lum
            );
            self.points.push(Point {
                section: section.clone(),
                method: LGH.into(),
                label: label.to_string(),
                spp: 16,
                run: full,
                metrics,
                seconds,
            });
        }
        self.ladder(&section, PATH_TRACER_ALL, &|n| scene_text(&cache, look, small, n, "pathtrace"), &[], &t);
        for p in self.points.iter_mut().filter(|p| p.section == section && p.method == PATH_TRACER_ALL) {
            p.seconds *= scale;
        }
        MsSection {
            section,
            resolution: RES,
            small,
            scale,
            target_spp,
            target_seconds: runs.iter().map(Run::seconds).sum(),
            floor,
        }
    }

    /// Frame-to-frame stability on a sequence, dense look: per method the temporal error of each
    /// change against the reference's own change, and the flicker index (metrics.md). The
    /// stochastic methods get the LGH defaults' time per frame (their spp calibrated on the
    /// middle frame); every method renders with seed 0 in every frame, as farms usually do.
    fn temporal_section(&mut self, name: &str, set: &str, frames: (i32, i32), res: [u32; 2]) -> TemporalSection {
        let look = LOOKS[1];
        let pattern = self.data.join(set).join("explosion.{frame:04}.vdb");
        let section = format!("{set} frames {}–{}, dense look, {}×{}", frames.0, frames.1, res[0], res[1]);
        let reference = self.runner.sequence(
            &format!("{name}_dense_reference"),
            &scene_text(&pattern, look, res, 64, "reference"),
            &[],
            frames,
            true,
        );
        // Single scattering, as the reference.
        let lgh = self.runner.sequence(
            &format!("{name}_lgh"),
            &scene_text(&pattern, look, res, 16, "lgh"),
            &["lighting.bounces=0".to_string()],
            frames,
            false,
        );
        let lgh_seconds = lgh.iter().map(Run::seconds).sum::<f64>() / lgh.len() as f64;
        // Equal time: calibrate each stochastic method's seconds per spp on the middle frame.
        let middle = self.data.join(set).join(format!("explosion.{:04}.vdb", (frames.0 + frames.1) / 2));
        let mut methods: Vec<(String, Vec<Run>)> = vec![("LGH defaults, 16 spp".into(), lgh)];
        for (label, method, ov) in [
            ("many-light MC", "manylight", vec![]),
            ("path tracer, 1 order", "pathtrace", vec!["render.max_bounces=0".to_string()]),
        ] {
            let probe = self.runner.render(&scene_text(&middle, look, res, 16, method), &ov);
            let per_spp = (probe.seconds() - probe.stage("load")).max(1e-6) / 16.0;
            let spp = ((lgh_seconds / per_spp).floor() as u32).max(1);
            let runs = self.runner.sequence(
                &format!("{name}_{method}"),
                &scene_text(&pattern, look, res, spp, method),
                &ov,
                frames,
                false,
            );
            methods.push((format!("{label}, {spp} spp (equal time)"), runs));
        }
        let methods = methods
            .into_iter()
            .map(|(label, runs)| TemporalSeries {
                label,
                seconds_per_frame: runs.iter().map(Run::seconds).sum::<f64>() / runs.len() as f64,
                temporal: (0..runs.len() - 1)
                    .map(|f| {
                        temporal_error(
                            (&runs[f].image, &runs[f + 1].image),
                            (&reference[f].image, &reference[f + 1].image),
                        )
                    })
                    .collect(),
                per_frame: runs
                    .iter()
                    .zip(&reference)
                    .map(|(a, b)| ImageMetrics::of_rgb(&a.image, &b.image).rel_rmse_lum)
                    .collect(),
            })
            .collect();
        TemporalSection { name: name.into(), section, first_frame: frames.0, methods }
    }
}

/// The small synthetic scenes where approximations break (`pyrolight::eval::failure_cases`,
/// the same code `tests/it/failure_cases.rs` asserts), LGH defaults against the `reference`,
/// and the goals with other settings.
fn cases_section() -> CasesSection {
    let full = std::env::var("EVAL_CASES_FULL").is_ok();
    let t = std::time::Instant::now();
    let cases = pyrolight::eval::failure_cases(!full).unwrap();
    let seconds = t.elapsed().as_secs_f64();
    let variants = [
        ("defaults", &[][..]),
        ("`lighting.refine_depth = 0` (no refinement near thin sheets)", &["lighting.refine_depth=0"][..]),
        (
            "`lighting.top_lattice = 1` (the top level on the lattice of its own spacing)",
            &["lighting.top_lattice=1"][..],
        ),
        ("`lighting.near_shadow = false`", &["lighting.near_shadow=false"][..]),
        ("`lighting.lattice = 0.5` (lattices of half the level spacing)", &["lighting.lattice=0.5"][..]),
        ("`lighting.lattice = 0` (every level at every voxel)", &["lighting.lattice=0"][..]),
        ("`lighting.alpha = 4` (each level's blend twice as wide)", &["lighting.alpha=4"][..]),
    ]
    .into_iter()
    .map(|(name, set)| {
        let q = !full;
        let v = [
            pyrolight::eval::thin_sheet_with(q, set).unwrap(),
            pyrolight::eval::dim_far_field_with(q, true, set).unwrap(),
            pyrolight::eval::dim_far_field_with(q, false, set).unwrap(),
        ];
        (name, v)
    })
    .collect();
    CasesSection { full, seconds, cases, variants }
}
