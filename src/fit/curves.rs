//! What the chosen structure does with more data and how its errors lean.
//!
//! - Learning curve: in each fold, the structure fitted on the first m of its training
//!   subsequences (a seeded order) for m = 10 %, 20 %, …, 100 % of them, its error on those m
//!   (training) and on the fold's test set; averaged over the folds. Test error falling to meet
//!   the training error says more data would not help much (bias); a gap, that it would (variance).
//! - Bias/variance regression (the paper: slope .795, r .758): every speed sample's prediction
//!   by the model fitted without its fold (out of fold) against the speed measured, the
//!   least-squares line of computed over actual and the correlation. A slope below 1 is the
//!   model's shrinkage towards the mean speed (what it cannot explain it predicts as average).

use super::normalize::Normalized;
use super::search::{fit, Fitted, Structure};
use serde::Serialize;

/// One point of the learning curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LearningPoint {
    /// Training subsequences (mean over folds).
    pub size: f64,
    pub train: f64,
    pub test: f64,
}

fn subset<'a>(data: &'a [Normalized], fold: &[usize], keep: impl Fn(usize) -> bool) -> Vec<&'a Normalized> {
    data.iter().zip(fold).filter(|(_, &g)| keep(g)).map(|(s, _)| s).collect()
}

/// The learning curve of `structure` (10 sizes; a size where some fold cannot fit is left out).
pub fn learning_curve(
    data: &[Normalized],
    fold: &[usize],
    k: usize,
    structure: Structure,
    seed: u64,
) -> Vec<LearningPoint> {
    let mut out = Vec::new();
    for tenth in 1..=10 {
        let (mut size, mut train, mut test, mut ok) = (0.0, 0.0, 0.0, true);
        for f in 0..k {
            let mut pool = subset(data, fold, |g| g != f);
            fastrand::Rng::with_seed(seed ^ (f as u64) << 8).shuffle(&mut pool);
            let m = (pool.len() * tenth).div_ceil(10);
            let part = &pool[..m];
            let Some(model) = fit(structure, part.iter().copied()) else {
                ok = false;
                break;
            };
            size += m as f64;
            train += model.mean_error(part.iter().copied());
            test += model.mean_error(subset(data, fold, |g| g == f));
        }
        if ok {
            let kf = k as f64;
            out.push(LearningPoint { size: size / kf, train: train / kf, test: test / kf });
        }
    }
    out
}

/// The regression of computed over actual normalized speed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Regression {
    pub slope: f64,
    pub intercept: f64,
    /// Pearson correlation.
    pub r: f64,
    pub samples: usize,
    /// (actual, computed) per speed sample, out of fold (not serialized: the figure's dots).
    #[serde(skip)]
    pub points: Vec<(f64, f64)>,
}

/// Out-of-fold predictions of `structure` and the regression of computed over actual speed;
/// also each subsequence's out-of-fold error. `None` when a fold cannot fit it.
pub fn out_of_fold(
    data: &[Normalized],
    fold: &[usize],
    k: usize,
    structure: Structure,
) -> Option<(Regression, Vec<f64>)> {
    let models: Vec<Fitted> = (0..k).map(|f| fit(structure, subset(data, fold, |g| g != f))).collect::<Option<_>>()?;
    let mut points = Vec::new();
    let mut errors = Vec::with_capacity(data.len());
    for (s, &g) in data.iter().zip(fold) {
        let m = &models[g];
        errors.push(m.error(s));
        points.extend(s.t_hat.iter().zip(&s.delta).map(|(&t, &d)| (d, m.predict(t, s.accel))));
    }
    let n = points.len() as f64;
    let (mx, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for &(x, y) in &points {
        sxx += (x - mx) * (x - mx);
        sxy += (x - mx) * (y - my);
        syy += (y - my) * (y - my);
    }
    let slope = sxy / sxx;
    Some((
        Regression { slope, intercept: my - slope * mx, r: sxy / (sxx * syy).sqrt(), samples: points.len(), points },
        errors,
    ))
}
