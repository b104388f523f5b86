//! The recursions of a chain-structured model in log space, shared by the HMM (log
//! start and transition probabilities, log emission densities) and the CRF (start,
//! transition and unary potentials): forward, backward, Viterbi. `start` has K entries,
//! `trans` is K x K (`trans[(i, j)]` from i to j), `unary` is T x K.

use nalgebra::DMatrix;

/// `log(sum(exp(v)))`, stable.
pub fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + v.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

/// Forward pass: `log Z` (the log-likelihood for an HMM) and log alpha (T x K).
pub fn forward(start: &[f64], trans: &DMatrix<f64>, unary: &DMatrix<f64>) -> (f64, DMatrix<f64>) {
    let (t, k) = (unary.nrows(), unary.ncols());
    let mut a = DMatrix::from_element(t, k, f64::NEG_INFINITY);
    for j in 0..k {
        a[(0, j)] = start[j] + unary[(0, j)];
    }
    let mut buf = vec![0.0; k];
    for i in 1..t {
        for j in 0..k {
            for (p, b) in buf.iter_mut().enumerate() {
                *b = a[(i - 1, p)] + trans[(p, j)];
            }
            a[(i, j)] = log_sum_exp(&buf) + unary[(i, j)];
        }
    }
    let last: Vec<f64> = (0..k).map(|j| a[(t - 1, j)]).collect();
    (log_sum_exp(&last), a)
}

/// Backward pass: log beta (T x K).
pub fn backward(trans: &DMatrix<f64>, unary: &DMatrix<f64>) -> DMatrix<f64> {
    let (t, k) = (unary.nrows(), unary.ncols());
    let mut b = DMatrix::zeros(t, k);
    let mut buf = vec![0.0; k];
    for i in (0..t.saturating_sub(1)).rev() {
        for p in 0..k {
            for (j, v) in buf.iter_mut().enumerate() {
                *v = trans[(p, j)] + unary[(i + 1, j)] + b[(i + 1, j)];
            }
            b[(i, p)] = log_sum_exp(&buf);
        }
    }
    b
}

/// The best path and its score; ties go to the smaller state (numpy's argmax, as
/// hmmlearn decodes). An empty sequence has score 0 and no path.
pub fn viterbi(start: &[f64], trans: &DMatrix<f64>, unary: &DMatrix<f64>) -> (f64, Vec<usize>) {
    let (t, k) = (unary.nrows(), unary.ncols());
    if t == 0 {
        return (0.0, Vec::new());
    }
    let mut v = DMatrix::from_element(t, k, f64::NEG_INFINITY);
    let mut back = vec![vec![0usize; k]; t];
    for j in 0..k {
        v[(0, j)] = start[j] + unary[(0, j)];
    }
    for i in 1..t {
        for j in 0..k {
            let (best, arg) = (0..k)
                .map(|p| (v[(i - 1, p)] + trans[(p, j)], p))
                .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a });
            v[(i, j)] = best + unary[(i, j)];
            back[i][j] = arg;
        }
    }
    let (mut best, mut s) = (f64::NEG_INFINITY, 0);
    for j in 0..k {
        if v[(t - 1, j)] > best {
            best = v[(t - 1, j)];
            s = j;
        }
    }
    let mut path = vec![s; t];
    for i in (1..t).rev() {
        s = back[i][s];
        path[i - 1] = s;
    }
    (best, path)
}
