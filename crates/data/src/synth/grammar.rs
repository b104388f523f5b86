//! The suturing grammar: which gesture follows which, for how long, per surgeon.

use crate::classes::Gesture;
use crate::formats::Skill;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A surgeon's style: skill level and the habits it changes.
#[derive(Debug, Clone, PartialEq)]
pub struct SurgeonStyle {
    /// Letter `B`..
    pub user: char,
    /// Skill level.
    pub skill: Skill,
    /// Duration factor (novices are slower).
    pub slowness: f64,
    /// Tremor amplitude (m).
    pub tremor_m: f64,
    /// Probability of a pause (hesitation) inside a gesture.
    pub hesitation: f64,
    /// Probability of an IDLE gap between gestures.
    pub idle_gap: f64,
    /// Path wandering: size of detours (m).
    pub detour_m: f64,
    /// Probability of re-orienting the needle (G8) before positioning.
    pub orient: f64,
    /// Probability of an extra tightening (G9) or loosening (G10) after pulling.
    pub tighten: f64,
}

impl SurgeonStyle {
    /// A style for surgeon `user` of `skill`, varied by `rng`.
    pub fn new(user: char, skill: Skill, rng: &mut ChaCha8Rng) -> Self {
        let (slow, tremor, hes, idle, detour) = match skill {
            Skill::N => (1.45, 0.0007, 0.35, 0.45, 0.008),
            Skill::I => (1.15, 0.0004, 0.2, 0.3, 0.005),
            Skill::E => (0.9, 0.00015, 0.08, 0.15, 0.002),
        };
        let j = |rng: &mut ChaCha8Rng, v: f64| v * rng.random_range(0.8..1.25);
        Self {
            user,
            skill,
            slowness: j(rng, slow),
            tremor_m: j(rng, tremor),
            hesitation: j(rng, hes),
            idle_gap: j(rng, idle),
            detour_m: j(rng, detour),
            orient: rng.random_range(0.25..0.7),
            tighten: rng.random_range(0.1..0.4),
        }
    }
}

/// Mean duration of a gesture for an expert-speed surgeon (s).
fn base_duration_s(g: Gesture) -> f64 {
    match g {
        Gesture::G1 => 2.2,
        Gesture::G2 => 2.8,
        Gesture::G3 => 3.6,
        Gesture::G4 => 2.6,
        Gesture::G5 => 1.8,
        Gesture::G6 => 3.4,
        Gesture::G8 => 2.4,
        Gesture::G9 => 2.0,
        Gesture::G10 => 1.8,
        Gesture::G11 => 3.0,
        _ => 1.0,
    }
}

/// One segment of a demonstration: a gesture (or IDLE) for a number of 30 Hz frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    /// The gesture.
    pub gesture: Gesture,
    /// Frames.
    pub frames: usize,
    /// Stitch number it belongs to (0-based).
    pub stitch: usize,
}

/// The gesture sequence of one trial with `stitches` stitches.
pub fn sequence(
    style: &SurgeonStyle,
    stitches: usize,
    fps: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<Segment> {
    use Gesture::*;
    let mut gs: Vec<(Gesture, usize)> = vec![(G1, 0), (G5, 0)];
    for k in 0..stitches {
        if k == 0 || rng.random_bool(style.orient) {
            gs.push((G8, k));
        }
        gs.push((G2, k));
        gs.push((G3, k));
        gs.push((G6, k));
        if rng.random_bool(style.tighten) {
            gs.push((if rng.random_bool(0.5) { G9 } else { G10 }, k));
        }
        if k + 1 < stitches {
            gs.push((G4, k));
        }
    }
    gs.push((G11, stitches.saturating_sub(1)));
    let mut out = Vec::new();
    let dur = |rng: &mut ChaCha8Rng, mean_s: f64| -> usize {
        // log-normal around the mean, at least half a second
        let z: f64 = (0..4).map(|_| rng.random_range(-1.0..1.0)).sum::<f64>() * 0.5;
        ((mean_s * (0.22 * z).exp() * fps).round() as usize).max((fps * 0.5) as usize)
    };
    out.push(Segment {
        gesture: Idle,
        frames: dur(rng, 1.5 * style.slowness),
        stitch: 0,
    });
    for (g, k) in gs {
        out.push(Segment {
            gesture: g,
            frames: dur(rng, base_duration_s(g) * style.slowness),
            stitch: k,
        });
        if rng.random_bool(style.idle_gap) {
            out.push(Segment {
                gesture: Idle,
                frames: dur(rng, 0.9 * style.slowness),
                stitch: k,
            });
        }
    }
    out.push(Segment {
        gesture: Idle,
        frames: dur(rng, 1.2),
        stitch: stitches.saturating_sub(1),
    });
    out
}
