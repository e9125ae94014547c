//! [`DiffusionTail`]: the orders of multiple scattering after the last explicit pass, solved
//! at once as flux-limited diffusion over the voxels of the passes' grid:
//! −∇·(D∇Φ) + σa·Φ = σs·F_last, D = λ(R)/σt, with Marshak's vacuum condition (no light comes
//! back in: J·n = Φ/2) where the grid's blocks end. In smoke many mean free paths thick and
//! nearly white, light passes through hundreds of orders, each losing only a few per cent to
//! the edges and to absorption; its distribution settles into diffusion's, which a geometric
//! series of the first orders' ratio cannot follow. Owns the discretisation and
//! the solve; knows nothing of lights, shadows or cameras.
//!
//! Finite volumes on the voxels: between face neighbours i and j the conductance is
//! h²/(R_i + R_j), R = (h/2)/D = (σt·h/2)/λ the resistance of half a voxel; to the vacuum
//! beyond the grid h²/(R_i + 2) (Marshak's resistance). λ is Levermore and Pomraning's flux
//! limiter, λ(R) = (2 + R)/(6 + 3R + R²) with R = |∇Φ|/(σt·Φ): 1/3 (plain diffusion) where the
//! light is many mean free paths from any edge, 1/R where it streams, so that thin and empty
//! voxels pass light on at most as fast as it flies (|J| ≤ Φ) instead of short-circuiting
//! the smoke to the grid's edge (plain diffusion over floored empty voxels gains or loses
//! light with the floor). The limiter is found by [`LIMITER_ITERATIONS`] fixed-point steps
//! from plain diffusion, each solved by conjugate gradients with Jacobi preconditioning, the
//! three RGB channels in lockstep, warm-started from the step before: the steps that only find
//! the limiter to a residual of 1%, the last to `TOLERANCE` (10⁻⁴). Every sum is added per
//! fixed chunk, the chunks in order, so the result does not depend on the threads. In f32.
//! Measurements (floors, limiter steps, tolerances, iteration counts and time):
//! `benches/RESULTS.md`, "Diffusion tail".

use glam::{DVec3, IVec3, Vec3};
use rayon::prelude::*;
use rustc_hash::FxHashMap;

use crate::grid::{local_coord, local_index, SparseGrid, BLOCK_SHIFT, BLOCK_VOXELS};

/// Optical depth across a voxel that the first, unlimited solve floors σt·h at (empty voxels
/// conduct as if this thick); the limiter then takes over.
const MIN_CELL_DEPTH: f32 = 0.05;

/// Fixed-point steps of the flux limiter after the first, plain-diffusion solve.
pub const LIMITER_ITERATIONS: usize = 4;

/// Relative residual ‖b − A·Φ‖/‖b‖ per channel at which the last solve stops.
const TOLERANCE: f64 = 1e-4;

/// The same for the solves that only find the limiter.
const STEP_TOLERANCE: f64 = 1e-2;

/// Most conjugate-gradient iterations of one solve.
const MAX_ITERATIONS: usize = 4000;

/// Voxels per chunk of the ordered sums.
const CHUNK: usize = 4096;

/// Marshak's resistance to the vacuum (J = Φ/2).
const VACUUM_RESISTANCE: f32 = 2.0;

/// The tail's fluence per voxel of the passes' grid.
pub struct DiffusionTail {
    /// Φ per voxel: the n-th block of `for_each_block`'s voxel i at n·512 + i.
    fluence: Vec<Vec3>,
}

/// The diffusion system over the voxels of a grid's blocks.
struct System {
    /// Per voxel, its six face neighbours (−x, +x, −y, +y, −z, +z); `u32::MAX` past the grid.
    neighbours: Vec<[u32; 6]>,
    /// Per voxel, σt.
    sigma_t: Vec<f32>,
    /// Per voxel and channel, σa·ΔV.
    absorption: Vec<Vec3>,
    /// Per voxel, the resistance of half of it, (σt·h/2)/λ.
    resistance: Vec<f32>,
    /// Per voxel and channel, the matrix's diagonal.
    diagonal: Vec<Vec3>,
    h: f32,
}

impl DiffusionTail {
    /// The fluence of the orders that the source `source(ijk)` starts (σs·F of the last
    /// pass, power per unit volume and 4π), on the voxels of `density`'s blocks, σt =
    /// `sigma_t_per_density`·ρ, σa = σt·(1 − `albedo`) per channel.
    pub fn solve(
        density: &SparseGrid,
        sigma_t_per_density: f32,
        albedo: Vec3,
        source: &(dyn Fn(IVec3) -> Vec3 + Sync),
    ) -> Self {
        let mut origins = Vec::new();
        density.for_each_block(|o, _| origins.push(o));
        let mut system = System::new(density, &origins, sigma_t_per_density, albedo);
        let volume = system.h.powi(3);
        let b: Vec<Vec3> = (0..origins.len() * BLOCK_VOXELS)
            .into_par_iter()
            .map(|v| source(origins[v / BLOCK_VOXELS] + local_coord(v % BLOCK_VOXELS)) * volume)
            .collect();
        // The steps that only find the limiter stop at a looser residual than the last.
        let mut fluence = system.conjugate_gradients(&b, None, STEP_TOLERANCE);
        for step in 1..=LIMITER_ITERATIONS {
            let lambda = system.limiter(&fluence);
            system.set_resistance(Some(&lambda));
            let tolerance = if step == LIMITER_ITERATIONS { TOLERANCE } else { STEP_TOLERANCE };
            fluence = system.conjugate_gradients(&b, Some(fluence), tolerance);
        }
        DiffusionTail { fluence }
    }

    /// The tail's fluence at local voxel `local` of the `block`-th block (`for_each_block`).
    #[inline]
    pub fn fluence(&self, block: usize, local: usize) -> Vec3 {
        self.fluence[block * BLOCK_VOXELS + local]
    }
}

impl System {
    fn new(density: &SparseGrid, origins: &[IVec3], sigma_t_per_density: f32, albedo: Vec3) -> Self {
        let h = density.transform().voxel_size().max_element();
        let slot: FxHashMap<IVec3, u32> =
            origins.iter().enumerate().map(|(n, o)| (*o >> BLOCK_SHIFT, n as u32)).collect();
        let n = origins.len() * BLOCK_VOXELS;
        let voxel = |v: usize| origins[v / BLOCK_VOXELS] + local_coord(v % BLOCK_VOXELS);
        let sigma_t: Vec<f32> =
            (0..n).into_par_iter().map(|v| density.value(voxel(v)).max(0.0) * sigma_t_per_density).collect();
        const FACES: [IVec3; 6] = [IVec3::NEG_X, IVec3::X, IVec3::NEG_Y, IVec3::Y, IVec3::NEG_Z, IVec3::Z];
        let neighbours: Vec<[u32; 6]> = (0..n)
            .into_par_iter()
            .map(|v| {
                let ijk = voxel(v);
                FACES.map(|d| {
                    let q = ijk + d;
                    slot.get(&(q >> BLOCK_SHIFT)).map_or(u32::MAX, |&s| s * BLOCK_VOXELS as u32 + local_index(q) as u32)
                })
            })
            .collect();
        let absorb = (Vec3::ONE - albedo).max(Vec3::ZERO) * h.powi(3);
        let absorption = sigma_t.iter().map(|s| absorb * *s).collect();
        let mut system = System { neighbours, sigma_t, absorption, resistance: Vec::new(), diagonal: Vec::new(), h };
        system.set_resistance(None);
        system
    }

    /// Half-voxel resistances from the limiter `lambda` per voxel (`None`: plain diffusion,
    /// λ = 1/3, σt·h floored at [`MIN_CELL_DEPTH`]) and the diagonal they give.
    fn set_resistance(&mut self, lambda: Option<&[f32]>) {
        let h = self.h;
        self.resistance = match lambda {
            None => self.sigma_t.iter().map(|s| 1.5 * (s * h).max(MIN_CELL_DEPTH)).collect(),
            Some(l) => self.sigma_t.iter().zip(l).map(|(s, l)| 0.5 * streaming_sigma_t(*s, h) * h / l).collect(),
        };
        let area = h * h;
        self.diagonal = (0..self.sigma_t.len())
            .into_par_iter()
            .map(|v| {
                let faces: f32 = self.neighbours[v].iter().map(|&j| area / (self.resistance[v] + self.beyond(j))).sum();
                Vec3::splat(faces) + self.absorption[v]
            })
            .collect();
    }

    /// The resistance on the far side of a face: the neighbour's half voxel, or the vacuum's.
    #[inline]
    fn beyond(&self, j: u32) -> f32 {
        if j == u32::MAX {
            VACUUM_RESISTANCE
        } else {
            self.resistance[j as usize]
        }
    }

    /// Levermore and Pomraning's λ(R) = (2 + R)/(6 + 3R + R²), R = |∇Φ|/(σt·Φ), per voxel
    /// (Φ summed over the channels, ∇ by central differences, zero past the grid).
    fn limiter(&self, phi: &[Vec3]) -> Vec<f32> {
        let h = self.h;
        (0..phi.len())
            .into_par_iter()
            .map(|v| {
                let at = |j: u32| if j == u32::MAX { 0.0 } else { phi[j as usize].element_sum() };
                let nb = &self.neighbours[v];
                let grad = Vec3::new(at(nb[1]) - at(nb[0]), at(nb[3]) - at(nb[2]), at(nb[5]) - at(nb[4])) / (2.0 * h);
                let f = phi[v].element_sum();
                let s = streaming_sigma_t(self.sigma_t[v], h);
                let r = if f > 0.0 { (grad.length() / (s * f)).min(1e6) } else { 0.0 };
                flux_limiter(r)
            })
            .collect()
    }

    /// y = A·x.
    fn apply(&self, x: &[Vec3], y: &mut [Vec3]) {
        let area = self.h * self.h;
        y.par_iter_mut().enumerate().for_each(|(v, out)| {
            let mut s = self.diagonal[v] * x[v];
            for &j in &self.neighbours[v] {
                if j != u32::MAX {
                    s -= x[j as usize] * (area / (self.resistance[v] + self.resistance[j as usize]));
                }
            }
            *out = s;
        });
    }

    /// Preconditioned (Jacobi) conjugate gradients from `start` (zero if `None`), the three
    /// channels in lockstep; the fluence clamped at 0.
    fn conjugate_gradients(&self, b: &[Vec3], start: Option<Vec<Vec3>>, tolerance: f64) -> Vec<Vec3> {
        let n = b.len();
        let mut r = b.to_vec();
        let mut ap = vec![Vec3::ZERO; n];
        let mut x = match start {
            Some(x) => {
                self.apply(&x, &mut ap);
                r.par_iter_mut().zip(&ap).for_each(|(r, ap)| *r -= *ap);
                x
            }
            None => vec![Vec3::ZERO; n],
        };
        let inv: Vec<Vec3> = self.diagonal.iter().map(|d| d.recip()).collect();
        let mut z: Vec<Vec3> = r.iter().zip(&inv).map(|(r, m)| *r * *m).collect();
        let mut p = z.clone();
        let b_norm = dot(b, b).to_array().map(f64::sqrt);
        let mut rz = dot(&r, &z);
        let mut iterations = 0;
        while iterations < MAX_ITERATIONS {
            let rr = dot(&r, &r);
            if (0..3).all(|c| rr[c].sqrt() <= tolerance * b_norm[c]) {
                break;
            }
            self.apply(&p, &mut ap);
            let alpha = ratio(rz, dot(&p, &ap));
            x.par_iter_mut().zip(&p).for_each(|(x, p)| *x += *p * alpha);
            r.par_iter_mut().zip(&ap).for_each(|(r, ap)| *r -= *ap * alpha);
            z.par_iter_mut().zip(r.par_iter().zip(&inv)).for_each(|(z, (r, m))| *z = *r * *m);
            let rz_next = dot(&r, &z);
            let beta = ratio(rz_next, rz);
            rz = rz_next;
            p.par_iter_mut().zip(&z).for_each(|(p, z)| *p = *z + *p * beta);
            iterations += 1;
        }
        x.into_iter().map(|v| v.max(Vec3::ZERO)).collect()
    }
}

/// σt as the limiter reads it: at least 10⁻⁶/h, so that in an empty voxel R is large, λ ≈
/// 1/R and the resistance (σt·h/2)/λ ≈ (h/2)·|∇Φ|/Φ stays finite.
#[inline]
fn streaming_sigma_t(sigma_t: f32, h: f32) -> f32 {
    sigma_t.max(1e-6 / h)
}

/// Levermore and Pomraning's flux limiter λ(R) = (2 + R)/(6 + 3R + R²): 1/3 at R = 0
/// (diffusion), → 1/R as R → ∞ (free streaming, |J| = λ·|∇Φ|/σt → Φ).
pub fn flux_limiter(r: f32) -> f32 {
    (2.0 + r) / (6.0 + 3.0 * r + r * r)
}

/// a/b per channel, 0 where b is 0.
fn ratio(a: DVec3, b: DVec3) -> Vec3 {
    let mut k = Vec3::ZERO;
    for c in 0..3 {
        if b[c] != 0.0 {
            k[c] = (a[c] / b[c]) as f32;
        }
    }
    k
}

/// Σ a·b per channel in f64, per fixed chunk, the chunks in order.
fn dot(a: &[Vec3], b: &[Vec3]) -> DVec3 {
    let parts: Vec<DVec3> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(a, b)| a.iter().zip(b).map(|(a, b)| (*a * *b).as_dvec3()).sum())
        .collect();
    parts.into_iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{GridTransform, BLOCK_DIM};

    /// `n` blocks per axis, voxel size `h`: density 1 in the inner `n − 2·pad` blocks per axis,
    /// 0 in the `pad` blocks around them.
    fn cube(n: i32, pad: i32, h: f64) -> SparseGrid {
        let mut blocks = Vec::new();
        for x in 0..n {
            for y in 0..n {
                for z in 0..n {
                    let inner = [x, y, z].iter().all(|&c| c >= pad && c < n - pad);
                    blocks.push((IVec3::new(x, y, z) * BLOCK_DIM, vec![if inner { 1.0 } else { 0.0 }; BLOCK_VOXELS]));
                }
            }
        }
        SparseGrid::from_blocks("density", 0.0, GridTransform::uniform(h), blocks)
    }

    /// The fluence at the voxel `ijk` of a solved tail.
    fn at(grid: &SparseGrid, tail: &DiffusionTail, ijk: IVec3) -> Vec3 {
        let mut found = None;
        let mut n = 0;
        grid.for_each_block(|o, _| {
            if o == ijk >> BLOCK_SHIFT << BLOCK_SHIFT {
                found = Some(n);
            }
            n += 1;
        });
        tail.fluence(found.unwrap(), local_index(ijk))
    }

    #[test]
    fn deep_inside_a_uniform_medium_the_fluence_is_the_source_over_absorption() {
        // Far from any edge the diffusion equation reduces to σa·Φ = S.
        let g = cube(6, 0, 0.1);
        let sigma_t = 20.0; // σt·h = 2
        let albedo = Vec3::new(0.9, 0.8, 0.5);
        let tail = DiffusionTail::solve(&g, sigma_t, albedo, &|_| Vec3::ONE);
        let phi = at(&g, &tail, IVec3::splat(24));
        let expected = Vec3::ONE / (sigma_t * (Vec3::ONE - albedo));
        assert!(((phi / expected) - Vec3::ONE).abs().max_element() < 0.01, "{phi} vs {expected}");
    }

    #[test]
    fn without_absorption_everything_leaves_through_the_vacuum() {
        // Albedo 1: the light the source puts in, Σ S·ΔV, is the light Marshak's faces let
        // out, Σ h²·Φ/(R + 2) over the faces past the grid (the solve's steps, as `solve`).
        let g = cube(2, 0, 0.1);
        let mut origins = Vec::new();
        g.for_each_block(|o, _| origins.push(o));
        let mut system = System::new(&g, &origins, 25.0, Vec3::ONE);
        let b = vec![Vec3::splat(1e-3); origins.len() * BLOCK_VOXELS];
        let mut phi = system.conjugate_gradients(&b, None, TOLERANCE);
        for _ in 0..LIMITER_ITERATIONS {
            let lambda = system.limiter(&phi);
            system.set_resistance(Some(&lambda));
            phi = system.conjugate_gradients(&b, Some(phi), TOLERANCE);
        }
        let area = 0.01f32;
        let mut out = 0.0f64;
        for (v, nb) in system.neighbours.iter().enumerate() {
            let vacuum = nb.iter().filter(|&&j| j == u32::MAX).count() as f32;
            out += (vacuum * area * phi[v].x / (system.resistance[v] + VACUUM_RESISTANCE)) as f64;
        }
        let put_in = 1e-3 * b.len() as f64;
        assert!((out / put_in - 1.0).abs() < 1e-3, "out {out}, in {put_in}");
    }

    #[test]
    fn the_limiter_runs_from_diffusion_to_free_flight() {
        assert!((flux_limiter(0.0) - 1.0 / 3.0).abs() < 1e-7);
        // |J| = λ·R·Φ tends to Φ (light flies at most at its speed) and never exceeds it.
        for r in [0.1f32, 1.0, 10.0, 1e3, 1e6] {
            assert!(flux_limiter(r) * r <= 1.0 + 1e-6, "R {r}");
        }
        assert!((flux_limiter(1e6) * 1e6 - 1.0).abs() < 1e-3);
        // Monotone: the steeper the gradient, the less the light diffuses.
        assert!(flux_limiter(0.5) < flux_limiter(0.0) && flux_limiter(5.0) < flux_limiter(0.5));
    }

    #[test]
    fn empty_voxels_around_the_smoke_do_not_short_circuit_it() {
        // A cube 16 voxels of σt·h 0.5 a side, alone and inside two blocks of empty voxels a
        // side: physically the same (vacuum is vacuum). The limited shell passes light on no
        // faster than it flies: the centre keeps its fluence within 4.2%, where plain
        // diffusion (empty voxels floored at σt·h 0.05) loses 8.2% — and a quarter of the
        // light of mantaflow64 frame 12 ×40, whose puffs are separated by thin smoke.
        let h = 0.1;
        let sigma_t = 5.0;
        let alone = cube(2, 0, h);
        let padded = cube(6, 2, h);
        let a = DiffusionTail::solve(&alone, sigma_t, Vec3::ONE, &|_| Vec3::ONE);
        let inside = |ijk: IVec3| if padded.value(ijk) > 0.0 { Vec3::ONE } else { Vec3::ZERO };
        let p = DiffusionTail::solve(&padded, sigma_t, Vec3::ONE, &inside);
        let (ca, cp) = (at(&alone, &a, IVec3::splat(8)).x, at(&padded, &p, IVec3::splat(24)).x);
        assert!((cp / ca - 1.0).abs() < 0.06, "alone {ca}, padded {cp}");
    }
}
