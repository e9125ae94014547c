//! The evaluation's report, rendered once from what was measured: the points of every section
//! ([`Point`]) and what each section adds to them ([`Section`]). `write` turns them into
//! `docs/eval/README.md` (or `NAME.md`), the CSV of every point and the charts. Nothing here
//! runs a render; main.rs measures and hands its results over.

use std::fmt::Write as _;
use std::path::Path;

use pyrolight::eval::{flicker_index, pareto_front, time_to_error, CaseResult, EqualError, ImageMetrics};

use crate::chart::{self, ErrorTimeChart, Series, COLOURS};
use crate::runner::Run;

/// One measured point: a `pyrolight render` process (or a Cycles rung) and its error.
pub struct Point {
    pub section: String,
    pub method: String,
    pub label: String,
    pub spp: u32,
    pub run: Run,
    pub metrics: ImageMetrics,
    /// The time the point is charted at: the run's stages (or Cycles' render call).
    pub seconds: f64,
}

/// The series names the frame section measures (its points' `method`).
pub const LGH: &str = "LGH";
pub const MANY_LIGHT: &str = "many-light MC";
pub const PATH_TRACER_1: &str = "path tracer (1 order)";
pub const CYCLES: &str = "Cycles (vs its 4096 spp)";
pub const PATH_TRACER_ALL: &str = "path tracer (all orders)";

/// The label of the LGH defaults' point in every section, and of the 1080p rows.
pub const DEFAULTS: &str = "defaults";
/// The multiple-scattering section's single-scattered LGH point.
pub const SINGLE_ONLY: &str = "single scattering only";

/// What a section measured beyond its points.
pub enum Section {
    Frame(FrameSection),
    Hd(HdSection),
    MultipleScattering(MsSection),
    Temporal(TemporalSection),
    Cases(CasesSection),
}

/// The 320×240 frame of one look against the `reference` (its points: LGH's settings, the
/// ladders, Cycles' rungs), with its 1920×1080 rows.
pub struct FrameSection {
    pub look: &'static str,
    pub section: String,
    pub resolution: [u32; 2],
    pub reference_seconds: f64,
    /// How the reference's time was taken (wall time, or CPU time over 2 threads).
    pub reference_timing: String,
    pub reference_peak_mib: f64,
    /// Cycles' version and its 4096-spp image against pyrolight's target.
    pub cycles: Option<(String, ImageMetrics)>,
    pub hd: HdSection,
}

/// LGH at 1920×1080 against the `reference` rendered there (points of `section`, labelled
/// [`DEFAULTS`] and "4 spp"); the time ratios come from the ladders of `ladders_of` at 320×240,
/// scaled by `pixels`.
pub struct HdSection {
    pub look: &'static str,
    pub section: String,
    pub ladders_of: String,
    pub reference_spp: u32,
    pub reference_seconds: f64,
    /// The 1080p frame's pixels over the 320×240 frame's.
    pub pixels: f64,
}

/// Multiple scattering on the dense look against the converged path tracer: LGH's points at
/// the frame's resolution with their error box-averaged to `small`, the path tracer's at
/// `small` with their times × `scale`.
pub struct MsSection {
    pub section: String,
    /// LGH's frames (their times).
    pub resolution: [u32; 2],
    pub small: [u32; 2],
    pub scale: f64,
    pub target_spp: u32,
    pub target_seconds: f64,
    /// metrics.md: half the luminance relative RMSE between the target's two seeds.
    pub floor: f64,
}

/// Frame-to-frame stability of a sequence.
pub struct TemporalSection {
    /// The chart's file stem (`temporal_NAME`).
    pub name: String,
    pub section: String,
    pub first_frame: i32,
    pub methods: Vec<TemporalSeries>,
}

/// One method over a sequence.
pub struct TemporalSeries {
    pub label: String,
    pub seconds_per_frame: f64,
    /// metrics.md temporal error of each change f → f+1 against the reference's own change.
    pub temporal: Vec<f64>,
    /// Each frame's luminance relative RMSE against its reference frame.
    pub per_frame: Vec<f64>,
}

/// The failure cases at their goals, and with other settings.
pub struct CasesSection {
    pub full: bool,
    pub seconds: f64,
    pub cases: Vec<CaseResult>,
    /// (settings, the thin sheet, the bright voxel, the dim far field).
    pub variants: Vec<(&'static str, [CaseResult; 3])>,
}

/// Where the report goes.
pub struct Destination<'a> {
    pub docs: &'a Path,
    pub commit: String,
    /// `EVAL_REPORT=NAME`: NAME.md and points_NAME.csv instead of README.md and points.csv.
    pub name: Option<String>,
}

/// The points of `section`'s series `method`, as (seconds, luminance error).
fn series(points: &[Point], section: &str, method: &str) -> Vec<(f64, f64)> {
    points
        .iter()
        .filter(|p| p.section == section && p.method == method)
        .map(|p| (p.seconds, p.metrics.rel_rmse_lum))
        .collect()
}

fn point<'p>(points: &'p [Point], section: &str, method: &str, label: &str) -> &'p Point {
    points
        .iter()
        .find(|p| p.section == section && p.method == method && p.label == label)
        .unwrap_or_else(|| panic!("eval: no point {section} / {method} / {label}"))
}

/// "N×" for an equal-error time against `seconds` ("(extrapolated)" when beyond the ladder).
fn fmt_ratio(eq: Option<EqualError>, seconds: f64) -> String {
    match eq {
        Some(e) => format!("{:.1}×{}", e.seconds / seconds, if e.extrapolated { " (extrapolated)" } else { "" }),
        None => "—".into(),
    }
}

/// The time ratio at `error` to `seconds` on a ladder ("—" without one).
fn ratio_on(ladder: &[(f64, f64)], error: f64, seconds: f64) -> String {
    if ladder.is_empty() {
        return "—".into();
    }
    fmt_ratio(time_to_error(ladder, error), seconds)
}

/// Writes the report, its CSV and its charts.
pub fn write(to: &Destination<'_>, points: &[Point], sections: &[Section]) -> String {
    let mut r = String::from("# pyrolight evaluation: speed against accuracy\n\n");
    r += &format!(
        "Written by `cargo bench --bench eval` (benches/eval/main.rs) at commit {} on 2 cores; every point is one `pyrolight render` process, its error against the target in the conventions of `../shared/design/metrics.md` (relative RMSE over the mean of the target, background included). Targets are kept in `target/eval-cache/`, so a rerun re-measures only the points. All times of one table come from one run; the machine is noisy, so compare ratios.\n\n",
        to.commit
    );
    r += &headlines(points, sections);
    for s in sections {
        r += &match s {
            Section::Frame(f) => frame_body(to.docs, points, f),
            Section::Hd(h) => format!("## res-128 frame 16, {} look, 1920×1080\n{}\n", h.look, hd_rows(points, h).0),
            Section::MultipleScattering(m) => ms_body(to.docs, points, m),
            Section::Temporal(t) => temporal_body(to.docs, t),
            Section::Cases(c) => cases_body(c),
        };
    }
    let md = to.name.as_ref().map_or("README.md".to_string(), |n| format!("{n}.md"));
    std::fs::write(to.docs.join(md), &r).unwrap();
    let csv_name = to.name.as_ref().map_or("points.csv".to_string(), |n| format!("points_{n}.csv"));
    std::fs::write(to.docs.join(csv_name), csv(points)).unwrap();
    r
}

/// The headline tables: single scattering per look, multiple scattering, flicker.
fn headlines(points: &[Point], sections: &[Section]) -> String {
    let mut r = String::new();
    let frames: Vec<&FrameSection> =
        sections.iter().filter_map(|s| if let Section::Frame(f) = s { Some(f) } else { None }).collect();
    if !frames.is_empty() {
        r += "## Headline (res-128 frame 16, 320×240)\n\nSingle scattering: LGH at its defaults (16 spp) with `lighting.bounces = 0` against the `reference` method; the other columns are how much longer each method takes than the LGH defaults to reach the same luminance error (equal-error time ratio, interpolated on its ladder; \"extrapolated\" beyond its last rung with the Monte Carlo slope ½). At 1920×1080, LGH is measured against the `reference` method rendered there; the stochastic methods' times at LGH's 1080p error are their 320×240 times scaled by the pixel count (their error is their light sampling noise, which does not depend on the resolution; LGH's is mostly the variation within a pixel, which shrinks with it).\n\n";
        r += "| look | LGH lum. rel. RMSE | LGH RGB rel. RMSE | LGH s | reference ÷ LGH | many-light MC ÷ LGH | path tracer ÷ LGH | Cycles ÷ LGH | LGH lum. rel. RMSE at 1080p | LGH s at 1080p | many-light ÷ LGH, 1080p | path tracer ÷ LGH, 1080p | Cycles ÷ LGH, 1080p |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
        for f in frames {
            let d = point(points, &f.section, LGH, DEFAULTS);
            let (dt, de) = (d.seconds, d.metrics.rel_rmse_lum);
            let ratio = |method: &str| ratio_on(&series(points, &f.section, method), de, dt);
            let cycles = if f.cycles.is_none() { "— (Blender not installed)".into() } else { ratio(CYCLES) };
            writeln!(
                r,
                "| {} | {:.2}% | {:.2}% | {:.2} s | {:.0}× | {} | {} | {} | {} |",
                f.look,
                100.0 * de,
                100.0 * d.metrics.rel_rmse_rgb,
                dt,
                f.reference_seconds / dt,
                ratio(MANY_LIGHT),
                ratio(PATH_TRACER_1),
                cycles,
                hd_rows(points, &f.hd).1,
            )
            .unwrap();
        }
        r += "\n";
    }
    for s in sections {
        if let Section::MultipleScattering(m) = s {
            let (d, single) = (point(points, &m.section, LGH, DEFAULTS), point(points, &m.section, LGH, SINGLE_ONLY));
            let eq = fmt_ratio(
                time_to_error(&series(points, &m.section, PATH_TRACER_ALL), d.metrics.rel_rmse_lum),
                d.seconds,
            );
            r += &format!("Multiple scattering (the defaults' passes) against the converged path tracer:\n\n| look | LGH defaults lum. rel. RMSE | LGH s ({}×{}) | ÷ single-scattered frame | path tracer ÷ LGH at equal error |\n|---|---|---|---|---|\n", m.resolution[0], m.resolution[1]);
            writeln!(
                r,
                "| dense, multiple scattering | {:.2}% (vs converged path tracer, {}×{}; floor {:.2}%) | {:.2} s | {:.2}× | {eq} |\n",
                100.0 * d.metrics.rel_rmse_lum,
                m.small[0],
                m.small[1],
                100.0 * m.floor,
                d.seconds,
                d.seconds / single.seconds
            )
            .unwrap();
        }
    }
    let temporal: Vec<&TemporalSection> =
        sections.iter().filter_map(|s| if let Section::Temporal(t) = s { Some(t) } else { None }).collect();
    if !temporal.is_empty() {
        r += "Flicker index (metrics.md: mean temporal error of the frame-to-frame changes against the reference's), stochastic methods at the LGH defaults' time per frame:\n\n| sequence | method | flicker index |\n|---|---|---|\n";
        for t in temporal {
            for m in &t.methods {
                writeln!(r, "| {} | {} | {:.2}% |", t.section, m.label, 100.0 * flicker_index(&m.temporal)).unwrap();
            }
        }
        r += "\n";
    }
    r
}

/// The frame section: its chart, the table of its points (Pareto front marked) and its 1080p
/// rows.
fn frame_body(docs: &Path, points: &[Point], f: &FrameSection) -> String {
    let section = &f.section;
    let lgh = series(points, section, LGH);
    let ml = series(points, section, MANY_LIGHT);
    let pt = series(points, section, PATH_TRACER_1);
    let cy = series(points, section, CYCLES);
    // The Pareto front of pyrolight's points (Cycles is charted against its own image).
    let ours: Vec<(f64, f64)> = lgh.iter().chain(&ml).chain(&pt).copied().collect();
    let on = pareto_front(&ours);
    let front: Vec<(f64, f64)> = ours.iter().zip(&on).filter(|(_, f)| **f).map(|(p, _)| *p).collect();
    let d = point(points, section, LGH, DEFAULTS);
    let mut chart_series = vec![
        Series { name: "LGH (settings)".into(), points: lgh, joined: false, colour: COLOURS[0] },
        Series { name: "many-light MC".into(), points: ml, joined: true, colour: COLOURS[1] },
        Series { name: "path tracer, 1 order".into(), points: pt, joined: true, colour: COLOURS[2] },
    ];
    if !cy.is_empty() {
        chart_series.push(Series {
            name: "Cycles 3.4 (vs its 4096 spp)".into(),
            points: cy,
            joined: true,
            colour: COLOURS[3],
        });
    }
    let [w, h] = f.resolution;
    let stem = format!("error_time_{}", f.look);
    chart::error_time(
        &docs.join(&stem),
        &ErrorTimeChart {
            title: format!("{section}, {w}×{h}, single scattering"),
            y_label: "luminance relative RMSE vs reference".into(),
            series: &chart_series,
            front,
            highlight: Some(((d.seconds, d.metrics.rel_rmse_lum), "LGH defaults".into())),
            markers: vec![(f.reference_seconds, format!("reference method ({:.0} s)", f.reference_seconds))],
        },
    );

    let mut r = format!("## {section}, {w}×{h}\n\n");
    r += &format!(
        "Target: the `reference` method (every voxel light, exact shadows) at 256 spp: {:.0} s ({}), peak {:.0} MiB. LGH rows are single scattering (`lighting.bounces = 0`, as the target); \"defaults\" are every other setting at its default.\n\n",
        f.reference_seconds, f.reference_timing, f.reference_peak_mib
    );
    r += &format!("![error against time]({stem}.svg)\n\n");
    if let Some((version, vs_target)) = &f.cycles {
        r += &format!(
            "Cycles (Blender {version}) at 4096 spp against pyrolight's target: luminance {:.2}%, RGB {:.2}%, mean luminance ratio {:.4} (its own blackbody fit and volume sampling; the Cycles series is charted against its own 4096-spp image).\n\n",
            100.0 * vs_target.rel_rmse_lum,
            100.0 * vs_target.rel_rmse_rgb,
            vs_target.mean_lum_ratio
        );
    }
    r += "| method | setting | spp | load+lights+hierarchy s | shadows s | illumination s | render s | total s | peak MiB | lum. rel. RMSE | RGB rel. RMSE | mean lum. ratio | mean rel. err (bright) | p99 rel. err (bright) | Pareto |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    // The front's flags follow `ours`: LGH, then the ladders, in the order measured.
    let mut flags = on.iter();
    let mut flag = |method: &str| if method == CYCLES { false } else { *flags.next().unwrap_or(&false) };
    let ordered = [LGH, MANY_LIGHT, PATH_TRACER_1, CYCLES];
    for method in ordered {
        for p in points.iter().filter(|p| &p.section == section && p.method == method) {
            let s = &p.run;
            writeln!(
                r,
                "| {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.0} | {:.2}% | {:.2}% | {:.4} | {:.2}% | {:.2}% | {} |",
                p.method,
                p.label,
                p.spp,
                s.stage("load") + s.stage("lights") + s.stage("hierarchy"),
                s.stage("filtered_density") + s.stage("shadows"),
                s.stage("illumination") + s.stage("multiple_scattering"),
                s.stage("render") + s.stage("cycles render"),
                p.seconds,
                s.peak_mib,
                100.0 * p.metrics.rel_rmse_lum,
                100.0 * p.metrics.rel_rmse_rgb,
                p.metrics.mean_lum_ratio,
                100.0 * p.metrics.mean_rel_bright,
                100.0 * p.metrics.p99_rel_bright,
                if flag(method) { "●" } else { "" }
            )
            .unwrap();
        }
    }
    r += &hd_rows(points, &f.hd).0;
    r += "\n";
    r
}

/// The 1080p table and the headline's 1080p cells (from its defaults' row).
fn hd_rows(points: &[Point], h: &HdSection) -> (String, String) {
    let mut table = format!(
        "\nAt 1920×1080, against the `reference` method rendered there ({} spp, {:.0} s; its own noise counts as LGH's error). The other methods' times are their 320×240 times at LGH's error, scaled by the pixel count ({:.0}×):\n\n| LGH | lum. rel. RMSE | RGB rel. RMSE | illumination s | render s | total s | peak MiB | many-light MC ÷ LGH | path tracer ÷ LGH | Cycles ÷ LGH |\n|---|---|---|---|---|---|---|---|---|---|\n",
        h.reference_spp, h.reference_seconds, h.pixels
    );
    let mut cells = "— | — | — | — | —".to_string();
    for p in points.iter().filter(|p| p.section == h.section) {
        let m = &p.metrics;
        // Their time at 1080p is `pixels` times their 320×240 time: LGH's time per 320×240 worth.
        let r: Vec<String> = [MANY_LIGHT, PATH_TRACER_1, CYCLES]
            .iter()
            .map(|method| ratio_on(&series(points, &h.ladders_of, method), m.rel_rmse_lum, p.seconds / h.pixels))
            .collect();
        let defaults = p.label == DEFAULTS;
        writeln!(
            table,
            "| {} spp{} | {:.2}% | {:.2}% | {:.2} | {:.2} | {:.2} | {:.0} | {} | {} | {} |",
            p.spp,
            if defaults { " (defaults)" } else { "" },
            100.0 * m.rel_rmse_lum,
            100.0 * m.rel_rmse_rgb,
            p.run.stage("illumination"),
            p.run.stage("render"),
            p.seconds,
            p.run.peak_mib,
            r[0],
            r[1],
            r[2],
        )
        .unwrap();
        if defaults {
            cells = format!("{:.2}% | {:.1} s | {} | {} | {}", 100.0 * m.rel_rmse_lum, p.seconds, r[0], r[1], r[2]);
        }
    }
    (table, cells)
}

/// The multiple-scattering section: chart, table, and the defaults' sentence.
fn ms_body(docs: &Path, points: &[Point], m: &MsSection) -> String {
    let section = &m.section;
    let lgh = series(points, section, LGH);
    let pt = series(points, section, PATH_TRACER_ALL);
    let ours: Vec<(f64, f64)> = lgh.iter().chain(&pt).copied().collect();
    let on = pareto_front(&ours);
    let front = ours.iter().zip(&on).filter(|(_, f)| **f).map(|(p, _)| *p).collect();
    let d = point(points, section, LGH, DEFAULTS);
    let single = point(points, section, LGH, SINGLE_ONLY).seconds;
    let (bt, be) = (d.seconds, d.metrics.rel_rmse_lum);
    let [sw, sh] = m.small;
    let [w, h] = m.resolution;
    chart::error_time(
        &docs.join("error_time_multiple_scattering"),
        &ErrorTimeChart {
            title: format!("Multiple scattering, dense look: error at {sw}×{sh}, time at {w}×{h}"),
            y_label: "luminance relative RMSE vs converged path tracer".into(),
            series: &[
                Series { name: "LGH (settings)".into(), points: lgh, joined: false, colour: COLOURS[0] },
                Series {
                    name: format!("path tracer, all orders (time ×{:.0})", m.scale),
                    points: pt.clone(),
                    joined: true,
                    colour: COLOURS[2],
                },
            ],
            front,
            highlight: Some(((bt, be), "LGH defaults".into())),
            markers: vec![(single, "LGH single-scattered frame".into())],
        },
    );
    let mut r = format!("## {section}\n\n");
    r += &format!(
        "Target: the path tracer (`render.max_bounces` 16 = 17 orders) at {sw}×{sh}, 2 × {} spp (seeds 0 and 1, {:.0} s); its noise floor (metrics.md: half the luminance relative RMSE between the two seeds) is {:.2}%. LGH renders {w}×{h} frames (stages and times below), box-averaged to {sw}×{sh} for their error; the path tracer renders {sw}×{sh} and its times are × {:.0} (the pixel count: n spp at {sw}×{sh} are what a {w}×{h} frame at n spp box-averaged to {sw}×{sh} holds).\n\n",
        m.target_spp,
        m.target_seconds,
        100.0 * m.floor,
        m.scale
    );
    r += &format!("![error against time](error_time_multiple_scattering.svg)\n\n| method | setting | spp | illumination s | multiple scattering s (passes) | render s | total s ({w}×{h}) | ÷ single-scattered frame | peak MiB | lum. rel. RMSE ({sw}×{sh}) | mean lum. ratio | Pareto |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mut flags = on.iter();
    for method in [LGH, PATH_TRACER_ALL] {
        for p in points.iter().filter(|p| &p.section == section && p.method == method) {
            let lgh = p.method == LGH;
            let cell = |v: f64| if lgh { format!("{v:.2}") } else { "—".into() };
            writeln!(
                r,
                "| {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.0} | {:.2}% | {:.4} | {} |",
                p.method,
                p.label,
                p.spp,
                cell(p.run.stage("illumination")),
                cell(p.run.stage("multiple_scattering")),
                cell(p.run.stage("render")),
                p.seconds,
                p.seconds / single,
                p.run.peak_mib,
                100.0 * p.metrics.rel_rmse_lum,
                p.metrics.mean_lum_ratio,
                if *flags.next().unwrap_or(&false) { "●" } else { "" }
            )
            .unwrap();
        }
    }
    let eq = fmt_ratio(time_to_error(&pt, be), bt);
    writeln!(
        r,
        "\nLGH defaults: {:.2}% in {bt:.2} s at {w}×{h} ({:.2}× the single-scattered frame); the path tracer needs {eq} that time to reach the same error (the companion paper's anchor: 39×).\n",
        100.0 * be,
        bt / single
    )
    .unwrap();
    r
}

/// A temporal section: its table and chart.
fn temporal_body(docs: &Path, t: &TemporalSection) -> String {
    let mut r = format!("## Temporal stability: {}\n\n", t.section);
    r += "Each change f → f+1 of a method against the reference's own change (metrics.md temporal error); the flicker index is its mean over the sequence. Per-frame error: luminance relative RMSE of each frame against its reference frame.\n\n";
    r += "| method | seconds per frame | flicker index | largest temporal error | mean per-frame lum. rel. RMSE |\n|---|---|---|---|---|\n";
    let mut series = Vec::new();
    for (i, m) in t.methods.iter().enumerate() {
        writeln!(
            r,
            "| {} | {:.2} | {:.2}% | {:.2}% | {:.2}% |",
            m.label,
            m.seconds_per_frame,
            100.0 * flicker_index(&m.temporal),
            100.0 * m.temporal.iter().cloned().fold(0.0, f64::max),
            100.0 * m.per_frame.iter().sum::<f64>() / m.per_frame.len() as f64
        )
        .unwrap();
        series.push(Series {
            name: m.label.clone(),
            points: m.temporal.iter().enumerate().map(|(f, e)| ((t.first_frame + f as i32) as f64, *e)).collect(),
            joined: true,
            colour: COLOURS[i],
        });
    }
    chart::per_frame(
        &docs.join(format!("temporal_{}", t.name)),
        &format!("Temporal error per frame: {}", t.section),
        "temporal error",
        &series,
    );
    r += &format!("\n![temporal error per frame](temporal_{}.svg)\n\n", t.name);
    r
}

/// The failure cases: each beside its bound and goal, and the goals with other settings.
fn cases_body(c: &CasesSection) -> String {
    let mut r = String::from("## Where methods fail\n\n");
    r += &format!(
        "Small synthetic caches (`src/eval/failure_cases.rs`; {} sizes, {:.0} s), LGH at its defaults with single scattering against the `reference` method; `tests/it/failure_cases.rs` asserts each bound. Where the issue gives no bound, the bound is the measured value plus about 25%: it catches regressions, it does not say LGH is right there. The goal is the quality the method should reach (issue 20); below the table, the settings that reach it.\n\n| case | measured | value | bound | within | goal | reached |\n|---|---|---|---|---|---|---|\n",
        if c.full { "full (`EVAL_CASES_FULL=1`)" } else { "the tests'" },
        c.seconds
    );
    for case in &c.cases {
        writeln!(
            r,
            "| {} | {} | {:.4} | {:.4} | {} | {} | {} |",
            case.name.replace('|', "\\|"),
            case.what_is_measured.replace('|', "\\|"),
            case.value,
            case.bound,
            if case.passed { "yes" } else { "**no**" },
            case.goal.map_or("—".to_string(), |g| format!("{g:.4}")),
            if case.meets_goal() { "yes" } else { "**no**" }
        )
        .unwrap();
    }
    r += "\nThe goals with other settings (same cases and sizes):\n\n| settings | thin dense sheet | one bright voxel | dim far field |\n|---|---|---|---|\n";
    let cell = |c: &CaseResult| format!("{:.4}{}", c.value, if c.meets_goal() { "" } else { " (misses)" });
    for (name, v) in &c.variants {
        writeln!(r, "| {name} | {} | {} | {} |", cell(&v[0]), cell(&v[1]), cell(&v[2])).unwrap();
    }
    r += "\nThe three goals are met at the defaults. The thin sheet: within one lattice cell of a sheet up to three voxels thin that stands σt·h 2 or more above the density on both sides (`lighting.refine_depth`), the thin voxels evaluate the coarse levels themselves, each shadow marched to the voxel; without that (`refine_depth = 0`) the coarse lattices interpolate light from corners on the sheet's lit side, and the near shadow's stretch and the corners' shadows leave a gap where the sheet lies. The bright voxel and the dim far field: the fire's top level lights the far field beyond the fire, and its blend weight rises from 0 at h to 1 at 2h (the hierarchy's top never falls); on a lattice of its own spacing the whole rise lies within one cell and the light interpolated there sags between the corners (one light 30 voxels away along an axis: the slab gets 0.79–0.85 of its 1/d²), so the fire's top level and those above are evaluated on the lattice of the level below (`lighting.top_lattice = 0.5`; with 1, its row in the table, they err 21% and 16%). The middle levels' blend peaks between their corners too; halving every lattice (`lattice = 0.5`) or doubling every blend (`alpha = 4`) costs 2.7× and 6.7× the illumination time, and three other changes were measured and not kept (`benches/RESULTS.md`, the report before this one).\n";
    r += "\n";
    r
}

/// Every point as a CSV row.
fn csv(points: &[Point]) -> String {
    let mut csv = String::from("section,method,setting,spp,seconds,load,lights,hierarchy,filtered_density,shadows,illumination,multiple_scattering,render,peak_mib,rel_rmse_rgb,rel_rmse_lum,mean_lum_ratio,mean_rel_bright,p99_rel_bright\n");
    for p in points {
        let st = |k: &str| p.run.stage(k);
        let m = &p.metrics;
        writeln!(
            csv,
            "\"{}\",\"{}\",\"{}\",{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.1},{:.6},{:.6},{:.6},{:.6},{:.6}",
            p.section,
            p.method,
            p.label,
            p.spp,
            p.seconds,
            st("load"),
            st("lights"),
            st("hierarchy"),
            st("filtered_density"),
            st("shadows"),
            st("illumination"),
            st("multiple_scattering"),
            st("render") + st("cycles render"),
            p.run.peak_mib,
            m.rel_rmse_rgb,
            m.rel_rmse_lum,
            m.mean_lum_ratio,
            m.mean_rel_bright,
            m.p99_rel_bright
        )
        .unwrap();
    }
    csv
}
