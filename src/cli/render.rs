//! `pyrolight render SCENE.toml [--set key=value]… [--output F] [--res WxH] [--spp N]
//! [--threads N] [--method lgh|reference] [--placement cache|sample] [--frames A-B]`: renders a
//! frame (or a range) to EXR (half RGBA beauty, AOVs, metadata) and a PNG preview; prints
//! per-stage timings.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Mutex;

use clap::Args;

use crate::batch::{parse_frames, render_and_write, shot_top_level};
use crate::emission::EmissionModel;
use crate::error::Error;
use crate::lights::emissive_lights;
use crate::output::{self, OutputTarget};
use crate::render::{estimate_reference_cost, format_bytes, peak_memory_bytes, Observer};
use crate::scene::{expand_frame_pattern, Method, SceneFile};
use crate::volume::FrameGrids;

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
    /// `lgh` or `reference`.
    #[arg(long, value_parser = ["lgh", "reference"])]
    pub method: Option<String>,
    /// `cache` or `sample`.
    #[arg(long, value_parser = ["cache", "sample"])]
    pub placement: Option<String>,
    /// Render a frame range, N, A-B or A-B:STEP; `volume.path` and `output.path` need a frame
    /// pattern (`{frame:04}` or `####`). The hierarchy's top level is fixed for the whole range.
    #[arg(long)]
    pub frames: Option<String>,
    /// Render even when the estimated memory or time exceeds the limits (render.memory_limit,
    /// render.time_limit).
    #[arg(long)]
    pub force: bool,
    /// Print no progress (timings are still printed).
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

/// Every output of the run (EXR and PNG of each frame) against every input (the scene file and
/// each frame's cache): see [`output::check_outputs`].
fn check_outputs(args: &RenderArgs, scenes: &[SceneFile]) -> Result<(), Error> {
    let mut inputs = vec![args.scene.clone()];
    let mut outputs = Vec::new();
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
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(base.render.threads)
        .build()
        .map_err(|e| Error::Internal(e.to_string()))?;
    let scenes: Vec<SceneFile> = match &args.frames {
        None if expand_frame_pattern(&base.volume.path, 0).is_some() => {
            return Err(Error::Usage(format!(
                "volume.path '{}' has a frame pattern: say which frames to render with --frames (e.g. --frames 16 or --frames 1-48)",
                base.volume.path
            )));
        }
        None => vec![base],
        Some(spec) => {
            let frames = parse_frames(spec).map_err(Error::Usage)?;
            if base.lighting.top_level.is_none() && frames.len() > 1 {
                let top = shot_top_level(&base, &frames)?;
                if !args.quiet {
                    eprintln!("shot: {} frames, hierarchy top level {top} for all of them", frames.len());
                }
                base.lighting.top_level = Some(top);
            }
            frames.iter().map(|&f| base.for_frame(f)).collect::<Result<_, _>>()?
        }
    };
    check_outputs(args, &scenes)?;
    if scenes[0].render.method == Method::Reference && !args.quiet {
        print_reference_estimate(&scenes[0], pool.current_num_threads())?;
    }
    let observer = CliObserver::new(args.quiet);
    for scene in &scenes {
        let outcome = pool.install(|| render_and_write(scene, &observer));
        observer.finish_stage();
        let outcome = outcome?;
        let t = &outcome.timings;
        let total: f64 = t.rows().iter().map(|r| r.1).sum();
        let line: Vec<String> = t.rows().iter().map(|(n, s)| format!("{n} {s:.2} s")).collect();
        let frame = outcome.frame.map(|f| format!("frame {f}: ")).unwrap_or_default();
        eprintln!(
            "{frame}wrote {}{}",
            outcome.exr.display(),
            outcome.png.as_ref().map(|p| format!(" and {}", p.display())).unwrap_or_default()
        );
        let peak = peak_memory_bytes().map(|b| format!(", peak memory {}", format_bytes(b))).unwrap_or_default();
        eprintln!("{frame}timings: {} (total {total:.2} s){peak}", line.join(", "));
    }
    Ok(())
}

fn print_reference_estimate(scene: &SceneFile, threads: usize) -> Result<(), Error> {
    let file = scene.cache_file();
    let grids = FrameGrids::load(&file, &scene.volume.grids, &scene.volume.roles())?;
    let model = EmissionModel::new(&scene.volume.emission, &grids, scene.volume.medium().sigma_a_per_density());
    let n = emissive_lights(&model).len();
    let cost = estimate_reference_cost(scene, &grids, n);
    eprintln!(
        "reference: {n} lights with exact shadows, about {cost:.2e} shadow-march samples (~{:.0} s on {threads} threads at 10 ns per sample)",
        cost * 1e-8 / threads as f64,
    );
    Ok(())
}

/// Progress on stderr (a bar on a terminal, a line per tenth otherwise; nothing with `-q`) and
/// warnings (always).
struct CliObserver {
    quiet: bool,
    terminal: bool,
    /// The stage shown and the last tenth printed.
    last: Mutex<(String, usize)>,
    bar: Mutex<Option<indicatif::ProgressBar>>,
}

impl CliObserver {
    fn new(quiet: bool) -> Self {
        CliObserver {
            quiet,
            terminal: std::io::stderr().is_terminal(),
            last: Mutex::new((String::new(), 0)),
            bar: Mutex::new(None),
        }
    }

    /// Clears the bar at the end of a frame.
    fn finish_stage(&self) {
        if let Some(b) = self.bar.lock().unwrap().take() {
            b.finish_and_clear();
        }
        *self.last.lock().unwrap() = (String::new(), 0);
    }
}

impl Observer for CliObserver {
    fn progress(&self, stage: &str, done: usize, total: usize) {
        if self.quiet {
            return;
        }
        if self.terminal {
            let mut b = self.bar.lock().unwrap();
            let mut l = self.last.lock().unwrap();
            if l.0 != stage {
                if let Some(old) = b.take() {
                    old.finish_and_clear();
                }
                let pb = indicatif::ProgressBar::new(total as u64);
                pb.set_style(
                    indicatif::ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} {eta}")
                        .unwrap()
                        .progress_chars("=> "),
                );
                pb.set_message(stage.to_string());
                *b = Some(pb);
                l.0 = stage.to_string();
            }
            if let Some(pb) = b.as_ref() {
                pb.set_position(done as u64);
            }
        } else {
            let mut l = self.last.lock().unwrap();
            let tenth = done * 10 / total.max(1);
            if l.0 != stage || tenth > l.1 {
                eprintln!("{stage}: {done}/{total}");
                *l = (stage.to_string(), tenth);
            }
        }
    }

    fn warning(&self, message: &str) {
        match self.bar.lock().unwrap().as_ref() {
            Some(pb) => pb.println(format!("pyrolight: warning: {message}")),
            None => eprintln!("pyrolight: warning: {message}"),
        }
    }
}
