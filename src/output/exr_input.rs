//! [`RgbImage`]: an EXR's RGB read back — the first RGBA layer, row-major, top row first — and
//! its box average to a coarser size. What `pyrolight compare`, the tests and the benchmarks read.

use std::path::Path;

#[derive(Debug, Clone, PartialEq)]
pub struct RgbImage {
    pub width: usize,
    pub height: usize,
    /// Row-major, top row first.
    pub pixels: Vec<[f32; 3]>,
}

impl RgbImage {
    /// Reads the first RGBA layer of an EXR (any channel type; missing channels read as 0).
    pub fn read_exr(path: &Path) -> Result<Self, String> {
        use exr::prelude::*;
        let image = read_first_rgba_layer_from_file(
            path,
            |res, _| (res.width(), vec![[0.0f32; 3]; res.width() * res.height()]),
            |(w, px): &mut (usize, Vec<[f32; 3]>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                px[pos.y() * *w + pos.x()] = [r, g, b];
            },
        )
        .map_err(|e| e.to_string())?;
        let size = image.layer_data.size;
        Ok(RgbImage { width: size.width(), height: size.height(), pixels: image.layer_data.channel_data.pixels.1 })
    }

    /// The mean of each `k`×`k` block of pixels (the image a box pixel filter gives at 1/k of
    /// the resolution), or `None` unless `k` ≥ 1 divides both sides.
    pub fn box_downsampled(&self, k: usize) -> Option<RgbImage> {
        if k == 0 || !self.width.is_multiple_of(k) || !self.height.is_multiple_of(k) {
            return None;
        }
        let (w, h) = (self.width / k, self.height / k);
        let scale = 1.0 / (k * k) as f64;
        let pixels = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let mut sum = [0.0f64; 3];
                for dy in 0..k {
                    for dx in 0..k {
                        let p = self.pixels[(y * k + dy) * self.width + x * k + dx];
                        (0..3).for_each(|c| sum[c] += p[c] as f64);
                    }
                }
                sum.map(|s| (s * scale) as f32)
            })
            .collect();
        Some(RgbImage { width: w, height: h, pixels })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_downsampling_averages_blocks_and_refuses_factors_that_do_not_divide() {
        let image = RgbImage { width: 4, height: 2, pixels: (0..8).map(|i| [i as f32, 2.0 * i as f32, 1.0]).collect() };
        let half = image.box_downsampled(2).unwrap();
        assert_eq!((half.width, half.height), (2, 1));
        // Block (0,1,4,5) and block (2,3,6,7).
        assert_eq!(half.pixels, vec![[2.5, 5.0, 1.0], [4.5, 9.0, 1.0]]);
        assert_eq!(image.box_downsampled(1).unwrap(), image);
        assert!(image.box_downsampled(3).is_none());
        assert!(image.box_downsampled(0).is_none());
    }
}
