//! Incremental PCA (Ross et al. 2008), streaming over batches of frames: the paper's
//! "iPCA" embedding row of Table I, computed on downsampled frames without holding
//! them all. The update is scikit-learn's `IncrementalPCA.partial_fit` (the running
//! mean and the previous components folded into each batch's SVD, signs fixed so the
//! largest entry of each component is positive), checked against it on a fixture
//! (`tests/golden/make_ipca_expected.py`).

use nalgebra::{DMatrix, DVector, SVD};

/// The state of an incremental PCA.
#[derive(Debug, Clone, PartialEq)]
pub struct IncrementalPca {
    /// Components kept.
    pub n_components: usize,
    /// Frames seen.
    pub n_seen: usize,
    /// Running mean (D).
    pub mean: DVector<f64>,
    /// Running variance (D).
    pub var: DVector<f64>,
    /// Components (n_components x D), rows unit vectors.
    pub components: DMatrix<f64>,
    /// Their singular values.
    pub singular_values: Vec<f64>,
    /// Variance explained by each component.
    pub explained_variance: Vec<f64>,
}

impl IncrementalPca {
    /// An empty PCA keeping `n_components` components of `dims`-dimensional frames.
    pub fn new(n_components: usize, dims: usize) -> Self {
        Self {
            n_components,
            n_seen: 0,
            mean: DVector::zeros(dims),
            var: DVector::zeros(dims),
            components: DMatrix::zeros(0, dims),
            singular_values: Vec::new(),
            explained_variance: Vec::new(),
        }
    }

    /// Folds a batch of frames (rows) in. A batch must have at least `n_components`
    /// rows (as scikit-learn requires) and the right width; otherwise it is refused.
    pub fn partial_fit(&mut self, x: &DMatrix<f64>) -> Result<(), crate::EvalError> {
        let (n, d) = (x.nrows(), x.ncols());
        let bad = |detail: String| crate::EvalError::Batch {
            rows: n,
            cols: d,
            detail,
        };
        if d != self.mean.len() {
            return Err(bad(format!("the PCA has {} columns", self.mean.len())));
        }
        if n < self.n_components || n == 0 {
            return Err(bad(format!(
                "fewer frames than the {} components",
                self.n_components
            )));
        }
        // running mean and variance (scikit-learn's _incremental_mean_and_var)
        let batch_mean = DVector::from_fn(d, |j, _| x.column(j).mean());
        let batch_var = DVector::from_fn(d, |j, _| {
            x.column(j)
                .iter()
                .map(|v| (v - batch_mean[j]).powi(2))
                .sum::<f64>()
                / n as f64
        });
        let total = self.n_seen + n;
        let (a, b) = (self.n_seen as f64, n as f64);
        let new_mean = (&self.mean * a + &batch_mean * b) / total as f64;
        let delta = &batch_mean - &self.mean;
        let new_var = DVector::from_fn(d, |j, _| {
            (self.var[j] * a + batch_var[j] * b + delta[j] * delta[j] * a * b / total as f64)
                / total as f64
        });
        let centred = x - DMatrix::from_fn(n, d, |_, j| batch_mean[j]);
        let stacked = if self.n_seen == 0 {
            centred
        } else {
            let k = self.components.nrows();
            let corr = (&self.mean - &batch_mean) * ((a / total as f64) * b).sqrt();
            let mut s = DMatrix::zeros(k + n + 1, d);
            for i in 0..k {
                for j in 0..d {
                    s[(i, j)] = self.singular_values[i] * self.components[(i, j)];
                }
            }
            s.view_mut((k, 0), (n, d)).copy_from(&centred);
            for j in 0..d {
                s[(k + n, j)] = corr[j];
            }
            s
        };
        let svd = SVD::new(stacked, false, true);
        let vt = svd
            .v_t
            .ok_or_else(|| bad("the SVD did not converge".into()))?;
        let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
        order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
        let k = self.n_components.min(order.len());
        let mut comps = DMatrix::zeros(k, d);
        let mut sv = Vec::with_capacity(k);
        for (r, &i) in order.iter().take(k).enumerate() {
            let row = vt.row(i);
            // svd_flip(u_based_decision=False): the largest |entry| of each row positive
            let big = row
                .iter()
                .copied()
                .max_by(|p, q| p.abs().total_cmp(&q.abs()))
                .unwrap_or(1.0);
            let sign = if big < 0.0 { -1.0 } else { 1.0 };
            for j in 0..d {
                comps[(r, j)] = row[j] * sign;
            }
            sv.push(svd.singular_values[i]);
        }
        self.explained_variance = sv
            .iter()
            .map(|s| s * s / (total as f64 - 1.0).max(1.0))
            .collect();
        self.components = comps;
        self.singular_values = sv;
        self.mean = new_mean;
        self.var = new_var;
        self.n_seen = total;
        Ok(())
    }

    /// Projects frames (rows) onto the components.
    pub fn transform(&self, x: &DMatrix<f64>) -> DMatrix<f64> {
        let d = self.mean.len();
        let centred = x - DMatrix::from_fn(x.nrows(), d, |_, j| self.mean[j]);
        centred * self.components.transpose()
    }
}
