//! A linear-chain CRF on any embedding (paper Sec. IV, Table I's CRF column: "32
//! potential functions"): unary potentials linear in the frame's embedding (one weight
//! per class and embedding dimension, so 32 potential functions per class for the 32-D
//! embeddings), a start potential and a class-to-class transition potential, trained by
//! maximum likelihood: exact forward-backward marginals give the gradient of the
//! negative log-likelihood, minimised with Adam and an L2 penalty. Decoding is Viterbi.
//!
//! `score(y | x) = s[y_0] + sum_t (W[y_t] . x_t + b[y_t]) + sum_{t>0} T[y_{t-1}, y_t]`,
//! `p(y | x) = exp(score) / Z(x)`, `log Z` by the forward recursion in log space
//! (checked against brute-force enumeration on tiny chains).

use crate::chain;
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

/// CRF parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Crf {
    /// Unary weights (C x D).
    pub w: DMatrix<f64>,
    /// Unary biases (C).
    pub b: Vec<f64>,
    /// Start potentials (C).
    pub start: Vec<f64>,
    /// Transition potentials (C x C), `trans[(i, j)]` from class i to j.
    pub trans: DMatrix<f64>,
}

/// Training settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrfTrain {
    /// Passes over the sequences.
    pub epochs: usize,
    /// Adam learning rate.
    pub lr: f64,
    /// L2 penalty on every parameter (per frame).
    pub l2: f64,
    /// Shuffling seed.
    pub seed: u64,
}

impl Default for CrfTrain {
    fn default() -> Self {
        Self {
            epochs: 30,
            lr: 0.05,
            l2: 1e-4,
            seed: 0,
        }
    }
}

/// The gradient of the negative log-likelihood, shaped like [`Crf`].
type Grad = Crf;

impl Crf {
    /// An all-zero CRF for `classes` classes on `dims`-dimensional frames.
    pub fn zeros(classes: usize, dims: usize) -> Self {
        Self {
            w: DMatrix::zeros(classes, dims),
            b: vec![0.0; classes],
            start: vec![0.0; classes],
            trans: DMatrix::zeros(classes, classes),
        }
    }

    /// Classes.
    pub fn classes(&self) -> usize {
        self.b.len()
    }

    /// Unary potentials of every frame (T x C).
    pub fn unary(&self, x: &DMatrix<f64>) -> DMatrix<f64> {
        let mut u = x * self.w.transpose();
        for mut r in u.row_iter_mut() {
            for (c, v) in r.iter_mut().enumerate() {
                *v += self.b[c];
            }
        }
        u
    }

    /// The score of a labelling.
    pub fn score(&self, x: &DMatrix<f64>, y: &[usize]) -> f64 {
        let u = self.unary(x);
        let mut s = self.start[y[0]];
        for (t, &c) in y.iter().enumerate() {
            s += u[(t, c)];
            if t > 0 {
                s += self.trans[(y[t - 1], c)];
            }
        }
        s
    }

    /// `log Z(x)`.
    pub fn log_partition(&self, x: &DMatrix<f64>) -> f64 {
        chain::forward(&self.start, &self.trans, &self.unary(x)).0
    }

    /// Negative log-likelihood of `y` and its gradient.
    pub fn nll_grad(&self, x: &DMatrix<f64>, y: &[usize]) -> (f64, Grad) {
        let (c, d, t) = (self.classes(), x.ncols(), x.nrows());
        let u = self.unary(x);
        let (lz, a) = chain::forward(&self.start, &self.trans, &u);
        let be = chain::backward(&self.trans, &u);
        let mut g = Crf::zeros(c, d);
        for i in 0..t {
            for j in 0..c {
                let p = (a[(i, j)] + be[(i, j)] - lz).exp() - f64::from(u8::from(y[i] == j));
                for k in 0..d {
                    g.w[(j, k)] += p * x[(i, k)];
                }
                g.b[j] += p;
                if i == 0 {
                    g.start[j] += p;
                }
            }
            if i + 1 < t {
                for p in 0..c {
                    for j in 0..c {
                        let m = (a[(i, p)] + self.trans[(p, j)] + u[(i + 1, j)] + be[(i + 1, j)]
                            - lz)
                            .exp();
                        g.trans[(p, j)] += m;
                    }
                }
                g.trans[(y[i], y[i + 1])] -= 1.0;
            }
        }
        (lz - self.score(x, y), g)
    }

    /// The most likely labelling (ties to the smaller class).
    pub fn viterbi(&self, x: &DMatrix<f64>) -> Vec<usize> {
        chain::viterbi(&self.start, &self.trans, &self.unary(x)).1
    }

    /// Trains on `(frames, labels)` sequences by Adam on the mean NLL per frame;
    /// returns each epoch's mean NLL per frame (each sequence's taken as it was visited).
    pub fn fit(&mut self, data: &[(DMatrix<f64>, Vec<usize>)], cfg: &CrfTrain) -> Vec<f64> {
        let flat = |p: &Crf| -> Vec<f64> {
            p.w.iter()
                .chain(&p.b)
                .chain(&p.start)
                .chain(p.trans.iter())
                .copied()
                .collect()
        };
        let mut m = vec![0.0; flat(self).len()];
        let mut v = m.clone();
        let mut step = 0i32;
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let mut order: Vec<usize> = (0..data.len()).collect();
        let mut history = Vec::new();
        for _ in 0..cfg.epochs {
            order.shuffle(&mut rng);
            let (mut total, mut frames) = (0.0, 0usize);
            for &i in &order {
                let (x, y) = &data[i];
                if y.is_empty() {
                    continue;
                }
                let (nll, g) = self.nll_grad(x, y);
                total += nll;
                frames += y.len();
                let n = y.len() as f64;
                let params = flat(self);
                let grad: Vec<f64> = flat(&g)
                    .iter()
                    .zip(&params)
                    .map(|(g, p)| g / n + cfg.l2 * p)
                    .collect();
                step += 1;
                let (b1, b2) = (0.9f64, 0.999f64);
                let mut newp = params;
                for k in 0..newp.len() {
                    m[k] = b1 * m[k] + (1.0 - b1) * grad[k];
                    v[k] = b2 * v[k] + (1.0 - b2) * grad[k] * grad[k];
                    let mh = m[k] / (1.0 - b1.powi(step));
                    let vh = v[k] / (1.0 - b2.powi(step));
                    newp[k] -= cfg.lr * mh / (vh.sqrt() + 1e-8);
                }
                self.set_flat(&newp);
            }
            history.push(total / frames.max(1) as f64);
        }
        history
    }

    fn set_flat(&mut self, p: &[f64]) {
        let (c, d) = (self.classes(), self.w.ncols());
        let mut it = p.iter().copied();
        for k in 0..c * d {
            self.w[k] = it.next().unwrap_or(0.0);
        }
        for v in self.b.iter_mut().chain(self.start.iter_mut()) {
            *v = it.next().unwrap_or(0.0);
        }
        for k in 0..c * c {
            self.trans[k] = it.next().unwrap_or(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    fn random_crf(c: usize, d: usize, seed: u64) -> Crf {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut r = || rng.random_range(-1.0..1.0);
        Crf {
            w: DMatrix::from_fn(c, d, |_, _| r()),
            b: (0..c).map(|_| r()).collect(),
            start: (0..c).map(|_| r()).collect(),
            trans: DMatrix::from_fn(c, c, |_, _| r()),
        }
    }

    #[test]
    fn the_partition_function_equals_brute_force_enumeration() {
        for (c, t, seed) in [(2, 1, 1), (3, 4, 2), (4, 3, 3), (2, 6, 4)] {
            let crf = random_crf(c, 2, seed);
            let mut rng = ChaCha8Rng::seed_from_u64(seed + 10);
            let x = DMatrix::from_fn(t, 2, |_, _| rng.random_range(-2.0..2.0));
            let mut scores = Vec::new();
            for code in 0..c.pow(t as u32) {
                let y: Vec<usize> = (0..t).map(|i| code / c.pow(i as u32) % c).collect();
                scores.push(crf.score(&x, &y));
            }
            let brute = chain::log_sum_exp(&scores);
            let lz = crf.log_partition(&x);
            assert!((lz - brute).abs() < 1e-10, "C={c} T={t}: {lz} vs {brute}");
        }
    }

    #[test]
    fn the_gradient_matches_finite_differences() {
        let crf = random_crf(3, 2, 7);
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let x = DMatrix::from_fn(5, 2, |_, _| rng.random_range(-1.0..1.0));
        let y = vec![0, 0, 2, 1, 1];
        let (_, g) = crf.nll_grad(&x, &y);
        let h = 1e-6;
        let nll = |c: &Crf| c.nll_grad(&x, &y).0;
        for k in 0..6 {
            let (mut a, mut b) = (crf.clone(), crf.clone());
            a.w[k] += h;
            b.w[k] -= h;
            let fd = (nll(&a) - nll(&b)) / (2.0 * h);
            assert!((fd - g.w[k]).abs() < 1e-5, "w[{k}]: {fd} vs {}", g.w[k]);
        }
        for k in 0..9 {
            let (mut a, mut b) = (crf.clone(), crf.clone());
            a.trans[k] += h;
            b.trans[k] -= h;
            let fd = (nll(&a) - nll(&b)) / (2.0 * h);
            assert!(
                (fd - g.trans[k]).abs() < 1e-5,
                "trans[{k}]: {fd} vs {}",
                g.trans[k]
            );
        }
    }

    #[test]
    fn training_learns_a_sticky_two_class_chain() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let data: Vec<(DMatrix<f64>, Vec<usize>)> = (0..6)
            .map(|_| {
                let mut s = 0usize;
                let y: Vec<usize> = (0..40)
                    .map(|_| {
                        if rng.random_bool(0.1) {
                            s = 1 - s;
                        }
                        s
                    })
                    .collect();
                let x = DMatrix::from_fn(40, 1, |i, _| {
                    (if y[i] == 0 { -1.0 } else { 1.0 }) + rng.random_range(-1.2..1.2)
                });
                (x, y)
            })
            .collect();
        let mut crf = Crf::zeros(2, 1);
        let hist = crf.fit(&data, &CrfTrain::default());
        assert!(hist.last().unwrap() < &(hist[0] * 0.8), "{hist:?}");
        assert!(
            crf.trans[(0, 0)] > crf.trans[(0, 1)],
            "learned that labels persist"
        );
        let (x, y) = &data[0];
        let p = crf.viterbi(x);
        let right = p.iter().zip(y).filter(|(a, b)| a == b).count();
        assert!(right as f64 / y.len() as f64 > 0.85, "{right}");
    }
}
