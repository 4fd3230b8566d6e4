//! The best-fitting model Δ of a subsequence: least squares of the model's curve to the measured
//! normalized speeds, Δ restricted to the model's positive-speed range.
//!
//! The model's normalized speeds on the subsequence's own sample grid are polynomials in Δ for
//! the literal spacing ([`crate::model::polynomial`]), so a motion written by the model with
//! Δ = A is fitted back to A, on any grid: the sum of squared residuals against them is a
//! polynomial of twice their degree, minimized here exactly on the range (a scan of its values,
//! then Newton on its derivative). The calibrated spacing is fitted by its own search
//! ([`crate::model::calibrated::fit`]).

use crate::model::normalize::normalized_speed;
use crate::model::polynomial::{eval_poly as eval, model_speed_polys, Poly};
use crate::model::SpeedModel;

/// Σ_i weight_i (y_i - P_i(Δ))² as a polynomial in Δ.
pub fn rss_poly(y: &[f64], polys: &[Poly], weight: impl Fn(usize) -> f64) -> Poly {
    let deg = polys.iter().map(Vec::len).max().unwrap_or(1);
    let mut out = vec![0.0; 2 * deg - 1];
    let mut e = vec![0.0; deg];
    for (i, (&yi, p)) in y.iter().zip(polys).enumerate() {
        e.iter_mut().for_each(|v| *v = 0.0);
        for (a, b) in e.iter_mut().zip(p) {
            *a = -b;
        }
        e[0] += yi;
        let w = weight(i);
        for a in 0..deg {
            if e[a] == 0.0 {
                continue;
            }
            for b in 0..deg {
                out[a + b] += w * e[a] * e[b];
            }
        }
    }
    out
}

/// The minimum of polynomial `p` on [lo, hi]: (argmin, value). A scan of 160 points, then
/// Newton steps on p' kept inside the bracketing cells, to ~1e-12 in Δ.
pub fn minimize_poly(p: &[f64], lo: f64, hi: f64) -> (f64, f64) {
    const STEPS: usize = 160;
    let dp: Poly = p.iter().enumerate().skip(1).map(|(i, a)| i as f64 * a).collect();
    let ddp: Poly = dp.iter().enumerate().skip(1).map(|(i, a)| i as f64 * a).collect();
    let h = (hi - lo) / STEPS as f64;
    let mut best = (lo, eval(p, lo));
    let mut best_i = 0;
    for i in 1..=STEPS {
        let x = lo + h * i as f64;
        let v = eval(p, x);
        if v < best.1 {
            best = (x, v);
            best_i = i;
        }
    }
    let (a, b) = (lo + h * best_i.saturating_sub(1) as f64, (lo + h * (best_i + 1) as f64).min(hi));
    let mut x = best.0;
    for _ in 0..40 {
        let (g, c) = (eval(&dp, x), eval(&ddp, x));
        if c <= 0.0 || !g.is_finite() {
            break;
        }
        let nx = (x - g / c).clamp(a, b);
        if (nx - x).abs() < 1e-14 {
            x = nx;
            break;
        }
        x = nx;
    }
    let v = eval(p, x);
    if v < best.1 {
        (x, v)
    } else {
        best
    }
}

/// How far the family's fit of Δ may be from the exact one: 1.9e-3 measured on short grids
/// (`fits_as_the_exact_solve` in `model/family.rs`), where the least squares is flat in Δ.
const FAMILY_REACH: f64 = 4e-3;

/// The fit of the model to one subsequence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelFit {
    /// The best-fitting model Δ (inside the model's positive-speed range).
    pub accel: f64,
    /// Mean absolute difference between measured and model normalized speeds (the paper's metric).
    pub error: f64,
}

/// The best-fitting model Δ of a subsequence with sample times `times` and arc lengths `w`
/// (N ≥ 3 samples, both key-frames included); `None` when it has no length or N < 3.
pub fn fit_model(model: &SpeedModel, times: &[f64], w: &[f64]) -> Option<ModelFit> {
    if times.len() < 3 {
        return None;
    }
    let y = normalized_speed(times, w)?;
    if model.spacing == crate::model::Spacing::Calibrated {
        // the factored family places the minimum (within FAMILY_REACH), the spacing's own solves
        // settle it
        let (start, _) = crate::model::family::Family::of(model).fit_speeds(model, times, &y);
        let (accel, error) = crate::model::calibrated::fit_near(model, times, &y, start, FAMILY_REACH);
        return Some(ModelFit { accel, error });
    }
    let polys = model_speed_polys(model, times);
    let rss = rss_poly(&y, &polys, |_| 1.0);
    let (lo, hi) = model.positive_range;
    let (accel, _) = minimize_poly(&rss, lo, hi);
    let error = y.iter().zip(&polys).map(|(v, p)| (v - eval(p, accel)).abs()).sum::<f64>() / y.len() as f64;
    Some(ModelFit { accel, error })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::arc_fractions;

    fn grid(n: usize, fps: f64) -> Vec<f64> {
        (0..n).map(|k| k as f64 / fps).collect()
    }

    /// A motion written by the model with Δ = A is fitted back to A, on 12 and 24 fps grids and
    /// uneven ones, to 1e-6 (exact arithmetic would give A; the scan + Newton is that precise).
    #[test]
    fn fit_returns_the_generating_accel() {
        for spacing in [crate::model::Spacing::Literal, crate::model::Spacing::Calibrated] {
            let m = SpeedModel { spacing, ..SpeedModel::default() };
            for times in
                [grid(5, 12.0), grid(7, 12.0), grid(13, 24.0), grid(30, 24.0), vec![0.0, 0.04, 0.09, 0.13, 0.2]]
            {
                for a in [-0.6, -0.3, -0.1, 0.0, 0.15, 0.4, 0.6] {
                    let w: Vec<f64> = arc_fractions(&m, &times, a).iter().map(|f| 2.0 + 3.5 * f).collect();
                    let fit = fit_model(&m, &times, &w).unwrap();
                    assert!((fit.accel - a).abs() < 1e-6, "N={} A={a}: {}", times.len(), fit.accel);
                    assert!(fit.error < 1e-9);
                }
            }
        }
    }

    #[test]
    fn fit_stays_in_the_positive_range() {
        let m = SpeedModel::default();
        let t = grid(9, 24.0);
        // strongly accelerating: the fit hits the upper bound
        let w: Vec<f64> = t.iter().map(|x| x.powi(6)).collect();
        let fit = fit_model(&m, &t, &w).unwrap();
        assert!(fit.accel <= m.positive_range.1 && fit.accel > 0.6, "{fit:?}");
        assert!(fit_model(&m, &t, &[1.0; 9]).is_none());
        assert!(fit_model(&m, &t[..2], &[0.0, 1.0]).is_none());
    }

    #[test]
    fn minimize_poly_finds_interior_and_boundary_minima() {
        let (x, v) = minimize_poly(&[0.09, -0.6, 1.0], -0.68, 0.69);
        assert!((x - 0.3).abs() < 1e-12 && v.abs() < 1e-12);
        let (x, _) = minimize_poly(&[0.0, 1.0], -0.68, 0.69);
        assert_eq!(x, -0.68);
    }
}
