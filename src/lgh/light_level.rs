//! [`LightLevel`]: the lights of one hierarchy level and their spatial index — lights sorted
//! by brick (a cube of 4 level spacings) and a sparse brick index (memory follows the occupied
//! bricks, not the level's bounds), so a query visits only the bricks its ball overlaps: no
//! search tree, no allocation per query.

use glam::{IVec3, Vec3};

use crate::grid::{SparseIndex, SparseIndexBuilder};
use crate::lights::PointLight;

const EMPTY: u32 = u32::MAX;
/// Brick edge in level spacings.
const BRICK_SPACINGS: f32 = 4.0;

#[derive(Debug, Clone)]
pub struct LightLevel {
    level: usize,
    spacing: f32,
    lights: Vec<PointLight>,
    brick_size: f32,
    /// Inclusive brick bounds of the lights.
    brick_min: IVec3,
    brick_max: IVec3,
    /// Brick → index into `ranges`.
    bricks: SparseIndex,
    ranges: Vec<(u32, u32)>,
}

impl LightLevel {
    /// Indexes `lights` (reordered by brick, stably: the order stays deterministic).
    pub fn new(level: usize, spacing: f32, mut lights: Vec<PointLight>) -> Self {
        let brick_size = spacing * BRICK_SPACINGS;
        let brick_of = |p: Vec3| (p / brick_size).floor().as_ivec3();
        let (brick_min, brick_max) = lights
            .iter()
            .fold((IVec3::MAX, IVec3::MIN), |(lo, hi), l| (lo.min(brick_of(l.position)), hi.max(brick_of(l.position))));
        let mut keyed: Vec<(IVec3, PointLight)> = lights.drain(..).map(|l| (brick_of(l.position), l)).collect();
        keyed.sort_by_key(|(b, _)| (b.x, b.y, b.z));
        let keys: Vec<IVec3> = keyed.iter().map(|(b, _)| *b).collect();
        lights.extend(keyed.into_iter().map(|(_, l)| l));
        let mut bricks = SparseIndexBuilder::new(EMPTY);
        let mut ranges: Vec<(u32, u32)> = Vec::new();
        let mut start = 0usize;
        while start < lights.len() {
            let b = keys[start];
            let mut end = start + 1;
            while end < lights.len() && keys[end] == b {
                end += 1;
            }
            bricks.set(b, ranges.len() as u32);
            ranges.push((start as u32, end as u32));
            start = end;
        }
        LightLevel { level, spacing, lights, brick_size, brick_min, brick_max, bricks: bricks.build(), ranges }
    }

    pub fn level(&self) -> usize {
        self.level
    }
    /// Vertex spacing h_ℓ (world units).
    pub fn spacing(&self) -> f32 {
        self.spacing
    }
    pub fn lights(&self) -> &[PointLight] {
        &self.lights
    }

    /// Bytes held by the lights and the index.
    pub fn memory_bytes(&self) -> usize {
        self.lights.len() * std::mem::size_of::<PointLight>() + self.bricks.memory_bytes() + self.ranges.len() * 8
    }

    /// Calls `f(index, light, d²)` for every light with `lo² ≤ d² < hi²` of `x`, in a fixed
    /// order. `hi = ∞` visits every light.
    #[inline]
    pub fn for_each_in_shell(&self, x: Vec3, lo: f32, hi: f32, mut f: impl FnMut(usize, &PointLight, f32)) {
        let (lo2, hi2) = (lo * lo, hi * hi);
        let visit = |range: std::ops::Range<usize>, f: &mut dyn FnMut(usize, &PointLight, f32)| {
            for (i, l) in self.lights[range.clone()].iter().enumerate() {
                let d2 = (l.position - x).length_squared();
                if d2 >= lo2 && d2 < hi2 {
                    f(range.start + i, l, d2);
                }
            }
        };
        if !hi.is_finite() || self.lights.is_empty() {
            visit(0..self.lights.len(), &mut f);
            return;
        }
        let b0 = ((x - Vec3::splat(hi)) / self.brick_size).floor().as_ivec3().max(self.brick_min);
        let b1 = ((x + Vec3::splat(hi)) / self.brick_size).floor().as_ivec3().min(self.brick_max);
        for bx in b0.x..=b1.x {
            for by in b0.y..=b1.y {
                for bz in b0.z..=b1.z {
                    let e = self.bricks.get(IVec3::new(bx, by, bz));
                    if e == EMPTY {
                        continue;
                    }
                    // Skip bricks entirely outside the ball.
                    let lo_c = IVec3::new(bx, by, bz).as_vec3() * self.brick_size;
                    let nearest = x.clamp(lo_c, lo_c + Vec3::splat(self.brick_size));
                    if (nearest - x).length_squared() >= hi2 {
                        continue;
                    }
                    let (s, t) = self.ranges[e as usize];
                    visit(s as usize..t as usize, &mut f);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_query_matches_a_linear_scan() {
        let mut lights = Vec::new();
        let mut rng = crate::sampling::PixelRng::new(12345, 0, 0, 0);
        let mut rnd = || rng.next_f32();
        for _ in 0..3000 {
            lights.push(PointLight { position: Vec3::new(rnd(), rnd(), rnd()) * 3.0 - 1.0, intensity: Vec3::ONE });
        }
        let level = LightLevel::new(1, 0.1, lights.clone());
        for q in 0..50 {
            let x = Vec3::new(rnd(), rnd(), rnd()) * 4.0 - 1.5;
            let (lo, hi) = if q % 2 == 0 { (0.0, 0.45) } else { (0.2, 0.8) };
            let mut got = Vec::new();
            level.for_each_in_shell(x, lo, hi, |_, l, _| got.push(l.position.to_array()));
            let mut want: Vec<_> = lights
                .iter()
                .filter(|l| {
                    let d2 = (l.position - x).length_squared();
                    d2 >= lo * lo && d2 < hi * hi
                })
                .map(|l| l.position.to_array())
                .collect();
            got.sort_by(|a, b| a.partial_cmp(b).unwrap());
            want.sort_by(|a, b| a.partial_cmp(b).unwrap());
            assert_eq!(got, want);
        }
    }
}
