//! A Gaussian hidden semi-Markov model (explicit-duration HMM) on any embedding (paper
//! Sec. IV, Table I's HSMM column: K = 30 states, a multivariate Gaussian per state): a
//! state emits a whole segment whose length is drawn from its own duration distribution
//! (non-parametric over 1..=`max_duration` frames), then moves to another state (no self
//! transitions). Forward-backward over segments, Viterbi over segments and EM, all in log
//! space; O(T K D) per pass for T frames, K states and D the longest duration.
//!
//! The model is started from a fitted [`GaussianHmm`] ([`GaussianHsmm::from_hmm`]): its
//! Gaussians, its start probabilities, and durations and transitions counted on its
//! Viterbi paths. The greedy state -> label map is [`crate::hmm::fit_state_map`], as for
//! the HMM. Regularisation is the HMM's (a state no frame visits keeps its mean and takes
//! the pooled covariance; singular covariances get a ridge), and every duration and
//! transition keeps a probability above 1e-300, so no score is ever NaN.
//!
//! The recursions ([`forward`], [`backward`], [`viterbi`], [`posteriors`]) take log
//! emissions T x K, so they are checked against brute-force enumeration of every
//! segmentation of tiny chains (unit tests below).

use crate::chain::log_sum_exp;
use crate::hmm::GaussianHmm;
use nalgebra::DMatrix;

/// Explicit-duration HMM parameters in log space, for the recursions.
#[derive(Debug, Clone, PartialEq)]
pub struct LogParams {
    /// log P(first segment's state) (K).
    pub start: Vec<f64>,
    /// log P(j | i) between segments (K x K; the diagonal is -inf unless K = 1).
    pub trans: DMatrix<f64>,
    /// log P(duration = d + 1 | state j) at `[(j, d)]` (K x D).
    pub duration: DMatrix<f64>,
}

impl LogParams {
    fn k(&self) -> usize {
        self.start.len()
    }

    fn d(&self) -> usize {
        self.duration.ncols()
    }
}

/// Cumulative sums of the log emissions: `c[(t, j)]` = sum of rows `0..t` (T+1 x K).
fn cumulative(unary: &DMatrix<f64>) -> DMatrix<f64> {
    let (t, k) = (unary.nrows(), unary.ncols());
    let mut c = DMatrix::zeros(t + 1, k);
    for i in 0..t {
        for j in 0..k {
            c[(i + 1, j)] = c[(i, j)] + unary[(i, j)];
        }
    }
    c
}

/// The forward pass. Returns the log-likelihood, log alpha (segment of j ends at t,
/// T x K) and log alpha* (segment of j starts at t, T x K).
pub fn forward(p: &LogParams, unary: &DMatrix<f64>) -> (f64, DMatrix<f64>, DMatrix<f64>) {
    let (t_len, k, dmax) = (unary.nrows(), p.k(), p.d());
    let c = cumulative(unary);
    let mut a = DMatrix::from_element(t_len, k, f64::NEG_INFINITY);
    let mut s = DMatrix::from_element(t_len, k, f64::NEG_INFINITY);
    let mut buf = Vec::with_capacity(k.max(dmax));
    for t in 0..t_len {
        for j in 0..k {
            s[(t, j)] = if t == 0 {
                p.start[j]
            } else {
                buf.clear();
                buf.extend((0..k).map(|i| a[(t - 1, i)] + p.trans[(i, j)]));
                log_sum_exp(&buf)
            };
        }
        for j in 0..k {
            buf.clear();
            for d in 1..=dmax.min(t + 1) {
                let b = t + 1 - d;
                buf.push(s[(b, j)] + p.duration[(j, d - 1)] + c[(t + 1, j)] - c[(b, j)]);
            }
            a[(t, j)] = log_sum_exp(&buf);
        }
    }
    let ll = if t_len == 0 {
        0.0
    } else {
        log_sum_exp(&(0..k).map(|j| a[(t_len - 1, j)]).collect::<Vec<_>>())
    };
    (ll, a, s)
}

/// The backward pass: log beta (rest of the data given a segment of j ended at t) and
/// log beta* (the data from t on given a segment of j starts at t), both T x K.
pub fn backward(p: &LogParams, unary: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let (t_len, k, dmax) = (unary.nrows(), p.k(), p.d());
    let c = cumulative(unary);
    let mut b = DMatrix::from_element(t_len, k, f64::NEG_INFINITY);
    let mut s = DMatrix::from_element(t_len, k, f64::NEG_INFINITY);
    let mut buf = Vec::with_capacity(k.max(dmax));
    for t in (0..t_len).rev() {
        for j in 0..k {
            b[(t, j)] = if t + 1 == t_len {
                0.0
            } else {
                buf.clear();
                buf.extend((0..k).map(|n| p.trans[(j, n)] + s[(t + 1, n)]));
                log_sum_exp(&buf)
            };
        }
        for j in 0..k {
            buf.clear();
            for d in 1..=dmax.min(t_len - t) {
                let e = t + d - 1;
                buf.push(p.duration[(j, d - 1)] + c[(e + 1, j)] - c[(t, j)] + b[(e, j)]);
            }
            s[(t, j)] = log_sum_exp(&buf);
        }
    }
    (b, s)
}

/// Expected sufficient statistics of one sequence under `p`.
#[derive(Debug, Clone, PartialEq)]
pub struct Posteriors {
    /// The log-likelihood.
    pub log_likelihood: f64,
    /// P(frame t is in a segment of state j) (T x K); rows sum to 1.
    pub frames: DMatrix<f64>,
    /// Expected number of first segments in each state (K).
    pub start: Vec<f64>,
    /// Expected transitions i -> j (K x K).
    pub trans: DMatrix<f64>,
    /// Expected segments of state j lasting d + 1 frames at `[(j, d)]` (K x D).
    pub duration: DMatrix<f64>,
}

/// Forward-backward over segments: the posteriors EM needs.
pub fn posteriors(p: &LogParams, unary: &DMatrix<f64>) -> Posteriors {
    let (t_len, k, dmax) = (unary.nrows(), p.k(), p.d());
    let (ll, a, astar) = forward(p, unary);
    let (b, bstar) = backward(p, unary);
    let c = cumulative(unary);
    let mut diff = DMatrix::<f64>::zeros(t_len + 1, k);
    let mut duration = DMatrix::zeros(k, dmax);
    let mut start = vec![0.0; k];
    let mut trans = DMatrix::zeros(k, k);
    if t_len == 0 || !ll.is_finite() {
        return Posteriors {
            log_likelihood: ll,
            frames: DMatrix::zeros(t_len, k),
            start,
            trans,
            duration,
        };
    }
    for s in 0..t_len {
        for j in 0..k {
            let head = astar[(s, j)];
            if head == f64::NEG_INFINITY {
                continue;
            }
            for d in 1..=dmax.min(t_len - s) {
                let e = s + d - 1;
                let lp = head + p.duration[(j, d - 1)] + c[(e + 1, j)] - c[(s, j)] + b[(e, j)] - ll;
                let w = lp.exp();
                if w == 0.0 {
                    continue;
                }
                duration[(j, d - 1)] += w;
                diff[(s, j)] += w;
                diff[(e + 1, j)] -= w;
                if s == 0 {
                    start[j] += w;
                }
            }
        }
    }
    for t in 0..t_len.saturating_sub(1) {
        for i in 0..k {
            for j in 0..k {
                trans[(i, j)] += (a[(t, i)] + p.trans[(i, j)] + bstar[(t + 1, j)] - ll).exp();
            }
        }
    }
    let mut frames = DMatrix::zeros(t_len, k);
    let mut run = vec![0.0f64; k];
    for t in 0..t_len {
        for j in 0..k {
            run[j] += diff[(t, j)];
            frames[(t, j)] = run[j].max(0.0);
        }
    }
    Posteriors {
        log_likelihood: ll,
        frames,
        start,
        trans,
        duration,
    }
}

/// The best segmentation: its log-probability and the state of every frame. Ties go to
/// the smaller state, then the shorter duration. An empty sequence has score 0.
pub fn viterbi(p: &LogParams, unary: &DMatrix<f64>) -> (f64, Vec<usize>) {
    let (t_len, k, dmax) = (unary.nrows(), p.k(), p.d());
    if t_len == 0 {
        return (0.0, Vec::new());
    }
    let c = cumulative(unary);
    let mut v = DMatrix::from_element(t_len, k, f64::NEG_INFINITY);
    let mut vs = DMatrix::from_element(t_len, k, f64::NEG_INFINITY);
    let mut from = vec![vec![0usize; k]; t_len];
    let mut dur = vec![vec![1usize; k]; t_len];
    for t in 0..t_len {
        for j in 0..k {
            if t == 0 {
                vs[(t, j)] = p.start[j];
            } else {
                let (best, arg) = (0..k)
                    .map(|i| (v[(t - 1, i)] + p.trans[(i, j)], i))
                    .fold((f64::NEG_INFINITY, 0), |x, y| if y.0 > x.0 { y } else { x });
                vs[(t, j)] = best;
                from[t][j] = arg;
            }
        }
        for j in 0..k {
            let (best, arg) = (1..=dmax.min(t + 1))
                .map(|d| {
                    let b = t + 1 - d;
                    (
                        vs[(b, j)] + p.duration[(j, d - 1)] + c[(t + 1, j)] - c[(b, j)],
                        d,
                    )
                })
                .fold((f64::NEG_INFINITY, 1), |x, y| if y.0 > x.0 { y } else { x });
            v[(t, j)] = best;
            dur[t][j] = arg;
        }
    }
    let (mut best, mut j) = (f64::NEG_INFINITY, 0);
    for s in 0..k {
        if v[(t_len - 1, s)] > best {
            best = v[(t_len - 1, s)];
            j = s;
        }
    }
    let mut path = vec![j; t_len];
    let mut end = t_len; // exclusive end of the segment being traced
    while end > 0 {
        let d = dur[end - 1][j].clamp(1, end);
        let begin = end - d;
        for slot in &mut path[begin..end] {
            *slot = j;
        }
        if begin > 0 {
            j = from[begin][j];
        }
        end = begin;
    }
    (best, path)
}

/// A Gaussian HSMM: the Gaussians of `emit` (its own start and transitions are unused),
/// segment starts, transitions between segments and a duration distribution per state.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianHsmm {
    /// The Gaussians (and their regularisation).
    pub emit: GaussianHmm,
    /// P(first segment's state) (K).
    pub start: Vec<f64>,
    /// P(j | i) between segments (K x K), zero diagonal unless K = 1.
    pub trans: DMatrix<f64>,
    /// P(duration = d + 1 | j) at `[(j, d)]` (K x D).
    pub duration: DMatrix<f64>,
}

/// Probabilities are kept above this before their log is taken.
const FLOOR: f64 = 1e-300;

impl GaussianHsmm {
    /// States.
    pub fn states(&self) -> usize {
        self.start.len()
    }

    /// The longest duration in frames.
    pub fn max_duration(&self) -> usize {
        self.duration.ncols()
    }

    /// Starts from a fitted HMM: its Gaussians and starts; durations are the run lengths
    /// of its Viterbi paths over `seqs` (runs longer than `max_duration` count as runs of
    /// `max_duration`), transitions the changes of state along them, each with a
    /// pseudo-count of 1 so that every duration and transition stays possible.
    pub fn from_hmm(hmm: &GaussianHmm, seqs: &[DMatrix<f64>], max_duration: usize) -> Self {
        let k = hmm.states();
        let dmax = max_duration.max(1);
        let mut dur = DMatrix::from_element(k, dmax, 1.0);
        let mut trans = DMatrix::from_element(k, k, 1.0);
        for x in seqs {
            let (_, path) = hmm.viterbi(x);
            let mut i = 0;
            while i < path.len() {
                let mut e = i;
                while e + 1 < path.len() && path[e + 1] == path[i] {
                    e += 1;
                }
                let n = e + 1 - i;
                dur[(path[i], n.min(dmax) - 1)] += 1.0;
                if e + 1 < path.len() {
                    trans[(path[i], path[e + 1])] += 1.0;
                }
                i = e + 1;
            }
        }
        let mut m = Self {
            emit: hmm.clone(),
            start: hmm.start.clone(),
            trans,
            duration: dur,
        };
        m.normalise();
        m
    }

    /// Rows of `trans` and `duration` and `start` summing to 1, the diagonal of `trans`
    /// zero (K > 1); a row with nothing in it becomes uniform.
    fn normalise(&mut self) {
        let k = self.states();
        if k > 1 {
            for i in 0..k {
                self.trans[(i, i)] = 0.0;
            }
        }
        let rows = |m: &mut DMatrix<f64>, skip_diag: bool| {
            for i in 0..m.nrows() {
                let s: f64 = m.row(i).iter().sum();
                let n = m.ncols() - usize::from(skip_diag);
                for j in 0..m.ncols() {
                    if skip_diag && i == j {
                        continue;
                    }
                    m[(i, j)] = if s > 0.0 && s.is_finite() {
                        m[(i, j)] / s
                    } else {
                        1.0 / n.max(1) as f64
                    };
                }
            }
        };
        rows(&mut self.trans, k > 1);
        rows(&mut self.duration, false);
        let s: f64 = self.start.iter().sum();
        for v in &mut self.start {
            *v = if s > 0.0 && s.is_finite() {
                *v / s
            } else {
                1.0 / k as f64
            };
        }
    }

    /// The parameters in log space (probabilities floored at 1e-300; the diagonal of the
    /// transitions is -inf when K > 1).
    pub fn log_params(&self) -> LogParams {
        let ln = |p: f64| p.max(FLOOR).ln();
        let k = self.states();
        let mut trans = self.trans.map(ln);
        if k > 1 {
            for i in 0..k {
                trans[(i, i)] = f64::NEG_INFINITY;
            }
        }
        LogParams {
            start: self.start.iter().map(|p| ln(*p)).collect(),
            trans,
            duration: self.duration.map(ln),
        }
    }

    /// Log-likelihood of a sequence (rows are frames). -inf when no segmentation fits
    /// (only K = 1 with a sequence longer than the longest duration).
    pub fn score(&self, x: &DMatrix<f64>) -> f64 {
        forward(&self.log_params(), &self.emit.log_emissions(x)).0
    }

    /// The most likely state of every frame under the best segmentation, and its
    /// log-probability.
    pub fn viterbi(&self, x: &DMatrix<f64>) -> (f64, Vec<usize>) {
        viterbi(&self.log_params(), &self.emit.log_emissions(x))
    }

    /// One EM step over `seqs`; returns the log-likelihood before the step.
    pub fn em_step(&mut self, seqs: &[DMatrix<f64>]) -> f64 {
        let lp = self.log_params();
        let k = self.states();
        let mut start = vec![0.0; k];
        let mut trans = DMatrix::zeros(k, k);
        let mut duration = DMatrix::zeros(k, self.max_duration());
        let mut gammas = Vec::with_capacity(seqs.len());
        let mut total = 0.0;
        for x in seqs {
            let post = posteriors(&lp, &self.emit.log_emissions(x));
            total += post.log_likelihood;
            for (a, b) in start.iter_mut().zip(&post.start) {
                *a += b;
            }
            trans += &post.trans;
            duration += &post.duration;
            gammas.push(post.frames);
        }
        self.start = start;
        self.trans = trans;
        self.duration = duration;
        self.normalise();
        self.emit.update_gaussians(seqs, &gammas);
        total
    }

    /// EM until the log-likelihood gains less than `tol` or `iters` steps; returns the
    /// log-likelihood at the start of each step.
    pub fn fit(&mut self, seqs: &[DMatrix<f64>], iters: usize, tol: f64) -> Vec<f64> {
        let mut history = Vec::new();
        for _ in 0..iters {
            let before = self.em_step(seqs);
            history.push(before);
            if !before.is_finite()
                || history.len() >= 2 && (before - history[history.len() - 2]).abs() < tol
            {
                break;
            }
        }
        history
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_params(k: usize, dmax: usize, rng: &mut ChaCha8Rng) -> LogParams {
        let mut norm = |n: usize, skip: Option<usize>| -> Vec<f64> {
            let v: Vec<f64> = (0..n)
                .map(|i| {
                    if Some(i) == skip {
                        0.0
                    } else {
                        rng.random_range(0.1..1.0)
                    }
                })
                .collect();
            let s: f64 = v.iter().sum();
            v.iter()
                .map(|x| {
                    if *x == 0.0 {
                        f64::NEG_INFINITY
                    } else {
                        (x / s).ln()
                    }
                })
                .collect()
        };
        let start = norm(k, None);
        let trans_rows: Vec<Vec<f64>> = (0..k).map(|i| norm(k, Some(i))).collect();
        let dur_rows: Vec<Vec<f64>> = (0..k).map(|_| norm(dmax, None)).collect();
        LogParams {
            start,
            trans: DMatrix::from_fn(k, k, |i, j| trans_rows[i][j]),
            duration: DMatrix::from_fn(k, dmax, |i, d| dur_rows[i][d]),
        }
    }

    /// Every segmentation of `t` frames into (state, duration) runs: (log-prob, path).
    fn enumerate(p: &LogParams, u: &DMatrix<f64>) -> Vec<(f64, Vec<usize>)> {
        fn go(
            p: &LogParams,
            u: &DMatrix<f64>,
            at: usize,
            prev: Option<usize>,
            score: f64,
            path: &mut Vec<usize>,
            out: &mut Vec<(f64, Vec<usize>)>,
        ) {
            let t = u.nrows();
            if at == t {
                out.push((score, path.clone()));
                return;
            }
            for j in 0..p.start.len() {
                let enter = match prev {
                    None => p.start[j],
                    Some(i) => p.trans[(i, j)],
                };
                if enter == f64::NEG_INFINITY {
                    continue;
                }
                for d in 1..=p.duration.ncols().min(t - at) {
                    let e: f64 = (at..at + d).map(|f| u[(f, j)]).sum();
                    path.extend(std::iter::repeat_n(j, d));
                    go(
                        p,
                        u,
                        at + d,
                        Some(j),
                        score + enter + p.duration[(j, d - 1)] + e,
                        path,
                        out,
                    );
                    path.truncate(at);
                }
            }
        }
        let mut out = Vec::new();
        go(p, u, 0, None, 0.0, &mut Vec::new(), &mut out);
        out
    }

    #[test]
    fn forward_viterbi_and_posteriors_equal_brute_force_enumeration() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for (k, dmax, t) in [(2, 3, 5), (3, 2, 6), (3, 4, 4), (2, 6, 6)] {
            let p = random_params(k, dmax, &mut rng);
            let u = DMatrix::from_fn(t, k, |_, _| rng.random_range(-3.0..0.0));
            let all = enumerate(&p, &u);
            let scores: Vec<f64> = all.iter().map(|a| a.0).collect();
            let z = log_sum_exp(&scores);
            let (ll, _, _) = forward(&p, &u);
            assert!((ll - z).abs() < 1e-10, "K={k} D={dmax} T={t}: {ll} vs {z}");
            let (_, bstar) = backward(&p, &u);
            let z_back = log_sum_exp(
                &(0..k)
                    .map(|j| p.start[j] + bstar[(0, j)])
                    .collect::<Vec<_>>(),
            );
            assert!((z_back - z).abs() < 1e-10, "backward {z_back} vs {z}");
            let best = all.iter().map(|a| a.0).fold(f64::NEG_INFINITY, f64::max);
            let (vb, path) = viterbi(&p, &u);
            assert!((vb - best).abs() < 1e-10, "viterbi {vb} vs {best}");
            let hit = all
                .iter()
                .find(|a| (a.0 - best).abs() < 1e-12)
                .map(|a| &a.1);
            assert_eq!(Some(&path), hit);
            // frame posteriors: the probability mass of segmentations through (t, j)
            let post = posteriors(&p, &u);
            for f in 0..t {
                for j in 0..k {
                    let mass: f64 = all
                        .iter()
                        .filter(|a| a.1[f] == j)
                        .map(|a| (a.0 - z).exp())
                        .sum();
                    assert!((post.frames[(f, j)] - mass).abs() < 1e-9, "gamma({f},{j})");
                }
            }
            let segs: f64 = post.duration.iter().sum();
            let expected: f64 = all
                .iter()
                .map(|a| {
                    let runs = 1 + a.1.windows(2).filter(|w| w[0] != w[1]).count();
                    runs as f64 * (a.0 - z).exp()
                })
                .sum();
            // adjacent segments never share a state, so runs = segments
            assert!(
                (segs - expected).abs() < 1e-9,
                "segments {segs} vs {expected}"
            );
            let tr: f64 = post.trans.iter().sum();
            assert!((tr - (expected - 1.0)).abs() < 1e-9);
        }
    }

    fn two_state_data(seed: u64) -> Vec<DMatrix<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..3)
            .map(|_| {
                let mut states = Vec::new();
                let mut s = 0usize;
                while states.len() < 80 {
                    let d = rng.random_range(6..12);
                    states.extend(std::iter::repeat_n(s, d));
                    s = 1 - s;
                }
                states.truncate(80);
                DMatrix::from_fn(80, 2, |i, _| {
                    let m = if states[i] == 0 { -1.0 } else { 1.0 };
                    m + rng.random_range(-1.2..1.2)
                })
            })
            .collect()
    }

    #[test]
    fn em_never_decreases_the_likelihood_and_stays_finite() {
        let data = two_state_data(1);
        let mut h = GaussianHmm::init(&data, 2, 0);
        h.fit(&data, 10, 1e-9);
        let mut m = GaussianHsmm::from_hmm(&h, &data, 16);
        let hist = m.fit(&data, 15, 1e-12);
        for w in hist.windows(2) {
            assert!(w[1] >= w[0] - 1e-6, "{hist:?}");
        }
        for j in 0..2 {
            assert_eq!(m.trans[(j, j)], 0.0);
            assert!((m.duration.row(j).sum() - 1.0).abs() < 1e-9);
        }
        // the HSMM's durations smooth the noisy frames better than the HMM's path
        let (_, path) = m.viterbi(&data[0]);
        let runs = 1 + path.windows(2).filter(|w| w[0] != w[1]).count();
        assert!((5..=16).contains(&runs), "{runs} runs");
    }

    #[test]
    fn degenerate_data_stays_finite() {
        let data = vec![DMatrix::from_element(30, 3, 0.5)];
        let mut h = GaussianHmm::init(&data, 3, 0);
        h.fit(&data, 3, 1e-9);
        let mut m = GaussianHsmm::from_hmm(&h, &data, 8);
        m.fit(&data, 3, 1e-9);
        let (lp, path) = m.viterbi(&data[0]);
        assert!(lp.is_finite() && path.len() == 30);
        assert!(m.score(&data[0]).is_finite());
        assert!(m.duration.iter().all(|v| v.is_finite()));
    }
}
