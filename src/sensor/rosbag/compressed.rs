//! image_transport's compressed images (`sensor_msgs/msg/CompressedImage`):
//! the `compressed` transport's JPEG/PNG colour and the `compressedDepth`
//! transport's PNG or RVL depth.
//!
//! The `format` strings are image_transport_plugins': `"<source encoding>;
//! <codec> compressed <encoded as>"` for colour (`"rgb8; jpeg compressed
//! bgr8"`) and `"<source encoding>; compressedDepth <png|rvl>"` for depth;
//! older publishers wrote the codec alone (`"jpeg"`).

use std::io::Cursor;

use image::{DynamicImage, ImageFormat, ImageReader, RgbImage};

use super::msg::CompressedImage;
use crate::sensor::frames::DepthReading;
use crate::sensor::DepthImage;

/// The `ConfigHeader` compressedDepth puts before the PNG or RVL data:
/// `int32 format; float depthParam[2]`, little-endian.
const DEPTH_HEADER_BYTES: usize = 12;

/// Colour encodings a `compressed` source may have (before the `;`).
const COLOR_SOURCES: [&str; 8] = ["rgb8", "bgr8", "rgba8", "bgra8", "rgb16", "bgr16", "rgba16", "bgra16"];

/// Whether a `compressedDepth` transport wrote `format`.
pub(super) fn is_compressed_depth(format: &str) -> bool {
    format.contains("compressedDepth")
}

/// Whether `format` is a `compressed` colour image (or a codec alone, as
/// older publishers wrote it), not depth or greyscale.
pub(super) fn is_compressed_color(format: &str) -> bool {
    if is_compressed_depth(format) {
        return false;
    }
    match format.split_once(';') {
        None => true,
        Some((source, _)) => COLOR_SOURCES.contains(&source.trim()),
    }
}

/// An 8-bit RGB image of a `compressed` colour message.
///
/// image_transport converts colour to `bgr8` before OpenCV's `imencode`,
/// which writes a standard JPEG/PNG: decoded here it has the true colours
/// whatever the source encoding (`rgb8; jpeg compressed bgr8` as well as
/// `bgr8; ...`). A format that names a colour source but not
/// `compressed bgr` was encoded from RGB-ordered memory, so its red and blue
/// are swapped back, as compressed_image_transport's subscriber does.
pub(super) fn color_of(image: &CompressedImage) -> Result<RgbImage, String> {
    let format = &image.format;
    if is_compressed_depth(format) {
        return Err(format!("format {format:?} is compressedDepth, not a colour image"));
    }
    let decoded = image::load_from_memory(&image.data).map_err(|e| {
        format!("CompressedImage data ({} bytes, format {format:?}) is not a JPEG or PNG image: {e}", image.data.len())
    })?;
    if !decoded.color().has_color() {
        return Err(format!(
            "CompressedImage (format {format:?}) is greyscale: the target detector needs colour (record the colour camera's topic)"
        ));
    }
    let mut rgb = decoded.to_rgb8();
    let swapped = format
        .split_once(';')
        .is_some_and(|(source, codec)| COLOR_SOURCES.contains(&source.trim()) && !codec.contains("compressed bgr"));
    if swapped {
        for p in rgb.pixels_mut() {
            p.0.swap(0, 2);
        }
    }
    Ok(rgb)
}

/// How compressedDepth stored the depth values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DepthCodec {
    Png,
    Rvl,
}

/// What the 16-bit values compressedDepth stored mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DepthValues {
    /// `16UC1`: millimetres, 0 = no return.
    Millimetres,
    /// `32FC1`: quantised inverse depth, 0 = no return.
    InverseDepth,
}

/// The source encoding and codec of a compressedDepth `format`, as
/// compressed_depth_image_transport's `decodeCompressedDepthImage` reads it:
/// no `;` is the older png-only format, `compressedDepth` without a codec
/// name is png.
fn depth_format(format: &str) -> Result<(DepthValues, DepthCodec), String> {
    let (source, codec) = match format.split_once(';') {
        None => (format, DepthCodec::Png),
        Some((source, rest)) => {
            let codec = if rest.contains("compressedDepth png") {
                DepthCodec::Png
            } else if rest.contains("compressedDepth rvl") {
                DepthCodec::Rvl
            } else if rest.contains("compressedDepth") && !rest.contains("compressedDepth ") {
                DepthCodec::Png
            } else if rest.contains("compressedDepth") {
                return Err(format!(
                    "compressedDepth format {format:?} is neither png nor rvl (republish the depth with compressedDepth's png format, or raw)"
                ));
            } else {
                return Err(format!(
                    "format {format:?} is not image_transport's compressedDepth (depth is read raw or as compressedDepth png/rvl)"
                ));
            };
            (source, codec)
        }
    };
    let values = match source.trim() {
        "16UC1" | "mono16" => DepthValues::Millimetres,
        "32FC1" => DepthValues::InverseDepth,
        other => {
            return Err(format!(
                "compressedDepth of encoding {other:?} (format {format:?}) is not 16UC1 (millimetres) or 32FC1 (metres)"
            ))
        }
    };
    Ok((values, codec))
}

/// The quantisation parameters and the codec's bytes of a compressedDepth
/// message.
fn depth_parts(image: &CompressedImage) -> Result<(f32, f32, &[u8]), String> {
    if image.data.len() <= DEPTH_HEADER_BYTES {
        return Err(format!(
            "compressedDepth data holds {} bytes: not even its {DEPTH_HEADER_BYTES}-byte header and an image",
            image.data.len()
        ));
    }
    let float_at =
        |at: usize| f32::from_le_bytes([image.data[at], image.data[at + 1], image.data[at + 2], image.data[at + 3]]);
    Ok((float_at(4), float_at(8), &image.data[DEPTH_HEADER_BYTES..]))
}

/// Width and height of an RVL image (its first two little-endian `u32`s).
fn rvl_size(data: &[u8]) -> Result<(u32, u32), String> {
    if data.len() < 8 {
        return Err(format!("compressedDepth RVL data holds {} bytes, fewer than its 8-byte size", data.len()));
    }
    let width = u32::from_le_bytes([data[0], data[1], data[2], data[3]]);
    let height = u32::from_le_bytes([data[4], data[5], data[6], data[7]]);
    // Larger than any depth camera: corrupt data, not a frame to allocate.
    if width == 0 || height == 0 || u64::from(width) * u64::from(height) > 1 << 28 {
        return Err(format!("compressedDepth RVL image claims the size {width}x{height}"));
    }
    Ok((width, height))
}

/// Width and height of a compressedDepth image, read from its PNG or RVL
/// header without decoding it.
pub(super) fn depth_size(image: &CompressedImage) -> Result<(u32, u32), String> {
    let (_, codec) = depth_format(&image.format)?;
    let (_, _, data) = depth_parts(image)?;
    match codec {
        DepthCodec::Png => ImageReader::with_format(Cursor::new(data), ImageFormat::Png)
            .into_dimensions()
            .map_err(|e| format!("compressedDepth data (format {:?}) is not a PNG image: {e}", image.format)),
        DepthCodec::Rvl => rvl_size(data),
    }
}

/// Depth in metres of a compressedDepth message, and its pixels without a
/// return.
pub(super) fn depth_of(image: &CompressedImage, no_return: &[u16]) -> Result<DepthReading, String> {
    let (values, codec) = depth_format(&image.format)?;
    let (quant_a, quant_b, data) = depth_parts(image)?;
    let (width, height, stored) = match codec {
        DepthCodec::Png => {
            let decoded = image::load_from_memory_with_format(data, ImageFormat::Png)
                .map_err(|e| format!("compressedDepth data (format {:?}) is not a PNG image: {e}", image.format))?;
            let DynamicImage::ImageLuma16(grey) = decoded else {
                return Err(format!(
                    "compressedDepth PNG (format {:?}) is {:?}, not 16-bit greyscale",
                    image.format,
                    decoded.color()
                ));
            };
            (grey.width(), grey.height(), grey.into_raw())
        }
        DepthCodec::Rvl => {
            let (width, height) = rvl_size(data)?;
            let pixels = width as usize * height as usize;
            (width, height, decode_rvl(&data[8..], pixels)?)
        }
    };
    let (w, h) = (width as usize, height as usize);
    match values {
        DepthValues::Millimetres => {
            let sentinels = crate::sensor::sentinel_pixels(&stored, no_return);
            let (depth, invalid) =
                DepthImage::from_sensor_units(w, h, &stored, 1000.0, no_return).map_err(|e| e.to_string())?;
            Ok(DepthReading { depth, invalid, sentinels })
        }
        DepthValues::InverseDepth => {
            // compressed_depth_image_transport codec.cpp
            // (decodeCompressedDepthImage): a stored value v != 0 is the depth
            // depthQuantA / (v - depthQuantB) in metres, v = 0 is no return (NaN).
            let metres =
                stored.iter().map(|&v| if v == 0 { f32::NAN } else { quant_a / (f32::from(v) - quant_b) }).collect();
            let (depth, invalid) = DepthImage::from_sensor_metres(w, h, metres).map_err(|e| e.to_string())?;
            Ok(DepthReading { depth, invalid, sentinels: 0 })
        }
    }
}

/// RVL's variable-length nibbles, read from little-endian 32-bit words
/// high nibble first (compressed_depth_image_transport rvl_codec.cpp).
struct Nibbles<'a> {
    data: &'a [u8],
    word: u32,
    left_in_word: u32,
}

impl Nibbles<'_> {
    fn nibble(&mut self) -> Option<u32> {
        if self.left_in_word == 0 {
            let (word, rest) = self.data.split_first_chunk::<4>()?;
            self.word = u32::from_le_bytes(*word);
            self.data = rest;
            self.left_in_word = 8;
        }
        let nibble = self.word >> 28;
        self.word <<= 4;
        self.left_in_word -= 1;
        Some(nibble)
    }

    /// One value: 3 bits a nibble, low bits first, the 4th bit "more follow".
    fn value(&mut self) -> Option<u32> {
        let mut value = 0u32;
        for shift in (0..32).step_by(3) {
            let nibble = self.nibble()?;
            value |= (nibble & 0x7) << shift;
            if nibble & 0x8 == 0 {
                return Some(value);
            }
        }
        None
    }
}

/// Decodes `pixels` 16-bit values of RVL (Wilson's run-length and
/// variable-length codec, as rvl_codec.cpp's `DecompressRVL`): runs of
/// zeros and of non-zeros, each non-zero a zig-zag delta to the previous one.
fn decode_rvl(data: &[u8], pixels: usize) -> Result<Vec<u16>, String> {
    let mut nibbles = Nibbles { data, word: 0, left_in_word: 0 };
    let ended = || format!("compressedDepth RVL data ends before its {pixels} pixels");
    let mut out = Vec::with_capacity(pixels);
    let mut previous: u16 = 0;
    while out.len() < pixels {
        let zeros = nibbles.value().ok_or_else(ended)? as usize;
        if zeros > pixels - out.len() {
            return Err(format!("compressedDepth RVL data holds more than its {pixels} pixels"));
        }
        out.resize(out.len() + zeros, 0);
        let nonzeros = nibbles.value().ok_or_else(ended)? as usize;
        if nonzeros > pixels - out.len() {
            return Err(format!("compressedDepth RVL data holds more than its {pixels} pixels"));
        }
        for _ in 0..nonzeros {
            let positive = nibbles.value().ok_or_else(ended)?;
            let delta = (positive >> 1) as i32 ^ -((positive & 1) as i32);
            let current = previous.wrapping_add(delta as u16);
            out.push(current);
            previous = current;
        }
    }
    Ok(out)
}
