//! The paper's model selection: every combination of a per-subsequence polynomial in t̂ of
//! degree p = 1..3 and, for each of its p + 1 coefficients, a polynomial in Δ of degree 0..4
//! (5² + 5³ + 5⁴ = 775 models), scored by k-fold cross-validation on the mean absolute error of
//! the normalized speed.
//!
//! A model is fitted in two least-squares steps: per training subsequence j, the polynomial
//! δ ≈ Σ_c d_{c,j} t̂^c (subsequences with fewer than p + 1 speed samples cannot determine it and
//! are left out of this step), then per coefficient c the polynomial d_c(Δ) of degree q_c
//! through the points (Δ_j, d_{c,j}). Its prediction for a subsequence with measured Δ is
//! δ̂_k = Σ_c d_c(Δ) t̂_k^c; its error there the mean over k of |δ̂_k - δ_k|, and a set's error the
//! mean over its subsequences (each weighs the same, whatever its N).
//!
//! Cost: the per-subsequence fits do not depend on the fold and are made once per p; a fold's
//! training moments are the whole set's minus the fold's ([`super::lsq::Moments`]), so each of
//! the 45 coefficient polynomials of a fold is one 5 × 5 solve. The models of one p share
//! partial sums: the prediction vectors are accumulated coefficient by coefficient, so the 625
//! cubic models of a fold cost 625 + 125 + 25 + 5 passes over the samples (605 subsequences of
//! 6.6 speed samples: 775 × 10 in 0.12 s, `cargo bench --bench fit` on a loaded 2-core machine).
//!
//! Folds are seeded: subsequence i goes to fold `perm[i] % k` for a permutation drawn from
//! `fastrand` with the seed, so the same data and seed give the same table.

use super::lsq::{poly_fit, Moments};
use super::normalize::Normalized;
use crate::model::polynomial::eval_poly;

/// Highest degree of a coefficient polynomial in Δ.
pub const MAX_COEF_DEGREE: usize = 4;
/// Highest degree of the per-subsequence polynomial in t̂.
pub const MAX_APPROX_DEGREE: usize = 3;

/// A model's structure: the degree of the polynomial in t̂, and of each coefficient's in Δ.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Structure {
    /// p: δ is a polynomial of degree p in t̂.
    pub approx: usize,
    /// q_c for c = 0..=p (entries past p are unused and 0).
    pub coef: [usize; 4],
}

impl Structure {
    /// The paper's model: a cubic with coefficient degrees 2, 3, 2, 3.
    pub const PAPER: Structure = Structure { approx: 3, coef: [2, 3, 2, 3] };

    /// Number of coefficients a_{c,i}: Σ (q_c + 1).
    pub fn count(&self) -> usize {
        self.coef[..=self.approx].iter().map(|q| q + 1).sum()
    }

    /// The paper's notation: `poly. 3 - 2, 3, 2, 3 (14)`.
    pub fn name(&self) -> String {
        let q: Vec<String> = self.coef[..=self.approx].iter().map(|q| q.to_string()).collect();
        format!("poly. {} - {} ({})", self.approx, q.join(", "), self.count())
    }

    /// All 775 structures, p ascending, then the q_c lexicographically (q_0 slowest).
    pub fn all() -> Vec<Structure> {
        let mut out = Vec::new();
        for approx in 1..=MAX_APPROX_DEGREE {
            let n = (MAX_COEF_DEGREE + 1).pow(approx as u32 + 1);
            for code in 0..n {
                let mut coef = [0; 4];
                let mut rest = code;
                for c in (0..=approx).rev() {
                    coef[c] = rest % (MAX_COEF_DEGREE + 1);
                    rest /= MAX_COEF_DEGREE + 1;
                }
                out.push(Structure { approx, coef });
            }
        }
        out
    }
}

/// A fitted model: its structure and per coefficient the polynomial in Δ (lowest power first).
#[derive(Clone, Debug, PartialEq)]
pub struct Fitted {
    pub structure: Structure,
    /// `rows[c]`: d_c(Δ), c = 0..=p.
    pub rows: Vec<Vec<f64>>,
}

impl Fitted {
    /// δ̂(t̂, Δ).
    pub fn predict(&self, t_hat: f64, accel: f64) -> f64 {
        self.rows.iter().rev().fold(0.0, |acc, row| acc * t_hat + eval_poly(row, accel))
    }

    /// Mean absolute error on one subsequence.
    pub fn error(&self, s: &Normalized) -> f64 {
        let sum: f64 = s.t_hat.iter().zip(&s.delta).map(|(&t, &d)| (self.predict(t, s.accel) - d).abs()).sum();
        sum / s.len() as f64
    }

    /// Mean of [`Fitted::error`] over `set`.
    pub fn mean_error<'a>(&self, set: impl IntoIterator<Item = &'a Normalized>) -> f64 {
        let (mut sum, mut n) = (0.0, 0usize);
        for s in set {
            sum += self.error(s);
            n += 1;
        }
        sum / n as f64
    }
}

/// The per-subsequence polynomial of degree `p` (None when it has too few speed samples).
pub fn subsequence_coefficients(s: &Normalized, p: usize) -> Option<Vec<f64>> {
    if s.len() < p + 1 {
        return None;
    }
    poly_fit(&s.t_hat, &s.delta, p)
}

/// Fits `structure` on the subsequences `set` (None when some coefficient is undetermined).
pub fn fit<'a>(structure: Structure, set: impl IntoIterator<Item = &'a Normalized>) -> Option<Fitted> {
    let p = structure.approx;
    let mut moments = vec![Moments::default(); p + 1];
    for s in set {
        if let Some(d) = subsequence_coefficients(s, p) {
            for (m, &v) in moments.iter_mut().zip(&d) {
                m.add(s.accel, v, 1.0);
            }
        }
    }
    let rows: Option<Vec<Vec<f64>>> = moments.iter().zip(structure.coef).map(|(m, q)| m.fit(q)).collect();
    Some(Fitted { structure, rows: rows? })
}

/// The fold of each of `n` subsequences: a seeded permutation, dealt round-robin into `k`.
pub fn folds(n: usize, k: usize, seed: u64) -> Vec<usize> {
    let mut perm: Vec<usize> = (0..n).collect();
    fastrand::Rng::with_seed(seed).shuffle(&mut perm);
    let mut fold = vec![0; n];
    for (pos, &i) in perm.iter().enumerate() {
        fold[i] = pos % k;
    }
    fold
}

/// One model's cross-validated scores.
#[derive(Clone, Debug, PartialEq)]
pub struct Scored {
    pub structure: Structure,
    /// Mean test error over all subsequences (each tested once, in its fold). NaN: a fold
    /// could not fit the model.
    pub test: f64,
    /// Mean over folds of the training error.
    pub train: f64,
    /// Test error of each fold.
    pub fold_test: Vec<f64>,
}

impl Scored {
    /// Standard deviation of the folds' test errors.
    pub fn fold_sd(&self) -> f64 {
        sd(&self.fold_test)
    }
}

/// Sample standard deviation (0 for fewer than 2 values).
pub fn sd(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// Samples flattened across subsequences, for the passes over all of them.
struct Flat {
    /// t̂ of each sample, its δ, the Δ of its subsequence, 1/N' of its subsequence, its fold.
    t: Vec<f64>,
    y: Vec<f64>,
    accel: Vec<f64>,
    weight: Vec<f64>,
    fold: Vec<usize>,
}

impl Flat {
    fn new(data: &[Normalized], fold: &[usize]) -> Self {
        let total: usize = data.iter().map(Normalized::len).sum();
        let mut f = Flat {
            t: Vec::with_capacity(total),
            y: Vec::with_capacity(total),
            accel: Vec::with_capacity(total),
            weight: Vec::with_capacity(total),
            fold: Vec::with_capacity(total),
        };
        for (s, &k) in data.iter().zip(fold) {
            for (&t, &y) in s.t_hat.iter().zip(&s.delta) {
                f.t.push(t);
                f.y.push(y);
                f.accel.push(s.accel);
                f.weight.push(1.0 / s.len() as f64);
                f.fold.push(k);
            }
        }
        f
    }
}

/// What the passes of one fold read: δ per sample and its weights in the test and training sums.
struct Pass<'a> {
    y: &'a [f64],
    w_test: &'a [f64],
    w_train: &'a [f64],
}

/// Error sums of one fold: Σ over samples of weight × |error|, test and training.
#[derive(Clone, Copy, Default)]
struct Sums {
    test: f64,
    train: f64,
}

/// Scores all 775 structures ([`Structure::all`] order) by `k`-fold cross-validation, the fold
/// of subsequence i being `fold[i]` (< k).
pub fn search(data: &[Normalized], fold: &[usize], k: usize) -> Vec<Scored> {
    let flat = Flat::new(data, fold);
    let mut n_test = vec![0usize; k];
    for &f in fold {
        n_test[f] += 1;
    }
    let structures = Structure::all();
    let mut sums = vec![vec![Sums::default(); k]; structures.len()];
    let mut offset = 0;
    for p in 1..=MAX_APPROX_DEGREE {
        // per subsequence d_{c,j}: the moments of (Δ_j, d_{c,j}), whole set and per fold
        let mut whole = vec![Moments::default(); p + 1];
        let mut per_fold = vec![vec![Moments::default(); p + 1]; k];
        for (s, &f) in data.iter().zip(fold) {
            if let Some(d) = subsequence_coefficients(s, p) {
                for (c, &v) in d.iter().enumerate() {
                    whole[c].add(s.accel, v, 1.0);
                    per_fold[f][c].add(s.accel, v, 1.0);
                }
            }
        }
        let count = (MAX_COEF_DEGREE + 1).pow(p as u32 + 1);
        for f in 0..k {
            // contrib[c][q][sample] = d_c(Δ) t̂^c with d_c of degree q fitted on the training folds
            let contrib: Vec<Vec<Vec<f64>>> = (0..=p)
                .map(|c| {
                    let train = whole[c].minus(&per_fold[f][c]);
                    (0..=MAX_COEF_DEGREE)
                        .map(|q| match train.fit(q) {
                            Some(row) => flat
                                .t
                                .iter()
                                .zip(&flat.accel)
                                .map(|(&t, &a)| eval_poly(&row, a) * t.powi(c as i32))
                                .collect(),
                            None => vec![f64::NAN; flat.t.len()],
                        })
                        .collect()
                })
                .collect();
            // each sample's weight in the fold's test and training sums (branch-free passes)
            let w_test: Vec<f64> =
                flat.weight.iter().zip(&flat.fold).map(|(&w, &g)| if g == f { w } else { 0.0 }).collect();
            let w_train: Vec<f64> = flat.weight.iter().zip(&w_test).map(|(w, t)| w - t).collect();
            let pass = Pass { y: &flat.y, w_test: &w_test, w_train: &w_train };
            let mut partial = vec![vec![0.0; flat.t.len()]; p];
            let mut code = 0;
            accumulate(&pass, &contrib, 0, &mut partial, &mut |s: Sums| {
                sums[offset + code][f] = s;
                code += 1;
            });
            debug_assert_eq!(code, count);
        }
        offset += count;
    }
    structures
        .into_iter()
        .zip(sums)
        .map(|(structure, s)| {
            let total_test: f64 = s.iter().map(|x| x.test).sum();
            let fold_test: Vec<f64> = s.iter().zip(&n_test).map(|(x, &n)| x.test / n as f64).collect();
            let n = data.len();
            let train = s.iter().zip(&n_test).map(|(x, &nt)| x.train / (n - nt) as f64).sum::<f64>() / k as f64;
            Scored { structure, test: total_test / n as f64, train, fold_test }
        })
        .collect()
}

/// Σ_i w_i |base_i + add_i - y_i| for the test and the training weights, in 4 lanes (independent
/// add chains, which the compiler can keep in vector registers).
fn error_sums(pass: &Pass, base: &[f64], add: &[f64]) -> Sums {
    const LANES: usize = 4;
    let (mut test, mut train) = ([0.0; LANES], [0.0; LANES]);
    let n = add.len() / LANES * LANES;
    for i in (0..n).step_by(LANES) {
        for l in 0..LANES {
            let e = (base[i + l] + add[i + l] - pass.y[i + l]).abs();
            test[l] += e * pass.w_test[i + l];
            train[l] += e * pass.w_train[i + l];
        }
    }
    let mut s = Sums { test: test.iter().sum(), train: train.iter().sum() };
    for i in n..add.len() {
        let e = (base[i] + add[i] - pass.y[i]).abs();
        s.test += e * pass.w_test[i];
        s.train += e * pass.w_train[i];
    }
    s
}

/// Depth-first over the coefficient degrees: `partial[c-1]` holds Σ_{c' < c} of the chosen
/// contributions; at the last coefficient each degree's error sums are reported in order.
fn accumulate(
    pass: &Pass,
    contrib: &[Vec<Vec<f64>>],
    c: usize,
    partial: &mut [Vec<f64>],
    report: &mut impl FnMut(Sums),
) {
    let p = contrib.len() - 1;
    for q in 0..=MAX_COEF_DEGREE {
        let add = &contrib[c][q];
        if c == p {
            report(error_sums(pass, &partial[p - 1], add));
        } else {
            let (done, rest) = partial.split_at_mut(c);
            let next = &mut rest[0];
            match done.last() {
                Some(prev) => next.iter_mut().zip(prev.iter().zip(add)).for_each(|(n, (a, b))| *n = a + b),
                None => next.copy_from_slice(add),
            }
            accumulate(pass, contrib, c + 1, partial, report);
        }
    }
}

/// The structure with the lowest cross-validated error (NaN scores never; ties to fewer
/// coefficients, then to the earlier structure).
pub fn lowest(scores: &[Scored]) -> Option<usize> {
    (0..scores.len()).filter(|&i| scores[i].test.is_finite()).min_by(|&a, &b| {
        let (x, y) = (&scores[a], &scores[b]);
        x.test.total_cmp(&y.test).then(x.structure.count().cmp(&y.structure.count())).then(a.cmp(&b))
    })
}

/// The chosen model, by the one-standard-error rule (Breiman et al., *Classification and
/// Regression Trees*; Hastie et al., *Elements of Statistical Learning* 7.10): among the
/// structures whose error is within `se` (the standard error of the lowest one's) of the
/// lowest, the one with the fewest coefficients, then the lowest error. Several models are
/// equally good within what the data can tell apart; the rule keeps the simplest, where the
/// lowest error alone drifts to extra coefficients that fit the noise.
pub fn best(scores: &[Scored], se: f64) -> Option<usize> {
    let low = &scores[lowest(scores)?];
    let bound = low.test + se;
    (0..scores.len()).filter(|&i| scores[i].test <= bound).min_by(|&a, &b| {
        let (x, y) = (&scores[a], &scores[b]);
        x.structure.count().cmp(&y.structure.count()).then(x.test.total_cmp(&y.test)).then(a.cmp(&b))
    })
}

/// Per number of coefficients, the best test and the best training error among the structures
/// with that many (the paper's figure 10): (count, test, train, structure of the best test).
pub fn by_count(scores: &[Scored]) -> Vec<(usize, f64, f64, Structure)> {
    let mut out: Vec<(usize, f64, f64, Structure)> = Vec::new();
    let max = scores.iter().map(|s| s.structure.count()).max().unwrap_or(0);
    for n in 1..=max {
        let with: Vec<&Scored> = scores.iter().filter(|s| s.structure.count() == n && s.test.is_finite()).collect();
        if let Some(b) = with.iter().min_by(|a, b| a.test.total_cmp(&b.test)) {
            let train = with.iter().map(|s| s.train).fold(f64::INFINITY, f64::min);
            out.push((n, b.test, train, b.structure));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn there_are_775_structures_and_the_paper_s_is_one() {
        let all = Structure::all();
        assert_eq!(all.len(), 775);
        assert!(all.contains(&Structure::PAPER));
        assert_eq!(Structure::PAPER.count(), 14);
        assert_eq!(Structure::PAPER.name(), "poly. 3 - 2, 3, 2, 3 (14)");
        let set: std::collections::HashSet<_> = all.iter().collect();
        assert_eq!(set.len(), 775);
    }

    #[test]
    fn folds_are_seeded_and_balanced() {
        let a = folds(605, 10, 7);
        assert_eq!(a, folds(605, 10, 7));
        assert_ne!(a, folds(605, 10, 8));
        for f in 0..10 {
            let n = a.iter().filter(|&&x| x == f).count();
            assert!(n == 60 || n == 61, "{n}");
        }
    }

    /// The incremental search scores a model as fitting it from scratch on each fold does.
    #[test]
    fn search_equals_direct_fits() {
        let data = crate::fit::synth::paper_like(
            &crate::SpeedModel::default(),
            &crate::fit::synth::PaperSpec { subsequences: 120, ..Default::default() },
        );
        let norm: Vec<Normalized> = data.iter().filter_map(Normalized::of).collect();
        let fold = folds(norm.len(), 5, 3);
        let scores = search(&norm, &fold, 5);
        for pick in [0, 24, 100, 400, 774] {
            let st = scores[pick].structure;
            let mut total = 0.0;
            for f in 0..5 {
                let m = fit(st, norm.iter().zip(&fold).filter(|(_, &g)| g != f).map(|(s, _)| s)).unwrap();
                let test: Vec<&Normalized> = norm.iter().zip(&fold).filter(|(_, &g)| g == f).map(|(s, _)| s).collect();
                let e = m.mean_error(test.iter().copied());
                assert!((e - scores[pick].fold_test[f]).abs() < 1e-9, "{st:?} fold {f}");
                total += e * test.len() as f64;
            }
            assert!((total / norm.len() as f64 - scores[pick].test).abs() < 1e-9);
        }
    }
}
