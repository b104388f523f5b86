//! A Gaussian hidden Markov model on any embedding (paper Sec. IV, Table I's HMM
//! column: K = 30 states, a multivariate Gaussian per state), in log space: the forward
//! and backward passes, Viterbi, Baum-Welch EM, and the greedy state -> label map
//! fitted on training sequences and applied after Viterbi on test ones.
//!
//! Numerics follow hmmlearn's `GaussianHMM(covariance_type="full")` (checked to 1e-6 on
//! the same parameters and data: log-likelihood, Viterbi path and log-probability, and
//! one EM step; `tests/golden/make_hmm_expected.py`). Where hmmlearn would produce NaN
//! we regularise, as documented on [`GaussianHmm::reg`]:
//! - a covariance is made positive definite by adding `reg x (trace / D) x I` (plus
//!   1e-9) before its Cholesky factor is taken, doubling the ridge until it succeeds;
//! - a state that no frame visits in an EM step keeps its mean, and takes the data's
//!   pooled covariance;
//! - probabilities of transitions and starts never seen are kept above 1e-300 (no -inf).

use crate::chain;
use nalgebra::{Cholesky, DMatrix, DVector, Dyn};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub use crate::chain::log_sum_exp;

/// A Gaussian HMM with full covariances.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianHmm {
    /// Start probabilities (K).
    pub start: Vec<f64>,
    /// Transition probabilities, `trans[(i, j)]` = P(j | i) (K x K).
    pub trans: DMatrix<f64>,
    /// Means (K of D).
    pub means: Vec<DVector<f64>>,
    /// Covariances (K of D x D).
    pub covs: Vec<DMatrix<f64>>,
    /// Relative ridge: `reg x (trace / D) x I` is added to every covariance when its
    /// factor is taken (and doubled until the matrix is positive definite). 0 reproduces
    /// hmmlearn exactly where its covariances are positive definite.
    pub reg: f64,
}

/// A Cholesky factor and log-determinant per state, for log-densities.
struct Factors {
    chol: Vec<Cholesky<f64, Dyn>>,
    log_det: Vec<f64>,
}

fn factor(c: &DMatrix<f64>, reg: f64) -> Cholesky<f64, Dyn> {
    let d = c.nrows();
    let scale = (c.trace() / d.max(1) as f64).abs().max(1e-12);
    let mut ridge = reg * scale;
    if c.iter().all(|v| v.is_finite()) {
        for _ in 0..80 {
            let m = c + DMatrix::identity(d, d) * ridge;
            if let Some(ch) = Cholesky::new(m) {
                return ch;
            }
            ridge = (ridge * 2.0).max(1e-9 * scale.max(1.0));
        }
    }
    // not finite, or beyond any ridge: the identity (documented regularisation)
    Cholesky::new(DMatrix::identity(d, d)).unwrap_or_else(|| unreachable!("I is positive definite"))
}

impl GaussianHmm {
    /// States.
    pub fn states(&self) -> usize {
        self.start.len()
    }

    /// Dimensions.
    pub fn dims(&self) -> usize {
        self.means.first().map_or(0, |m| m.len())
    }

    /// A model for `k` states initialised on `seqs` (rows are frames): means by k-means
    /// (k-means++ seeding, 10 Lloyd steps, seed `seed`), every covariance the pooled
    /// covariance, uniform starts, transitions staying with probability 0.9.
    pub fn init(seqs: &[DMatrix<f64>], k: usize, seed: u64) -> Self {
        let rows: Vec<DVector<f64>> = seqs
            .iter()
            .flat_map(|s| (0..s.nrows()).map(move |i| s.row(i).transpose()))
            .collect();
        let d = rows.first().map_or(0, |r| r.len());
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut means: Vec<DVector<f64>> = Vec::with_capacity(k);
        if !rows.is_empty() {
            means.push(rows[rng.random_range(0..rows.len())].clone());
            while means.len() < k {
                let d2: Vec<f64> = rows
                    .iter()
                    .map(|r| {
                        means
                            .iter()
                            .map(|m| (r - m).norm_squared())
                            .fold(f64::INFINITY, f64::min)
                    })
                    .collect();
                let total: f64 = d2.iter().sum();
                let mut u = rng.random_range(0.0..1.0) * total;
                let mut pick = rows.len() - 1;
                for (i, v) in d2.iter().enumerate() {
                    if u < *v {
                        pick = i;
                        break;
                    }
                    u -= v;
                }
                means.push(rows[pick].clone());
            }
            for _ in 0..10 {
                let mut sum = vec![DVector::zeros(d); k];
                let mut n = vec![0usize; k];
                for r in &rows {
                    let j = (0..k)
                        .min_by(|&a, &b| {
                            (r - &means[a])
                                .norm_squared()
                                .total_cmp(&(r - &means[b]).norm_squared())
                        })
                        .unwrap_or(0);
                    sum[j] += r;
                    n[j] += 1;
                }
                for j in 0..k {
                    if n[j] > 0 {
                        means[j] = &sum[j] / n[j] as f64;
                    }
                }
            }
        } else {
            means = vec![DVector::zeros(d); k];
        }
        let cov = pooled_cov(&rows, d);
        let mut trans = DMatrix::from_element(k, k, 0.1 / (k.max(2) - 1) as f64);
        for i in 0..k {
            trans[(i, i)] = if k == 1 { 1.0 } else { 0.9 };
        }
        Self {
            start: vec![1.0 / k as f64; k],
            trans,
            means,
            covs: vec![cov; k],
            reg: 1e-3,
        }
    }

    fn factors(&self) -> Factors {
        let chol: Vec<_> = self.covs.iter().map(|c| factor(c, self.reg)).collect();
        let log_det = chol
            .iter()
            .map(|c| 2.0 * c.l().diagonal().iter().map(|v| v.ln()).sum::<f64>())
            .collect();
        Factors { chol, log_det }
    }

    /// Log-density of every frame under every state (T x K).
    pub fn log_emissions(&self, x: &DMatrix<f64>) -> DMatrix<f64> {
        let f = self.factors();
        let (t, k, d) = (x.nrows(), self.states(), self.dims());
        let c = -0.5 * d as f64 * (2.0 * std::f64::consts::PI).ln();
        DMatrix::from_fn(t, k, |i, j| {
            let diff = x.row(i).transpose() - &self.means[j];
            let z = f.chol[j].l().solve_lower_triangular(&diff).unwrap_or(diff);
            c - 0.5 * f.log_det[j] - 0.5 * z.norm_squared()
        })
    }

    fn log_params(&self) -> (Vec<f64>, DMatrix<f64>) {
        let ln = |p: f64| p.max(1e-300).ln();
        (
            self.start.iter().map(|p| ln(*p)).collect(),
            self.trans.map(ln),
        )
    }

    /// Forward pass: log-likelihood and log alpha (T x K).
    fn forward(&self, le: &DMatrix<f64>) -> (f64, DMatrix<f64>) {
        let (ls, lt) = self.log_params();
        chain::forward(&ls, &lt, le)
    }

    fn backward(&self, le: &DMatrix<f64>) -> DMatrix<f64> {
        chain::backward(&self.log_params().1, le)
    }

    /// Log-likelihood of a sequence (hmmlearn's `score`).
    pub fn score(&self, x: &DMatrix<f64>) -> f64 {
        if x.nrows() == 0 {
            return 0.0;
        }
        self.forward(&self.log_emissions(x)).0
    }

    /// The most likely state path and its log-probability (hmmlearn's `decode`).
    pub fn viterbi(&self, x: &DMatrix<f64>) -> (f64, Vec<usize>) {
        if x.nrows() == 0 {
            return (0.0, Vec::new());
        }
        let (ls, lt) = self.log_params();
        chain::viterbi(&ls, &lt, &self.log_emissions(x))
    }

    /// One Baum-Welch step over `seqs`; returns the log-likelihood before the step.
    pub fn em_step(&mut self, seqs: &[DMatrix<f64>]) -> f64 {
        let k = self.states();
        let mut start = vec![0.0; k];
        let mut trans = DMatrix::zeros(k, k);
        let mut gammas = Vec::with_capacity(seqs.len());
        let mut total = 0.0;
        let (_, lt) = self.log_params();
        for x in seqs {
            let t = x.nrows();
            if t == 0 {
                gammas.push(DMatrix::zeros(0, k));
                continue;
            }
            let le = self.log_emissions(x);
            let (ll, a) = self.forward(&le);
            let b = self.backward(&le);
            total += ll;
            let g = DMatrix::from_fn(t, k, |i, j| (a[(i, j)] + b[(i, j)] - ll).exp());
            for j in 0..k {
                start[j] += g[(0, j)];
            }
            for i in 0..t.saturating_sub(1) {
                for p in 0..k {
                    for j in 0..k {
                        trans[(p, j)] +=
                            (a[(i, p)] + lt[(p, j)] + le[(i + 1, j)] + b[(i + 1, j)] - ll).exp();
                    }
                }
            }
            gammas.push(g);
        }
        let ssum: f64 = start.iter().sum();
        self.start = start.iter().map(|s| s / ssum.max(1e-300)).collect();
        for p in 0..k {
            let rs: f64 = trans.row(p).sum();
            if rs > 0.0 {
                for j in 0..k {
                    self.trans[(p, j)] = trans[(p, j)] / rs;
                }
            }
        }
        self.update_gaussians(seqs, &gammas);
        total
    }

    /// The M-step of the Gaussians from frame posteriors (`gammas[s]` is T x K for
    /// `seqs[s]`): weighted means and covariances; a state with no weight keeps its mean
    /// and takes the pooled covariance of all frames. Shared with the HSMM.
    pub fn update_gaussians(&mut self, seqs: &[DMatrix<f64>], gammas: &[DMatrix<f64>]) {
        let (k, d) = (self.states(), self.dims());
        let mut post = vec![0.0; k];
        let mut sx = vec![DVector::zeros(d); k];
        let mut sxx = vec![DMatrix::zeros(d, d); k];
        let mut rows = Vec::new();
        for (x, g) in seqs.iter().zip(gammas) {
            for i in 0..x.nrows().min(g.nrows()) {
                let xi = x.row(i).transpose();
                let outer = &xi * xi.transpose();
                for j in 0..k {
                    let w = g[(i, j)];
                    post[j] += w;
                    sx[j] += &xi * w;
                    sxx[j] += &outer * w;
                }
                rows.push(xi);
            }
        }
        let pooled = pooled_cov(&rows, d);
        for j in 0..k {
            if post[j] < 1e-10 {
                // a state no frame visits: its mean stays, it takes the pooled covariance
                self.covs[j] = pooled.clone();
                continue;
            }
            let m = &sx[j] / post[j];
            let c = &sxx[j] / post[j] - &m * m.transpose();
            self.means[j] = m;
            self.covs[j] = (&c + c.transpose()) * 0.5;
        }
    }

    /// EM until the log-likelihood gains less than `tol` or `iters` steps; returns the
    /// log-likelihood at the start of each step (the model's before that step's update).
    pub fn fit(&mut self, seqs: &[DMatrix<f64>], iters: usize, tol: f64) -> Vec<f64> {
        let mut history = Vec::new();
        for _ in 0..iters {
            let before = self.em_step(seqs);
            history.push(before);
            if history.len() >= 2 && (before - history[history.len() - 2]).abs() < tol {
                break;
            }
        }
        history
    }
}

fn pooled_cov(rows: &[DVector<f64>], d: usize) -> DMatrix<f64> {
    let n = rows.len().max(1) as f64;
    let mean = rows.iter().fold(DVector::zeros(d), |a, r| a + r) / n;
    let mut c = DMatrix::zeros(d, d);
    for r in rows {
        let z = r - &mean;
        c += &z * z.transpose();
    }
    let c = c / n;
    if c.iter().all(|v| v.is_finite()) && c.trace() > 0.0 {
        c
    } else {
        DMatrix::identity(d, d)
    }
}

/// The greedy state -> label map: each state takes the label it co-occurs with most in
/// the training paths (ties to the smaller label); a state never visited takes the most
/// frequent label overall.
pub fn fit_state_map(
    paths: &[Vec<usize>],
    labels: &[Vec<usize>],
    states: usize,
    classes: usize,
) -> Vec<usize> {
    let mut counts = vec![vec![0usize; classes]; states];
    let mut overall = vec![0usize; classes];
    for (p, l) in paths.iter().zip(labels) {
        for (&s, &c) in p.iter().zip(l) {
            if s < states && c < classes {
                counts[s][c] += 1;
                overall[c] += 1;
            }
        }
    }
    let argmax = |v: &[usize]| {
        v.iter()
            .enumerate()
            .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))
            .map_or(0, |(i, _)| i)
    };
    let fallback = argmax(&overall);
    counts
        .iter()
        .map(|c| {
            if c.iter().sum::<usize>() == 0 {
                fallback
            } else {
                argmax(c)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_state_data(seed: u64) -> Vec<DMatrix<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..3)
            .map(|_| {
                let mut s = 0usize;
                let states: Vec<usize> = (0..60)
                    .map(|_| {
                        if rng.random_bool(0.1) {
                            s = 1 - s;
                        }
                        s
                    })
                    .collect();
                let noise: Vec<f64> = (0..120).map(|_| rng.random_range(-0.5..0.5)).collect();
                DMatrix::from_fn(60, 2, |i, c| {
                    let m = if states[i] == 0 { -2.0 } else { 2.0 };
                    m + noise[i * 2 + c]
                })
            })
            .collect()
    }

    #[test]
    fn em_never_decreases_the_likelihood_and_finds_two_clusters() {
        let data = two_state_data(3);
        let mut h = GaussianHmm::init(&data, 2, 0);
        let hist = h.fit(&data, 30, 1e-9);
        for w in hist.windows(2) {
            assert!(w[1] >= w[0] - 1e-6, "{hist:?}");
        }
        let mut m: Vec<f64> = h.means.iter().map(|m| m[0]).collect();
        m.sort_by(f64::total_cmp);
        assert!(
            (m[0] + 2.0).abs() < 0.3 && (m[1] - 2.0).abs() < 0.3,
            "{m:?}"
        );
    }

    #[test]
    fn degenerate_states_and_singular_covariances_stay_finite() {
        // every frame identical: zero covariance; 4 states for one point
        let data = vec![DMatrix::from_element(20, 3, 1.5)];
        let mut h = GaussianHmm::init(&data, 4, 1);
        h.fit(&data, 5, 1e-9);
        let s = h.score(&data[0]);
        assert!(s.is_finite(), "{s}");
        let (lp, path) = h.viterbi(&data[0]);
        assert!(lp.is_finite() && path.len() == 20);
        assert!(h.means.iter().all(|m| m.iter().all(|v| v.is_finite())));
        assert!(h.covs.iter().all(|c| c.iter().all(|v| v.is_finite())));
    }

    #[test]
    fn the_state_map_takes_each_states_majority() {
        let paths = vec![vec![0, 0, 1, 1, 1, 2]];
        let labels = vec![vec![5, 5, 3, 3, 4, 4]];
        assert_eq!(fit_state_map(&paths, &labels, 4, 6), vec![5, 3, 4, 3]);
    }
}
