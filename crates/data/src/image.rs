//! The one image resize of the project: an area-average (box filter) resampler of
//! packed rgb8 frames. Frame caches, `m2v predict` on bags and the embedder node all
//! resize with it, so a frame reaches the network with the same pixels whichever way
//! it came (a video decoded by ffmpeg at its native size, or a ROS image message).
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

/// Resizes a packed rgb8 frame `sw x sh` to `dw x dh` by area averaging (rounded to
/// nearest). The same size returns a copy.
pub fn resize_rgb8(src: &[u8], sw: u32, sh: u32, dw: u32, dh: u32) -> Result<Vec<u8>, String> {
    let (sw, sh, dw, dh) = (sw as usize, sh as usize, dw as usize, dh as usize);
    if sw == 0 || sh == 0 || dw == 0 || dh == 0 {
        return Err(format!("cannot resize {sw}x{sh} to {dw}x{dh}: zero size"));
    }
    if src.len() != sw * sh * 3 {
        return Err(format!(
            "a {sw}x{sh} rgb8 frame has {} bytes, got {}",
            sw * sh * 3,
            src.len()
        ));
    }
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
        assert!(
            resize_rgb8(&src, 320, 240, 128, 96)
                .unwrap()
                .iter()
                .all(|&v| v == 77)
        );
        assert!(resize_rgb8(&src, 320, 240, 0, 96).is_err());
        assert!(resize_rgb8(&src[1..], 320, 240, 128, 96).is_err());
    }
}
