//! `pyrolight compare REFERENCE IMAGE… [--json]`: the error of each image against a reference
//! EXR in the conventions of `../shared/design/metrics.md` (relative RMSE over the reference's
//! mean, of luminance and of RGB; mean luminance ratio; relative error of the bright pixels).
//! Where one image is an integer multiple of the other's size in both directions, the larger is
//! box-averaged to the smaller (a box pixel filter at the coarser resolution), so a 320×240
//! reference serves a 64×48 render. For regression checks on a farm and for measuring methods.

use std::path::{Path, PathBuf};

use clap::Args;
use serde::Serialize;

use crate::error::Error;
use crate::eval::ImageMetrics;
use crate::output::RgbImage;

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The reference EXR.
    pub reference: PathBuf,
    /// EXRs to measure against it.
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Print JSON (one array of rows) instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// One image measured against the reference.
#[derive(Serialize, Debug)]
pub struct CompareRow {
    pub image: String,
    /// The size compared at (after box averaging).
    pub size: [usize; 2],
    #[serde(flatten)]
    pub metrics: ImageMetrics,
}

/// Each of `images` measured against `reference` (the rows `--json` prints).
pub fn compare_files(reference: &Path, images: &[PathBuf]) -> Result<Vec<CompareRow>, Error> {
    let r = read_reference(reference)?;
    let mut rows = Vec::new();
    for path in images {
        let (r, t) = at_common_size(r.clone(), read(path)?, path)?;
        rows.push(CompareRow {
            image: path.display().to_string(),
            size: [t.width, t.height],
            metrics: ImageMetrics::of_rgb(&t.pixels, &r.pixels),
        });
    }
    Ok(rows)
}

/// An EXR whose pixels are all finite (a NaN or infinite pixel makes every metric meaningless:
/// exit 3 naming the file and the count).
fn read(path: &Path) -> Result<RgbImage, Error> {
    let image = RgbImage::read_exr(path).map_err(|detail| Error::Image { path: path.display().to_string(), detail })?;
    let bad = image.pixels.iter().filter(|p| !p.iter().all(|c| c.is_finite())).count();
    if bad > 0 {
        return Err(Error::Image {
            path: path.display().to_string(),
            detail: format!("{bad} of {} pixels are NaN or infinite", image.pixels.len()),
        });
    }
    Ok(image)
}

/// The reference, which must hold some light: errors relative to a black reference's mean have
/// no meaning.
fn read_reference(path: &Path) -> Result<RgbImage, Error> {
    let image = read(path)?;
    let mean = image.pixels.iter().map(|p| crate::eval::luminance(*p)).sum::<f64>() / image.pixels.len().max(1) as f64;
    if !(mean > 0.0) {
        return Err(Error::Image {
            path: path.display().to_string(),
            detail: "the reference is black (mean luminance 0): errors relative to its mean have no meaning".into(),
        });
    }
    Ok(image)
}

/// `a` and `b` at the size of the smaller, or an error naming both sizes.
fn at_common_size(a: RgbImage, b: RgbImage, what: &Path) -> Result<(RgbImage, RgbImage), Error> {
    let factor = |big: &RgbImage, small: &RgbImage| {
        (small.width > 0 && small.height > 0 && big.width.is_multiple_of(small.width))
            .then(|| big.width / small.width)
            .filter(|&k| big.height == small.height * k)
    };
    if let Some(k) = factor(&a, &b) {
        return Ok((a.box_downsampled(k).expect("k divides"), b));
    }
    if let Some(k) = factor(&b, &a) {
        return Ok((a, b.box_downsampled(k).expect("k divides")));
    }
    Err(Error::Image {
        path: what.display().to_string(),
        detail: format!(
            "{}×{} cannot be compared with the reference's {}×{} (neither is an integer multiple of the other)",
            b.width, b.height, a.width, a.height
        ),
    })
}

pub fn run(args: &CompareArgs) -> Result<(), Error> {
    let rows = compare_files(&args.reference, &args.images)?;
    if args.json {
        out!("{}", serde_json::to_string_pretty(&rows).map_err(|e| Error::Internal(e.to_string()))?);
        return Ok(());
    }
    out!("reference: {}", args.reference.display());
    out!(
        "{:>9} {:>13} {:>13} {:>10} {:>11} {:>10}  image",
        "size",
        "lum rel RMSE",
        "RGB rel RMSE",
        "mean lum",
        "bright rel",
        "bright p99"
    );
    for row in &rows {
        let m = &row.metrics;
        out!(
            "{:>9} {:>12.3}% {:>12.3}% {:>10.4} {:>10.3}% {:>9.3}%  {}",
            format!("{}×{}", row.size[0], row.size[1]),
            100.0 * m.rel_rmse_lum,
            100.0 * m.rel_rmse_rgb,
            m.mean_lum_ratio,
            100.0 * m.mean_rel_bright,
            100.0 * m.p99_rel_bright,
            row.image
        );
    }
    Ok(())
}
