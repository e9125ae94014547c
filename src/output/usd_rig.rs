//! The light rig as files (`pyrolight lights --usd`): a UsdLux layer in USD's text format
//! (`.usda`) — one `SphereLight` per rig light, its position, colour and intensity time-sampled
//! per frame, `normalize` off — and a JSON file beside it with the same data in plain numbers
//! (for hosts without USD: the README's Blender script makes point lights from it). Both are
//! written atomically. Knows nothing of how the rig was built.
//!
//! UsdLux's units: a sphere light of radius r emits radiance L = intensity · 2^exposure · color
//! from its surface, so its power is π·L·4πr²; a rig light of radiant intensity I (W/sr, the
//! fire's own unit) gets L = I/(πr²) and so emits 4πI, the power of the fire it gathers.

use std::fmt::Write as _;
use std::path::Path;

use glam::Vec3;
use serde::Serialize;

use super::atomic_file::write_atomically;
use crate::error::Error;
use crate::lgh::{LightRig, RigSample};

/// What the layer records besides the rig.
#[derive(Debug, Clone)]
pub struct RigDescription {
    /// Frames per second of the shot (the layer's `timeCodesPerSecond`).
    pub fps: f32,
    /// Whether each light's intensity carries the smoke's shadowing toward the outside.
    pub shadowed: bool,
    /// The cache (or scene) the rig is of, for the layer's `doc`.
    pub source: String,
    /// Metres per world unit of the shot (the layer's `metersPerUnit`): the host's unit, 1 for
    /// Blender and Houdini.
    pub meters_per_unit: f32,
}

/// UsdLux colour (max component 1) and intensity (radiance, `normalize` off) of a light of
/// radiant intensity `i` (W/sr per channel, negative channels clamped to 0) and radius `r`:
/// π r² · intensity · color = i.
pub fn usd_color_intensity(i: Vec3, r: f32) -> (Vec3, f32) {
    let i = i.max(Vec3::ZERO);
    let m = i.max_element();
    if !(m > 0.0) {
        return (Vec3::ONE, 0.0);
    }
    (i / m, m / (std::f32::consts::PI * r * r))
}

/// The prim name of a vertex: `L_3_m2_10` for (3, −2, 10).
fn prim_name(v: glam::IVec3) -> String {
    let c = |x: i32| if x < 0 { format!("m{}", -(x as i64)) } else { x.to_string() };
    format!("L_{}_{}_{}", c(v.x), c(v.y), c(v.z))
}

/// Each frame's sample, with the frames where the light is dark held at the nearest lit
/// frame's position and colour (so interpolation between frames does not sweep it) and
/// intensity 0.
fn held(samples: &[Option<RigSample>]) -> Vec<(RigSample, bool)> {
    let lit: Vec<usize> = samples.iter().enumerate().filter_map(|(i, s)| s.map(|_| i)).collect();
    (0..samples.len())
        .map(|i| match samples[i] {
            Some(s) => (s, true),
            None => {
                let nearest = *lit.iter().min_by_key(|&&j| j.abs_diff(i)).expect("a rig light is lit in some frame");
                (samples[nearest].unwrap(), false)
            }
        })
        .collect()
}

/// A float as USD's text format reads it back: plain decimals as Rust prints them (what every
/// shot's numbers are), scientific notation from 1e15 up, where the plain form is a run of
/// digits USD parses as an integer literal that overflows.
fn usd_float(x: f32) -> String {
    if x.abs() < 1e15 {
        x.to_string()
    } else {
        format!("{x:e}")
    }
}

fn v3(v: Vec3) -> String {
    format!("({}, {}, {})", usd_float(v.x), usd_float(v.y), usd_float(v.z))
}

/// `text` as a USD string literal's contents: backslashes, quotes and control characters
/// (a newline in a file name) escaped, as USD's text format reads them.
fn usd_string(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '\\' => s.push_str("\\\\"),
            '"' => s.push_str("\\\""),
            '\n' => s.push_str("\\n"),
            '\r' => s.push_str("\\r"),
            '\t' => s.push_str("\\t"),
            c if c.is_control() => {
                let mut buf = [0u8; 4];
                for b in c.encode_utf8(&mut buf).bytes() {
                    let _ = write!(s, "\\x{b:02x}");
                }
            }
            c => s.push(c),
        }
    }
    s
}

/// Refuses a rig whose numbers 32-bit floats cannot hold (a scaled cache's intensities
/// overflow): every position, colour and intensity the layer and the JSON would carry must be
/// finite. Names the light and the frame.
pub fn check_rig_finite(rig: &LightRig) -> Result<(), Error> {
    let finite = |v: Vec3| v.is_finite();
    for light in &rig.lights {
        for (&f, sample) in rig.frames.iter().zip(&light.samples) {
            let Some(sample) = sample else { continue };
            let (c, i) = usd_color_intensity(sample.intensity, rig.radius);
            if !(finite(sample.position) && finite(sample.intensity) && finite(c) && i.is_finite()) {
                return Err(Error::Overflow(format!(
                    "light rig: light {} at frame {f} has position {}, intensity {} (UsdLux intensity {i}): beyond 32-bit floats (scale the cache down with volume.transform.scale or volume.emission.intensity); nothing was written",
                    prim_name(light.vertex),
                    v3(sample.position),
                    v3(sample.intensity),
                )));
            }
        }
    }
    if !(rig.radius.is_finite() && rig.spacing.is_finite() && rig.radius > 0.0) {
        return Err(Error::Overflow(format!(
            "light rig: radius {} and spacing {} are beyond 32-bit floats; nothing was written",
            rig.radius, rig.spacing
        )));
    }
    Ok(())
}

/// The `.usda` text of `rig`.
pub fn usda_text(rig: &LightRig, d: &RigDescription) -> String {
    let mut s = String::new();
    let (start, end) = (rig.frames.iter().min().copied().unwrap_or(0), rig.frames.iter().max().copied().unwrap_or(0));
    let _ = writeln!(s, "#usda 1.0\n(");
    let _ = writeln!(s, "    defaultPrim = \"FireRig\"");
    let _ = writeln!(
        s,
        "    doc = \"pyrolight light rig of {}: level {} of the Lighting Grid Hierarchy ({} lights, spacing {}), {}\"",
        usd_string(&d.source),
        rig.level,
        rig.lights.len(),
        usd_float(rig.spacing),
        if d.shadowed { "intensities shadowed by the smoke toward the outside" } else { "unshadowed" }
    );
    let _ = writeln!(s, "    startTimeCode = {start}\n    endTimeCode = {end}");
    let fps = usd_float(d.fps);
    let _ = writeln!(s, "    timeCodesPerSecond = {fps}\n    framesPerSecond = {fps}");
    let _ = writeln!(s, "    metersPerUnit = {}", usd_float(d.meters_per_unit));
    let _ = writeln!(s, "    upAxis = \"Z\"\n)\n");
    let _ = writeln!(s, "def Xform \"FireRig\" (\n    kind = \"assembly\"\n)\n{{");
    for light in &rig.lights {
        let samples = held(&light.samples);
        let _ = writeln!(s, "    def SphereLight \"{}\"\n    {{", prim_name(light.vertex));
        let _ = writeln!(s, "        float inputs:radius = {}", usd_float(rig.radius));
        let _ = writeln!(s, "        bool inputs:normalize = 0\n        float inputs:exposure = 0");
        let mut colors = Vec::new();
        let mut intensities = Vec::new();
        let mut positions = Vec::new();
        for (&f, (sample, lit)) in rig.frames.iter().zip(&samples) {
            let (c, i) = usd_color_intensity(sample.intensity, rig.radius);
            colors.push(format!("{f}: {}", v3(c)));
            intensities.push(format!("{f}: {}", usd_float(if *lit { i } else { 0.0 })));
            positions.push(format!("{f}: {}", v3(sample.position)));
        }
        let _ = writeln!(s, "        color3f inputs:color.timeSamples = {{ {} }}", colors.join(", "));
        let _ = writeln!(s, "        float inputs:intensity.timeSamples = {{ {} }}", intensities.join(", "));
        let _ = writeln!(s, "        double3 xformOp:translate.timeSamples = {{ {} }}", positions.join(", "));
        let _ = writeln!(s, "        uniform token[] xformOpOrder = [\"xformOp:translate\"]");
        let v = light.vertex;
        let _ = writeln!(s, "        custom int3 pyrolight:vertex = ({}, {}, {})\n    }}", v.x, v.y, v.z);
    }
    let _ = writeln!(s, "}}");
    s
}

#[derive(Serialize)]
struct JsonLight {
    name: String,
    vertex: [i32; 3],
    /// World position per frame.
    position: Vec<[f32; 3]>,
    /// Radiant intensity per frame (W/sr per RGB channel; 0 where dark).
    intensity: Vec<[f32; 3]>,
}

#[derive(Serialize)]
struct JsonRig {
    source: String,
    level: usize,
    spacing: f32,
    radius: f32,
    fps: f32,
    shadowed: bool,
    frames: Vec<i64>,
    intensity_unit: &'static str,
    lights: Vec<JsonLight>,
}

/// The JSON text of `rig`.
pub fn rig_json(rig: &LightRig, d: &RigDescription) -> String {
    let lights = rig
        .lights
        .iter()
        .map(|l| {
            let samples = held(&l.samples);
            JsonLight {
                name: prim_name(l.vertex),
                vertex: l.vertex.to_array(),
                position: samples.iter().map(|(s, _)| s.position.to_array()).collect(),
                intensity: samples
                    .iter()
                    .map(|(s, lit)| if *lit { s.intensity.max(Vec3::ZERO).to_array() } else { [0.0; 3] })
                    .collect(),
            }
        })
        .collect();
    let rig = JsonRig {
        source: d.source.clone(),
        level: rig.level,
        spacing: rig.spacing,
        radius: rig.radius,
        fps: d.fps,
        shadowed: d.shadowed,
        frames: rig.frames.clone(),
        intensity_unit: "radiant intensity, W/sr per linear RGB channel (a point light of power 4*pi*I)",
        lights,
    };
    serde_json::to_string_pretty(&rig).unwrap_or_default()
}

/// Writes the rig's `.usda` at `usd` and its JSON at `json` (each atomically).
pub fn write_light_rig(usd: &Path, json: &Path, rig: &LightRig, d: &RigDescription) -> Result<(), Error> {
    check_rig_finite(rig)?;
    let (text, data) = (usda_text(rig, d), rig_json(rig, d));
    write_atomically(usd, |p| std::fs::write(p, &text).map_err(|e| e.to_string()))?;
    write_atomically(json, |p| std::fs::write(p, &data).map_err(|e| e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn usd_units_give_the_lights_power() {
        // A sphere light's power is π·L·4πr² (Lambertian surface); L = I/(πr²) makes it 4πI.
        let (i, r) = (Vec3::new(2.0, 1.0, 0.5), 0.3);
        let (c, l) = usd_color_intensity(i, r);
        assert_eq!(c.max_element(), 1.0);
        let power = std::f32::consts::PI * l * c * 4.0 * std::f32::consts::PI * r * r;
        assert!((power - 4.0 * std::f32::consts::PI * i).abs().max_element() < 1e-5, "{power}");
        assert_eq!(usd_color_intensity(Vec3::new(-1.0, 0.0, 0.0), r).1, 0.0);
        assert_eq!(prim_name(glam::IVec3::new(3, -2, 10)), "L_3_m2_10");
    }

    #[test]
    fn strings_and_floats_are_written_as_usd_reads_them() {
        assert_eq!(usd_string("a\"b\\c\nd\te\u{1}"), "a\\\"b\\\\c\\nd\\te\\x01");
        assert_eq!(usd_float(24.0), "24");
        assert_eq!(usd_float(0.5), "0.5");
        assert_eq!(usd_float(1e30), "1e30");
        assert_eq!(usd_float(-2.5e20), "-2.5e20");
        assert_eq!("1e30".parse::<f32>().unwrap(), 1e30);
    }

    #[test]
    fn a_rig_beyond_floats_is_refused() {
        let light = |i: Vec3| crate::lgh::RigLight {
            vertex: glam::IVec3::ZERO,
            samples: vec![Some(RigSample { position: Vec3::ONE, intensity: i })],
        };
        let rig = |i: Vec3| LightRig {
            level: 1,
            spacing: 1.0,
            radius: 0.5,
            frames: vec![12],
            lights: vec![light(i)],
            total_intensity: vec![i],
        };
        check_rig_finite(&rig(Vec3::ONE)).unwrap();
        let e = check_rig_finite(&rig(Vec3::new(f32::INFINITY, 1.0, 1.0))).unwrap_err();
        assert!(matches!(e, Error::Overflow(_)) && e.to_string().contains("frame 12"), "{e}");
        // A finite intensity whose radiance overflows: I / (π r²) with r tiny.
        let mut tiny = rig(Vec3::splat(1e30));
        tiny.radius = 1e-10;
        assert!(check_rig_finite(&tiny).is_err());
    }

    #[test]
    fn dark_frames_hold_the_nearest_lit_sample() {
        let s = |x: f32| Some(RigSample { position: Vec3::splat(x), intensity: Vec3::ONE });
        let h = held(&[None, s(1.0), None, None, s(4.0)]);
        let got: Vec<(f32, bool)> = h.iter().map(|(s, lit)| (s.position.x, *lit)).collect();
        assert_eq!(got, vec![(1.0, false), (1.0, true), (1.0, false), (4.0, false), (4.0, true)]);
    }
}
