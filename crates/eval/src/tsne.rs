//! Exact t-SNE (van der Maaten and Hinton, 2008) for the paper's Fig. 1: test embeddings
//! in 2-D, coloured by surgeme. It follows scikit-learn's `TSNE(method="exact")`:
//! conditional probabilities by binary search on each point's precision to the wanted
//! perplexity (squared Euclidean distances), symmetrised and normalised joint
//! probabilities P, a Student-t kernel with one degree of freedom in 2-D, gradient
//! descent with momentum (0.5, then 0.8) and per-parameter gains, early exaggeration 12
//! for the first 250 iterations, the learning rate `max(N / 12 / 4, 50)` ("auto").
//! [`kl_divergence`] is scikit-learn's `_kl_divergence` (checked on a fixture against
//! scikit-learn: `tests/golden/make_tsne_expected.py`). O(N^2) memory and time per
//! iteration: meant for a few thousand points.

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// numpy's float64 machine epsilon, scikit-learn's floor for P and Q.
pub const MACHINE_EPSILON: f64 = f64::EPSILON;

/// Options of [`tsne`].
#[derive(Debug, Clone, PartialEq)]
pub struct TsneOptions {
    /// Perplexity (30).
    pub perplexity: f64,
    /// Iterations in all (1000).
    pub iterations: usize,
    /// Early exaggeration (12), for the first 250 iterations.
    pub early_exaggeration: f64,
    /// Seed of the initial layout (1e-4 x N(0, 1) per coordinate, scikit-learn's "random").
    pub seed: u64,
}

impl Default for TsneOptions {
    fn default() -> Self {
        Self {
            perplexity: 30.0,
            iterations: 1000,
            early_exaggeration: 12.0,
            seed: 0,
        }
    }
}

/// Squared Euclidean distances between the rows of `x` (N x N).
pub fn squared_distances(x: &DMatrix<f64>) -> DMatrix<f64> {
    let n = x.nrows();
    let mut d = DMatrix::zeros(n, n);
    for i in 0..n {
        for j in i + 1..n {
            let v = (x.row(i) - x.row(j)).norm_squared();
            d[(i, j)] = v;
            d[(j, i)] = v;
        }
    }
    d
}

/// The joint probabilities P (N x N, symmetric, zero diagonal, summing to 1, every
/// off-diagonal entry at least [`MACHINE_EPSILON`]) of squared distances `d`: each row's
/// precision found by bisection so that its conditional distribution has entropy
/// `ln(perplexity)` (to 1e-5, at most 100 steps), as scikit-learn's
/// `_binary_search_perplexity`.
pub fn joint_probabilities(d: &DMatrix<f64>, perplexity: f64) -> DMatrix<f64> {
    let n = d.nrows();
    let target = perplexity.ln();
    let mut cond = DMatrix::zeros(n, n);
    let mut row = vec![0.0; n];
    for i in 0..n {
        let (mut beta, mut lo, mut hi) = (1.0f64, f64::NEG_INFINITY, f64::INFINITY);
        for _ in 0..100 {
            let mut sum = 0.0;
            for j in 0..n {
                row[j] = if j == i {
                    0.0
                } else {
                    (-d[(i, j)] * beta).exp()
                };
                sum += row[j];
            }
            if sum == 0.0 {
                sum = 1e-8;
            }
            let mut sum_dp = 0.0;
            for j in 0..n {
                row[j] /= sum;
                sum_dp += d[(i, j)] * row[j];
            }
            let entropy = sum.ln() + beta * sum_dp;
            let diff = entropy - target;
            if diff.abs() <= 1e-5 {
                break;
            }
            if diff > 0.0 {
                lo = beta;
                beta = if hi == f64::INFINITY {
                    beta * 2.0
                } else {
                    (beta + hi) / 2.0
                };
            } else {
                hi = beta;
                beta = if lo == f64::NEG_INFINITY {
                    beta / 2.0
                } else {
                    (beta + lo) / 2.0
                };
            }
        }
        for j in 0..n {
            cond[(i, j)] = row[j];
        }
    }
    let mut p = &cond + cond.transpose();
    let total: f64 = p.sum();
    p /= total.max(MACHINE_EPSILON);
    for i in 0..n {
        for j in 0..n {
            p[(i, j)] = if i == j {
                0.0
            } else {
                p[(i, j)].max(MACHINE_EPSILON)
            };
        }
    }
    p
}

/// The KL divergence of P from the Student-t affinities Q of the layout `y` (N x 2), and
/// its gradient (N x 2): scikit-learn's `_kl_divergence` with one degree of freedom,
/// summing over each unordered pair once and doubling.
pub fn kl_divergence(p: &DMatrix<f64>, y: &DMatrix<f64>) -> (f64, DMatrix<f64>) {
    let n = y.nrows();
    let dims = y.ncols();
    let mut w = DMatrix::zeros(n, n);
    let mut sum = 0.0;
    for i in 0..n {
        for j in i + 1..n {
            let v = 1.0 / (1.0 + (y.row(i) - y.row(j)).norm_squared());
            w[(i, j)] = v;
            w[(j, i)] = v;
            sum += 2.0 * v;
        }
    }
    let mut kl = 0.0;
    let mut grad = DMatrix::zeros(n, dims);
    for i in 0..n {
        for j in 0..n {
            if i == j {
                continue;
            }
            let q = (w[(i, j)] / sum).max(MACHINE_EPSILON);
            let pij = p[(i, j)];
            if j > i {
                kl += 2.0 * pij * (pij.max(MACHINE_EPSILON) / q).ln();
            }
            let f = 4.0 * (pij - q) * w[(i, j)];
            for c in 0..dims {
                grad[(i, c)] += f * (y[(i, c)] - y[(j, c)]);
            }
        }
    }
    (kl, grad)
}

/// The result of [`tsne`].
#[derive(Debug, Clone, PartialEq)]
pub struct Tsne {
    /// The layout (N x 2).
    pub embedding: DMatrix<f64>,
    /// The final KL divergence (of P, not exaggerated).
    pub kl_divergence: f64,
}

/// Gradient descent with momentum and gains, scikit-learn's `_gradient_descent`.
fn descend(
    p: &DMatrix<f64>,
    y: &mut DMatrix<f64>,
    update: &mut DMatrix<f64>,
    gains: &mut DMatrix<f64>,
    iters: usize,
    momentum: f64,
    lr: f64,
) {
    for _ in 0..iters {
        let (_, grad) = kl_divergence(p, y);
        for i in 0..y.len() {
            let same = update[i] * grad[i] < 0.0;
            gains[i] = if same { gains[i] + 0.2 } else { gains[i] * 0.8 }.max(0.01);
            update[i] = momentum * update[i] - lr * gains[i] * grad[i];
            y[i] += update[i];
        }
    }
}

/// t-SNE of the rows of `x` into 2-D.
pub fn tsne(x: &DMatrix<f64>, opts: &TsneOptions) -> Tsne {
    let n = x.nrows();
    if n < 2 {
        return Tsne {
            embedding: DMatrix::zeros(n, 2),
            kl_divergence: 0.0,
        };
    }
    let perplexity = opts.perplexity.min((n - 1) as f64 / 3.0).max(1.0);
    let p = joint_probabilities(&squared_distances(x), perplexity);
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    // Box-Muller normals
    let mut y = DMatrix::from_fn(n, 2, |_, _| {
        let u: f64 = rng.random_range(f64::EPSILON..1.0);
        let v: f64 = rng.random_range(0.0..1.0);
        1e-4 * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    });
    let lr = (n as f64 / opts.early_exaggeration / 4.0).max(50.0);
    let mut update = DMatrix::zeros(n, 2);
    let mut gains = DMatrix::from_element(n, 2, 1.0);
    let early = opts.iterations.min(250);
    let pe = &p * opts.early_exaggeration;
    descend(&pe, &mut y, &mut update, &mut gains, early, 0.5, lr);
    descend(
        &p,
        &mut y,
        &mut update,
        &mut gains,
        opts.iterations - early,
        0.8,
        lr,
    );
    let kl = kl_divergence(&p, &y).0;
    Tsne {
        embedding: y,
        kl_divergence: kl,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gradient_is_the_derivative_of_the_divergence() {
        let x = DMatrix::from_fn(12, 3, |i, j| ((i * 7 + j * 3) % 5) as f64 + i as f64 * 0.1);
        let p = joint_probabilities(&squared_distances(&x), 4.0);
        assert!((p.sum() - 1.0).abs() < 1e-9);
        let y = DMatrix::from_fn(12, 2, |i, j| ((i * 5 + j) % 7) as f64 * 0.3);
        let (_, g) = kl_divergence(&p, &y);
        let h = 1e-6;
        for i in 0..y.len() {
            let mut a = y.clone();
            a[i] += h;
            let mut b = y.clone();
            b[i] -= h;
            let num = (kl_divergence(&p, &a).0 - kl_divergence(&p, &b).0) / (2.0 * h);
            assert!((num - g[i]).abs() < 1e-6, "{i}: {num} vs {}", g[i]);
        }
    }

    #[test]
    fn separated_clusters_stay_separated() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let x = DMatrix::from_fn(60, 4, |i, _| {
            (i / 20) as f64 * 10.0 + rng.random_range(-1.0..1.0)
        });
        let t = tsne(
            &x,
            &TsneOptions {
                perplexity: 10.0,
                ..TsneOptions::default()
            },
        );
        assert!(
            t.kl_divergence.is_finite() && t.kl_divergence < 1.0,
            "{}",
            t.kl_divergence
        );
        // (nearly) every point's nearest neighbour in the layout is of its own cluster
        let mut same = 0;
        for i in 0..60 {
            let d = |j: usize| {
                (t.embedding[(i, 0)] - t.embedding[(j, 0)]).powi(2)
                    + (t.embedding[(i, 1)] - t.embedding[(j, 1)]).powi(2)
            };
            let nn = (0..60)
                .filter(|&j| j != i)
                .min_by(|&a, &b| d(a).total_cmp(&d(b)))
                .unwrap_or(i);
            same += usize::from(nn / 20 == i / 20);
        }
        assert!(
            same >= 57,
            "{same} of 60 nearest neighbours in their own cluster"
        );
    }
}
