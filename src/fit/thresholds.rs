//! Category thresholds from annotated subsequences (paper 5.3: -0.1 ± .005 and 0.11 ± .002,
//! agreeing with the annotators on 79.6 / 78.1 / 78.5 % of ease-out / even / ease-in).
//!
//! Given each labelled subsequence's measured Δ and its label, the thresholds (lo, hi) maximize
//! the mean of the three per-category agreements (ease-in: Δ < lo, even: lo ≤ Δ ≤ hi,
//! ease-out: Δ > hi; a category nobody used is left out of the mean), so a common category
//! does not outvote the others. Candidates are the midpoints between consecutive distinct Δs
//! (and one beyond each end); every pair lo ≤ hi is tried with prefix counts, exactly. Ties
//! (a plateau of equal agreement) go to the middle of the plateau. Cross-validation: the
//! thresholds fitted on each fold's training set, their SD over folds, and the agreement of
//! each fold's thresholds on its test set, pooled.

use crate::model::Category;
use serde::Serialize;

/// At most this many candidate cuts (quantiles of Δ beyond it): the pair search is quadratic.
pub const MAX_CUTS: usize = 2048;

/// Fitted thresholds and their agreement with the labels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ThresholdFit {
    pub ease_in_below: f64,
    pub ease_out_above: f64,
    /// Agreement per annotated category: ease-in, even, ease-out (fraction of that category).
    pub agreement: [Option<f64>; 3],
}

fn index(c: Category) -> Option<usize> {
    match c {
        Category::EaseIn => Some(0),
        Category::Even => Some(1),
        Category::EaseOut => Some(2),
        Category::Still => None,
    }
}

/// Agreement per category of thresholds (lo, hi) on labelled points.
pub fn agreement(points: &[(f64, Category)], lo: f64, hi: f64) -> [Option<f64>; 3] {
    let mut hit = [0usize; 3];
    let mut n = [0usize; 3];
    for &(d, c) in points {
        let Some(i) = index(c) else { continue };
        n[i] += 1;
        let got = if d < lo {
            0
        } else if d > hi {
            2
        } else {
            1
        };
        hit[i] += usize::from(got == i);
    }
    [0, 1, 2].map(|i| (n[i] > 0).then(|| hit[i] as f64 / n[i] as f64))
}

/// The thresholds maximizing the mean per-category agreement; `None` without labelled points.
pub fn fit_thresholds(points: &[(f64, Category)]) -> Option<ThresholdFit> {
    let mut pts: Vec<(f64, usize)> = points.iter().filter_map(|&(d, c)| Some((d, index(c)?))).collect();
    if pts.is_empty() {
        return None;
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = [0, 1, 2].map(|i| pts.iter().filter(|p| p.1 == i).count());
    // cut j lies below sorted point `start[j]`: cuts between distinct values, plus both ends
    let mut start: Vec<usize> = vec![0];
    start.extend((1..pts.len()).filter(|&i| pts[i].0 > pts[i - 1].0));
    start.push(pts.len());
    if start.len() > MAX_CUTS {
        let m = start.len() - 1;
        start = (0..MAX_CUTS).map(|j| start[j * m / (MAX_CUTS - 1)]).collect();
        start.dedup();
    }
    let value = |j: usize| -> f64 {
        let i = start[j];
        if i == 0 {
            pts[0].0 - 1e-3
        } else if i == pts.len() {
            pts[i - 1].0 + 1e-3
        } else {
            0.5 * (pts[i - 1].0 + pts[i].0)
        }
    };
    // below[c][i]: points of category c among the first i sorted
    let mut below = vec![[0usize; 3]; pts.len() + 1];
    for (i, p) in pts.iter().enumerate() {
        below[i + 1] = below[i];
        below[i + 1][p.1] += 1;
    }
    let used: Vec<usize> = (0..3).filter(|&c| n[c] > 0).collect();
    let score = |a: usize, b: usize| -> f64 {
        let (ia, ib) = (start[a], start[b]);
        let hits = [below[ia][0], below[ib][1] - below[ia][1], n[2] - below[ib][2]];
        used.iter().map(|&c| hits[c] as f64 / n[c] as f64).sum::<f64>() / used.len() as f64
    };
    let mut best = f64::NEG_INFINITY;
    let mut ties: Vec<(usize, usize)> = Vec::new();
    for a in 0..start.len() {
        for b in a..start.len() {
            let s = score(a, b);
            if s > best + 1e-12 {
                best = s;
                ties.clear();
            }
            if s >= best - 1e-12 {
                ties.push((a, b));
            }
        }
    }
    let mut los: Vec<usize> = ties.iter().map(|t| t.0).collect();
    let mut his: Vec<usize> = ties.iter().map(|t| t.1).collect();
    los.sort_unstable();
    his.sort_unstable();
    let mid = (los[los.len() / 2], his[his.len() / 2]);
    let (a, b) = if mid.0 <= mid.1 && score(mid.0, mid.1) >= best - 1e-12 { mid } else { ties[0] };
    let (lo, hi) = (value(a), value(b));
    Some(ThresholdFit { ease_in_below: lo, ease_out_above: hi, agreement: agreement(points, lo, hi) })
}

/// Cross-validated thresholds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ThresholdCv {
    /// Fitted on all labelled subsequences.
    pub fit: ThresholdFit,
    /// SD over the folds of the thresholds fitted on their training sets.
    pub ease_in_sd: f64,
    pub ease_out_sd: f64,
    /// Agreement per category (ease-in, even, ease-out) of each fold's thresholds on its test set.
    pub cv_agreement: [Option<f64>; 3],
    /// Agreement of the built-in thresholds (-0.10, 0.11) on the same labels.
    pub built_in_agreement: [Option<f64>; 3],
    pub labelled: usize,
}

/// Fits and cross-validates thresholds on `points` with folds `fold` (< k); `None` without labels.
pub fn cross_validate(points: &[(f64, Category)], fold: &[usize], k: usize) -> Option<ThresholdCv> {
    let fit = fit_thresholds(points)?;
    let (mut los, mut his) = (Vec::new(), Vec::new());
    let mut tested: Vec<(f64, Category, f64, f64)> = Vec::new();
    for f in 0..k {
        let train: Vec<(f64, Category)> = points.iter().zip(fold).filter(|(_, &g)| g != f).map(|(p, _)| *p).collect();
        let Some(t) = fit_thresholds(&train) else { continue };
        los.push(t.ease_in_below);
        his.push(t.ease_out_above);
        tested.extend(
            points
                .iter()
                .zip(fold)
                .filter(|(_, &g)| g == f)
                .map(|(p, _)| (p.0, p.1, t.ease_in_below, t.ease_out_above)),
        );
    }
    let mut hit = [0usize; 3];
    let mut n = [0usize; 3];
    for &(d, c, lo, hi) in &tested {
        if let Some(i) = index(c) {
            n[i] += 1;
            let a = agreement(&[(d, c)], lo, hi);
            hit[i] += usize::from(a[i] == Some(1.0));
        }
    }
    let b = crate::SpeedModel::default().thresholds;
    Some(ThresholdCv {
        fit,
        ease_in_sd: super::search::sd(&los),
        ease_out_sd: super::search::sd(&his),
        cv_agreement: [0, 1, 2].map(|i| (n[i] > 0).then(|| hit[i] as f64 / n[i] as f64)),
        built_in_agreement: agreement(points, b.ease_in_below, b.ease_out_above),
        labelled: points.iter().filter(|p| index(p.1).is_some()).count(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use Category::*;

    #[test]
    fn separable_labels_are_split_between_the_classes() {
        let pts = [(-0.4, EaseIn), (-0.2, EaseIn), (0.0, Even), (0.05, Even), (0.3, EaseOut), (0.5, EaseOut)];
        let t = fit_thresholds(&pts).unwrap();
        assert!((t.ease_in_below - -0.1).abs() < 1e-12, "{t:?}");
        assert!((t.ease_out_above - 0.175).abs() < 1e-12, "{t:?}");
        assert_eq!(t.agreement, [Some(1.0), Some(1.0), Some(1.0)]);
    }

    #[test]
    fn no_labels_no_thresholds() {
        assert!(fit_thresholds(&[]).is_none());
    }
}
