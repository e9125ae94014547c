//! [`IlluminationCache`]: in-scattered light evaluated once per voxel of the medium (lgh.md §9
//! placement (b)) and interpolated by the march. Stores the fluence F0 per RGB channel and, for
//! anisotropic phase functions, its first moment F1 = Σ F_j ω_j, so that
//! Ls(ωo) ≈ (F0 + 3g·F1·ωo) / 4π — Henyey–Greenstein to first order in spherical harmonics.
//!
//! Each level is evaluated where it varies (`LatticePlan`): the fine levels at every voxel
//! (their level-0 shadow marches reading a dense copy of the density around each block), the
//! coarse levels on lattices of a few voxels' spacing, interpolated to the voxels. With the
//! near shadow, a coarse light's shadow stops short of its lattice point and each voxel adds
//! the last stretch through its own density, per direction bin, so self-shadowing finer than
//! the lattice survives. Near a sheet of smoke a few voxels thin and optically thick
//! (`Refinement`), whose shadow a lattice cannot hold, the thin voxels evaluate the coarse
//! levels themselves. "Voxel" is the voxel of the grid the cache is built on: the density,
//! or with `lighting.coarse_cache` the density filtered to a raised first level, whose index
//! space the cache keeps (`transform`). Owns the evaluation and storage; knows nothing of
//! cameras.

use std::ops::RangeInclusive;
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{IVec3, Vec3};
use rayon::prelude::*;

use rustc_hash::FxHashMap;

use crate::grid::{
    corner_offset, floor_ivec3, local_coord, local_index, neighbour_offset, straddled_axes, trilinear, DenseBrick,
    GridTransform, IndexPoint, SparseGrid, VoxelSet, BLOCK_DIM, BLOCK_SHIFT, BLOCK_VOXELS,
};
use crate::render::lighting::lattice_plan::{LatticeGroup, LatticePlan, Refinement};
use crate::render::lighting::light_source::LightSource;

pub struct IlluminationCache {
    f0: [SparseGrid; 3],
    /// F1 per axis and channel (x.R, x.G, x.B, y.R, …) when g ≠ 0.
    f1: Option<Vec<SparseGrid>>,
    voxels: usize,
    /// The three F0 planes store each block in the same slot (checked at build).
    shared_slots: bool,
}

/// Values per lattice point: F0 (RGB), then F1 per axis and channel when anisotropic.
type Planes = Vec<Vec<f32>>;

/// The needed voxels of one density block (origin, mask of its 512 voxels).
type BlockMask = (IVec3, Box<[bool; BLOCK_VOXELS]>);

impl IlluminationCache {
    /// Evaluates `light` for every voxel of the density grid whose 27-neighbourhood holds
    /// density (the voxels the march's trilinear lookups can reach), in parallel over blocks:
    /// the levels of each group of `plan` on its lattice, the coarse lattices interpolated
    /// trilinearly to the voxels. With `only`, just the needed voxels in that set are
    /// evaluated (the rest read as zero): the voxels a camera march reads, when nothing else
    /// reads the cache. `progress(done, total)` is called per block.
    pub fn build(
        density: &SparseGrid,
        light: &LightSource<'_>,
        plan: &LatticePlan,
        anisotropic: bool,
        only: Option<&VoxelSet>,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Self {
        let t = *density.transform();
        let masks = needed_masks(density, only);
        // Coarse lattices first: the points whose cells hold a needed voxel.
        let coarse: Vec<(&LatticeGroup, Vec<BlockMask>)> =
            plan.groups.iter().filter(|g| g.spacing > 1).map(|g| (g, lattice_points(&masks, g.spacing))).collect();
        let total = masks.len() + coarse.iter().map(|(_, b)| b.len()).sum::<usize>();
        let done = AtomicUsize::new(0);
        let tick = || progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
        let setup = CacheBuild {
            density,
            t,
            h: t.voxel_size().max_element(),
            light,
            channels: if anisotropic { 12 } else { 3 },
            near: plan.near_shadow.filter(|_| matches!(light, LightSource::Lgh(_))),
        };
        let coarse_grids: Vec<CoarseLattice> =
            coarse.iter().map(|(g, blocks)| setup.evaluate_lattice(g, blocks, &tick)).collect();
        let pass = VoxelPass::new(&setup, plan, &coarse_grids);
        let blocks: Vec<(IVec3, Planes, usize)> = masks
            .par_iter()
            .map(|(origin, mask)| {
                let (planes, n) = pass.evaluate_block(*origin, mask);
                tick();
                (*origin, planes, n)
            })
            .collect();
        Self::from_blocks(t, blocks, setup.channels, anisotropic)
    }

    /// The cache of the evaluated voxel blocks (origin, planes, voxels evaluated) of the index
    /// space of `t`, `channels` planes each (F1's planes after F0's when `anisotropic`).
    fn from_blocks(t: GridTransform, blocks: Vec<(IVec3, Planes, usize)>, channels: usize, anisotropic: bool) -> Self {
        let voxels = blocks.iter().map(|b| b.2).sum();
        let evaluated: Vec<(IVec3, Planes)> = blocks.into_iter().map(|(o, p, _)| (o, p)).collect();
        let mut grids = planes_to_grids(t, &evaluated, channels).into_iter();
        let f0 = [grids.next().unwrap(), grids.next().unwrap(), grids.next().unwrap()];
        let f1 = anisotropic.then(|| grids.collect());
        let shared_slots = shares_slots(&f0, &evaluated);
        IlluminationCache { f0, f1, voxels, shared_slots }
    }

    /// A cache holding given fluence values (F0 per RGB channel, isotropic) on blocks of the
    /// index space of `t`, each block's three planes in channel order; blocks in a fixed order.
    pub fn from_fluence(t: GridTransform, blocks: Vec<(IVec3, Vec<Vec<f32>>)>) -> Self {
        let voxels = blocks.len() * BLOCK_VOXELS;
        let mut grids = planes_to_grids(t, &blocks, 3).into_iter();
        let f0 = [grids.next().unwrap(), grids.next().unwrap(), grids.next().unwrap()];
        let shared_slots = shares_slots(&f0, &blocks);
        IlluminationCache { f0, f1: None, voxels, shared_slots }
    }

    /// Trilinear F0 at `p`: the three planes share their block slots (built from the same
    /// blocks in the same order), so one block look-up serves the three channels where the
    /// eight corners share a block; the same values as three `sample_index` calls.
    /// Where the corners straddle blocks, each corner's block is looked up once for the three
    /// channels (a block absent from the planes reads as their background, 0).
    #[inline]
    fn sample_f0(&self, p: IndexPoint) -> Vec3 {
        let i = floor_ivec3(p.0);
        if !self.shared_slots {
            return Vec3::new(self.f0[0].sample_index(p), self.f0[1].sample_index(p), self.f0[2].sample_index(p));
        }
        let f = p.0 - i.as_vec3();
        let mut corners = [[0.0f32; 8]; 3];
        if (i & IVec3::splat(7)).cmplt(IVec3::splat(7)).all() {
            if let Some(slot) = self.f0[0].dense_slot(i >> BLOCK_SHIFT) {
                let l = local_index(i);
                for (c, corners) in corners.iter_mut().enumerate() {
                    let v = self.f0[c].dense_values(slot);
                    *corners = std::array::from_fn(|n| v[l + (n >> 2) * 64 + ((n >> 1) & 1) * 8 + (n & 1)]);
                }
            }
        } else {
            // The corners straddle 2, 4 or 8 blocks: each is looked up once.
            let base = i >> BLOCK_SHIFT;
            let cross = straddled_axes(i);
            let mut slots: [Option<Option<usize>>; 8] = [None; 8];
            for n in 0..8 {
                let key = n & cross;
                let slot = *slots[key].get_or_insert_with(|| self.f0[0].dense_slot(base + corner_offset(key)));
                if let Some(slot) = slot {
                    let l = local_index(i + corner_offset(n));
                    for (c, corners) in corners.iter_mut().enumerate() {
                        corners[n] = self.f0[c].dense_values(slot)[l];
                    }
                }
            }
        }
        Vec3::new(trilinear(&corners[0], f), trilinear(&corners[1], f), trilinear(&corners[2], f))
    }

    /// The cached fluence F0 (per RGB channel) at voxel `ijk` of the density grid.
    pub fn fluence(&self, ijk: IVec3) -> Vec3 {
        Vec3::new(self.f0[0].value(ijk), self.f0[1].value(ijk), self.f0[2].value(ijk))
    }

    /// The three F0 planes (R, G, B) when the cache is isotropic (no F1): then
    /// [`in_scattered`](Self::in_scattered) is max(F0, 0)/4π of their trilinear samples.
    pub fn isotropic_planes(&self) -> Option<&[SparseGrid; 3]> {
        self.f1.is_none().then_some(&self.f0)
    }

    /// The index space the cache is stored in (the grid it was built on).
    pub fn transform(&self) -> &GridTransform {
        self.f0[0].transform()
    }

    /// Voxels evaluated.
    pub fn voxels(&self) -> usize {
        self.voxels
    }

    pub fn memory_bytes(&self) -> usize {
        self.f0.iter().chain(self.f1.iter().flatten()).map(SparseGrid::memory_bytes).sum()
    }

    /// In-scattered radiance per unit σs toward `wo` at index point `p` of the density grid.
    #[inline]
    pub fn in_scattered(&self, p: IndexPoint, wo: Vec3, g: f32) -> Vec3 {
        let f0 = self.sample_f0(p);
        let mut l = f0;
        if let Some(f1) = &self.f1 {
            let mut dot = Vec3::ZERO;
            for axis in 0..3 {
                let m = Vec3::new(
                    f1[axis * 3].sample_index(p),
                    f1[axis * 3 + 1].sample_index(p),
                    f1[axis * 3 + 2].sample_index(p),
                );
                dot += m * wo[axis];
            }
            l += 3.0 * g * dot;
        }
        l.max(Vec3::ZERO) / (4.0 * std::f32::consts::PI)
    }
}

/// Largest dense copy of a grid around a block (values): 1 MiB.
const MAX_BRICK_VOXELS: usize = 1 << 18;

/// World bounds of the block of 8³ points at `origin` of a grid with transform `t`.
fn block_world_box(t: &GridTransform, origin: IVec3) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    for n in 0..8 {
        let c = origin + IVec3::new((n >> 2) & 1, (n >> 1) & 1, n & 1) * 7;
        let p = t.voxel_centre(c);
        lo = lo.min(p);
        hi = hi.max(p);
    }
    (lo, hi)
}

/// Dense copies of `grids` (filtered levels 0, 1, …; `None`: a level not read) over a block's
/// box grown by the reach of its lights; none when the reach is unbounded, `None` entries when
/// a copy would be too big.
fn bricks_around<'g>(
    grids: &[Option<&'g SparseGrid>],
    (lo, hi): (Vec3, Vec3),
    reach: f32,
) -> Vec<Option<DenseBrick<'g>>> {
    if !reach.is_finite() {
        return Vec::new();
    }
    grids
        .iter()
        .map(|g| {
            g.and_then(|g| DenseBrick::covering(g, lo - Vec3::splat(reach), hi + Vec3::splat(reach), MAX_BRICK_VOXELS))
        })
        .collect()
}

/// Longest near-shadow stretch, in voxels: the receiver's last stretch of every coarse-lattice
/// light's shadow is marched per voxel over half the lattice spacing (at least one voxel, at
/// most this): the six direction bins err more the longer the stretch.
const NEAR_VOXELS: usize = 8;

/// Most planes a coarse lattice holds per point: F0 and F1 (12 channels) in each of the six
/// bins, and each bin's direction toward its lights.
const MAX_LATTICE_PLANES: usize = 6 * 12 + 6 * 3;

/// Optical depth from `x` over 1…[`NEAR_VOXELS`] voxels of size `h` toward each of the six
/// bins' lights (the bins of `LightSource::far_field_binned`: ±x, ±y, ±z), through the
/// unfiltered density (`density`, world point → ρ; midpoint rule, one sample per voxel). Each
/// bin is marched along its lights' luminance-weighted direction `toward[b]` (its axis where it
/// holds none): the share of an oblique light binned to an axis crosses a thin sheet as the
/// light does, instead of running along it.
fn near_optical_depths(
    density: impl Fn(Vec3) -> f32,
    x: Vec3,
    h: f32,
    sigma_t_per_density: f32,
    toward: &[Vec3; 6],
) -> [[f32; NEAR_VOXELS]; 6] {
    let mut taus = [[0.0f32; NEAR_VOXELS]; 6];
    for (b, tau) in taus.iter_mut().enumerate() {
        let mut axis = Vec3::ZERO;
        axis[b / 2] = if b % 2 == 0 { 1.0 } else { -1.0 };
        let dir = toward[b].try_normalize().unwrap_or(axis);
        let mut sum = 0.0;
        for (k, t) in tau.iter_mut().enumerate() {
            sum += density(x + dir * ((k as f32 + 0.5) * h));
            *t = sum * h * sigma_t_per_density;
        }
    }
    taus
}

/// The density's blocks holding a needed voxel, each with its mask of needed voxels
/// ([`needed_voxels`], within `only` where given).
fn needed_masks(density: &SparseGrid, only: Option<&VoxelSet>) -> Vec<BlockMask> {
    let mut origins = Vec::new();
    density.for_each_block(|o, _| origins.push(o));
    origins
        .par_iter()
        .filter_map(|&o| {
            let mut mask = needed_voxels(density, o);
            if let Some(set) = only {
                for (i, m) in mask.iter_mut().enumerate() {
                    *m = *m && set.contains(o + local_coord(i));
                }
                if !mask.iter().any(|&m| m) {
                    return None;
                }
            }
            Some((o, mask))
        })
        .collect()
}

/// What every part of one cache build reads: the density, its index space `t` and voxel size
/// `h` (world units), the light, the channels of a value (3: F0; 12: F0 and F1) and the near
/// shadow's σt per unit density (`None`: no near shadow).
struct CacheBuild<'a, 'l> {
    density: &'a SparseGrid,
    t: GridTransform,
    h: f32,
    light: &'a LightSource<'l>,
    channels: usize,
    near: Option<f32>,
}

/// One coarse group evaluated on its lattice: its spacing (voxels), its near-shadow length
/// in voxels (0: none), its planes (per direction bin with the near shadow, then each bin's
/// direction toward its lights) and its levels.
struct CoarseLattice {
    spacing: i32,
    near_voxels: usize,
    field: LatticeField,
    levels: RangeInclusive<usize>,
}

impl CacheBuild<'_, '_> {
    /// The levels of coarse group `g` evaluated at its lattice points `blocks`, in parallel
    /// over blocks, `tick` called per block.
    fn evaluate_lattice(&self, g: &LatticeGroup, blocks: &[BlockMask], tick: &(dyn Fn() + Sync)) -> CoarseLattice {
        let (light, channels, h) = (self.light, self.channels, self.h);
        let ct = self.t.coarsened(g.spacing as f32);
        let near_voxels = self.near.map_or(0, |_| (g.spacing as usize / 2).clamp(1, NEAR_VOXELS));
        let bins = if near_voxels > 0 { 6 } else { 1 };
        // With the near shadow, each bin's luminance-weighted direction toward its
        // lights follows its values (3 planes per bin).
        let towards = if near_voxels > 0 { 3 * bins } else { 0 };
        let first = *g.levels.start();
        let (grids, reach) = (light.marched_grids(first), light.reach(first));
        let evaluated: Vec<(IVec3, LatticeBlock)> = blocks
            .par_iter()
            .map(|(origin, mask)| {
                let bricks = bricks_around(&grids, block_world_box(&ct, *origin), reach);
                let mut planes = vec![vec![0.0f32; BLOCK_VOXELS]; channels * bins + towards];
                for i in (0..BLOCK_VOXELS).filter(|&i| mask[i]) {
                    let x = ct.voxel_centre(*origin + local_coord(i));
                    if near_voxels > 0 {
                        let far = light.far_field_binned(x, g.levels.clone(), near_voxels as f32 * h, &bricks);
                        for (b, (f0, f1, toward)) in far.into_iter().enumerate() {
                            store(&mut planes[b * channels..(b + 1) * channels], i, (f0, f1));
                            for k in 0..3 {
                                planes[channels * bins + 3 * b + k][i] = toward[k];
                            }
                        }
                    } else {
                        store(&mut planes, i, light.fluence_moments_in(x, g.levels.clone(), &bricks));
                    }
                }
                tick();
                (*origin, LatticeBlock::of(&planes, mask))
            })
            .collect();
        CoarseLattice {
            spacing: g.spacing,
            near_voxels,
            field: LatticeField::new(evaluated, channels * bins + towards),
            levels: g.levels.clone(),
        }
    }
}

/// The per-voxel pass of a cache build: the fine levels evaluated at each needed voxel, plus
/// every coarse lattice interpolated to it (its near shadow marched, near thin sheets its
/// levels evaluated at the voxel itself).
struct VoxelPass<'b, 'a, 'l> {
    setup: &'b CacheBuild<'a, 'l>,
    coarse: &'b [CoarseLattice],
    /// The fine levels (`None`: every level is on a coarse lattice), the grids their shadow
    /// marches read and how far from a receiver.
    fine: Option<RangeInclusive<usize>>,
    fine_grids: Vec<Option<&'a SparseGrid>>,
    fine_reach: f32,
    refine: Option<Refinement>,
    /// Per coarse group, the cells near thin optically thick sheets (`Refinement`).
    sheet_cells: Vec<FxHashMap<IVec3, f32>>,
    /// The near shadow's σt per unit density, where a coarse lattice leaves one.
    near_used: Option<f32>,
}

impl<'b, 'a, 'l> VoxelPass<'b, 'a, 'l> {
    /// The pass for `plan`'s fine levels and the evaluated `coarse` lattices.
    fn new(setup: &'b CacheBuild<'a, 'l>, plan: &LatticePlan, coarse: &'b [CoarseLattice]) -> Self {
        let light = setup.light;
        let fine = plan.groups.iter().find(|g| g.spacing == 1).map(|g| g.levels.clone());
        // The fine levels' marches stay within their reach of the receivers: one dense copy of
        // the grids they read around each block serves them all.
        let (fine_grids, fine_reach) = match &fine {
            Some(l) => (light.marched_grids(*l.start()), light.reach(*l.start())),
            None => (Vec::new(), f32::INFINITY),
        };
        // The near shadows are marched per voxel only when a coarse lattice leaves them.
        let refine = plan.refine.filter(|_| matches!(light, LightSource::Lgh(_)));
        let sheets = refine.map_or_else(Vec::new, |r| sheet_voxels(setup.density, r, setup.h));
        let sheet_cells: Vec<FxHashMap<IVec3, f32>> = coarse.iter().map(|c| cells_near(&sheets, c.spacing)).collect();
        let near_used = setup.near.filter(|_| coarse.iter().any(|c| c.near_voxels > 0));
        VoxelPass { setup, coarse, fine, fine_grids, fine_reach, refine, sheet_cells, near_used }
    }

    /// The planes of the voxel block at `origin` (its needed voxels `mask` evaluated, the rest
    /// 0) and how many voxels were evaluated.
    fn evaluate_block(&self, origin: IVec3, mask: &[bool; BLOCK_VOXELS]) -> (Planes, usize) {
        let CacheBuild { density, t, h, light, channels, .. } = *self.setup;
        let bricks = bricks_around(&self.fine_grids, block_world_box(&t, origin), self.fine_reach);
        // The density the near shadows march, copied around the block.
        let near_density = self
            .near_used
            .and_then(|_| bricks_around(&[Some(density)], block_world_box(&t, origin), NEAR_VOXELS as f32 * h).pop())
            .flatten();
        let near_sample = |p: Vec3| match &near_density {
            Some(b) => b.sample_index(t.index_from_world(p)),
            None => density.sample_world(p),
        };
        // Each coarse lattice around this block: the points its voxels interpolate.
        let windows: Vec<LatticeWindow<'_>> = self
            .coarse
            .iter()
            .map(|c| {
                let s = IVec3::splat(c.spacing);
                let last = origin + IVec3::splat(BLOCK_DIM - 1);
                c.field.window(origin.div_euclid(s), last.div_euclid(s) + IVec3::ONE)
            })
            .collect();
        let mut planes = vec![vec![0.0f32; BLOCK_VOXELS]; channels];
        // Every coarse group's interpolated planes at the voxel (reused per voxel).
        let mut accs = vec![[0.0f32; MAX_LATTICE_PLANES]; self.coarse.len()];
        // Per coarse group, the share of the voxel's value it evaluates itself.
        let mut betas = vec![0.0f32; self.coarse.len()];
        let mut n = 0;
        for i in (0..BLOCK_VOXELS).filter(|&i| mask[i]) {
            n += 1;
            let ijk = origin + local_coord(i);
            let x = t.voxel_centre(ijk);
            let toward = self.sample_lattices(ijk, &windows, &mut accs, &mut betas);
            let taus = self
                .near_used
                .map(|sigma_t_per_density| near_optical_depths(near_sample, x, h, sigma_t_per_density, &toward));
            if let Some(levels) = &self.fine {
                store(&mut planes, i, light.fluence_moments_in(x, levels.clone(), &bricks));
            }
            self.add_lattices(&mut planes, i, x, &accs, &betas, &taus);
        }
        (planes, n)
    }

    /// Interpolates every coarse lattice at voxel `ijk` into `accs` and its share evaluated at
    /// the voxel itself (near a thin sheet) into `betas`; returns the bins' directions toward
    /// their lights, summed over the groups that leave a near shadow: each bin's last stretch
    /// is marched along it.
    #[inline]
    fn sample_lattices(
        &self,
        ijk: IVec3,
        windows: &[LatticeWindow<'_>],
        accs: &mut [[f32; MAX_LATTICE_PLANES]],
        betas: &mut [f32],
    ) -> [Vec3; 6] {
        let CacheBuild { density, h, channels, .. } = *self.setup;
        let refine = self.refine;
        let mut toward = [Vec3::ZERO; 6];
        for (((lattice, window), acc), (beta, sheet_cells)) in
            self.coarse.iter().zip(windows).zip(accs.iter_mut()).zip(betas.iter_mut().zip(&self.sheet_cells))
        {
            let s = &lattice.spacing;
            let acc = &mut acc[..lattice.field.planes];
            acc.fill(0.0);
            window.sample(ijk.as_vec3() / *s as f32, acc);
            *beta = match (refine, sheet_cells.get(&ijk.div_euclid(IVec3::splat(*s)))) {
                (Some(r), Some(&sheet)) => r.weight(sheet, density.value(ijk) * r.sigma_t_per_density * h),
                _ => 0.0,
            };
            if lattice.near_voxels > 0 {
                let d = &acc[6 * channels..];
                for (b, t) in toward.iter_mut().enumerate() {
                    *t += Vec3::new(d[3 * b], d[3 * b + 1], d[3 * b + 2]);
                }
            }
        }
        toward
    }

    /// Adds every coarse lattice's value at voxel `i` (world point `x`) to `planes`: its
    /// interpolation `accs` (each bin through its near optical depth `taus`), or near a thin
    /// sheet, by its share `betas`, its levels evaluated at the voxel itself.
    #[inline]
    fn add_lattices(
        &self,
        planes: &mut Planes,
        i: usize,
        x: Vec3,
        accs: &[[f32; MAX_LATTICE_PLANES]],
        betas: &[f32],
        taus: &Option<[[f32; NEAR_VOXELS]; 6]>,
    ) {
        let (light, channels) = (self.setup.light, self.setup.channels);
        for ((lattice, acc), &beta) in self.coarse.iter().zip(accs.iter()).zip(betas.iter()) {
            let (near_voxels, levels) = (&lattice.near_voxels, &lattice.levels);
            let acc = &acc[..lattice.field.planes];
            // The cell's interpolation, added to the voxel's planes (`out`, the
            // channels' values at the voxel).
            let interpolated = |out: &mut dyn FnMut(usize, f32)| match (taus, *near_voxels) {
                (Some(taus), n) if n > 0 => {
                    for (b, tau) in taus.iter().enumerate() {
                        let tr = (-tau[n - 1]).exp();
                        for c in 0..channels {
                            out(c, tr * acc[b * channels + c]);
                        }
                    }
                }
                _ => {
                    for (c, v) in acc.iter().take(channels).enumerate() {
                        out(c, *v);
                    }
                }
            };
            if beta == 0.0 {
                interpolated(&mut |c, v| planes[c][i] += v);
            } else {
                // Near a thin sheet: in part or in full the levels evaluated at the
                // voxel itself, each shadow marched to it.
                let mut v = [0.0f32; 12];
                if beta < 1.0 {
                    interpolated(&mut |c, x| v[c] += x);
                }
                let at = channel_values(light.fluence_moments_in(x, levels.clone(), &[]));
                for (c, plane) in planes.iter_mut().enumerate() {
                    plane[i] += (1.0 - beta) * v[c] + beta * at[c];
                }
            }
        }
    }
}

/// The voxels of the block at `origin` whose 27-neighbourhood holds density. The occupancy of
/// the block and a one-voxel border is read once (10³ look-ups).
fn needed_voxels(density: &SparseGrid, origin: IVec3) -> Box<[bool; BLOCK_VOXELS]> {
    let mut occupied = [false; 1000];
    for (k, o) in occupied.iter_mut().enumerate() {
        let c = IVec3::new(k as i32 / 100, (k as i32 / 10) % 10, k as i32 % 10) - IVec3::ONE;
        *o = density.value(origin + c) > 0.0;
    }
    let mut mask = Box::new([false; BLOCK_VOXELS]);
    for (i, m) in mask.iter_mut().enumerate() {
        let l = local_coord(i);
        *m = (0..27).any(|k| {
            let c = l + neighbour_offset(k) + IVec3::ONE; // border-shifted
            occupied[(c.x * 100 + c.y * 10 + c.z) as usize]
        });
    }
    mask
}

/// The points of the lattice of spacing `s` voxels (lattice index j at voxel s·j) that the
/// trilinear interpolation at the needed voxels reads, as blocks of the lattice in key order
/// (a fixed order: the image does not depend on threads). Each voxel block first gathers, per
/// lattice cell it overlaps, which of the cell's 8 corners its needed voxels read (in
/// parallel); the corners then go into the lattice's blocks once per cell, not once per voxel.
fn lattice_points(masks: &[BlockMask], s: i32) -> Vec<BlockMask> {
    let div = |v: IVec3| v.div_euclid(IVec3::splat(s));
    let per_block: Vec<Vec<(IVec3, u8)>> = masks
        .par_iter()
        .map(|(origin, mask)| {
            let (j0, j1) = (div(*origin), div(*origin + IVec3::splat(BLOCK_DIM - 1)));
            let n = j1 - j0 + IVec3::ONE;
            let mut cells = vec![0u8; (n.x * n.y * n.z) as usize];
            for i in (0..BLOCK_VOXELS).filter(|&i| mask[i]) {
                let v = *origin + local_coord(i);
                let j = div(v);
                // A voxel on a lattice plane reads only that plane (its weight on the next is 0).
                let on = (v - j * s).cmpeq(IVec3::ZERO);
                let l = j - j0;
                cells[((l.x * n.y + l.y) * n.z + l.z) as usize] |= CORNERS_READ[on.bitmask() as usize];
            }
            let mut read = Vec::new();
            for (k, &m) in cells.iter().enumerate().filter(|(_, &m)| m != 0) {
                let k = k as i32;
                read.push((j0 + IVec3::new(k / (n.y * n.z), (k / n.z) % n.y, k % n.z), m));
            }
            read
        })
        .collect();
    let mut blocks: FxHashMap<IVec3, Box<[bool; BLOCK_VOXELS]>> = FxHashMap::default();
    for (j, m) in per_block.into_iter().flatten() {
        for corner in (0..8).filter(|c| m & (1 << c) != 0) {
            let c = j + IVec3::new((corner >> 2) & 1, (corner >> 1) & 1, corner & 1);
            let b = blocks.entry(c >> BLOCK_SHIFT).or_insert_with(|| Box::new([false; BLOCK_VOXELS]));
            b[local_index(c)] = true;
        }
    }
    let mut v: Vec<BlockMask> = blocks.into_iter().map(|(k, m)| (k << 3, m)).collect();
    v.sort_unstable_by_key(|(k, _)| (k.x, k.y, k.z));
    v
}

/// The corners (bit (dx << 2) | (dy << 1) | dz) of its lattice cell that the trilinear weights
/// of a voxel read, by which lattice planes it lies on (bit 0 x, 1 y, 2 z, as
/// `BVec3::bitmask`): on a plane along an axis, only the corners with offset 0 there.
const CORNERS_READ: [u8; 8] = {
    let mut t = [0u8; 8];
    let mut on = 0;
    while on < 8 {
        let mut corner = 0;
        while corner < 8 {
            let (dx, dy, dz) = ((corner >> 2) & 1, (corner >> 1) & 1, corner & 1);
            if !((dx == 1 && on & 1 != 0) || (dy == 1 && on & 2 != 0) || (dz == 1 && on & 4 != 0)) {
                t[on] |= 1 << corner;
            }
            corner += 1;
        }
        on += 1;
    }
    t
};

/// Several planes of values on a sparse lattice (blocks of 8³ points), one block table for
/// all planes: memory follows the evaluated blocks however far apart they lie. A point's
/// values of every plane lie together, so an interpolation reads a few cache lines per corner,
/// not one per plane.
struct LatticeField {
    blocks: FxHashMap<IVec3, usize>,
    planes: usize,
    /// Per block slot, the place among `values`' points of each of its 512 points
    /// ([`NOT_EVALUATED`]: a point no needed voxel reads, 0).
    points: Vec<Box<[u32; BLOCK_VOXELS]>>,
    /// Evaluated point × plane.
    values: Vec<f32>,
}

/// A lattice point that was not evaluated (it reads as 0).
const NOT_EVALUATED: u32 = u32::MAX;

/// One lattice block's evaluated points (those of its mask), each with its planes.
struct LatticeBlock {
    /// Local index of each evaluated point, ascending.
    points: Vec<u16>,
    /// Evaluated point × plane.
    values: Vec<f32>,
}

impl LatticeBlock {
    /// The points of `mask` in `planes` (a stray voxel's few lattice points keep a few
    /// kilobytes, not the whole block's).
    fn of(planes: &Planes, mask: &[bool; BLOCK_VOXELS]) -> Self {
        let points: Vec<u16> = (0..BLOCK_VOXELS).filter(|&i| mask[i]).map(|i| i as u16).collect();
        let values = points.iter().flat_map(|&i| planes.iter().map(move |plane| plane[i as usize])).collect();
        LatticeBlock { points, values }
    }
}

impl LatticeField {
    fn new(evaluated: Vec<(IVec3, LatticeBlock)>, planes: usize) -> Self {
        let mut blocks = FxHashMap::default();
        let total: usize = evaluated.iter().map(|(_, b)| b.values.len()).sum();
        let mut values = Vec::with_capacity(total);
        let mut points = Vec::with_capacity(evaluated.len());
        for (slot, (origin, b)) in evaluated.into_iter().enumerate() {
            blocks.insert(origin >> BLOCK_SHIFT, slot);
            let mut place = Box::new([NOT_EVALUATED; BLOCK_VOXELS]);
            let first = (values.len() / planes.max(1)) as u32;
            for (n, &i) in b.points.iter().enumerate() {
                place[i as usize] = first + n as u32;
            }
            points.push(place);
            values.extend_from_slice(&b.values);
        }
        LatticeField { blocks, planes, points, values }
    }

    /// The slots of the lattice blocks holding the lattice points `lo`…`hi` (at most two blocks
    /// per axis: a voxel block's points on a lattice of spacing ≥ 2), looked up once for every
    /// [`LatticeWindow::sample`] there.
    fn window(&self, lo: IVec3, hi: IVec3) -> LatticeWindow<'_> {
        let base = lo >> BLOCK_SHIFT;
        debug_assert!(((hi >> BLOCK_SHIFT) - base).cmple(IVec3::ONE).all(), "{lo} {hi}");
        let slots = std::array::from_fn(|n| {
            let key = base + IVec3::new((n as i32 >> 2) & 1, (n as i32 >> 1) & 1, n as i32 & 1);
            self.blocks.get(&key).copied()
        });
        LatticeWindow { field: self, base, slots }
    }
}

/// A [`LatticeField`] around one voxel block: its lattice blocks' slots, resolved once.
struct LatticeWindow<'f> {
    field: &'f LatticeField,
    /// The first lattice block key; slot n is block `base` + (n >> 2 & 1, n >> 1 & 1, n & 1).
    base: IVec3,
    slots: [Option<usize>; 8],
}

impl LatticeWindow<'_> {
    /// Adds the trilinear interpolation of every plane at lattice index point `p` (inside the
    /// window) to `out` (points outside the evaluated blocks count as 0).
    #[inline]
    fn sample(&self, p: Vec3, out: &mut [f32]) {
        let field = self.field;
        let i = p.floor();
        let f = p - i;
        let i = i.as_ivec3();
        for n in 0..8 {
            let d = IVec3::new((n >> 2) & 1, (n >> 1) & 1, n & 1);
            let w = (if d.x == 1 { f.x } else { 1.0 - f.x })
                * (if d.y == 1 { f.y } else { 1.0 - f.y })
                * (if d.z == 1 { f.z } else { 1.0 - f.z });
            if w == 0.0 {
                continue;
            }
            let c = i + d;
            let k = (c >> BLOCK_SHIFT) - self.base;
            let Some(slot) = self.slots[(k.x * 4 + k.y * 2 + k.z) as usize] else { continue };
            let point = field.points[slot][local_index(c)];
            if point == NOT_EVALUATED {
                continue;
            }
            let base = point as usize * field.planes;
            for (o, v) in out.iter_mut().zip(&field.values[base..base + field.planes]) {
                *o += w * v;
            }
        }
    }
}

/// The voxels of `density` that stand out as a thin sheet by more than the refinement's depth
/// ([`sheet_rise`] × σt·h), each with that optical depth. Blocks whose largest value stays below
/// it are skipped unread, so a frame with no such voxel pays one look at each block's maximum.
fn sheet_voxels(density: &SparseGrid, r: Refinement, h: f32) -> Vec<(IVec3, f32)> {
    let tau_per_density = r.sigma_t_per_density * h;
    let mut sheets = Vec::new();
    density.for_each_block(|origin, block| {
        if !(density.block_max(origin >> BLOCK_SHIFT) * tau_per_density > r.depth) {
            return;
        }
        block.for_each_voxel(origin, density.background(), |ijk, rho| {
            if rho * tau_per_density > r.depth {
                let tau = sheet_rise(|v| density.value(v), ijk) * tau_per_density;
                if tau > r.depth {
                    sheets.push((ijk, tau));
                }
            }
        });
    });
    sheets
}

/// How far the density at `ijk` stands above the density on both sides of it along an axis,
/// one or two voxels away (the largest over the three axes, ≥ 0): a sheet up to three voxels
/// thin rises by its own density; the edge of thick smoke, with thick smoke on one side, and
/// smoke that varies smoothly hardly rise.
fn sheet_rise(density: impl Fn(IVec3) -> f32, ijk: IVec3) -> f32 {
    let rho = density(ijk);
    let mut rise = 0.0f32;
    for axis in 0..3 {
        for k in 1..=2 {
            let mut d = IVec3::ZERO;
            d[axis] = k;
            rise = rise.max(rho - density(ijk + d).max(density(ijk - d)));
        }
    }
    rise
}

/// The cells of the lattice of spacing `s` voxels (cell j holds voxels s·j … s·j + s − 1)
/// within one cell of a sheet voxel, each with the largest optical depth of those sheets: a
/// voxel's trilinear weights read its cell's corners, whose shadows stop up to a cell away.
fn cells_near(sheets: &[(IVec3, f32)], s: i32) -> FxHashMap<IVec3, f32> {
    let mut cells: FxHashMap<IVec3, f32> = FxHashMap::default();
    for (ijk, tau) in sheets {
        let j = ijk.div_euclid(IVec3::splat(s));
        for k in 0..27 {
            let m = cells.entry(j + neighbour_offset(k)).or_insert(0.0);
            *m = m.max(*tau);
        }
    }
    cells
}

/// Fluence moments as a cache's channel values (F0 RGB, then F1 per axis and channel).
#[inline]
fn channel_values((f0, f1): (Vec3, [Vec3; 3])) -> [f32; 12] {
    let mut v = [0.0f32; 12];
    for c in 0..3 {
        v[c] = f0[c];
        for axis in 0..3 {
            v[3 + axis * 3 + c] = f1[axis][c];
        }
    }
    v
}

/// Stores fluence moments at point `i` of a cache's planes (F0 only when they are three).
#[inline]
fn store(planes: &mut [Vec<f32>], i: usize, moments: (Vec3, [Vec3; 3])) {
    for (plane, v) in planes.iter_mut().zip(channel_values(moments)) {
        plane[i] = v;
    }
}

/// Whether the three F0 planes store every block of `blocks` in the same slot.
fn shares_slots(f0: &[SparseGrid; 3], blocks: &[(IVec3, Planes)]) -> bool {
    blocks.iter().all(|(o, _)| {
        let s = f0[0].dense_slot(*o >> BLOCK_SHIFT);
        s.is_some() && f0[1].dense_slot(*o >> BLOCK_SHIFT) == s && f0[2].dense_slot(*o >> BLOCK_SHIFT) == s
    })
}

fn planes_to_grids(t: GridTransform, blocks: &[(IVec3, Planes)], channels: usize) -> Vec<SparseGrid> {
    (0..channels)
        .map(|c| {
            let bl: Vec<(IVec3, Vec<f32>)> = blocks.iter().map(|(o, p)| (*o, p[c].clone())).collect();
            SparseGrid::from_blocks(format!("illumination_{c}"), 0.0, t, bl)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sheet up to three voxels thin rises above its sides by its own density (at its middle
    /// voxel, or at both of a two-voxel sheet); the edge of a thick block and a smooth ramp do
    /// not rise, so thick smoke is not refined for its edges.
    #[test]
    fn a_thin_sheet_rises_above_its_sides_and_an_edge_does_not() {
        for thickness in 1..=3 {
            let sheet = |v: IVec3| if (0..thickness).contains(&v.x) { 5.0 } else { 0.1 };
            let rises: Vec<f32> = (0..thickness).map(|x| sheet_rise(sheet, IVec3::new(x, 3, -2))).collect();
            let middle = rises[(thickness as usize - 1) / 2];
            assert!((middle - 4.9).abs() < 1e-6, "thickness {thickness}: {rises:?}");
        }
        // Four voxels thick: its middle voxels have the sheet on one side at two voxels.
        let slab = |v: IVec3| if (0..4).contains(&v.x) { 5.0 } else { 0.0 };
        assert_eq!(sheet_rise(slab, IVec3::new(1, 0, 0)), 0.0);
        let edge = |v: IVec3| if v.x >= 0 { 5.0 } else { 0.0 };
        assert_eq!(sheet_rise(edge, IVec3::new(0, 0, 0)), 0.0);
        let ramp = |v: IVec3| 0.5 * v.x as f32 + 0.1 * v.y as f32;
        assert!(sheet_rise(ramp, IVec3::new(4, 2, 1)).abs() < 1e-6);
        // A lone bright voxel rises along every axis.
        let dot = |v: IVec3| if v == IVec3::ZERO { 3.0 } else { 1.0 };
        assert_eq!(sheet_rise(dot, IVec3::ZERO), 2.0);
    }

    /// The lattice points gathered per cell are those of the plain rule, voxel by voxel: each
    /// needed voxel reads the corners of its lattice cell with a non-zero trilinear weight.
    #[test]
    fn lattice_points_are_the_corners_the_needed_voxels_read() {
        let mut masks: Vec<BlockMask> = Vec::new();
        let mut seed = 12345u32;
        for origin in [IVec3::ZERO, IVec3::new(8, 0, 0), IVec3::new(-8, 16, -24), IVec3::new(40, -8, 8)] {
            let mut mask = Box::new([false; BLOCK_VOXELS]);
            for m in mask.iter_mut() {
                seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
                *m = seed >> 29 == 0;
            }
            masks.push((origin, mask));
        }
        for s in [2, 4, 8, 16] {
            let mut want: std::collections::BTreeSet<(i32, i32, i32)> = Default::default();
            for (origin, mask) in &masks {
                for i in (0..BLOCK_VOXELS).filter(|&i| mask[i]) {
                    let v = *origin + local_coord(i);
                    let j = IVec3::new(v.x.div_euclid(s), v.y.div_euclid(s), v.z.div_euclid(s));
                    let f = (v - j * s).as_vec3() / s as f32;
                    for n in 0..8 {
                        let d = IVec3::new((n >> 2) & 1, (n >> 1) & 1, n & 1);
                        let w = |a: usize| if d[a] == 1 { f[a] } else { 1.0 - f[a] };
                        if w(0) * w(1) * w(2) > 0.0 {
                            let c = j + d;
                            want.insert((c.x, c.y, c.z));
                        }
                    }
                }
            }
            let mut got: std::collections::BTreeSet<(i32, i32, i32)> = Default::default();
            for (origin, mask) in lattice_points(&masks, s) {
                for i in (0..BLOCK_VOXELS).filter(|&i| mask[i]) {
                    let c = origin + local_coord(i);
                    got.insert((c.x, c.y, c.z));
                }
            }
            assert_eq!(got, want, "spacing {s}");
        }
    }
}
