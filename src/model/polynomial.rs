//! The literal spacing (Eq. 3-4, [`super::spacing`]) as polynomials in Δ, on a given grid.
//!
//! The model's normalized speeds on the subsequence's own sample grid are what Eq. 4 writes
//! ([`super::arc_fractions`] in the literal spacing, without its negative-step guard): with
//! dt_k = Δt_k / T,
//!
//! ```text
//! m_k(Δ) = δ(t̂_k, Δ) - c(Δ),   c(Δ) = Σ_j δ(t̂_j, Δ) dt_j - 1
//!        = 1 + Σ_c d_c(Δ) (t̂_k^(c-1) - μ_c),   μ_c = Σ_j t̂_j^(c-1) dt_j
//! ```
//!
//! Each m_k is a polynomial in Δ (degree 3 for the built-in table) and so is the cumulative
//! arc-length fraction ẇ_i(Δ) = Σ_{k<i} m_k(Δ) dt_k: a fit over Δ (`analysis::fit`) or a
//! segment cost over Δ (`analysis::detect`) is then a polynomial too, minimized exactly.

use super::normalize::normalized_time;
use super::SpeedModel;

/// A polynomial in Δ, lowest power first.
pub type Poly = Vec<f64>;

/// Evaluates a polynomial (lowest power first).
pub fn eval_poly(p: &[f64], x: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, &a| acc * x + a)
}

fn add_scaled(acc: &mut Poly, p: &[f64], s: f64) {
    if acc.len() < p.len() {
        acc.resize(p.len(), 0.0);
    }
    for (a, b) in acc.iter_mut().zip(p) {
        *a += s * b;
    }
}

/// m_k(Δ) for k = 1..N-1 as polynomials in Δ (see the module doc), for sample times `times`.
pub fn model_speed_polys(model: &SpeedModel, times: &[f64]) -> Vec<Poly> {
    let n = times.len();
    let total = times[n - 1] - times[0];
    let dt: Vec<f64> = times.windows(2).map(|p| (p[1] - p[0]) / total).collect();
    let th = normalized_time(times);
    let mu: Vec<f64> = (0..4).map(|c| th.iter().zip(&dt).map(|(t, w)| t.powi(c) * w).sum()).collect();
    th.iter()
        .map(|&t| {
            let mut p: Poly = vec![1.0];
            for (c, row) in model.coefficients.iter().enumerate() {
                add_scaled(&mut p, row, t.powi(c as i32) - mu[c]);
            }
            p
        })
        .collect()
}

/// ẇ_1..ẇ_N (cumulative arc-length fractions) as polynomials in Δ.
pub fn model_fraction_polys(model: &SpeedModel, times: &[f64]) -> Vec<Poly> {
    let n = times.len();
    let total = times[n - 1] - times[0];
    let mut out = Vec::with_capacity(n);
    let mut acc: Poly = vec![0.0];
    out.push(acc.clone());
    for (k, p) in model_speed_polys(model, times).iter().enumerate() {
        add_scaled(&mut acc, p, (times[k + 1] - times[k]) / total);
        out.push(acc.clone());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{arc_fractions, Spacing};

    fn grid(n: usize, fps: f64) -> Vec<f64> {
        (0..n).map(|k| k as f64 / fps).collect()
    }

    /// The polynomials give the literal spacing's fractions, on uniform and uneven grids.
    #[test]
    fn polys_reproduce_eq4() {
        let m = SpeedModel { spacing: Spacing::Literal, ..SpeedModel::default() };
        for times in [grid(7, 12.0), grid(13, 24.0), vec![0.0, 0.03, 0.07, 0.2, 0.21, 0.4]] {
            for d in [-0.4, 0.0, 0.25] {
                let w = arc_fractions(&m, &times, d);
                let fr = model_fraction_polys(&m, &times);
                for (a, p) in w.iter().zip(&fr) {
                    assert!((a - eval_poly(p, d)).abs() < 1e-12, "{times:?} {d}");
                }
            }
        }
    }
}
