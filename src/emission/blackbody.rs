//! Blackbody colour and radiance (`../shared/design/lgh.md` §6). Pure functions plus a table
//! over Kelvin built once. Units: Planck radiance in W·m⁻²·sr⁻¹·m⁻¹; integrated "XYZ" with the
//! unscaled CIE 1931 2° functions (Y in W·m⁻²·sr⁻¹ weighted by ȳ).

use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::color_space::{xyz_to_linear, ColorSpace};
use super::cycles_blackbody::CyclesColour;

/// Stefan–Boltzmann constant (W·m⁻²·K⁻⁴), as Cycles uses it.
pub const STEFAN_BOLTZMANN: f64 = 5.670373e-8;
/// Cycles' Principled Volume blackbody scale: σ · 1e-6 / π (radiance per K⁴ per unit length).
pub const CYCLES_SCALE: f64 = STEFAN_BOLTZMANN * 1e-6 / std::f64::consts::PI;
/// Below this temperature nothing is emitted (the visible output of a 500 K body is < 1e-9 of
/// a 1500 K one's).
pub const T_MIN_KELVIN: f32 = 500.0;
const T_MAX_KELVIN: f32 = 40_000.0;
const TABLE_STEP: f32 = 10.0;

const PLANCK_H: f64 = 6.626_070_15e-34;
const LIGHT_C: f64 = 2.997_924_58e8;
const BOLTZMANN_K: f64 = 1.380_649e-23;

/// Planck's law: spectral radiance of a blackbody, W·m⁻²·sr⁻¹ per metre of wavelength.
pub fn planck_radiance(lambda_m: f64, kelvin: f64) -> f64 {
    let a = 2.0 * PLANCK_H * LIGHT_C * LIGHT_C / lambda_m.powi(5);
    let x = PLANCK_H * LIGHT_C / (lambda_m * BOLTZMANN_K * kelvin);
    a / x.exp_m1()
}

/// CIE 1931 2° colour-matching functions at `lambda_nm`, by the multi-lobe Gaussian fit of
/// Wyman, Sloan & Shirley (JCGT 2(2), 2013).
pub fn cie_xyz_bar(lambda_nm: f64) -> [f64; 3] {
    let g = |mu: f64, s1: f64, s2: f64| {
        let t = (lambda_nm - mu) / if lambda_nm < mu { s1 } else { s2 };
        (-0.5 * t * t).exp()
    };
    [
        1.056 * g(599.8, 37.9, 31.0) + 0.362 * g(442.0, 16.0, 26.7) - 0.065 * g(501.1, 20.4, 26.2),
        0.821 * g(568.8, 46.9, 40.5) + 0.286 * g(530.9, 16.3, 31.1),
        1.217 * g(437.0, 11.8, 36.0) + 0.681 * g(459.0, 26.0, 13.8),
    ]
}

/// XYZ of a blackbody: Planck's law integrated against the CIE functions, 360–830 nm, 1 nm.
pub fn planck_xyz(kelvin: f64) -> [f64; 3] {
    planck_xyz_with(&cie_table(), kelvin)
}

fn cie_table() -> Vec<(f64, [f64; 3])> {
    (360..=830).map(|nm| (nm as f64, cie_xyz_bar(nm as f64))).collect()
}

fn planck_xyz_with(cie: &[(f64, [f64; 3])], kelvin: f64) -> [f64; 3] {
    let mut xyz = [0.0; 3];
    for &(l, c) in cie {
        let b = planck_radiance(l * 1e-9, kelvin) * 1e-9; // per nm
        for k in 0..3 {
            xyz[k] += b * c[k];
        }
    }
    xyz
}

/// The Planckian locus chromaticity by the cubic fit of Kim et al. (2002), 1667–25000 K: an
/// independent check of [`planck_xyz`].
pub fn planckian_locus_xy(t: f64) -> (f64, f64) {
    let x = if t <= 4000.0 {
        -0.2661239e9 / t.powi(3) - 0.2343589e6 / t.powi(2) + 0.8776956e3 / t + 0.179910
    } else {
        -3.0258469e9 / t.powi(3) + 2.1070379e6 / t.powi(2) + 0.2226347e3 / t + 0.240390
    };
    let y = if t <= 2222.0 {
        -1.1063814 * x.powi(3) - 1.34811020 * x.powi(2) + 2.18555832 * x - 0.20219683
    } else if t <= 4000.0 {
        -0.9549476 * x.powi(3) - 1.37418593 * x.powi(2) + 2.09137015 * x - 0.16748867
    } else {
        3.0817580 * x.powi(3) - 5.87338670 * x.powi(2) + 3.75112997 * x - 0.37001483
    };
    (x, y)
}

/// How Kelvin becomes radiance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BlackbodyMode {
    /// Physical Planck radiance (W·m⁻²·sr⁻¹, ȳ-weighted) in linear RGB.
    Planck,
    /// Blender Cycles' Principled Volume: 5.670373e-8 · 1e-6/π · T⁴ × Cycles' own blackbody
    /// colour (measured from Blender 3.4; unit luminance, held constant below 800 K and above
    /// 12 000 K, some channels slightly negative below ~1900 K as in Cycles).
    #[default]
    Cycles,
    /// Unit-luminance blackbody colour (Arnold/USD style); scale with the intensity setting.
    Normalized,
}

/// Blackbody radiance by table: for `planck` and `normalized`, the unit-luminance Planck colour
/// and ln(luminance) every 10 K; for `cycles`, Cycles' measured colour ([`CyclesColour`]).
#[derive(Debug, Clone)]
pub struct Blackbody {
    mode: BlackbodyMode,
    colour: Vec<Vec3>,
    ln_luminance: Vec<f32>,
    cycles: Option<CyclesColour>,
}

impl Blackbody {
    pub fn new(mode: BlackbodyMode, space: ColorSpace) -> Self {
        if mode == BlackbodyMode::Cycles {
            let cycles = Some(CyclesColour::new(space));
            return Blackbody { mode, colour: Vec::new(), ln_luminance: Vec::new(), cycles };
        }
        let n = ((T_MAX_KELVIN - T_MIN_KELVIN) / TABLE_STEP) as usize + 1;
        let w = space.luminance_weights();
        let cie = cie_table();
        let entries: Vec<(Vec3, f32)> = (0..n)
            .into_par_iter()
            .map(|i| {
                let t = (T_MIN_KELVIN + i as f32 * TABLE_STEP) as f64;
                let xyz = planck_xyz_with(&cie, t);
                let rgb = xyz_to_linear(xyz, space);
                (rgb / w.dot(rgb), xyz[1].ln() as f32)
            })
            .collect();
        let (colour, ln_luminance) = entries.into_iter().unzip();
        Blackbody { mode, colour, ln_luminance, cycles: None }
    }

    /// Linear RGB radiance (per unit length for the emission coefficient) at `kelvin`; zero
    /// below [`T_MIN_KELVIN`]; above it `planck` and `normalized` hold the colour of 40 000 K
    /// and `cycles` Cycles' colour of 12 000 K.
    #[inline]
    pub fn radiance(&self, kelvin: f32) -> Vec3 {
        if !(kelvin >= T_MIN_KELVIN) {
            return Vec3::ZERO;
        }
        if let Some(c) = &self.cycles {
            return c.colour(kelvin) * (CYCLES_SCALE * (kelvin as f64).powi(4)) as f32;
        }
        let u = ((kelvin.min(T_MAX_KELVIN) - T_MIN_KELVIN) / TABLE_STEP).min((self.colour.len() - 1) as f32);
        let i = (u as usize).min(self.colour.len() - 2);
        let f = u - i as f32;
        let c = self.colour[i].lerp(self.colour[i + 1], f);
        match self.mode {
            BlackbodyMode::Normalized => c,
            BlackbodyMode::Cycles => unreachable!("cycles colours come from CyclesColour"),
            BlackbodyMode::Planck => {
                let ln_y = self.ln_luminance[i] + (self.ln_luminance[i + 1] - self.ln_luminance[i]) * f;
                c * ln_y.exp()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn xy(xyz: [f64; 3]) -> (f64, f64) {
        let s = xyz[0] + xyz[1] + xyz[2];
        (xyz[0] / s, xyz[1] / s)
    }

    #[test]
    fn planck_6500k_lies_on_the_planckian_locus() {
        // lgh.md §6 "physically based Planck radiance (CIE 1931 integrated)": 6500 K within 0.002.
        let (x, y) = xy(planck_xyz(6500.0));
        let (lx, ly) = planckian_locus_xy(6500.0);
        assert!((x - lx).abs() < 0.002 && (y - ly).abs() < 0.002, "({x}, {y}) vs ({lx}, {ly})");
        assert!((lx - 0.3135).abs() < 5e-4 && (ly - 0.3237).abs() < 5e-4);
        for t in [2000.0, 3000.0, 10000.0] {
            let (x, y) = xy(planck_xyz(t));
            let (lx, ly) = planckian_locus_xy(t);
            assert!((x - lx).abs() < 0.003 && (y - ly).abs() < 0.003, "{t} K: ({x}, {y}) vs ({lx}, {ly})");
        }
    }

    #[test]
    fn planck_integral_matches_stefan_boltzmann_scale() {
        // Total radiance σT⁴/π; the visible ȳ-weighted part is a fixed fraction at a given T.
        let t = 5800.0;
        let total: f64 = (10..100_000).map(|nm| planck_radiance(nm as f64 * 1e-9, t) * 1e-9).sum();
        let expect = STEFAN_BOLTZMANN * t.powi(4) / std::f64::consts::PI;
        assert!((total / expect - 1.0).abs() < 1e-3, "{total} vs {expect}");
    }

    #[test]
    fn cycles_3000k_luminance_is_1_462() {
        // Cycles Principled Volume: σ · 1e-6/π · T⁴ with a unit-luminance colour.
        let bb = Blackbody::new(BlackbodyMode::Cycles, ColorSpace::Rec709);
        let y = ColorSpace::Rec709.luminance_weights().dot(bb.radiance(3000.0));
        assert!((y / 1.462 - 1.0).abs() < 0.005, "{y}");
        let n = Blackbody::new(BlackbodyMode::Normalized, ColorSpace::Acescg);
        let yn = ColorSpace::Acescg.luminance_weights().dot(n.radiance(1800.0));
        assert!((yn - 1.0).abs() < 1e-4);
    }

    #[test]
    fn colours_are_finite_non_negative_and_warm_to_cool() {
        for mode in [BlackbodyMode::Planck, BlackbodyMode::Cycles, BlackbodyMode::Normalized] {
            for space in [ColorSpace::Rec709, ColorSpace::Acescg] {
                let bb = Blackbody::new(mode, space);
                let w = space.luminance_weights();
                for t in [f32::NAN, -5.0, 0.0, 499.0, 500.0, 800.0, 1234.5, 1500.0, 3000.0, 6500.0, 39999.0, 1e6] {
                    let c = bb.radiance(t);
                    // Cycles' colour has slightly negative channels when cool (as Cycles does);
                    // its luminance is never negative.
                    let non_negative =
                        if mode == BlackbodyMode::Cycles { w.dot(c) >= 0.0 } else { c.min_element() >= 0.0 };
                    assert!(c.is_finite() && non_negative, "{mode:?} {space:?} {t}: {c}");
                }
                assert_eq!(bb.radiance(400.0), Vec3::ZERO);
                let warm = bb.radiance(1500.0);
                let cool = bb.radiance(12000.0);
                // Warm is redder and less blue, per unit luminance (Cycles' blue is < 0 at 1500 K).
                assert!(warm.x / w.dot(warm) > cool.x / w.dot(cool) && warm.z / w.dot(warm) < cool.z / w.dot(cool));
            }
        }
    }

    #[test]
    fn planck_table_interpolates_the_integral() {
        let bb = Blackbody::new(BlackbodyMode::Planck, ColorSpace::Rec709);
        for t in [1234.5f32, 1777.0, 2999.9] {
            let exact = xyz_to_linear(planck_xyz(t as f64), ColorSpace::Rec709);
            let got = bb.radiance(t);
            assert!(((got - exact).length() / exact.length()) < 2e-3, "{t}: {got} vs {exact}");
        }
    }
}
