//! `ease-gltf fit`: the paper's analysis pipeline, fitting a speed model from a library of
//! motion, written as a table `--model` reads.
//!
//! 1. [`data`], [`csv`]: trajectories (glTF translation channels, CSV samples) cut at their
//!    key-frames into subsequences of N ≥ 3 samples.
//! 2. [`normalize`]: Eq. 1-2 per subsequence: δ_k at t̂_k, and Δ (their least-squares slope).
//! 3. [`search`]: per subsequence a least-squares polynomial in t̂ of degree p = 1..3, per
//!    coefficient a polynomial in Δ of degree 0..4: all 775 combinations scored by k-fold
//!    cross-validation (seeded folds) on the mean absolute error of δ; the chosen one by the
//!    one-standard-error rule, refitted on all the data ([`lsq`]: the small solves).
//! 4. [`thresholds`]: category thresholds from labels, cross-validated.
//! 5. [`curves`]: the learning curve and the regression of computed over actual speed.
//! 6. [`figure`]: SVGs of the search (the paper's figure 10), the learning curve and the
//!    regression; [`report`]: the model file and the text tables.
//!
//! The degree-0 approximation (constant speed; mean δ is 1 on a uniform grid) is not one of the
//! 775: its error is reported as the baseline.

pub mod csv;
pub mod curves;
pub mod data;
pub mod figure;
pub mod lsq;
pub mod normalize;
pub mod report;
pub mod search;
pub mod synth;
pub mod thresholds;

use curves::{learning_curve, out_of_fold, LearningPoint, Regression};
use normalize::Normalized;
use search::{Fitted, Scored, Structure};
use thresholds::ThresholdCv;

/// How to fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// Cross-validation folds (the paper: 10).
    pub folds: usize,
    /// Seed of the fold assignment (and the learning curve's subsets).
    pub seed: u64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions { folds: 10, seed: 1 }
    }
}

/// Everything a fit finds.
#[derive(Clone, Debug)]
pub struct FitResult {
    pub scores: Vec<Scored>,
    /// Index in `scores` of the chosen structure (one-SE rule) and of the lowest error.
    pub chosen: usize,
    pub lowest: usize,
    /// Standard error of the lowest CV error (SD of its subsequences' errors / √n): the
    /// one-SE rule's margin.
    pub standard_error: f64,
    /// The chosen structure fitted on all subsequences.
    pub model: Fitted,
    /// SD of each coefficient's per-subsequence values around its polynomial in Δ (the paper's
    /// Table 2 SD column; 0 for a coefficient no subsequence could determine).
    pub row_sd: Vec<f64>,
    /// Standard error of each a_{c,i}: grouped jackknife over the folds' fits.
    pub coefficient_se: Vec<Vec<f64>>,
    /// Cross-validated error of the chosen structure: mean over subsequences, its SD over them.
    pub cv_error: f64,
    pub cv_error_sd: f64,
    /// Mean absolute error of constant speed (δ ≡ 1), the baseline.
    pub constant_error: f64,
    pub thresholds: Option<ThresholdCv>,
    pub learning: Vec<LearningPoint>,
    pub regression: Regression,
    pub subsequences: usize,
    /// Mean speed samples N - 1 per subsequence.
    pub mean_steps: f64,
    /// The 5th and 95th percentiles of the subsequences' Δ: the model is fitted there and
    /// extrapolated beyond (a library without acceleration gives a model without it).
    pub accel_range: [f64; 2],
    pub folds: usize,
    pub seed: u64,
}

/// The smallest library: two subsequences per fold.
pub fn min_subsequences(folds: usize) -> usize {
    2 * folds
}

/// Runs the search and everything after it on `data`.
pub fn fit_normalized(data: &[Normalized], opts: &FitOptions) -> Result<FitResult, String> {
    let k = opts.folds;
    if k < 2 {
        return Err("cross-validation needs at least 2 folds".into());
    }
    if data.len() < min_subsequences(k) {
        return Err(format!(
            "{} subsequences of 3 or more samples that move: {k}-fold cross-validation needs at least {}",
            data.len(),
            min_subsequences(k)
        ));
    }
    let fold = search::folds(data.len(), k, opts.seed);
    let scores = search::search(data, &fold, k);
    let lowest = search::lowest(&scores).ok_or("no model could be fitted in every fold (too few distinct Δ values)")?;
    // the standard error of the lowest CV error: its subsequences' errors' SD / √n
    let (_, low_errors) =
        out_of_fold(data, &fold, k, scores[lowest].structure).ok_or("a fold cannot fit the lowest-error model")?;
    let standard_error = search::sd(&low_errors) / (low_errors.len() as f64).sqrt();
    let chosen = search::best(&scores, standard_error).expect("the lowest is within its own SE");
    let structure = scores[chosen].structure;
    let model = search::fit(structure, data).ok_or("the chosen model cannot be fitted on all subsequences")?;
    let (regression, errors) = out_of_fold(data, &fold, k, structure).ok_or("a fold cannot fit the chosen model")?;
    let cv_error = errors.iter().sum::<f64>() / errors.len() as f64;
    let row_sd = row_sd(data, &model);
    let coefficient_se = jackknife(data, &fold, k, structure, &model);
    let constant_error =
        data.iter().map(|s| s.delta.iter().map(|d| (d - 1.0).abs()).sum::<f64>() / s.len() as f64).sum::<f64>()
            / data.len() as f64;
    let labelled: Vec<(f64, crate::model::Category)> = data.iter().filter_map(|s| Some((s.accel, s.label?))).collect();
    let label_fold: Vec<usize> = data.iter().zip(&fold).filter(|(s, _)| s.label.is_some()).map(|(_, &f)| f).collect();
    let thresholds = if labelled.len() >= min_subsequences(k) {
        thresholds::cross_validate(&labelled, &label_fold, k)
    } else {
        None
    };
    Ok(FitResult {
        chosen,
        lowest,
        standard_error,
        learning: learning_curve(data, &fold, k, structure, opts.seed),
        cv_error,
        cv_error_sd: search::sd(&errors),
        constant_error,
        row_sd,
        coefficient_se,
        model,
        regression,
        thresholds,
        subsequences: data.len(),
        mean_steps: data.iter().map(Normalized::len).sum::<usize>() as f64 / data.len() as f64,
        accel_range: percentiles(data),
        folds: k,
        seed: opts.seed,
        scores,
    })
}

fn percentiles(data: &[Normalized]) -> [f64; 2] {
    let mut a: Vec<f64> = data.iter().map(|s| s.accel).collect();
    a.sort_by(f64::total_cmp);
    let at = |q: f64| a[((a.len() - 1) as f64 * q).round() as usize];
    [at(0.05), at(0.95)]
}

/// Per coefficient, the SD of the subsequences' own coefficient around the fitted polynomial.
fn row_sd(data: &[Normalized], model: &Fitted) -> Vec<f64> {
    let p = model.structure.approx;
    let mut res: Vec<Vec<f64>> = vec![Vec::new(); p + 1];
    for s in data {
        if let Some(d) = search::subsequence_coefficients(s, p) {
            for (c, v) in d.iter().enumerate() {
                res[c].push(v - crate::model::polynomial::eval_poly(&model.rows[c], s.accel));
            }
        }
    }
    res.iter().map(|r| (r.iter().map(|e| e * e).sum::<f64>() / (r.len().max(2) - 1) as f64).sqrt()).collect()
}

/// Grouped jackknife over the folds: SE² = (k-1)/k Σ_f (θ_f - θ̄)², θ_f fitted without fold f.
fn jackknife(data: &[Normalized], fold: &[usize], k: usize, structure: Structure, model: &Fitted) -> Vec<Vec<f64>> {
    let fits: Vec<Fitted> = (0..k)
        .filter_map(|f| search::fit(structure, data.iter().zip(fold).filter(|(_, &g)| g != f).map(|(s, _)| s)))
        .collect();
    model
        .rows
        .iter()
        .enumerate()
        .map(|(c, row)| {
            (0..row.len())
                .map(|i| {
                    let v: Vec<f64> = fits.iter().map(|m| m.rows[c][i]).collect();
                    let mean = v.iter().sum::<f64>() / v.len() as f64;
                    ((k as f64 - 1.0) / k as f64 * v.iter().map(|x| (x - mean).powi(2)).sum::<f64>()).sqrt()
                })
                .collect()
        })
        .collect()
}
