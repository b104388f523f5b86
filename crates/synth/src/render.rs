//! A small software renderer for the stereo endoscope view: tissue pad, incision,
//! stitches, thread, the curved needle, and both instruments (shaft, wrist, jaws).
//! Per demonstration nuisances: lighting, colour temperature, background texture,
//! a small viewpoint change, sensor noise and blur. No colour or marker depends on
//! the gesture: only instrument motion and scene state show it.

use super::motion::{NEEDLE_RADIUS_M, SceneFrame, stitch_points};
use m2v_kinematics::Isometry3;
use nalgebra::{Point3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A pinhole camera.
#[derive(Debug, Clone, Copy)]
pub struct Camera {
    /// `camera_from_world` (optical frame: z forward, x right, y down).
    pub camera_from_world: Isometry3<f64>,
    /// Focal length (px).
    pub f_px: f64,
    /// Image size.
    pub width: u32,
    /// Image size.
    pub height: u32,
}

impl Camera {
    /// Projects a world point: (u, v, depth) or `None` behind the camera.
    pub fn project(&self, p: &Vector3<f64>) -> Option<(f64, f64, f64)> {
        let c = self.camera_from_world * Point3::from(*p);
        (c.z > 0.005).then(|| {
            (
                self.f_px * c.x / c.z + self.width as f64 / 2.0,
                self.f_px * c.y / c.z + self.height as f64 / 2.0,
                c.z,
            )
        })
    }
}

/// Per-demonstration appearance.
#[derive(Debug, Clone)]
pub struct DemoStyle {
    /// Overall brightness.
    pub light: f64,
    /// Red and blue gains (colour temperature).
    pub rb_gain: (f64, f64),
    /// Sensor noise amplitude (0-255 scale).
    pub noise: f64,
    /// Box blur radius (0 or 1).
    pub blur: usize,
    /// Seed of the tissue and background textures.
    pub texture_seed: u64,
    /// Tissue base colour.
    pub tissue_rgb: [f64; 3],
    /// Viewpoint change: small rotation (rad) and shift (m) of the endoscope.
    pub view_jitter: ([f64; 3], [f64; 3]),
}

impl DemoStyle {
    /// A random appearance.
    pub fn random(rng: &mut ChaCha8Rng) -> Self {
        Self {
            light: rng.random_range(0.7..1.2),
            rb_gain: (rng.random_range(0.85..1.15), rng.random_range(0.85..1.15)),
            noise: rng.random_range(2.0..9.0),
            blur: usize::from(rng.random_bool(0.4)),
            texture_seed: rng.random(),
            tissue_rgb: [
                rng.random_range(170.0..220.0),
                rng.random_range(90.0..130.0),
                rng.random_range(90.0..125.0),
            ],
            view_jitter: (
                [
                    rng.random_range(-0.06..0.06),
                    rng.random_range(-0.06..0.06),
                    rng.random_range(-0.15..0.15),
                ],
                [
                    rng.random_range(-0.006..0.006),
                    rng.random_range(-0.006..0.006),
                    rng.random_range(-0.01..0.01),
                ],
            ),
        }
    }
}

fn hash(mut x: u64) -> u64 {
    x ^= x >> 33;
    x = x.wrapping_mul(0xff51_afd7_ed55_8ccd);
    x ^= x >> 33;
    x = x.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    x ^ (x >> 33)
}

/// Smooth value noise in [0, 1] at world coordinates (m), cell size `cell`.
fn value_noise(seed: u64, x: f64, y: f64, cell: f64) -> f64 {
    let (gx, gy) = (x / cell, y / cell);
    let (ix, iy) = (gx.floor(), gy.floor());
    let (fx, fy) = (gx - ix, gy - iy);
    let at = |dx: f64, dy: f64| {
        let h = hash(
            seed ^ ((ix + dx) as i64 as u64).wrapping_mul(0x9e37_79b9)
                ^ ((iy + dy) as i64 as u64).wrapping_mul(0x85eb_ca6b),
        );
        (h >> 11) as f64 / (1u64 << 53) as f64
    };
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(fx), s(fy));
    let top = at(0.0, 0.0) * (1.0 - sx) + at(1.0, 0.0) * sx;
    let bot = at(0.0, 1.0) * (1.0 - sx) + at(1.0, 1.0) * sx;
    top * (1.0 - sy) + bot * sy
}

/// The static background of one camera of a demo: pad, incision, table (linear RGB floats).
pub fn background(cam: &Camera, style: &DemoStyle) -> Vec<[f32; 3]> {
    let (w, h) = (cam.width as usize, cam.height as usize);
    let world_from_camera = cam.camera_from_world.inverse();
    let origin = world_from_camera.translation.vector;
    let mut out = vec![[0.0f32; 3]; w * h];
    for v in 0..h {
        for u in 0..w {
            let d = world_from_camera.rotation
                * Vector3::new(
                    (u as f64 + 0.5 - w as f64 / 2.0) / cam.f_px,
                    (v as f64 + 0.5 - h as f64 / 2.0) / cam.f_px,
                    1.0,
                );
            let t = if d.z.abs() > 1e-9 {
                -origin.z / d.z
            } else {
                -1.0
            };
            let p = origin + d * t.max(0.0);
            let s = style.texture_seed;
            let rgb = if t > 0.0 && p.x.abs() < 0.05 && p.y.abs() < 0.035 {
                let n = 0.6 * value_noise(s, p.x, p.y, 0.004)
                    + 0.4 * value_noise(s ^ 1, p.x, p.y, 0.0012);
                let vein = (value_noise(s ^ 2, p.x, p.y, 0.01) - 0.5).abs() < 0.03;
                let mut c = style.tissue_rgb.map(|ch| ch * (0.8 + 0.35 * n));
                if vein {
                    c = c.map(|ch| ch * 0.8);
                }
                if p.y.abs() < 0.0006 && p.x.abs() < 0.04 {
                    c = [c[0] * 0.55, c[1] * 0.4, c[2] * 0.45]; // the incision
                }
                c
            } else {
                let n = value_noise(s ^ 3, p.x, p.y, 0.01);
                let base = 35.0 + 40.0 * n;
                [base * 1.1, base * 0.9, base * 0.85]
            };
            out[v * w + u] = [rgb[0] as f32, rgb[1] as f32, rgb[2] as f32];
        }
    }
    out
}

/// A frame buffer being drawn.
struct Canvas<'a> {
    px: &'a mut [[f32; 3]],
    w: usize,
    h: usize,
}

impl Canvas<'_> {
    /// A capsule between two projected points (u, v, depth), radius in px.
    fn segment(
        &mut self,
        a: (f64, f64, f64),
        b: (f64, f64, f64),
        r: f64,
        rgb: [f64; 3],
        shade: bool,
    ) {
        self.capsule((a.0, a.1), (b.0, b.1), r, rgb, shade);
    }

    /// A shaded capsule between two image points with radius `r` px.
    fn capsule(&mut self, a: (f64, f64), b: (f64, f64), r: f64, rgb: [f64; 3], shade: bool) {
        let (x0, x1) = (a.0.min(b.0) - r - 1.0, a.0.max(b.0) + r + 1.0);
        let (y0, y1) = (a.1.min(b.1) - r - 1.0, a.1.max(b.1) + r + 1.0);
        let (x0, x1) = (
            x0.max(0.0) as usize,
            (x1.min(self.w as f64 - 1.0)).max(0.0) as usize,
        );
        let (y0, y1) = (
            y0.max(0.0) as usize,
            (y1.min(self.h as f64 - 1.0)).max(0.0) as usize,
        );
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = (dx * dx + dy * dy).max(1e-9);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let t = (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0);
                let (cx, cy) = (a.0 + t * dx - px, a.1 + t * dy - py);
                let d = (cx * cx + cy * cy).sqrt();
                if d <= r + 0.5 {
                    let cover = (r + 0.5 - d).clamp(0.0, 1.0);
                    let k = if shade {
                        0.55 + 0.6 * (1.0 - (d / r.max(0.5)).powi(2)).max(0.0).sqrt()
                    } else {
                        1.0
                    };
                    let p = &mut self.px[y * self.w + x];
                    for c in 0..3 {
                        p[c] = (p[c] as f64 * (1.0 - cover) + rgb[c] * k * cover) as f32;
                    }
                }
            }
        }
    }
}

/// The thread's colour (linear RGB).
const THREAD_RGB: [f64; 3] = [95.0, 60.0, 150.0];

/// Thread width in pixels at a projected point.
fn thread_px(cam: &Camera, a: &(f64, f64, f64)) -> f64 {
    (0.00035 * cam.f_px / a.2).max(0.6)
}

/// Punctures of the stitches done and the thread over the top, then from the last exit
/// (or the knot) to the needle's tail, sagging.
fn draw_stitches_and_thread(cv: &mut Canvas<'_>, scene: &SceneFrame, cam: &Camera) {
    let scale = cam.f_px; // pixels per metre at 1 m depth
    let pr = |p: &Vector3<f64>| cam.project(p);
    let knot = Vector3::new(-0.034, 0.007, 0.0);
    let mut last = knot;
    for k in 0..scene.stitches_passed {
        let (e, x) = stitch_points(k);
        for p in [e, x] {
            if let Some((u, v, z)) = pr(&p) {
                cv.capsule(
                    (u, v),
                    (u, v),
                    (0.0007 * scale / z).max(0.8),
                    [80.0, 30.0, 35.0],
                    false,
                );
            }
        }
        if let (Some(a), Some(b)) = (pr(&last), pr(&e)) {
            cv.segment(a, b, thread_px(cam, &a), THREAD_RGB, false);
        }
        last = x;
    }
    let tail = scene.needle_in_world.translation.vector;
    let mid = (last + tail) / 2.0
        - Vector3::new(0.0, 0.0, 0.004 * ((last - tail).norm() / 0.03).min(1.0));
    let mut prev = pr(&last);
    for i in 1..=8 {
        let s = i as f64 / 8.0;
        let p = last * (1.0 - s) * (1.0 - s) + mid * 2.0 * s * (1.0 - s) + tail * s * s;
        let p = Vector3::new(p.x, p.y, p.z.max(0.0003));
        let cur = pr(&p);
        if let (Some(a), Some(b)) = (prev, cur) {
            cv.segment(a, b, thread_px(cam, &a), THREAD_RGB, false);
        }
        prev = cur;
    }
}

/// The needle: a half circle from the tail, hidden where it is under the tissue.
fn draw_needle(cv: &mut Canvas<'_>, scene: &SceneFrame, cam: &Camera) {
    let n = &scene.needle_in_world;
    let mut prev: Option<(f64, f64, f64)> = None;
    for i in 0..=12 {
        let th = std::f64::consts::PI * i as f64 / 12.0;
        let local = Vector3::new(
            NEEDLE_RADIUS_M * (1.0 - th.cos()),
            NEEDLE_RADIUS_M * th.sin(),
            0.0,
        );
        let p = n * Point3::from(local);
        let cur = if p.z >= -0.0002 {
            cam.project(&p.coords)
        } else {
            None
        };
        if let (Some(a), Some(b)) = (prev, cur) {
            cv.segment(
                a,
                b,
                (0.0004 * cam.f_px / a.2).max(0.7),
                [205.0, 205.0, 215.0],
                true,
            );
        }
        prev = cur;
    }
}

/// Both instruments, the farther first: shaft, wrist-to-tip segment, two jaws opening
/// by the jaw angle about the tip's y axis.
fn draw_instruments(cv: &mut Canvas<'_>, scene: &SceneFrame, cam: &Camera) {
    let scale = cam.f_px;
    let pr = |p: &Vector3<f64>| cam.project(p);
    let mut order = [0usize, 1];
    order.sort_by(|&a, &b| {
        let da = pr(&scene.wrist_in_world[a]).map_or(0.0, |p| p.2);
        let db = pr(&scene.wrist_in_world[b]).map_or(0.0, |p| p.2);
        db.total_cmp(&da)
    });
    for a in order {
        let tip = scene.tip_in_world[a];
        let wrist = scene.wrist_in_world[a];
        let rcm = scene.rcm_in_world[a];
        let far = wrist + (rcm - wrist).normalize() * 0.12;
        if let (Some(f), Some(wp)) = (pr(&far), pr(&wrist)) {
            cv.segment(f, wp, 0.0042 * scale / wp.2, [150.0, 152.0, 160.0], true);
            if let Some(t) = pr(&tip.translation.vector) {
                cv.segment(wp, t, 0.0022 * scale / t.2, [45.0, 45.0, 48.0], true);
            }
        }
        let half = scene.jaw[a] / 2.0;
        for sgn in [-1.0, 1.0] {
            let dir = tip.rotation * Vector3::new((sgn * half).sin(), 0.0, (sgn * half).cos());
            let end = tip.translation.vector + dir * 0.009;
            if let (Some(p0), Some(p1)) = (pr(&tip.translation.vector), pr(&end)) {
                cv.segment(p0, p1, 0.0009 * scale / p0.2, [70.0, 70.0, 75.0], true);
            }
        }
    }
}

/// The optics: a 5-point box blur when the demo has one.
fn blur(px: Vec<[f32; 3]>, w: usize, h: usize, style: &DemoStyle) -> Vec<[f32; 3]> {
    if style.blur == 0 {
        return px;
    }
    let mut b = px.clone();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let mut acc = [0.0f32; 3];
            for (dx, dy) in [(0i64, 0i64), (-1, 0), (1, 0), (0, -1), (0, 1)] {
                let q = px[(y as i64 + dy) as usize * w + (x as i64 + dx) as usize];
                for c in 0..3 {
                    acc[c] += q[c] / 5.0;
                }
            }
            b[y * w + x] = acc;
        }
    }
    b
}

/// The sensor: light, colour gains with a little flicker, vignetting, noise; to bytes.
fn expose(
    px: &[[f32; 3]],
    w: usize,
    h: usize,
    style: &DemoStyle,
    rng: &mut ChaCha8Rng,
    rgb: &mut [u8],
) {
    let flicker = 1.0 + rng.random_range(-0.03..0.03);
    let gains = [style.rb_gain.0, 1.0, style.rb_gain.1].map(|g| (g * style.light * flicker) as f32);
    let (cx, cy) = (w as f32 / 2.0, h as f32 / 2.0);
    let r2 = cx * cx + cy * cy;
    let mut s = rng.random::<u32>() | 1;
    for y in 0..h {
        for x in 0..w {
            let vig = 1.0 - 0.35 * (((x as f32 - cx).powi(2) + (y as f32 - cy).powi(2)) / r2);
            let p = px[y * w + x];
            for c in 0..3 {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                let noise =
                    ((s >> 8) as f32 / (1u32 << 24) as f32 - 0.5) * 2.0 * style.noise as f32;
                rgb[(y * w + x) * 3 + c] = (p[c] * gains[c] * vig + noise).clamp(0.0, 255.0) as u8;
            }
        }
    }
}

/// Draws one frame of the scene from `cam` into `rgb` (width * height * 3 bytes): the
/// demo's background, stitches and thread, needle, instruments, then optics and sensor.
pub fn render(
    scene: &SceneFrame,
    cam: &Camera,
    bg: &[[f32; 3]],
    style: &DemoStyle,
    rng: &mut ChaCha8Rng,
    rgb: &mut [u8],
) {
    let (w, h) = (cam.width as usize, cam.height as usize);
    let mut px = bg.to_vec();
    let mut cv = Canvas { px: &mut px, w, h };
    draw_stitches_and_thread(&mut cv, scene, cam);
    draw_needle(&mut cv, scene, cam);
    draw_instruments(&mut cv, scene, cam);
    let px = blur(px, w, h, style);
    expose(&px, w, h, style, rng, rgb);
}
