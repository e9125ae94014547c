//! `pyrolight render SCENE.toml [--set key=value]… [--output F] [--res WxH] [--spp N]
//! [--threads N] [--method lgh|reference] [--placement cache|sample]`: renders one frame to an
//! EXR (half RGBA beauty, AOVs, metadata) and a PNG preview; prints per-stage timings.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use clap::Args;

use crate::error::Error;
use crate::output::{self, ExrMetadata};
use crate::render::{estimate_reference_cost, render_frame};
use crate::scene::{Method, SceneFile};
use crate::vdb::CacheFile;
use crate::volume::{FrameGrids, GridRole};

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
    #[arg(long)]
    pub method: Option<String>,
    /// `cache` or `sample`.
    #[arg(long)]
    pub placement: Option<String>,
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
    Ok(o)
}

/// Fails early (before rendering) if the output directory cannot take a file.
fn check_writable(path: &Path) -> Result<(), Error> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let probe = dir.join(format!(".pyrolight-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| Error::Output {
        path: path.display().to_string(),
        detail: format!("directory {} is not writable: {e}", dir.display()),
    })?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

pub fn run(args: &RenderArgs) -> Result<(), Error> {
    let mut scene = SceneFile::load(&args.scene, &overrides(args)?)?;
    if let Some(o) = &args.output {
        scene.output.path = std::path::absolute(o).unwrap_or_else(|_| o.clone()).display().to_string();
    }
    let exr_path = scene.output_path();
    let png_path = scene.png_path();
    check_writable(&exr_path)?;
    if let Some(p) = &png_path {
        check_writable(p)?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(scene.render.threads)
        .build()
        .map_err(|e| Error::Internal(e.to_string()))?;
    if scene.render.method == Method::Reference && !args.quiet {
        let file = CacheFile::new(scene.volume_path());
        let mut roles = scene.volume.emission.roles();
        roles.push(GridRole::Density);
        let grids = FrameGrids::load(&file, &scene.volume.grids, &roles)?;
        let model = crate::emission::EmissionModel::new(
            &scene.volume.emission,
            &grids,
            scene.volume.medium().sigma_a_per_density(),
        );
        let n = crate::lights::emissive_lights(&model).len();
        let cost = estimate_reference_cost(&scene, &grids, n);
        eprintln!(
            "reference: {n} lights with exact shadows, about {:.2e} shadow-march samples (~{:.0} s on {} threads at 10 ns per sample)",
            cost,
            cost * 1e-8 / pool.current_num_threads() as f64,
            pool.current_num_threads()
        );
    }
    let quiet = args.quiet;
    let terminal = std::io::stderr().is_terminal();
    let last = Mutex::new((String::new(), 0usize));
    let bar = Mutex::new(None::<indicatif::ProgressBar>);
    let progress = |stage: &str, done: usize, total: usize| {
        if quiet {
            return;
        }
        if terminal {
            let mut b = bar.lock().unwrap();
            let mut l = last.lock().unwrap();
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
            let mut l = last.lock().unwrap();
            let tenth = done * 10 / total.max(1);
            if l.0 != stage || tenth > l.1 {
                eprintln!("{stage}: {done}/{total}");
                *l = (stage.to_string(), tenth);
            }
        }
    };
    let frame = pool.install(|| render_frame(&scene, &progress))?;
    if let Some(b) = bar.lock().unwrap().take() {
        b.finish_and_clear();
    }
    let mut timings = frame.timings.clone();
    let t = Instant::now();
    let img = &frame.image;
    let mut text = vec![
        ("version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ("source".to_string(), frame.file.path.display().to_string()),
        ("frame".to_string(), frame.file.frame.map_or("-".to_string(), |f| f.to_string())),
        ("method".to_string(), format!("{:?}", scene.render.method).to_lowercase()),
        ("placement".to_string(), format!("{:?}", scene.lighting.placement).to_lowercase()),
        ("alpha".to_string(), scene.lighting.alpha.to_string()),
        ("spp".to_string(), scene.render.spp.to_string()),
        ("lights".to_string(), frame.lights.to_string()),
    ];
    for (name, secs) in timings.rows() {
        if name != "write" {
            text.push((format!("time/{}", name.replace(' ', "_")), format!("{secs:.4}")));
        }
    }
    let meta = ExrMetadata {
        chromaticities: scene.volume.emission.color_space.chromaticities(),
        pixel_aspect: scene.camera.pixel_aspect,
        text,
    };
    let compression = output::compression_by_name(&scene.output.compression).expect("validated");
    let planes = output::ExrPlanes {
        width: img.width as usize,
        height: img.height as usize,
        beauty: &img.beauty,
        aovs: scene.output.aovs.then_some((&img.emission[..], &img.scattering[..], &img.depth[..])),
    };
    output::write_exr(&exr_path, planes, scene.output.half, compression, &meta)?;
    if let Some(p) = &png_path {
        output::write_png(p, img.width, img.height, &img.rgb(), scene.output.exposure)?;
    }
    timings.write = t.elapsed().as_secs_f64();
    {
        eprintln!(
            "wrote {}{}",
            exr_path.display(),
            png_path.as_ref().map(|p| format!(" and {}", p.display())).unwrap_or_default()
        );
        let total: f64 = timings.rows().iter().map(|r| r.1).sum();
        let line: Vec<String> = timings.rows().iter().map(|(n, s)| format!("{n} {:.2} s", s)).collect();
        eprintln!("timings: {} (total {:.2} s)", line.join(", "), total);
    }
    Ok(())
}
