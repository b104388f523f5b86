//! The one image resize of the project: an area-average (box filter) resampler of
//! packed rgb8 frames, [`fast_image_resize`]'s SIMD box convolution. Frame caches,
//! `m2v predict` on bags and the embedder node all resize with it, so a frame reaches
//! the network with the same pixels whichever way it came (a video decoded by ffmpeg
//! at its native size, a ROS image message, or a decoded JPEG). The hand-written
//! resampler of cache formats 1-3 stays as [`resize_rgb8_reference`], the baseline
//! `m2v data image-bench` measures against.
//!
//! ```
//! use m2v_data::image::resize_rgb8;
//! // a 4x2 image of two colours, halved: each output pixel averages a 2x2 block
//! let src: Vec<u8> = [[0, 0, 0], [0, 0, 0], [200, 100, 50], [200, 100, 50]].concat().repeat(2);
//! assert_eq!(resize_rgb8(&src, 4, 2, 2, 1)?, vec![0, 0, 0, 200, 100, 50]);
//! # Ok::<(), String>(())
//! ```

/// For each output index, the (source index, weight) pairs of its box, weights summing to 1.
fn taps(src: usize, dst: usize) -> Vec<Vec<(usize, f32)>> {
    let scale = src as f64 / dst as f64;
    (0..dst)
        .map(|o| {
            let (lo, hi) = (o as f64 * scale, (o + 1) as f64 * scale);
            let mut v = Vec::new();
            let mut i = lo.floor() as usize;
            while (i as f64) < hi && i < src {
                let w = (hi.min(i as f64 + 1.0) - lo.max(i as f64)) / scale;
                if w > 1e-12 {
                    v.push((i, w as f32));
                }
                i += 1;
            }
            v
        })
        .collect()
}

fn check_sizes(src: &[u8], sw: u32, sh: u32, dw: u32, dh: u32) -> Result<(), String> {
    if sw == 0 || sh == 0 || dw == 0 || dh == 0 {
        return Err(format!("cannot resize {sw}x{sh} to {dw}x{dh}: zero size"));
    }
    let want = u64::from(sw) * u64::from(sh) * 3;
    if src.len() as u64 != want {
        return Err(format!(
            "a {sw}x{sh} rgb8 frame has {want} bytes, got {}",
            src.len()
        ));
    }
    Ok(())
}

thread_local! {
    static RESIZER: std::cell::RefCell<fast_image_resize::Resizer> =
        std::cell::RefCell::new(fast_image_resize::Resizer::new());
}

/// Resizes a packed rgb8 frame `sw x sh` to `dw x dh` by area averaging (a box filter
/// as wide as the scale, SIMD). The same size returns a copy.
pub fn resize_rgb8(src: &[u8], sw: u32, sh: u32, dw: u32, dh: u32) -> Result<Vec<u8>, String> {
    use fast_image_resize::{FilterType, PixelType, ResizeAlg, ResizeOptions, images};
    check_sizes(src, sw, sh, dw, dh)?;
    if (sw, sh) == (dw, dh) {
        return Ok(src.to_vec());
    }
    let from = images::ImageRef::new(sw, sh, src, PixelType::U8x3).map_err(|e| e.to_string())?;
    let mut to = images::Image::new(dw, dh, PixelType::U8x3);
    let opts = ResizeOptions::new().resize_alg(ResizeAlg::Convolution(FilterType::Box));
    RESIZER
        .with_borrow_mut(|r| r.resize(&from, &mut to, &opts))
        .map_err(|e| e.to_string())?;
    Ok(to.into_vec())
}

/// The hand-written area average of cache formats 1-3 (rounded to nearest): the
/// baseline of `m2v data image-bench`. Not used by the pipeline.
pub fn resize_rgb8_reference(
    src: &[u8],
    sw: u32,
    sh: u32,
    dw: u32,
    dh: u32,
) -> Result<Vec<u8>, String> {
    check_sizes(src, sw, sh, dw, dh)?;
    let (sw, sh, dw, dh) = (sw as usize, sh as usize, dw as usize, dh as usize);
    if (sw, sh) == (dw, dh) {
        return Ok(src.to_vec());
    }
    let (tx, ty) = (taps(sw, dw), taps(sh, dh));
    // horizontal pass into f32 rows, then vertical
    let mut rows = vec![0f32; sh * dw * 3];
    for y in 0..sh {
        let s = &src[y * sw * 3..(y + 1) * sw * 3];
        let r = &mut rows[y * dw * 3..(y + 1) * dw * 3];
        for (x, t) in tx.iter().enumerate() {
            let mut acc = [0f32; 3];
            for &(i, w) in t {
                for c in 0..3 {
                    acc[c] += w * f32::from(s[i * 3 + c]);
                }
            }
            r[x * 3..x * 3 + 3].copy_from_slice(&acc);
        }
    }
    let mut out = vec![0u8; dw * dh * 3];
    for (y, t) in ty.iter().enumerate() {
        for x in 0..dw * 3 {
            let v: f32 = t.iter().map(|&(i, w)| w * rows[i * dw * 3 + x]).sum();
            out[y * dw * 3 + x] = v.round().clamp(0.0, 255.0) as u8;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_cover_the_source_and_constant_images_stay_constant() {
        for (s, d) in [(320, 128), (160, 128), (96, 128), (7, 3), (3, 7)] {
            for t in taps(s, d) {
                let sum: f32 = t.iter().map(|x| x.1).sum();
                assert!((sum - 1.0).abs() < 1e-5, "{s}->{d}: {sum}");
            }
        }
        let src = vec![77u8; 320 * 240 * 3];
        for f in [resize_rgb8, resize_rgb8_reference] {
            assert!(f(&src, 320, 240, 128, 96).unwrap().iter().all(|&v| v == 77));
            assert!(f(&src, 320, 240, 0, 96).is_err());
            assert!(f(&src[1..], 320, 240, 128, 96).is_err());
        }
    }

    #[test]
    fn the_simd_box_filter_agrees_with_the_area_average() {
        // a smooth frame with noise, at the sizes of real endoscopes
        for (w, h) in [(640u32, 480u32), (1280, 720), (1920, 1080), (320, 240)] {
            let src: Vec<u8> = (0..h)
                .flat_map(|y| {
                    (0..w).flat_map(move |x| {
                        let n = (x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663)) % 6;
                        [(x * 200 / w + n) as u8, (y * 200 / h) as u8, (n * 8) as u8]
                    })
                })
                .collect();
            let a = resize_rgb8(&src, w, h, 128, 96).unwrap();
            let b = resize_rgb8_reference(&src, w, h, 128, 96).unwrap();
            let mean = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (f64::from(*x) - f64::from(*y)).abs())
                .sum::<f64>()
                / a.len() as f64;
            assert!(mean < 1.0, "{w}x{h}: mean abs difference {mean}");
        }
    }
}
