//! The production EXR: one part with channels R, G, B, A (beauty, half by default), the AOVs
//! `emission.{R,G,B}`, `scattering.{R,G,B}` (single), `multiple_scattering.{R,G,B}` (same precision) and `Z` (float, camera distance at
//! which the transmittance falls below ½; +∞ where it never does), with `output.motion_vectors`
//! `motion.u`/`motion.v` (screen motion in pixels per frame, Nuke's convention), with surfaces
//! `surface.{R,G,B}`, `fire_light.{R,G,B}`, `shadow_catcher.{R,G,B}`, plus metadata attributes,
//! the camera's `worldToCamera` and `worldToNDC`, and `chromaticities`. Writes the file it is given: callers stage it through an
//! [`AtomicFile`](super::AtomicFile).

use std::path::Path;

use exr::meta::attribute::Chromaticities;
use exr::prelude::{
    f16, AnyChannel, AnyChannels, AttributeValue, Blocks, Compression, Encoding, FlatSamples, Image, ImageAttributes,
    IntegerBounds, Layer, LayerAttributes, LineOrder, SmallVec, Text, Vec2, WritableImage,
};

use crate::error::Error;
use crate::scene::ExrCompression;

/// The OpenEXR compression `output.compression` names.
fn exr_compression(c: ExrCompression) -> Compression {
    match c {
        ExrCompression::None => Compression::Uncompressed,
        ExrCompression::Rle => Compression::RLE,
        ExrCompression::Zips => Compression::ZIP1,
        ExrCompression::Zip => Compression::ZIP16,
        ExrCompression::Piz => Compression::PIZ,
        ExrCompression::Pxr24 => Compression::PXR24,
    }
}

/// What goes into the header besides the pixels.
#[derive(Debug, Clone)]
pub struct ExrMetadata {
    /// (x, y) chromaticities of red, green, blue and white.
    pub chromaticities: [[f32; 2]; 4],
    pub pixel_aspect: f32,
    /// Text attributes, written as `pyrolight/<key>`.
    pub text: Vec<(String, String)>,
    /// The standard camera attributes `worldToCamera` and `worldToNDC`: 16 numbers each in
    /// Imath's row-vector layout (row-major of the transposed column-vector matrix).
    pub camera: Option<([f32; 16], [f32; 16])>,
}

/// AOV planes: emission RGB, single scattering RGB, multiple scattering RGB, depth.
pub type AovPlanes<'a> = (&'a [[f32; 3]], &'a [[f32; 3]], &'a [[f32; 3]], &'a [f32]);

/// The planes of an image to write (row-major, top row first).
pub struct ExrPlanes<'a> {
    pub width: usize,
    pub height: usize,
    pub beauty: &'a [[f32; 4]],
    pub aovs: Option<AovPlanes<'a>>,
    /// `motion.u`, `motion.v` (pixels per frame; same precision as the colour).
    pub motion: Option<&'a [[f32; 2]]>,
    /// The surfaces' `surface`, `fire_light` and `shadow_catcher` RGB planes.
    pub surfaces: Option<&'a crate::render::SurfacePlanes>,
}

pub fn write_exr(
    path: &Path,
    planes: ExrPlanes<'_>,
    half: bool,
    compression: ExrCompression,
    meta: &ExrMetadata,
) -> Result<(), Error> {
    let n = planes.width * planes.height;
    let plane = |name: &str, f: &dyn Fn(usize) -> f32| -> AnyChannel<FlatSamples> {
        let samples = if half {
            FlatSamples::F16((0..n).map(|i| f16::from_f32(f(i))).collect())
        } else {
            FlatSamples::F32((0..n).map(f).collect())
        };
        AnyChannel::new(name, samples)
    };
    let b = planes.beauty;
    let mut channels: Vec<AnyChannel<FlatSamples>> =
        vec![plane("R", &|i| b[i][0]), plane("G", &|i| b[i][1]), plane("B", &|i| b[i][2]), plane("A", &|i| b[i][3])];
    if let Some((emission, scattering, multiple, depth)) = planes.aovs {
        for (k, c) in ["R", "G", "B"].iter().enumerate() {
            channels.push(plane(&format!("emission.{c}"), &|i| emission[i][k]));
            channels.push(plane(&format!("scattering.{c}"), &|i| scattering[i][k]));
            channels.push(plane(&format!("multiple_scattering.{c}"), &|i| multiple[i][k]));
        }
        channels.push(AnyChannel::new("Z", FlatSamples::F32(depth.to_vec())));
    }
    if let Some(motion) = planes.motion {
        channels.push(plane("motion.u", &|i| motion[i][0]));
        channels.push(plane("motion.v", &|i| motion[i][1]));
    }
    if let Some(s) = planes.surfaces {
        for (k, c) in ["R", "G", "B"].iter().enumerate() {
            channels.push(plane(&format!("surface.{c}"), &|i| s.surface[i][k]));
            channels.push(plane(&format!("fire_light.{c}"), &|i| s.fire_light[i][k]));
            channels.push(plane(&format!("shadow_catcher.{c}"), &|i| s.shadow_catcher[i][k]));
        }
    }
    let encoding = Encoding {
        compression: exr_compression(compression),
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let mut layer_attributes = LayerAttributes::default();
    if let Some((to_camera, to_ndc)) = meta.camera {
        layer_attributes.world_to_camera = Some(to_camera);
        layer_attributes.world_to_normalized_device = Some(to_ndc);
    }
    let layer = Layer::new(
        (planes.width, planes.height),
        layer_attributes,
        encoding,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    let mut attributes = ImageAttributes::new(IntegerBounds::from_dimensions((planes.width, planes.height)));
    attributes.pixel_aspect = meta.pixel_aspect;
    let [r, g, bl, w] = meta.chromaticities;
    attributes.chromaticities = Some(Chromaticities {
        red: Vec2(r[0], r[1]),
        green: Vec2(g[0], g[1]),
        blue: Vec2(bl[0], bl[1]),
        white: Vec2(w[0], w[1]),
    });
    for (k, v) in &meta.text {
        attributes
            .other
            .insert(Text::from(format!("pyrolight/{k}").as_str()), AttributeValue::Text(Text::from(v.as_str())));
    }
    let image = Image::new(attributes, layer);
    image.write().to_file(path).map_err(|e| Error::Output { path: path.display().to_string(), detail: e.to_string() })
}
