//! `pyrolight render SCENE.toml [--set key=value]… [--output F] [--res WxH] [--spp N]
//! [--threads N] [--method lgh|reference|pathtrace|manylight] [--placement cache|sample] [--frames SPEC
//! [--shot-frames SPEC] [--frame-offset N] [--skip-existing] [--stats F.jsonl]] [--progress P]`:
//! renders a frame (or a batch, each frame isolated from the others' failures) to EXR (half
//! RGBA beauty, AOVs, metadata) and a PNG preview; prints per-stage timings.

use std::path::PathBuf;

use clap::Args;

use super::batch_observer::ProgressDialect;
use crate::batch::{run_frames, shot_levels, BatchOptions, FrameEvent, FrameOutcome, FrameSpec};
use crate::error::Error;
use crate::lights::emissive_lights;
use crate::output::{self, OutputTarget};
use crate::render::{estimate_reference_cost, format_bytes, peak_memory_bytes, FrameInputs};
use crate::scene::{expand_frame_pattern, Method, SceneFile};

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// The scene file (TOML; see the README for every key).
    pub scene: PathBuf,
    /// Override any scene key, e.g. `--set volume.density_scale=8` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Output EXR path (relative to the current directory).
    #[arg(long, short)]
    pub output: Option<PathBuf>,
    /// Resolution, WIDTHxHEIGHT.
    #[arg(long)]
    pub res: Option<String>,
    /// Samples per pixel.
    #[arg(long)]
    pub spp: Option<u32>,
    /// Worker threads (0 = all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// `lgh`, `reference`, `pathtrace` or `manylight`.
    #[arg(long, value_parser = ["lgh", "reference", "pathtrace", "manylight"])]
    pub method: Option<String>,
    /// `cache` or `sample`.
    #[arg(long, value_parser = ["cache", "sample"])]
    pub placement: Option<String>,
    /// Frames to render: N, A-B, A-B:STEP, A-BxSTEP or lists (1,5,10-20); negative frames
    /// allowed. `volume.path` and `output.path` need a frame pattern ({frame:04}, ####, $F4,
    /// %04d). A frame that fails does not stop the others (exit 8 at the end).
    #[arg(long, allow_hyphen_values = true)]
    pub frames: Option<String>,
    /// The whole shot these frames belong to (same syntax): the hierarchy's top level comes
    /// from all of its caches, so that every chunk of the shot lights the same.
    #[arg(long, allow_hyphen_values = true, value_name = "SPEC")]
    pub shot_frames: Option<String>,
    /// Cache frame = shot frame + N (outputs keep the shot frame).
    #[arg(long, allow_hyphen_values = true, value_name = "N")]
    pub frame_offset: Option<i64>,
    /// Skip a frame whose EXR is complete (header and every chunk read) and whose PNG exists;
    /// a truncated EXR is rendered again.
    #[arg(long)]
    pub skip_existing: bool,
    /// Write one JSON line per frame (status, timings, lights, memory, settings) to FILE,
    /// rewritten atomically after each frame.
    #[arg(long, value_name = "FILE.jsonl")]
    pub stats: Option<PathBuf>,
    /// Progress: auto (a bar on a terminal, plain otherwise), bar, plain, openjd, none.
    #[arg(long, value_parser = ["auto", "bar", "plain", "openjd", "none"])]
    pub progress: Option<String>,
    /// Render even when the estimated memory or time exceeds the limits (render.memory_limit,
    /// render.time_limit).
    #[arg(long)]
    pub force: bool,
    /// Print no progress (timings are still printed): --progress none.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The CLI flags as `--set` overrides (flags win over the file and over `--set`).
fn overrides(args: &RenderArgs) -> Result<Vec<String>, Error> {
    let mut o = args.set.clone();
    if let Some(res) = &args.res {
        let (w, h) = res
            .split_once(['x', 'X'])
            .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)))
            .ok_or_else(|| Error::Usage(format!("--res: expected WIDTHxHEIGHT, got '{res}'")))?;
        o.push(format!("camera.resolution=[{w}, {h}]"));
    }
    if let Some(n) = args.spp {
        o.push(format!("render.spp={n}"));
    }
    if let Some(n) = args.threads {
        o.push(format!("render.threads={n}"));
    }
    if let Some(m) = &args.method {
        o.push(format!("render.method=\"{m}\""));
    }
    if let Some(p) = &args.placement {
        o.push(format!("lighting.placement=\"{p}\""));
    }
    if args.force {
        o.push("render.memory_limit=0".into());
        o.push("render.time_limit=0".into());
    }
    Ok(o)
}

/// Every output of the run (EXR and PNG of each frame, the stats file) against every input:
/// the scene file, its camera file, each rendered frame's cache and every cache of the shot
/// the run reads for its levels (`shot_caches`). See [`output::check_outputs`].
fn check_outputs(args: &RenderArgs, scenes: &[SceneFile], shot_caches: &[PathBuf]) -> Result<(), Error> {
    let mut inputs = vec![args.scene.clone()];
    inputs.extend(scenes[0].camera.file.as_deref().map(|f| scenes[0].resolve(f)));
    inputs.extend(shot_caches.iter().cloned());
    let mut outputs: Vec<OutputTarget> =
        args.stats.iter().map(|p| OutputTarget { key: "--stats", path: p.clone() }).collect();
    for s in scenes {
        inputs.push(s.volume_path());
        outputs.push(OutputTarget { key: "output.path", path: s.output_path() });
        if let Some(p) = s.png_path() {
            outputs.push(OutputTarget { key: "output.png", path: p });
        }
    }
    output::check_outputs(&outputs, &inputs)
}

pub fn run(args: &RenderArgs) -> Result<(), Error> {
    let mut base = SceneFile::load(&args.scene, &overrides(args)?)?;
    if let Some(o) = &args.output {
        base.output.path = std::path::absolute(o).unwrap_or_else(|_| o.clone()).display().to_string();
        if let Some(problem) = crate::scene::frame_pattern_problem(&base.output.path) {
            return Err(Error::Usage(format!("-o '{}': {problem}", o.display())));
        }
    }
    let dialect = ProgressDialect::resolve(args.progress.as_deref(), args.quiet);
    let chatty = dialect != ProgressDialect::None;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(base.render.threads)
        .build()
        .map_err(|e| Error::Internal(e.to_string()))?;
    for (flag, given) in [
        ("--shot-frames", args.shot_frames.is_some()),
        ("--frame-offset", args.frame_offset.is_some()),
        ("--skip-existing", args.skip_existing),
    ] {
        if given && args.frames.is_none() {
            return Err(Error::Usage(format!("{flag} needs --frames (the frames this task renders)")));
        }
    }
    let offset = args.frame_offset.unwrap_or(0);
    let observer = dialect.observer();
    // The caches a shot's levels are read from: inputs too, though this task may render none.
    let mut shot_caches = Vec::new();
    let scenes: Vec<SceneFile> = match &args.frames {
        None if expand_frame_pattern(&base.volume.path, 0).is_some() => {
            return Err(Error::Usage(format!(
                "volume.path '{}' has a frame pattern: say which frames to render with --frames (e.g. --frames 16 or --frames 1-48)",
                base.volume.path
            )));
        }
        None => {
            // An output named with a frame pattern would be written literally, `o.{frame:04}.exr`.
            let outputs = [("output.path", Some(&base.output.path)), ("output.png", base.output.png.as_ref())];
            if let Some((key, path)) =
                outputs.iter().find_map(|(k, p)| p.filter(|p| expand_frame_pattern(p, 0).is_some()).map(|p| (k, p)))
            {
                return Err(Error::Usage(format!(
                    "{key} '{path}' has a frame pattern: say which frames to render with --frames (e.g. --frames 16)"
                )));
            }
            vec![base.for_single_frame()?]
        }
        Some(spec) => {
            let frames = FrameSpec::parse("--frames", spec).map_err(Error::Usage)?;
            let shot = match &args.shot_frames {
                Some(s) => FrameSpec::parse("--shot-frames", s).map_err(Error::Usage)?,
                None => frames.clone(),
            };
            let in_shot: rustc_hash::FxHashSet<i64> = shot.frames().iter().copied().collect();
            if let Some(f) = frames.frames().iter().find(|f| !in_shot.contains(f)) {
                return Err(Error::Usage(format!(
                    "--frames '{spec}': frame {f} is not in --shot-frames '{}'",
                    args.shot_frames.as_deref().unwrap_or_default()
                )));
            }
            if shot.frames().len() > 1 || args.shot_frames.is_some() {
                let mut levels = pool.install(|| shot_levels(&base, shot.frames(), offset, observer.as_ref()))?;
                shot_caches = std::mem::take(&mut levels.caches);
                let (fire, unreadable) = (levels.fire, &levels.unreadable);
                // The scene's `top_level` wins over the shot's own.
                let top = base.lighting.top_level.unwrap_or(levels.top);
                if chatty {
                    let left_out = if unreadable.is_empty() {
                        String::new()
                    } else {
                        format!(" (unreadable, left out: {})", join(unreadable))
                    };
                    err!(
                        "shot: {} frames, hierarchy top level {top} and fire level {fire} for all of them{left_out}",
                        shot.frames().len()
                    );
                }
                base.lighting.top_level = Some(top);
                base.lighting.shot_fire_level = Some(fire);
            }
            frames.frames().iter().map(|&f| base.for_shot_frame(f, offset)).collect::<Result<_, _>>()?
        }
    };
    check_outputs(args, &scenes, &shot_caches)?;
    for w in base.warnings() {
        observer.warning(&w);
    }
    if scenes[0].render.method == Method::Reference && chatty {
        // A cache that cannot be read fails its frame below.
        let _ = print_reference_estimate(&scenes[0], pool.current_num_threads());
    }
    let batch = args.frames.is_some();
    let options = BatchOptions { skip_existing: args.skip_existing, stats: args.stats.as_deref() };
    let report = pool.install(|| {
        run_frames(&scenes, options, observer.as_ref(), &mut |scene, event| {
            let frame = scene.frame.map(|f| format!("frame {f}: ")).unwrap_or_default();
            match event {
                FrameEvent::Skipped(why) => err!("{frame}skipped: {why}"),
                FrameEvent::Incomplete(why) => err!("{why}; rendering it again"),
                // A single render's error is the command's own (printed once, by main).
                FrameEvent::Failed(e) if batch => err!("pyrolight: error: {frame}{e}"),
                FrameEvent::Failed(_) => {}
                FrameEvent::Rendered(outcome) => report_frame(&frame, outcome),
            }
        })
    })?;
    report.into_result(batch)
}

/// The lines of a frame written: its files, and its stage timings with the peak memory.
fn report_frame(frame: &str, outcome: &FrameOutcome) {
    let t = &outcome.timings;
    let total: f64 = t.rows().iter().map(|r| r.1).sum();
    let line: Vec<String> = t.rows().iter().map(|(n, s)| format!("{n} {s:.2} s")).collect();
    err!(
        "{frame}wrote {}{}",
        outcome.exr.display(),
        outcome.png.as_ref().map(|p| format!(" and {}", p.display())).unwrap_or_default()
    );
    let peak = peak_memory_bytes().map(|b| format!(", peak memory {}", format_bytes(b))).unwrap_or_default();
    err!("{frame}timings: {} (total {total:.2} s){peak}", line.join(", "));
}

/// Frames as a spec (`1-3, 7`): consecutive runs as ranges, at most [`MAX_LISTED_RUNS`] of
/// them and then how many frames are left unnamed.
fn join(frames: &[i64]) -> String {
    let mut runs: Vec<(i64, i64)> = Vec::new();
    for &f in frames {
        match runs.last_mut() {
            Some((_, last)) if last.checked_add(1) == Some(f) => *last = f,
            _ => runs.push((f, f)),
        }
    }
    let mut parts: Vec<String> = runs
        .iter()
        .take(MAX_LISTED_RUNS)
        .map(|&(a, b)| if a == b { a.to_string() } else { format!("{a}-{b}") })
        .collect();
    if runs.len() > MAX_LISTED_RUNS {
        let named: u64 = runs[..MAX_LISTED_RUNS].iter().map(|(a, b)| b.abs_diff(*a) + 1).sum();
        parts.push(format!("and {} more frames", frames.len() as u64 - named));
    }
    parts.join(", ")
}

const MAX_LISTED_RUNS: usize = 12;

#[cfg(test)]
mod tests {
    #[test]
    fn frame_lists_read_as_ranges() {
        assert_eq!(super::join(&[1, 2, 3, 7, 9, 10]), "1-3, 7, 9-10");
        assert_eq!(
            super::join(&[i64::MAX - 1, i64::MAX, i64::MIN]),
            format!("{}-{}, {}", i64::MAX - 1, i64::MAX, i64::MIN)
        );
        let sparse: Vec<i64> = (0..100).map(|i| i * 2).collect();
        assert_eq!(super::join(&sparse), "0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, and 88 more frames");
    }
}

fn print_reference_estimate(scene: &SceneFile, threads: usize) -> Result<(), Error> {
    let inputs = FrameInputs::load(scene)?;
    let n = emissive_lights(&inputs.emission()).len();
    let cost = estimate_reference_cost(scene, &inputs.grids, n);
    err!(
        "reference: {n} lights with exact shadows, about {cost:.2e} shadow-march samples (~{:.0} s on {threads} threads at 10 ns per sample)",
        cost * 1e-8 / threads as f64,
    );
    Ok(())
}
