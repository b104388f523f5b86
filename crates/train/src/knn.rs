//! k-nearest-neighbour classification in an embedding space (the paper's KNN column
//! and our per-epoch check): squared Euclidean distance, majority vote among the `k`
//! nearest, ties to the nearer neighbour's class.

use tch::{Kind, Tensor};

/// The class of every row of `query` (`Q x D`) from the `k` nearest rows of
/// `reference` (`R x D`, classes `labels`).
pub fn knn_predict(
    reference: &Tensor,
    labels: &[usize],
    query: &Tensor,
    k: usize,
) -> Result<Vec<usize>, tch::TchError> {
    let r = reference.size2()?.0 as usize;
    if r == 0 || labels.len() != r {
        return Err(tch::TchError::Shape(format!(
            "{r} reference rows, {} labels",
            labels.len()
        )));
    }
    let k = k.clamp(1, r);
    let rr = reference
        .f_square()?
        .f_sum_dim_intlist(1, false, Kind::Float)?
        .f_unsqueeze(0)?;
    let q = query.size2()?.0;
    let mut out = Vec::with_capacity(q as usize);
    let chunk = 512;
    let mut start = 0;
    while start < q {
        let len = chunk.min(q - start);
        let qc = query.f_narrow(0, start, len)?;
        let qq = qc.f_square()?.f_sum_dim_intlist(1, true, Kind::Float)?;
        let d = qq.f_add(&rr)?.f_sub(
            &qc.f_matmul(&reference.f_transpose(0, 1)?)?
                .f_mul_scalar(2.0)?,
        )?;
        let (_, idx) = d.f_topk(k as i64, 1, false, true)?;
        let idx: Vec<i64> = Vec::<i64>::try_from(idx.f_flatten(0, -1)?)?;
        for row in idx.chunks(k) {
            out.push(vote(row.iter().map(|&i| labels[i as usize])));
        }
        start += len;
    }
    Ok(out)
}

/// Majority class of neighbours given nearest first; a tie goes to the class whose
/// nearest member comes first.
fn vote(nearest_first: impl Iterator<Item = usize>) -> usize {
    let seen: Vec<usize> = nearest_first.collect();
    let count = |c: usize| seen.iter().filter(|&&x| x == c).count();
    let mut best: Option<(usize, usize)> = None;
    for &c in &seen {
        let n = count(c);
        if best.is_none_or(|(bn, _)| n > bn) {
            best = Some((n, c));
        }
    }
    best.map_or(0, |(_, c)| c)
}

/// Fraction of `pred` equal to `truth`.
pub fn accuracy(pred: &[usize], truth: &[usize]) -> f64 {
    if pred.is_empty() {
        return 0.0;
    }
    pred.iter().zip(truth).filter(|(a, b)| a == b).count() as f64 / pred.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_neighbours_vote() {
        let r = Tensor::from_slice(&[0.0f32, 0.0, 1.0, 0.0, 0.0, 1.0, 5.0, 5.0]).view([4, 2]);
        let q = Tensor::from_slice(&[0.1f32, 0.0, 4.0, 4.0, 0.9, 0.1]).view([3, 2]);
        let labels = [0, 1, 1, 2];
        assert_eq!(knn_predict(&r, &labels, &q, 1).unwrap(), vec![0, 2, 1]);
        // k = 3 around (0.1, 0): 0 (d .01), 1 (d .81), 1 (d 1.01) -> class 1
        assert_eq!(knn_predict(&r, &labels, &q, 3).unwrap()[0], 1);
        assert_eq!(accuracy(&[0, 1, 2], &[0, 1, 1]), 2.0 / 3.0);
        assert!(knn_predict(&r, &labels[..2], &q, 1).is_err());
    }
}
