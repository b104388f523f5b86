//! Compressed images as image_transport carries them (`sensor_msgs/CompressedImage` on
//! `<base>/compressed`): the format string parsed, JPEG and PNG decoded to packed rgb8
//! (zune-jpeg, png), and encoded (jpeg-encoder, png) for `m2v bag from-jigsaws
//! --compress`. Sans-io: bytes in, bytes out. A header is read without decoding
//! ([`peek_size`]), so a node can check and pair images, and apply its rate gate,
//! before it pays for a decode.
//!
//! ```
//! use m2v_data::codec::{Codec, Compress, decode_rgb8, peek_size};
//! let rgb: Vec<u8> = (0..16 * 8 * 3).map(|i| (i % 251) as u8).collect();
//! let jpeg = Compress::Jpeg { quality: 90 }.encode(&rgb, 16, 8)?;
//! let codec = Codec::from_format("rgb8; jpeg compressed bgr8")?;
//! assert_eq!(codec, Codec::Jpeg);
//! assert_eq!(peek_size(codec, &jpeg)?, (16, 8));
//! let (back, size) = decode_rgb8(codec, &jpeg, 4096)?;
//! assert_eq!((back.len(), size), (rgb.len(), (16, 8)));
//! // PNG is lossless
//! let png = Compress::Png.encode(&rgb, 16, 8)?;
//! assert_eq!(decode_rgb8(Codec::Png, &png, 4096)?.0, rgb);
//! # Ok::<(), m2v_data::DataError>(())
//! ```

use crate::DataError;

/// A codec of image_transport's `compressed` plugin that the suite decodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Codec {
    /// JPEG (baseline or progressive; colour or grey).
    Jpeg,
    /// PNG (8 or 16 bit; grey, rgb, with or without alpha, palette).
    Png,
}

impl Codec {
    /// The codec's name in a format string.
    pub fn name(self) -> &'static str {
        match self {
            Self::Jpeg => "jpeg",
            Self::Png => "png",
        }
    }

    /// The codec of a `CompressedImage.format`: `jpeg`, `png`, or image_transport's
    /// `ORIG_PIXFMT; CODEC compressed [PIXFMT]` (e.g. `rgb8; jpeg compressed bgr8`). An
    /// empty format is JPEG, as image_transport reads it. Depth (`compressedDepth`),
    /// theora, tiff and anything else are [`DataError::ImageFormat`].
    pub fn from_format(format: &str) -> Result<Self, DataError> {
        let unknown = || DataError::ImageFormat {
            format: format.to_owned(),
        };
        let f = format.trim();
        let codec = match f.split_once(';') {
            None => f,
            Some((_, rest)) => {
                let mut words = rest.split_whitespace();
                let codec = words.next().unwrap_or("");
                if words.next() != Some("compressed") {
                    return Err(unknown());
                }
                codec
            }
        };
        match codec.to_ascii_lowercase().as_str() {
            "" | "jpeg" | "jpg" => Ok(Self::Jpeg),
            "png" => Ok(Self::Png),
            _ => Err(unknown()),
        }
    }
}

/// How `m2v bag from-jigsaws --compress` writes the camera images: `jpeg`,
/// `jpeg:QUALITY` (1-100, default 90, as image_transport's `jpeg_quality` is 95 and
/// most camera drivers use 80-95) or `png`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compress {
    /// Lossy JPEG at a quality.
    Jpeg {
        /// 1-100.
        quality: u8,
    },
    /// Lossless PNG.
    Png,
}

impl std::str::FromStr for Compress {
    type Err = DataError;

    fn from_str(s: &str) -> Result<Self, DataError> {
        match s.split_once(':') {
            None if s == "jpeg" => Ok(Self::Jpeg { quality: 90 }),
            None if s == "png" => Ok(Self::Png),
            Some(("jpeg", q)) => match q.parse::<u8>() {
                Ok(quality @ 1..=100) => Ok(Self::Jpeg { quality }),
                _ => Err(DataError::Codec {
                    codec: "jpeg",
                    detail: format!("quality {q:?}: expected 1 to 100"),
                }),
            },
            _ => Err(DataError::Codec {
                codec: "image",
                detail: format!("{s:?}: expected jpeg, jpeg:QUALITY (1-100) or png"),
            }),
        }
    }
}

impl Compress {
    /// The codec.
    pub fn codec(self) -> Codec {
        match self {
            Self::Jpeg { .. } => Codec::Jpeg,
            Self::Png => Codec::Png,
        }
    }

    /// The `format` string image_transport writes for an rgb8 source.
    pub fn format_string(self) -> &'static str {
        match self {
            Self::Jpeg { .. } => "rgb8; jpeg compressed bgr8",
            Self::Png => "rgb8; png compressed bgr8",
        }
    }

    /// Encodes a packed rgb8 image.
    pub fn encode(self, rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, DataError> {
        let err = |detail: String| DataError::Codec {
            codec: self.codec().name(),
            detail,
        };
        if u64::from(width) * u64::from(height) * 3 != rgb.len() as u64 {
            return Err(err(format!(
                "{width}x{height} rgb8 is {} bytes, got {}",
                u64::from(width) * u64::from(height) * 3,
                rgb.len()
            )));
        }
        let mut out = Vec::new();
        match self {
            Self::Jpeg { quality } => {
                let (w, h) = (
                    u16::try_from(width).map_err(|_| err(format!("width {width} > 65535")))?,
                    u16::try_from(height).map_err(|_| err(format!("height {height} > 65535")))?,
                );
                jpeg_encoder::Encoder::new(&mut out, quality)
                    .encode(rgb, w, h, jpeg_encoder::ColorType::Rgb)
                    .map_err(|e| err(e.to_string()))?;
            }
            Self::Png => {
                let mut enc = png::Encoder::new(&mut out, width, height);
                enc.set_color(png::ColorType::Rgb);
                enc.set_depth(png::BitDepth::Eight);
                enc.set_compression(png::Compression::Fast);
                let mut w = enc.write_header().map_err(|e| err(e.to_string()))?;
                w.write_image_data(rgb).map_err(|e| err(e.to_string()))?;
                w.finish().map_err(|e| err(e.to_string()))?;
            }
        }
        Ok(out)
    }
}

fn corrupt(codec: Codec, detail: impl std::fmt::Display) -> DataError {
    DataError::Codec {
        codec: codec.name(),
        detail: detail.to_string(),
    }
}

fn check_magic(codec: Codec, data: &[u8]) -> Result<(), DataError> {
    let magic: &[u8] = match codec {
        Codec::Jpeg => &[0xFF, 0xD8],
        Codec::Png => &[0x89, b'P', b'N', b'G'],
    };
    if data.starts_with(magic) {
        Ok(())
    } else {
        let head: Vec<String> = data.iter().take(4).map(|b| format!("{b:02x}")).collect();
        Err(corrupt(
            codec,
            format!(
                "{} bytes starting [{}]: not a {} stream",
                data.len(),
                head.join(" "),
                codec.name()
            ),
        ))
    }
}

/// The (width, height) in the header, read without decoding the pixels.
pub fn peek_size(codec: Codec, data: &[u8]) -> Result<(u32, u32), DataError> {
    check_magic(codec, data)?;
    match codec {
        Codec::Jpeg => {
            let mut d =
                zune_jpeg::JpegDecoder::new(zune_jpeg::zune_core::bytestream::ZCursor::new(data));
            d.decode_headers().map_err(|e| corrupt(codec, e))?;
            let (w, h) = d
                .dimensions()
                .ok_or_else(|| corrupt(codec, "no frame header"))?;
            Ok((w as u32, h as u32))
        }
        Codec::Png => {
            // IHDR is the first chunk: width and height at bytes 16..24
            let field = |at: usize| {
                data.get(at..at + 4)
                    .map(|b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
            };
            if data.get(12..16) != Some(b"IHDR".as_slice()) {
                return Err(corrupt(codec, "no IHDR chunk first"));
            }
            match (field(16), field(20)) {
                (Some(w), Some(h)) => Ok((w, h)),
                _ => Err(corrupt(codec, "truncated IHDR")),
            }
        }
    }
}

/// Decodes to packed rgb8 (grey replicated, alpha dropped, 16 bit reduced to 8);
/// refuses an image with a side over `max_side` before allocating it. Strict: a
/// truncated or corrupt stream is an error, not a grey-filled image.
pub fn decode_rgb8(
    codec: Codec,
    data: &[u8],
    max_side: u32,
) -> Result<(Vec<u8>, (u32, u32)), DataError> {
    let (w, h) = peek_size(codec, data)?;
    if w == 0 || h == 0 || w > max_side || h > max_side {
        return Err(corrupt(
            codec,
            format!("{w}x{h}: outside 1..={max_side} per side"),
        ));
    }
    let rgb = match codec {
        Codec::Jpeg => {
            let opts = zune_jpeg::zune_core::options::DecoderOptions::default()
                .set_strict_mode(true)
                .set_max_width(max_side as usize)
                .set_max_height(max_side as usize)
                .jpeg_set_out_colorspace(zune_jpeg::zune_core::colorspace::ColorSpace::RGB);
            let mut d = zune_jpeg::JpegDecoder::new_with_options(
                zune_jpeg::zune_core::bytestream::ZCursor::new(data),
                opts,
            );
            d.decode().map_err(|e| corrupt(codec, e))?
        }
        Codec::Png => decode_png(data).map_err(|e| corrupt(codec, e))?,
    };
    let want = w as usize * h as usize * 3;
    if rgb.len() != want {
        return Err(corrupt(
            codec,
            format!("decoded {} bytes, expected {w}x{h}x3 = {want}", rgb.len()),
        ));
    }
    Ok((rgb, (w, h)))
}

fn decode_png(data: &[u8]) -> Result<Vec<u8>, String> {
    let mut dec = png::Decoder::new(std::io::Cursor::new(data));
    dec.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = dec.read_info().map_err(|e| e.to_string())?;
    let len = reader
        .output_buffer_size()
        .ok_or_else(|| "image too large".to_owned())?;
    let mut buf = vec![0u8; len];
    let info = reader.next_frame(&mut buf).map_err(|e| e.to_string())?;
    buf.truncate(info.buffer_size());
    let px = (info.width as usize) * (info.height as usize);
    let rgb = match info.color_type {
        png::ColorType::Rgb => buf,
        png::ColorType::Rgba => buf
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
        png::ColorType::Grayscale => buf.iter().flat_map(|&v| [v, v, v]).collect(),
        png::ColorType::GrayscaleAlpha => buf.chunks_exact(2).flat_map(|p| [p[0]; 3]).collect(),
        png::ColorType::Indexed => return Err("palette not expanded".into()),
    };
    if rgb.len() != px * 3 {
        return Err(format!("{} bytes for {px} pixels", rgb.len()));
    }
    Ok(rgb)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient(w: u32, h: u32) -> Vec<u8> {
        (0..h)
            .flat_map(|y| (0..w).flat_map(move |x| [(x * 7) as u8, (y * 5) as u8, 128]))
            .collect()
    }

    #[test]
    fn format_strings_of_image_transport_are_read() {
        for (f, c) in [
            ("jpeg", Codec::Jpeg),
            ("", Codec::Jpeg),
            ("rgb8; jpeg compressed bgr8", Codec::Jpeg),
            ("mono8; jpeg compressed ", Codec::Jpeg),
            ("bgr8; png compressed bgr8", Codec::Png),
            ("png", Codec::Png),
        ] {
            assert_eq!(Codec::from_format(f).ok(), Some(c), "{f:?}");
        }
        for f in [
            "16UC1; compressedDepth png",
            "theora",
            "tiff",
            "rgb8; tiff compressed",
        ] {
            let e = Codec::from_format(f).map(|_| ()).unwrap_err().to_string();
            assert!(e.contains(f), "{e}");
        }
        assert!(matches!(
            "jpeg:75".parse(),
            Ok(Compress::Jpeg { quality: 75 })
        ));
        assert!("jpeg:0".parse::<Compress>().is_err());
        assert!("webp".parse::<Compress>().is_err());
    }

    #[test]
    fn truncated_and_foreign_streams_are_errors() {
        let rgb = gradient(64, 48);
        for c in [Compress::Jpeg { quality: 85 }, Compress::Png] {
            let data = c.encode(&rgb, 64, 48).unwrap();
            assert_eq!(peek_size(c.codec(), &data).unwrap(), (64, 48));
            let cut = &data[..data.len() / 2];
            assert!(
                decode_rgb8(c.codec(), cut, 4096).is_err(),
                "{c:?} truncated"
            );
            assert!(decode_rgb8(c.codec(), &data[..10], 4096).is_err());
            assert!(decode_rgb8(c.codec(), &[], 4096).is_err());
            let small = decode_rgb8(c.codec(), &data, 32).unwrap_err().to_string();
            assert!(small.contains("outside"), "{small}");
        }
        let png = Compress::Png.encode(&rgb, 64, 48).unwrap();
        let e = decode_rgb8(Codec::Jpeg, &png, 4096)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a jpeg stream"), "{e}");
        // random bytes after a JPEG start-of-image marker (JPEG has no checksum: damage
        // inside the entropy-coded body can decode to wrong pixels; damage to its headers
        // or a cut stream is caught)
        let mut junk = vec![0xFF, 0xD8];
        junk.extend((0..4000u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8));
        assert!(decode_rgb8(Codec::Jpeg, &junk, 4096).is_err());
    }

    #[test]
    fn jpeg_round_trip_is_close_and_png_exact() {
        let rgb = gradient(64, 48);
        let j = Compress::Jpeg { quality: 95 }.encode(&rgb, 64, 48).unwrap();
        let (back, _) = decode_rgb8(Codec::Jpeg, &j, 4096).unwrap();
        let mean: f64 = rgb
            .iter()
            .zip(&back)
            .map(|(a, b)| (f64::from(*a) - f64::from(*b)).abs())
            .sum::<f64>()
            / rgb.len() as f64;
        assert!(mean < 3.0, "mean abs error {mean}");
        let p = Compress::Png.encode(&rgb, 64, 48).unwrap();
        assert_eq!(decode_rgb8(Codec::Png, &p, 4096).unwrap().0, rgb);
    }
}
