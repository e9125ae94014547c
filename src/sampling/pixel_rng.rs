//! [`PixelRng`]: a small generator seeded per pixel and sample (SplitMix64), so that results do
//! not depend on thread count or tile order.

#[derive(Debug, Clone)]
pub struct PixelRng(u64);

impl PixelRng {
    pub fn new(seed: u64, x: u32, y: u32, sample: u32) -> Self {
        let mut r = PixelRng(seed ^ ((x as u64) << 40) ^ ((y as u64) << 16) ^ sample as u64);
        r.next_u64();
        r.0 ^= 0x9E37_79B9_7F4A_7C15u64.wrapping_mul(1 + sample as u64);
        r
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
}
