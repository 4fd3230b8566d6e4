//! The calibrated spacing: arc-length fractions whose measured Δ (Eq. 1-2) is the requested Δ
//! on the subsequence's own sample grid, with the model's shape where the model is well-behaved.
//!
//! The literal spacing evaluates Eq. 3 at each sample's t̂; the paper learned that cubic on
//! 5-7 drawings per subsequence, and its t̂³ term measures differently on 13, 25 or 121 samples
//! (d4·Σt̂⁴/Σt̂² depends on N), while beyond |Δ| ≈ 0.35 the cubic itself wobbles. Here the
//! model becomes a speed *in continuous time* u ∈ [0, 1] (u = (t - t_1)/T), a family v_p(u) with
//! one parameter p, and p is calibrated per grid:
//!
//! - |p| ≤ P = 0.35: the cubic where it was learned. The paper's grid (7 samples, 6 steps) puts
//!   t̂ = ±1 at the middle of its first and last steps, so t̂(u) = σ(2u - 1) with σ = 6/5, and
//!   v_p = δ(t̂(u), p) + s·λ(p)·∫_{-σ}^{t̂} max(ε(p) - s·δ'(x, p), 0) dx  (s = sign p): the cubic
//!   with its slope floored at ε = 0.1·|p| in the direction of p, so the speed is strictly
//!   monotone. λ rises smoothly (smoothstep) from 0 at |p| = 0.08 to 1 at |p| = 0.16: below it
//!   the cubic is untouched (|Δ| < 0.2 need not be monotone), and the family stays continuous.
//! - |p| > P: the monotone continuation v_p = v_{±P}^{|p|/P}. A power of a positive increasing
//!   speed raises its measured Δ strictly (d/dγ of the slope is a covariance of two increasing
//!   functions of u under the weight v^γ: positive), so every Δ up to the grid's limit (≥ 1 for
//!   N ≥ 3) is reached, and the speed stays strictly monotone and positive.
//!
//! The step fractions are s_k = ∫ v_p over [u_k, u_{k+1}] / ∫_0^1 v_p: 8-point Gauss–Legendre
//! on pieces split where the floor starts or stops (exact for the cubic pieces, |p| ≤ P; 1e-12
//! relative beyond). The speed of a step is then an average of v_p over it, so it is monotone
//! step to step on any grid, uniform or not. p solves Σ g_k s_k / Σ s_k = Δ (the report's own
//! weights, [`accel_weights_into`]) by bracketing and the Illinois method, to 1e-12 in Δ: the
//! measured Δ of the fractions equals the request (to 1e-12 in f64; the f32 file adds its
//! rounding) and so increases strictly with it.
//!
//! Measured with the built-in table (`tests` below and `scripts/measured-accel`): on uniform
//! 5-7 sample grids for |Δ| ≤ 0.3 the fractions differ from the literal Eq. 3-4 at the same Δ
//! by at most 0.029 of the length and the normalized speeds by at most 0.15 (mostly the first or
//! last step, where the literal cubic measures short of the request: 0.272 for 0.3 on 5 samples);
//! from the literal cubic re-parameterized to measure Δ on that grid, by at most 0.021 (speeds
//! 0.13).
//! The speed ratio last step / first step at Δ = 0.693 is 3.8 (12 fps, 0.25 s) to 4.7
//! (60 fps, 4 s). Step to step the speed changes by at least 2e-4 relatively (60 fps, 4 s,
//! |Δ| ≥ 0.2), more on coarser grids.

use super::coefficients::eval_cubic;
use super::normalize::accel_weights_into;
use super::SpeedModel;
use crate::geometry::gauss_legendre::integrate8;

/// |p| up to which the (floored) cubic is used; beyond, its power.
const CUBIC_UP_TO: f64 = 0.35;
/// t̂ = ±SIGMA at the ends of the subsequence: the paper's 6-step grid has t̂ = ±1 at the middle
/// of its first and last steps.
const SIGMA: f64 = 6.0 / 5.0;
/// Slope floor ε = FLOOR·|p| (in δ per unit t̂).
const FLOOR: f64 = 0.1;
/// The floor is blended in between these |p|.
const RAMP: (f64, f64) = (0.08, 0.16);
/// The continuation's largest exponent (Δ at it is beyond the positive-speed range on every grid).
const MAX_POWER: f64 = 64.0;
/// The |p| where v_p is not smooth in p: the floor's ramp starts and ends, the power
/// continuation begins ([`super::family`] puts a table node on each).
pub(crate) const KINKS: [f64; 3] = [RAMP.0, RAMP.1, CUBIC_UP_TO];

/// The speed profile v_p(u) on u ∈ [0, 1].
#[derive(Clone, Copy, Debug)]
struct Profile {
    /// The cubic δ(t̂, q) at the base parameter q (p itself when |p| ≤ CUBIC_UP_TO).
    cubic: [f64; 4],
    /// Direction of the floor (+1: speed rising).
    sign: f64,
    /// Weight of the floor correction.
    lambda: f64,
    /// h(x) = ε - sign·δ'(x): where h > 0 the floor lifts the slope.
    h: [f64; 3],
    /// Intervals of t̂ where h > 0 (at most 2).
    lifted: [(f64, f64); 2],
    lifted_count: usize,
    /// Where the floor starts or stops, in u (the integrand's kinks).
    kinks: [f64; 2],
    kink_count: usize,
    /// The continuation's exponent (1 inside the cubic's range).
    power: f64,
}

impl Profile {
    fn new(model: &SpeedModel, p: f64) -> Self {
        let (q, power) =
            if p.abs() <= CUBIC_UP_TO { (p, 1.0) } else { (CUBIC_UP_TO.copysign(p), p.abs() / CUBIC_UP_TO) };
        let cubic = model.cubic(q);
        let sign = if q >= 0.0 { 1.0 } else { -1.0 };
        let lambda = smoothstep((q.abs() - RAMP.0) / (RAMP.1 - RAMP.0));
        let eps = FLOOR * q.abs() * lambda;
        // δ'(x) = d2 + 2 d3 x + 3 d4 x²
        let h = [eps - sign * cubic[1], -sign * 2.0 * cubic[2], -sign * 3.0 * cubic[3]];
        let mut cuts = [-SIGMA, SIGMA, SIGMA, SIGMA];
        let mut n = 2;
        for r in quadratic_roots(h) {
            if r > -SIGMA && r < SIGMA {
                cuts[n] = r;
                n += 1;
            }
        }
        cuts[..n].sort_by(f64::total_cmp);
        let mut prof = Profile {
            cubic,
            sign,
            lambda,
            h,
            lifted: [(0.0, 0.0); 2],
            lifted_count: 0,
            kinks: [0.0; 2],
            kink_count: 0,
            power,
        };
        for w in cuts[..n].windows(2) {
            let mid = 0.5 * (w[0] + w[1]);
            if lambda > 0.0 && h[0] + mid * (h[1] + mid * h[2]) > 0.0 && prof.lifted_count < 2 {
                prof.lifted[prof.lifted_count] = (w[0], w[1]);
                prof.lifted_count += 1;
            }
        }
        if lambda > 0.0 {
            for &c in &cuts[1..n - 1] {
                prof.kinks[prof.kink_count] = (c / SIGMA + 1.0) * 0.5;
                prof.kink_count += 1;
            }
        }
        prof
    }

    /// ∫ h from a to b.
    fn h_integral(&self, a: f64, b: f64) -> f64 {
        let big_h = |x: f64| x * (self.h[0] + x * (self.h[1] / 2.0 + x * self.h[2] / 3.0));
        big_h(b) - big_h(a)
    }

    /// v_p(u).
    fn speed(&self, u: f64) -> f64 {
        let t = SIGMA * (2.0 * u - 1.0);
        let mut v = eval_cubic(&self.cubic, t);
        for &(a, b) in &self.lifted[..self.lifted_count] {
            v += self.sign * self.lambda * self.h_integral(a, t.clamp(a, b));
        }
        // a custom table may dip below zero outside t̂ ∈ [-1, 1]: never run backwards
        let v = v.max(0.0);
        if self.power == 1.0 {
            v
        } else {
            v.powf(self.power)
        }
    }

    /// ∫ v_p over [a, b] (u), split at the kinks.
    fn integral(&self, a: f64, b: f64) -> f64 {
        let mut from = a;
        let mut sum = 0.0;
        for &k in &self.kinks[..self.kink_count] {
            if k > from && k < b {
                sum += integrate8(|u| self.speed(u), from, k);
                from = k;
            }
        }
        sum + integrate8(|u| self.speed(u), from, b)
    }
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Real roots of h0 + h1 x + h2 x² (NaN where there is none).
fn quadratic_roots(h: [f64; 3]) -> [f64; 2] {
    let [c, b, a] = h;
    if a.abs() < 1e-300 {
        return if b.abs() < 1e-300 { [f64::NAN; 2] } else { [-c / b, f64::NAN] };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return [f64::NAN; 2];
    }
    // the stable pair
    let q = -0.5 * (b + disc.sqrt().copysign(b));
    if q == 0.0 {
        return [0.0, f64::NAN];
    }
    [q / a, c / q]
}

/// F(u, p) = ∫_0^u v_p / ∫_0^1 v_p at each of the ascending normalized times `u` (in [0, 1]),
/// into `out`: the cumulative fractions the calibrated spacing writes at those times when its
/// parameter is p.
pub(crate) fn cumulative_into(model: &SpeedModel, p: f64, u: &[f64], out: &mut Vec<f64>) {
    let prof = Profile::new(model, p);
    let total = prof.integral(0.0, 1.0);
    out.clear();
    let (mut acc, mut from) = (0.0, 0.0);
    for &x in u {
        acc += prof.integral(from, x);
        from = x;
        out.push(acc / total);
    }
}

/// Steps s_k of profile p on the grid (normalized times `u`), summing to 1, into `out`; and
/// their Δ with weights `g`.
fn steps_and_accel(model: &SpeedModel, p: f64, u: &[f64], g: &[f64], out: &mut Vec<f64>) -> f64 {
    let prof = Profile::new(model, p);
    out.clear();
    out.extend(u.windows(2).map(|w| prof.integral(w[0], w[1])));
    let total: f64 = out.iter().sum();
    let mut slope = 0.0;
    for (s, gk) in out.iter_mut().zip(g) {
        *s /= total;
        slope += gk * *s;
    }
    slope
}

/// The calibrated steps s_1..s_{N-1} (summing to 1) for the N sample times `times` (N ≥ 3,
/// strictly increasing) and Δ = `delta`, into `out`; returns the calibrated parameter p.
pub fn steps_into(model: &SpeedModel, times: &[f64], delta: f64, out: &mut Vec<f64>) -> f64 {
    let n = times.len();
    assert!(n >= 3, "Δ is measured on 3 samples or more");
    let total = times[n - 1] - times[0];
    let u: Vec<f64> = times.iter().map(|t| (t - times[0]) / total).collect();
    let mut g = Vec::with_capacity(n - 1);
    accel_weights_into(times, &mut g);
    let f = |p: f64, out: &mut Vec<f64>| steps_and_accel(model, p, &u, &g, out) - delta;
    let limit = CUBIC_UP_TO * MAX_POWER;
    // bracket from p = Δ outward (F(p) ≈ Δ on most grids), doubling the step
    let mut a = delta.clamp(-limit, limit);
    let mut fa = f(a, out);
    if fa == 0.0 {
        return a;
    }
    let dir = if fa < 0.0 { 1.0 } else { -1.0 };
    let mut step = 0.125;
    let (mut b, mut fb);
    loop {
        b = (a + dir * step).clamp(-limit, limit);
        fb = f(b, out);
        if fb.signum() != fa.signum() || b.abs() >= limit {
            break;
        }
        (a, fa) = (b, fb);
        step *= 2.0;
    }
    if fb.signum() == fa.signum() {
        return b; // beyond what the grid can measure (not for N ≥ 3 in the positive range)
    }
    // Illinois: regula falsi that halves the stale end's value
    let mut side = 0;
    for _ in 0..200 {
        let c = (a * fb - b * fa) / (fb - fa);
        let fc = f(c, out);
        if fc.abs() <= 1e-13 || (b - a).abs() <= 1e-15 * (1.0 + c.abs()) {
            return c;
        }
        if fc.signum() == fb.signum() {
            (b, fb) = (c, fc);
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            (a, fa) = (c, fc);
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    let c = (a * fb - b * fa) / (fb - fa);
    f(c, out);
    c
}

/// The model's normalized speed as a curve over the grid's t̂ (N = `times.len()` ≥ 3), for
/// drawing: in the literal spacing δ(t̂, Δ) itself; in the calibrated one v_p / ∫v_p at the
/// time where a step of the grid whose start has that t̂ has its middle (exact on a uniform
/// grid, where the steps' normalized speeds are the averages of this curve over them).
pub fn speed_curve<'a>(model: &'a SpeedModel, times: &[f64], delta: f64) -> Box<dyn Fn(f64) -> f64 + 'a> {
    if model.spacing != super::Spacing::Calibrated || times.len() < 3 {
        return Box::new(move |t| model.speed(t, delta));
    }
    let mut scratch = Vec::new();
    let prof = Profile::new(model, steps_into(model, times, delta, &mut scratch));
    let total = prof.integral(0.0, 1.0);
    let m = (times.len() - 1) as f64;
    Box::new(move |t| prof.speed((0.5 * (t * (m - 1.0) / m + 1.0)).clamp(0.0, 1.0)) / total)
}

/// The model's normalized speeds δ_k on the grid `times` for Δ in calibrated spacing (what a
/// motion written with Δ shows): s_k / (Δt_k / T).
pub fn model_speeds(model: &SpeedModel, times: &[f64], delta: f64) -> Vec<f64> {
    let n = times.len();
    if n < 3 {
        return vec![1.0; n.saturating_sub(1)];
    }
    let mut s = Vec::with_capacity(n - 1);
    steps_into(model, times, delta, &mut s);
    let total = times[n - 1] - times[0];
    s.iter().zip(times.windows(2)).map(|(s, w)| s * total / (w[1] - w[0])).collect()
}

/// The best-fitting Δ of normalized speeds `y` (on the grid `times`) in calibrated spacing:
/// least squares over Δ in the positive-speed range (a scan of 48 points, golden section, then
/// Gauss-Newton), and the mean absolute difference there. Each cost is a solve of the spacing;
/// the analysis skips the scan ([`fit_near`] from the factored family's fit,
/// [`super::family::Family::fit_speeds`]), which lands on the same Δ.
pub fn fit(model: &SpeedModel, times: &[f64], y: &[f64]) -> (f64, f64) {
    let cost = |d: f64| -> f64 { model_speeds(model, times, d).iter().zip(y).map(|(m, v)| (m - v) * (m - v)).sum() };
    let (lo, hi) = model.positive_range;
    let scan = 48;
    let at = |i: usize| lo + (hi - lo) * i as f64 / scan as f64;
    let best = (0..=scan).map(|i| (i, cost(at(i)))).min_by(|a, b| a.1.total_cmp(&b.1)).map_or(0, |b| b.0);
    let accel = golden(&cost, at(best.saturating_sub(1)), at((best + 1).min(scan)), 1e-7);
    gauss_newton(model, times, y, accel)
}

/// [`fit`] from a start within `reach` of its minimum (the factored family's fit): golden
/// section and Gauss-Newton inside start ± reach, the steps of [`fit`] after its scan, so the
/// same Δ (to 1e-6, tested); [`fit`] itself when the minimum is at an end of that bracket
/// (not at an end of the positive range).
pub fn fit_near(model: &SpeedModel, times: &[f64], y: &[f64], start: f64, reach: f64) -> (f64, f64) {
    let cost = |d: f64| -> f64 { model_speeds(model, times, d).iter().zip(y).map(|(m, v)| (m - v) * (m - v)).sum() };
    let (lo, hi) = model.positive_range;
    let (a, b) = ((start - reach).max(lo), (start + reach).min(hi));
    let accel = golden(&cost, a, b, 1e-7);
    let at_edge = |e: f64, end: f64| e != end && (accel.0 - e).abs() < 1e-6;
    if at_edge(a, lo) || at_edge(b, hi) {
        return fit(model, times, y);
    }
    gauss_newton(model, times, y, accel)
}

/// The minimum of `cost` on [a, b] by golden section, to `tol` in the argument: (argmin, cost).
pub(super) fn golden(cost: &impl Fn(f64) -> f64, a: f64, b: f64, tol: f64) -> (f64, f64) {
    let (mut a, mut b) = (a, b);
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (b - r * (b - a), a + r * (b - a));
    let (mut f1, mut f2) = (cost(x1), cost(x2));
    while b - a > tol {
        if f1 <= f2 {
            (b, x2, f2) = (x2, x1, f1);
            x1 = b - r * (b - a);
            f1 = cost(x1);
        } else {
            (a, x1, f1) = (x1, x2, f2);
            x2 = a + r * (b - a);
            f2 = cost(x2);
        }
    }
    if f1 <= f2 {
        (x1, f1)
    } else {
        (x2, f2)
    }
}

/// Gauss-Newton on the residuals from `(Δ, its cost)` (the sum of squares is too flat near its
/// minimum to place it closer than ~1e-8 by comparing values), each step kept only while the
/// cost falls: the result and the mean absolute difference there.
fn gauss_newton(model: &SpeedModel, times: &[f64], y: &[f64], start: (f64, f64)) -> (f64, f64) {
    let cost = |d: f64| -> f64 { model_speeds(model, times, d).iter().zip(y).map(|(m, v)| (m - v) * (m - v)).sum() };
    let (mut accel, mut best) = start;
    for _ in 0..8 {
        let Some(next) = gauss_newton_step(model, times, y, accel) else { break };
        let c = cost(next);
        if c >= best || c.is_nan() {
            break;
        }
        (accel, best) = (next, c);
    }
    (accel, mean_abs_difference(model, times, y, accel))
}

/// The Gauss-Newton step from Δ = `accel` on the residuals m_k(Δ) - y_k (a forward difference
/// of 1e-6 for their slope), inside the positive range; `None` when the model does not move.
fn gauss_newton_step(model: &SpeedModel, times: &[f64], y: &[f64], accel: f64) -> Option<f64> {
    let h = 1e-6;
    let (m0, m1) = (model_speeds(model, times, accel), model_speeds(model, times, accel + h));
    let (mut num, mut den) = (0.0, 0.0);
    for ((a0, a1), v) in m0.iter().zip(&m1).zip(y) {
        let j = (a1 - a0) / h;
        num += (a0 - v) * j;
        den += j * j;
    }
    let (lo, hi) = model.positive_range;
    (den > 0.0).then(|| (accel - num / den).clamp(lo, hi))
}

/// The mean absolute difference between `y` and the model's normalized speeds at Δ = `accel`.
fn mean_abs_difference(model: &SpeedModel, times: &[f64], y: &[f64], accel: f64) -> f64 {
    let m = model_speeds(model, times, accel);
    m.iter().zip(y).map(|(m, v)| (m - v).abs()).sum::<f64>() / y.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::normalize::accel_from_steps;
    use crate::model::spacing::{arc_fractions, Spacing};
    use proptest::prelude::*;

    fn calibrated() -> SpeedModel {
        SpeedModel { spacing: Spacing::Calibrated, ..SpeedModel::default() }
    }

    fn measured(times: &[f64], w: &[f64]) -> f64 {
        let steps: Vec<f64> = w.windows(2).map(|p| p[1] - p[0]).collect();
        accel_from_steps(times, &steps).unwrap()
    }

    /// Every frame k/fps of [start, start + duration] plus both key-frame times, as the tool
    /// samples a subsequence whose key-frames fall between frames (first and last steps shorter).
    fn tool_grid(fps: f64, start: f64, duration: f64) -> Vec<f64> {
        let end = start + duration;
        let mut t = vec![start];
        let mut k = (start * fps).floor() as i64 + 1;
        while (k as f64) / fps < end - 1e-9 {
            let x = k as f64 / fps;
            if x > start + 1e-9 {
                t.push(x);
            }
            k += 1;
        }
        t.push(end);
        t
    }

    fn grid_strategy() -> impl Strategy<Value = Vec<f64>> {
        (prop::sample::select(vec![12.0, 24.0, 30.0, 60.0]), 0.0f64..1.0, 0.25f64..4.0, any::<bool>())
            .prop_map(|(fps, phase, duration, uniform)| {
                if uniform {
                    let n = ((duration * fps).round() as usize).max(3);
                    (0..=n).map(|k| k as f64 / fps).collect()
                } else {
                    tool_grid(fps, phase / fps, duration)
                }
            })
            .prop_filter("at least 4 samples", |t| t.len() >= 4)
    }

    fn literal_on(n: usize, delta: f64) -> Vec<f64> {
        let t: Vec<f64> = (0..n).map(|k| k as f64 / 12.0).collect();
        arc_fractions(&SpeedModel::default(), &t, delta)
    }

    proptest! {
        /// The measured Δ of the fractions is the request (to 1e-9), on any grid.
        #[test]
        fn measures_the_request(times in grid_strategy(), delta in -0.682f64..0.693) {
            let w = arc_fractions(&calibrated(), &times, delta);
            prop_assert_eq!(w[0], 0.0);
            prop_assert_eq!(*w.last().unwrap(), 1.0);
            let got = measured(&times, &w);
            prop_assert!((got - delta).abs() < 1e-9, "N={} Δ={delta}: measured {got}", times.len());
        }

        /// A larger request gives a larger measured Δ (and a different spacing).
        #[test]
        fn strictly_increasing_in_the_request(times in grid_strategy(), a in -0.682f64..0.693, b in -0.682f64..0.693) {
            prop_assume!((a - b).abs() > 1e-6);
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            let m = calibrated();
            let (wl, wh) = (arc_fractions(&m, &times, lo), arc_fractions(&m, &times, hi));
            prop_assert!(measured(&times, &wl) < measured(&times, &wh));
        }

        /// For |Δ| ≥ 0.2 the speed of every step is strictly above (ease-out) or below (ease-in)
        /// the one before: no stall, no wobble.
        #[test]
        fn monotone_speed(times in grid_strategy(), mag in 0.2f64..0.693, ease_in in any::<bool>()) {
            let delta = if ease_in { -mag.min(0.682) } else { mag };
            let w = arc_fractions(&calibrated(), &times, delta);
            let speed: Vec<f64> = (0..times.len() - 1).map(|k| (w[k + 1] - w[k]) / (times[k + 1] - times[k])).collect();
            for p in speed.windows(2) {
                let rise = (p[1] - p[0]) * delta.signum();
                prop_assert!(rise > 1e-6 * p[0], "Δ={delta} N={}: {speed:?}", times.len());
            }
        }
    }

    /// The module doc's numbers: the difference to the literal Eq. 3-4 on the paper's grids.
    #[test]
    fn close_to_the_paper_cubic_on_its_grids() {
        let (mut dw, mut dd) = (0.0f64, 0.0f64);
        for n in 5..=7 {
            let t: Vec<f64> = (0..n).map(|k| k as f64 / 12.0).collect();
            for i in -6..=6 {
                let delta = i as f64 * 0.05;
                let (a, b) = (arc_fractions(&calibrated(), &t, delta), literal_on(n, delta));
                for k in 0..n {
                    dw = dw.max((a[k] - b[k]).abs());
                }
                for k in 0..n - 1 {
                    dd = dd.max(((a[k + 1] - a[k]) - (b[k + 1] - b[k])).abs() * (n - 1) as f64);
                }
            }
        }
        assert!(dw < 0.03 && dd < 0.16, "fractions {dw}, speeds {dd}");
    }

    /// The drawn curve passes through the steps' normalized speeds (its averages over them).
    #[test]
    fn speed_curve_follows_the_steps() {
        let m = calibrated();
        let t: Vec<f64> = (0..=24).map(|k| k as f64 / 24.0).collect();
        let th = crate::model::normalize::normalized_time(&t);
        for delta in [-0.5, 0.3, 0.6] {
            let curve = speed_curve(&m, &t, delta);
            for (x, d) in th.iter().zip(model_speeds(&m, &t, delta)) {
                assert!((curve(*x) - d).abs() < 0.01 * d, "Δ={delta} t̂={x}: {} vs {d}", curve(*x));
            }
        }
    }

    /// Beyond the positive-speed range of the literal spacing the calibrated speed stays
    /// positive; the range the tool accepts is the same in both.
    #[test]
    fn speed_ratio_at_the_range_ends() {
        let t: Vec<f64> = (0..=240).map(|k| k as f64 / 60.0).collect();
        let w = arc_fractions(&calibrated(), &t, 0.693);
        let ratio = (w[240] - w[239]) / (w[1] - w[0]);
        assert!(ratio > 4.0 && ratio < 5.0, "{ratio}");
        let w = arc_fractions(&calibrated(), &t, -0.682);
        assert!(w.windows(2).all(|p| p[1] > p[0]));
    }
}
