//! The suturing grammar: which gesture follows which, for how long, per surgeon.
//!
//! A trial is JIGSAWS' task: four stitches of the cycle positioning (G2) > pushing
//! (G3) > pulling with the left hand (G6) > transferring the needle to the right hand
//! (G4), opened by reaching for the needle (G1), moving to the centre (G5) and maybe
//! orienting it (G8), closed by dropping the suture (G11); sometimes the right hand helps
//! tighten (G9) or the surgeon loosens more suture (G10), or re-orients the needle
//! after a transfer (G8). Rates and mean durations are those measured on real
//! JIGSAWS Suturing (`stats::real_jigsaws`).
//!
//! Optional gestures are planned for the whole set at once ([`plan_set`]): an event
//! of rate `r` over `n` slots happens in exactly `floor(n r + u)` randomly chosen slots
//! (`u` uniform), so a set's counts, and with them its statistics, vary little from
//! seed to seed while which trial gets which stays random.

use m2v_data::classes::Gesture;
use m2v_data::formats::Skill;
use rand::Rng;
use rand::seq::SliceRandom;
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
    /// Tremor amplitude of a tool (m): a resting tool moves this much.
    pub tremor_m: f64,
    /// Probability of a pause (hesitation) inside a gesture.
    pub hesitation: f64,
    /// Path wandering: size of detours (m).
    pub detour_m: f64,
    /// Size of the small corrective moves of a tool (m).
    pub fidget_m: f64,
    /// How often they come (s).
    pub fidget_period_s: f64,
    /// Gripper angle while squeezing the needle (rad, negative: past closed).
    pub hold_grip: f64,
    /// Gripper angle of a closed, empty gripper (rad).
    pub closed_grip: f64,
    /// Gripper angle of an open gripper (rad).
    pub open_grip: f64,
    /// Where this surgeon habitually puts each tool's targets, relative to the task's
    /// keyframes (m; left, right): real surgeons differ in paths, not only in durations.
    pub target_offset_m: [[f64; 3]; 2],
    /// How far the targets of one gesture scatter around them from one time to the next (m).
    pub target_scatter_m: f64,
    /// The side each tool habitually approaches a target from (unit-free direction; left,
    /// right): a via point this far off the straight path, scaled by the move's length.
    pub approach: [[f64; 3]; 2],
    /// Of each interval between keys, the share spent moving (the rest dwells at the key).
    pub move_share: f64,
    /// Probability that a grasp slips and the tool re-grasps (opens, backs off, closes again).
    pub regrasp: f64,
    /// Probability, per gesture, that the tool that is not working rests still (no
    /// corrective moves, 0.4 of the tremor) for the whole gesture.
    pub rest: f64,
}

impl SurgeonStyle {
    /// A style for surgeon `user` of `skill`, varied by `rng`.
    pub fn new(user: char, skill: Skill, rng: &mut ChaCha8Rng) -> Self {
        let (slow, tremor, hes, detour) = match skill {
            Skill::N => (1.2, 0.00018, 0.6, 0.006),
            Skill::I => (1.0, 0.00013, 0.45, 0.004),
            Skill::E => (0.82, 0.00009, 0.3, 0.002),
        };
        let j = |rng: &mut ChaCha8Rng, v: f64, by: f64| v * rng.random_range(1.0 - by..1.0 + by);
        Self {
            user,
            skill,
            slowness: j(rng, slow, 0.08),
            tremor_m: j(rng, tremor, 0.2),
            hesitation: j(rng, hes, 0.2),
            detour_m: j(rng, detour, 0.2),
            fidget_m: j(rng, 0.007, 0.2),
            fidget_period_s: j(rng, 1.0, 0.2),
            hold_grip: rng.random_range(-1.05..-0.85),
            closed_grip: rng.random_range(-0.5..-0.3),
            open_grip: rng.random_range(0.4..0.62),
            target_offset_m: [0, 1].map(|_| {
                [0.004, 0.004, 0.002].map(|m: f64| rng.random_range(-m..m) * scatter::SURGEON)
            }),
            target_scatter_m: j(rng, 0.0025, 0.3) * scatter::INSTANCE,
            approach: [0, 1].map(|_| {
                let d = [
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(0.0..1.0),
                ];
                let n = d.iter().map(|x: &f64| x * x).sum::<f64>().sqrt().max(1e-6);
                d.map(|x| x / n * 0.18 * scatter::APPROACH)
            }),
            move_share: rng.random_range(0.42..0.7),
            regrasp: j(rng, hes * 0.35, 0.3),
            rest: rng.random_range(0.3..0.6),
        }
    }
}

/// How much real surgeons' paths vary, as factors of the generator's base sizes: tuned
/// so that classifiers read the set's kinematics as well as real JIGSAWS' and no better
/// (`m2v data stats`: 1-NN 0.813, gradient boosting 0.908).
pub mod scatter {
    /// Each surgeon's habitual target offset (base: 4 mm across, 2 mm deep).
    pub const SURGEON: f64 = 1.0;
    /// Each trial's own offset of the targets on top of the surgeon's (base as above).
    pub const TRIAL: f64 = 1.3;
    /// One gesture's targets from one time to the next (base 2.5 mm).
    pub const INSTANCE: f64 = 1.6;
    /// The approach side's via point (base 18 % of the move's length).
    pub const APPROACH: f64 = 1.0;
    /// Annotation boundaries: up to this many 30 Hz frames off (real annotators disagree
    /// by a few frames).
    pub const LABEL_FRAMES: i64 = 12;
}

/// The skill mix's mean slowness (JIGSAWS' 8 surgeons: 4 novices, 2 intermediates, 2
/// experts): durations are set so that the set's means are the real ones.
const MEAN_SLOWNESS: f64 = 1.05;

/// Mean duration of a gesture over real JIGSAWS Suturing (s), and the spread of its
/// log-normal distribution.
fn duration(g: Gesture) -> (f64, f64) {
    match g {
        Gesture::G1 => (2.1, 0.25),
        Gesture::G2 => (3.5, 0.3),
        Gesture::G3 => (8.7, 0.3),
        Gesture::G4 => (4.5, 0.3),
        Gesture::G5 => (3.0, 0.25),
        Gesture::G6 => (4.8, 0.3),
        Gesture::G8 => (6.5, 0.25),
        Gesture::G9 => (3.0, 0.25),
        Gesture::G10 => (12.2, 0.12),
        Gesture::G11 => (7.4, 0.2),
        _ => (1.0, 0.3),
    }
}

/// One segment of a demonstration: a gesture (or IDLE) for a number of frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    /// The gesture.
    pub gesture: Gesture,
    /// Frames.
    pub frames: usize,
    /// Stitch number it belongs to (0-based).
    pub stitch: usize,
    /// A failed needle pass (G3 only): the needle goes in part way and is pulled back,
    /// and the surgeon positions (G2) and pushes again.
    pub failed: bool,
}

/// Which optional gestures one trial has.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct TrialPlan {
    /// Opens by reaching for the needle (G1).
    pub reach: bool,
    /// Then moves it to the centre (G5).
    pub to_centre: bool,
    /// Then orients it (G8) before the first positioning.
    pub orient_first: bool,
    /// After transfer `k` (G4), re-orients the needle (G8): one per stitch but the last.
    pub orient_after_transfer: Vec<bool>,
    /// After pulling in stitch `k` (G6): helps tighten (G9) or loosens (G10), or neither.
    pub after_pull: Vec<Option<Gesture>>,
    /// An IDLE pause after the gesture with this index of the sequence, if any.
    pub idle_after: Option<usize>,
    /// Stitch `k`'s first push fails (G3 > G2 > G3).
    pub failed_pass: Vec<bool>,
}

/// Rates per slot, from real JIGSAWS Suturing's counts (39 trials).
mod rates {
    /// Trials that open with G1 (then always G5).
    pub const REACH: f64 = 0.74;
    /// Trials without G1 that still have G5.
    pub const CENTRE_WITHOUT_REACH: f64 = 0.72;
    /// Trials with G5 that orient (G8) next.
    pub const ORIENT_FIRST: f64 = 0.74;
    /// Transfers (G4) followed by G8.
    pub const ORIENT_AFTER_TRANSFER: f64 = 0.12;
    /// Pulls (G6) followed by G9.
    pub const TIGHTEN: f64 = 0.15;
    /// Pulls (G6) followed by G10.
    pub const LOOSEN: f64 = 0.026;
    /// Trials with an IDLE pause between gestures.
    pub const IDLE_PAUSE: f64 = 0.15;
    /// Stitches whose first push fails (G3 > G2 > G3: under the 27 per 39 trials of the
    /// 8th most frequent real transition, which G3 > G2 is not).
    pub const FAILED_PASS: f64 = 0.08;
}

/// `floor(n rate + u)` of `n` slots, chosen at random.
fn quota(n: usize, rate: f64, rng: &mut ChaCha8Rng) -> Vec<bool> {
    let k = ((n as f64 * rate + rng.random_range(0.0..1.0)).floor() as usize).min(n);
    let mut v: Vec<bool> = (0..n).map(|i| i < k).collect();
    v.shuffle(rng);
    v
}

/// Plans the optional gestures of `trials` trials of `stitches` stitches each.
pub fn plan_set(trials: usize, stitches: usize, rng: &mut ChaCha8Rng) -> Vec<TrialPlan> {
    let reach = quota(trials, rates::REACH, rng);
    let no_reach = reach.iter().filter(|r| !**r).count();
    let mut centre_nr = quota(no_reach, rates::CENTRE_WITHOUT_REACH, rng).into_iter();
    let centre: Vec<bool> = reach
        .iter()
        .map(|&r| r || centre_nr.next().unwrap_or(false))
        .collect();
    let n_centre = centre.iter().filter(|c| **c).count();
    let mut orient_c = quota(n_centre, rates::ORIENT_FIRST, rng).into_iter();
    let transfers = stitches.saturating_sub(1);
    let mut orient_t = quota(trials * transfers, rates::ORIENT_AFTER_TRANSFER, rng).into_iter();
    // G9 and G10 on distinct pulls
    let pulls = trials * stitches;
    let mut after: Vec<Option<Gesture>> = vec![None; pulls];
    let n9 = quota(pulls, rates::TIGHTEN, rng)
        .iter()
        .filter(|b| **b)
        .count();
    let n10 = quota(pulls, rates::LOOSEN, rng)
        .iter()
        .filter(|b| **b)
        .count();
    let mut order: Vec<usize> = (0..pulls).collect();
    order.shuffle(rng);
    for (i, &p) in order.iter().enumerate() {
        if i < n10 {
            after[p] = Some(Gesture::G10);
        } else if i < n10 + n9 {
            after[p] = Some(Gesture::G9);
        }
    }
    let mut after = after.into_iter();
    let pauses = quota(trials, rates::IDLE_PAUSE, rng);
    let mut failed = quota(pulls, rates::FAILED_PASS, rng).into_iter();
    (0..trials)
        .map(|t| TrialPlan {
            reach: reach[t],
            to_centre: centre[t],
            orient_first: centre[t] && orient_c.next().unwrap_or(false),
            orient_after_transfer: (0..transfers)
                .map(|_| orient_t.next().unwrap_or(false))
                .collect(),
            after_pull: (0..stitches).map(|_| after.next().flatten()).collect(),
            idle_after: pauses[t].then(|| rng.random_range(2..8)),
            failed_pass: (0..stitches)
                .map(|_| failed.next().unwrap_or(false))
                .collect(),
        })
        .collect()
}

/// The gesture sequence of one trial with `stitches` stitches, as `plan` says.
pub fn sequence(
    style: &SurgeonStyle,
    plan: &TrialPlan,
    stitches: usize,
    fps: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<Segment> {
    use Gesture::*;
    // (gesture, stitch, failed pass)
    let mut gs: Vec<(Gesture, usize, bool)> = Vec::new();
    if plan.reach {
        gs.push((G1, 0, false));
    }
    if plan.to_centre {
        gs.push((G5, 0, false));
    }
    if plan.orient_first {
        gs.push((G8, 0, false));
    }
    for k in 0..stitches {
        gs.push((G2, k, false));
        if plan.failed_pass.get(k).copied().unwrap_or(false) {
            gs.push((G3, k, true));
            gs.push((G2, k, false));
        }
        gs.push((G3, k, false));
        gs.push((G6, k, false));
        if let Some(g) = plan.after_pull.get(k).copied().flatten() {
            gs.push((g, k, false));
        }
        if k + 1 < stitches {
            gs.push((G4, k, false));
            if plan.orient_after_transfer.get(k).copied().unwrap_or(false) {
                gs.push((G8, k + 1, false));
            }
        }
    }
    gs.push((G11, stitches.saturating_sub(1), false));
    let dur = |rng: &mut ChaCha8Rng, (mean_s, sigma): (f64, f64)| -> usize {
        // log-normal with this mean, at least half a second
        let z: f64 = (0..4).map(|_| rng.random_range(-1.0..1.0)).sum::<f64>() * 0.87;
        let s = mean_s * (sigma * z - sigma * sigma / 2.0).exp();
        ((s * fps).round() as usize)
            .max((fps * 0.5) as usize)
            .max(1)
    };
    let scale = style.slowness / MEAN_SLOWNESS;
    let mut out = vec![Segment {
        gesture: Idle,
        frames: dur(rng, (0.9, 0.3)),
        stitch: 0,
        failed: false,
    }];
    for (i, (g, k, failed)) in gs.into_iter().enumerate() {
        let (mean, sigma) = duration(g);
        // a failed push is cut short; the mean over all pushes stays the real one
        let mean = if failed { mean * 0.45 } else { mean };
        out.push(Segment {
            gesture: g,
            frames: dur(rng, (mean * scale, sigma)),
            stitch: k,
            failed,
        });
        if plan.idle_after == Some(i) {
            out.push(Segment {
                gesture: Idle,
                frames: dur(rng, (1.5, 0.3)),
                stitch: k,
                failed: false,
            });
        }
    }
    out.push(Segment {
        gesture: Idle,
        frames: dur(rng, (0.7, 0.3)),
        stitch: stitches.saturating_sub(1),
        failed: false,
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn quotas_are_exact_up_to_one() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..20 {
            let n = quota(160, 0.026, &mut rng).iter().filter(|b| **b).count();
            assert!((4..=5).contains(&n), "{n}");
        }
    }

    #[test]
    fn a_trial_is_four_cycles_with_their_optional_gestures() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let plans = plan_set(40, 4, &mut rng);
        let style = SurgeonStyle::new('D', Skill::E, &mut rng);
        let mut per_trial = 0.0;
        for p in &plans {
            let s = sequence(&style, p, 4, 30.0, &mut rng);
            let passes = s.iter().filter(|s| s.gesture == Gesture::G3 && !s.failed);
            assert_eq!(passes.count(), 4);
            let failed = s.iter().filter(|s| s.failed).count();
            assert_eq!(failed, p.failed_pass.iter().filter(|f| **f).count());
            let g: Vec<Gesture> = s
                .iter()
                .map(|s| s.gesture)
                .filter(|g| *g != Gesture::Idle)
                .collect();
            assert_eq!(g.iter().filter(|g| **g == Gesture::G4).count(), 3);
            assert_eq!(g.last(), Some(&Gesture::G11));
            per_trial += g.len() as f64 / plans.len() as f64;
        }
        assert!((18.5..21.0).contains(&per_trial), "{per_trial}");
        let g10 = plans
            .iter()
            .flat_map(|p| &p.after_pull)
            .filter(|g| **g == Some(Gesture::G10))
            .count();
        assert!((4..=5).contains(&g10), "{g10}");
    }
}
