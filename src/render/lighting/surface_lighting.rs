//! [`SurfaceLighting`]: the fire's light on the scene's surfaces, as the camera sees them —
//! the irradiance (shadowed through the smoke, and unshadowed for the shadow catcher) at the
//! surface points seen through a lattice of film positions every `stride` pixels (pixel
//! centres at stride 1), evaluated once in parallel from the frame's light source (the
//! shadowed hierarchy, or for `reference` every voxel light with exact shadows), and
//! interpolated bilinearly between lattice points for the samples in between. Reads the same lighting query as the medium: the hierarchy never learns what it
//! lights.

use glam::Vec3;
use rayon::prelude::*;

use crate::medium::Medium;
use crate::render::film::camera::Camera;
use crate::render::lighting::light_source::{LightSource, SurfaceQuery};
use crate::surface::{nearest_hit, Surface, SurfaceHit};

/// One pixel centre's view of the surfaces: which surface, and its irradiance there.
#[derive(Debug, Clone, Copy)]
struct Cell {
    surface: u32,
    shadowed: Vec3,
    unshadowed: Vec3,
}

pub struct SurfaceLighting<'a> {
    surfaces: Vec<Surface>,
    /// Lattice points per row and column, and their spacing (pixels).
    width: u32,
    height: u32,
    stride: f32,
    cells: Vec<Option<Cell>>,
    /// For a sample whose neighbouring lattice points see none of its surface (a bounded
    /// surface's edge): evaluated where it hits.
    source: Option<LightSource<'a>>,
    medium: Option<Medium<'a>>,
    query: SurfaceQuery,
}

impl<'a> SurfaceLighting<'a> {
    /// Evaluates the irradiance where the lattice's rays (`camera` at rest; film positions
    /// (i·stride + ½, j·stride + ½), covering the image) meet a surface. `progress(done,
    /// total)` per row.
    pub fn build(
        camera: &Camera,
        surfaces: Vec<Surface>,
        source: LightSource<'a>,
        medium: Medium<'a>,
        query: SurfaceQuery,
        stride: u32,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Self {
        let stride = stride.max(1);
        let (width, height) = (camera.width.div_ceil(stride) + 1, camera.height.div_ceil(stride) + 1);
        let s = stride as f32;
        let done = std::sync::atomic::AtomicUsize::new(0);
        let rows: Vec<Vec<Option<Cell>>> = (0..height)
            .into_par_iter()
            .map(|y| {
                let row = (0..width)
                    .map(|x| {
                        let d = camera.direction(x as f32 * s + 0.5, y as f32 * s + 0.5);
                        let hit = nearest_hit(&surfaces, camera.origin, d)?;
                        let n = surfaces[hit.index].normal;
                        let (shadowed, unshadowed) = source.surface_irradiance(hit.point, n, &medium, query);
                        Some(Cell { surface: hit.index as u32, shadowed, unshadowed })
                    })
                    .collect();
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, height as usize);
                row
            })
            .collect();
        let cells = rows.into_iter().flatten().collect();
        SurfaceLighting { surfaces, width, height, stride: s, cells, source: Some(source), medium: Some(medium), query }
    }

    /// Surfaces no light reaches (a frame where nothing emits): black.
    pub fn unlit(surfaces: Vec<Surface>) -> Self {
        SurfaceLighting {
            surfaces,
            width: 0,
            height: 0,
            stride: 1.0,
            cells: Vec::new(),
            source: None,
            medium: None,
            query: SurfaceQuery { alpha: 2.0, near_cells: 0.0 },
        }
    }

    pub fn surfaces(&self) -> &[Surface] {
        &self.surfaces
    }

    /// The lattice points that see a surface.
    pub fn lit_points(&self) -> usize {
        self.cells.iter().filter(|c| c.is_some()).count()
    }

    /// The irradiance (shadowed, unshadowed) for a camera sample at film position (`px`, `py`)
    /// (pixels, the top-left corner at 0) that hits `hit`: bilinear between the four nearest
    /// lattice points that see the same surface, renormalised over them; evaluated at the hit
    /// where none does.
    #[inline]
    pub fn irradiance(&self, px: f32, py: f32, hit: &SurfaceHit) -> (Vec3, Vec3) {
        let (fx, fy) = ((px - 0.5) / self.stride, (py - 0.5) / self.stride);
        let (x0, y0) = (fx.floor(), fy.floor());
        let (tx, ty) = (fx - x0, fy - y0);
        let (mut sh, mut un, mut wsum) = (Vec3::ZERO, Vec3::ZERO, 0.0f32);
        for (dx, dy, w) in
            [(0, 0, (1.0 - tx) * (1.0 - ty)), (1, 0, tx * (1.0 - ty)), (0, 1, (1.0 - tx) * ty), (1, 1, tx * ty)]
        {
            let (x, y) = (x0 as i64 + dx, y0 as i64 + dy);
            if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 || w <= 0.0 {
                continue;
            }
            if let Some(c) = self.cells[(y as u32 * self.width + x as u32) as usize] {
                if c.surface as usize == hit.index {
                    sh += c.shadowed * w;
                    un += c.unshadowed * w;
                    wsum += w;
                }
            }
        }
        match (self.source, &self.medium) {
            _ if wsum > 0.0 => (sh / wsum, un / wsum),
            (Some(source), Some(medium)) => {
                source.surface_irradiance(hit.point, self.surfaces[hit.index].normal, medium, self.query)
            }
            _ => (Vec3::ZERO, Vec3::ZERO),
        }
    }
}
