//! Stereo pairing and rate subsampling, transport-free: the embedder's first steps.
//!
//! [`StereoPairer`] pairs left and right images by header stamp, exactly (`slop_ns` 0)
//! or within `slop_ns`, and counts what it could not pair. Streams are assumed to move
//! forward in time: once a pair at stamp `t` is made, images older than `t` on either
//! side can never be paired and are counted as unpaired. [`RateGate`] then keeps the
//! pairs at the model's rate (the frame nearest each `k / rate_hz` after the first).

use std::collections::VecDeque;

/// A camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Left (capture1).
    Left,
    /// Right (capture2).
    Right,
}

impl Side {
    /// 0 for the left camera, 1 for the right: the index of per-camera arrays.
    pub fn index(self) -> usize {
        match self {
            Self::Left => 0,
            Self::Right => 1,
        }
    }
}

/// A stereo pair: the left stamp (the pair's stamp), left and right items.
#[derive(Debug, Clone, PartialEq)]
pub struct Pair<T> {
    /// Stamp of the left image (ns).
    pub stamp_ns: u64,
    /// Left.
    pub left: T,
    /// Right.
    pub right: T,
}

/// A stamp this far before the last pair means the stream started over.
const RESTART_NS: u64 = 1_000_000_000;

/// Pairs two streams by stamp.
#[derive(Debug, Clone)]
pub struct StereoPairer<T> {
    slop_ns: u64,
    max_pending: usize,
    pending: [VecDeque<(u64, T)>; 2],
    received: [u64; 2],
    unpaired: [u64; 2],
    paired: u64,
    last_pair_ns: Option<u64>,
}

impl<T> StereoPairer<T> {
    /// Pairs stamps within `slop_ns`, holding at most `max_pending` images per side.
    pub fn new(slop_ns: u64, max_pending: usize) -> Self {
        Self {
            slop_ns,
            max_pending: max_pending.max(1),
            pending: [VecDeque::new(), VecDeque::new()],
            received: [0; 2],
            unpaired: [0; 2],
            paired: 0,
            last_pair_ns: None,
        }
    }

    /// Changes the slop.
    pub fn set_slop_ns(&mut self, slop_ns: u64) {
        self.slop_ns = slop_ns;
    }

    /// Adds an image; returns a pair when it completes one.
    pub fn push(&mut self, side: Side, stamp_ns: u64, item: T) -> Option<Pair<T>> {
        let s = side.index();
        let o = 1 - s;
        self.received[s] += 1;
        if self.last_pair_ns.is_some_and(|p| stamp_ns + RESTART_NS < p) {
            // more than a second before the last pair: the stream restarted (a bag looped)
            self.clear();
        }
        // the closest partner within the slop
        let best = self.pending[o]
            .iter()
            .enumerate()
            .map(|(i, (t, _))| (i, t.abs_diff(stamp_ns)))
            .filter(|&(_, d)| d <= self.slop_ns)
            .min_by_key(|&(_, d)| d)
            .map(|(i, _)| i);
        if let Some(i) = best {
            // partners older than the match will never pair
            self.unpaired[o] += i as u64;
            let mut drained = self.pending[o].drain(..=i);
            let (other_ns, other) = drained.next_back()?;
            drop(drained);
            let stamp = if side == Side::Left {
                stamp_ns
            } else {
                other_ns
            };
            // own-side images older than this one will not pair either
            let before = self.pending[s].len();
            self.pending[s].retain(|(t, _)| *t > stamp_ns);
            self.unpaired[s] += (before - self.pending[s].len()) as u64;
            self.paired += 1;
            self.last_pair_ns = Some(stamp);
            let (left, right) = if side == Side::Left {
                (item, other)
            } else {
                (other, item)
            };
            return Some(Pair {
                stamp_ns: stamp,
                left,
                right,
            });
        }
        self.pending[s].push_back((stamp_ns, item));
        while self.pending[s].len() > self.max_pending {
            self.pending[s].pop_front();
            self.unpaired[s] += 1;
        }
        None
    }

    /// Forgets the pending images (counted as unpaired).
    pub fn clear(&mut self) {
        for s in 0..2 {
            self.unpaired[s] += self.pending[s].len() as u64;
            self.pending[s].clear();
        }
        self.last_pair_ns = None;
    }

    /// Images received per side (left, right).
    pub fn received(&self) -> [u64; 2] {
        self.received
    }

    /// Images that will never be paired, per side.
    pub fn unpaired(&self) -> [u64; 2] {
        self.unpaired
    }

    /// Pairs made.
    pub fn paired(&self) -> u64 {
        self.paired
    }

    /// Images waiting for a partner, per side.
    pub fn pending(&self) -> [usize; 2] {
        [self.pending[0].len(), self.pending[1].len()]
    }
}

/// Keeps one frame per `1 / rate_hz` of stamp time: the first frame, then the first
/// frame at or after each `first + k / rate_hz` (less 1 ms, so that stamps rounded to
/// the nanosecond still count), as the frame caches resample videos.
#[derive(Debug, Clone)]
pub struct RateGate {
    period_ns: u64,
    first_ns: Option<u64>,
    next_k: u64,
    last_ns: Option<u64>,
}

const RATE_TOLERANCE_NS: u64 = 1_000_000;

impl RateGate {
    /// A gate at `rate_hz` (0 or infinite: every frame).
    pub fn new(rate_hz: f64) -> Self {
        let period_ns = if rate_hz > 0.0 && rate_hz.is_finite() {
            (1e9 / rate_hz).round() as u64
        } else {
            0
        };
        Self {
            period_ns,
            first_ns: None,
            next_k: 0,
            last_ns: None,
        }
    }

    /// Whether the frame at `stamp_ns` is kept. A stamp that goes backwards starts over.
    pub fn admit(&mut self, stamp_ns: u64) -> bool {
        if self.last_ns.is_some_and(|l| stamp_ns < l) {
            self.reset();
        }
        self.last_ns = Some(stamp_ns);
        if self.period_ns == 0 {
            return true;
        }
        let first = *self.first_ns.get_or_insert(stamp_ns);
        let due = first + self.next_k * self.period_ns;
        if stamp_ns + RATE_TOLERANCE_NS >= due {
            let since = stamp_ns - first + RATE_TOLERANCE_NS;
            self.next_k = since / self.period_ns + 1;
            true
        } else {
            false
        }
    }

    /// Whether [`RateGate::admit`] would keep `stamp_ns`, without taking its slot (the
    /// intake decodes first, and a frame that does not decode leaves the slot to the next).
    pub fn would_admit(&self, stamp_ns: u64) -> bool {
        if self.period_ns == 0 || self.last_ns.is_some_and(|l| stamp_ns < l) {
            return true;
        }
        self.first_ns.is_none_or(|first| {
            stamp_ns + RATE_TOLERANCE_NS >= first + self.next_k * self.period_ns
        })
    }

    /// Sees a frame that was due but is not kept (it did not decode): its slot stays open.
    pub fn pass(&mut self, stamp_ns: u64) {
        if self.last_ns.is_some_and(|l| stamp_ns < l) {
            self.reset();
        }
        self.last_ns = Some(stamp_ns);
    }

    /// Starts over (a new stream).
    pub fn reset(&mut self) {
        self.first_ns = None;
        self.next_k = 0;
        self.last_ns = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_pairing_counts_the_unpaired() {
        let mut p = StereoPairer::new(0, 8);
        assert!(p.push(Side::Left, 100, "l100").is_none());
        assert!(p.push(Side::Left, 200, "l200").is_none());
        let pr = p.push(Side::Right, 200, "r200");
        assert_eq!(
            pr,
            Some(Pair {
                stamp_ns: 200,
                left: "l200",
                right: "r200"
            })
        );
        // l100 can never pair now
        assert_eq!(p.unpaired(), [1, 0]);
        assert!(p.push(Side::Right, 300, "r300").is_none());
        assert!(p.push(Side::Left, 301, "l301").is_none());
        assert_eq!(p.pending(), [1, 1]);
        assert_eq!(p.paired(), 1);
    }

    #[test]
    fn slop_pairs_the_nearest_and_stamps_with_the_left() {
        let mut p = StereoPairer::new(5, 8);
        assert!(p.push(Side::Right, 1000, 'a').is_none());
        assert!(p.push(Side::Right, 1004, 'b').is_none());
        let pr = p.push(Side::Left, 1003, 'L');
        assert_eq!(
            pr,
            Some(Pair {
                stamp_ns: 1003,
                left: 'L',
                right: 'b'
            })
        );
        assert_eq!(p.unpaired(), [0, 1]);
    }

    #[test]
    fn pending_is_bounded_when_one_camera_is_missing() {
        let mut p = StereoPairer::new(0, 4);
        for t in 0..10 {
            assert!(p.push(Side::Left, t, t).is_none());
        }
        assert_eq!(p.pending(), [4, 0]);
        assert_eq!(p.unpaired(), [6, 0]);
        assert_eq!(p.received(), [10, 0]);
    }

    #[test]
    fn rate_gate_keeps_every_tenth_of_30fps_and_all_of_3fps() {
        let mut g = RateGate::new(3.0);
        let kept: Vec<u64> = (0..61u64)
            .filter(|i| g.admit((*i as f64 * 1e9 / 30.0).round() as u64))
            .collect();
        assert_eq!(kept, [0, 10, 20, 30, 40, 50, 60]);
        let mut g = RateGate::new(3.0);
        assert!((0..20u64).all(|i| g.admit((i as f64 * 1e9 / 3.0).round() as u64)));
        // backwards: starts over
        assert!(g.admit(0));
        let mut all = RateGate::new(0.0);
        assert!((0..5).all(|i| all.admit(i)));
    }
}
