//! The metric losses of the paper's Table I (Sec. III-A), each its own unit with
//! its miner: [`triplet`] (Motion2Vec; Schroff et al. 2015), [`npairs`] (Sohn 2016),
//! [`svtcn`] (single-view TCN; Sermanet et al. 2018), [`tcc`] (temporal cycle
//! consistency, regression variant; Dwibedi et al. 2019). M2V-T is triplet plus a
//! weighted svTCN term, computed by the trainer on one batch.

pub mod npairs;
pub mod svtcn;
pub mod tcc;
pub mod triplet;

/// Index triplets into a batch: anchor, positive, negative.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Triplets {
    /// Anchors.
    pub anchor: Vec<i64>,
    /// Positives, one per anchor.
    pub positive: Vec<i64>,
    /// Negatives, one per anchor.
    pub negative: Vec<i64>,
}

impl Triplets {
    /// Number of triplets.
    pub fn len(&self) -> usize {
        self.anchor.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.anchor.is_empty()
    }
}

/// Squared Euclidean distances between the rows of `e` (`n x d`, row-major), `n x n`.
pub fn squared_distances(e: &[f32], n: usize) -> Vec<f32> {
    let d = e.len().checked_div(n).unwrap_or(0);
    let mut out = vec![0.0; n * n];
    for i in 0..n {
        for j in (i + 1)..n {
            let s: f32 = e[i * d..(i + 1) * d]
                .iter()
                .zip(&e[j * d..(j + 1) * d])
                .map(|(a, b)| (a - b) * (a - b))
                .sum();
            out[i * n + j] = s;
            out[j * n + i] = s;
        }
    }
    out
}
