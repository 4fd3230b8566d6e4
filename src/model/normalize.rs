//! Eq. 1-2: normalized speed and time, and Δ as the least-squares slope of one over the other.
//!
//! A subsequence has N samples (both key-frames included) with times t_k and arc lengths w_k.
//! Step k (from w_k to w_{k+1}) belongs to t_k; the last sample gets no speed value.
//!
//!   δ_k = (w_{k+1} - w_k)/(t_{k+1} - t_k) / (L / T)     (L = w_N - w_1, T = t_N - t_1)
//!
//! which on a uniform grid is exactly Eq. 1, (N-1)(w_{k+1} - w_k)/L; for non-uniform steps
//! (a key-frame between frames) it is the speed normalized by the mean speed.
//!
//!   h_k = t_k - mean(t_1..t_{N-1}),   t̂_k = h_k / max_k |h_k|        (Eq. 2)

/// Eq. 2: t̂_1..t̂_{N-1} for the N sample times `times`. Needs N ≥ 3 (else empty).
pub fn normalized_time(times: &[f64]) -> Vec<f64> {
    if times.len() < 3 {
        return Vec::new();
    }
    let steps = &times[..times.len() - 1];
    let mean = steps.iter().sum::<f64>() / steps.len() as f64;
    let h: Vec<f64> = steps.iter().map(|t| t - mean).collect();
    let max = h.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    h.iter().map(|v| v / max).collect()
}

/// Eq. 1: δ_1..δ_{N-1} for arc lengths `w` at `times`. `None` if the subsequence has no length.
pub fn normalized_speed(times: &[f64], w: &[f64]) -> Option<Vec<f64>> {
    let n = times.len();
    if n < 2 || w.len() != n {
        return None;
    }
    let length = w[n - 1] - w[0];
    let duration = times[n - 1] - times[0];
    if length <= 0.0 || duration <= 0.0 || length.is_nan() {
        return None;
    }
    let mean_speed = length / duration;
    Some((0..n - 1).map(|k| (w[k + 1] - w[k]) / (times[k + 1] - times[k]) / mean_speed).collect())
}

/// Least-squares slope of `y` over `x`.
pub fn ls_slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
    }
    sxy / sxx
}

/// Δ of a subsequence from its sample times and arc lengths; `None` when N < 3 or it has no length.
pub fn measure_accel(times: &[f64], w: &[f64]) -> Option<f64> {
    if w.len() != times.len() {
        return None;
    }
    let steps: Vec<f64> = w.windows(2).map(|p| p[1] - p[0]).collect();
    accel_from_steps(times, &steps)
}

/// Δ from the N sample times and the arc length of each of the N-1 steps: Eq. 1-2 and the
/// least-squares slope, in two passes, without allocating.
pub fn accel_from_steps(times: &[f64], steps: &[f64]) -> Option<f64> {
    let n = times.len();
    if n < 3 || steps.len() != n - 1 {
        return None;
    }
    let m = n - 1;
    let length: f64 = steps.iter().sum();
    let duration = times[n - 1] - times[0];
    if length <= 0.0 || duration <= 0.0 || length.is_nan() {
        return None;
    }
    let mean_speed = length / duration;
    let mean_t = times[..m].iter().sum::<f64>() / m as f64;
    let hmax = times[..m].iter().fold(0.0f64, |a, t| a.max((t - mean_t).abs()));
    // (t̂_k, δ_k) computed once each (on the stack for up to 64 steps)
    let mut small = [(0.0, 0.0); 64];
    let mut large = Vec::new();
    let points: &mut [(f64, f64)] = if m <= small.len() {
        &mut small[..m]
    } else {
        large.resize(m, (0.0, 0.0));
        &mut large
    };
    let (mut sx, mut sy) = (0.0, 0.0);
    for (k, p) in points.iter_mut().enumerate() {
        *p = ((times[k] - mean_t) / hmax, steps[k] / (times[k + 1] - times[k]) / mean_speed);
        sx += p.0;
        sy += p.1;
    }
    let (mx, my) = (sx / m as f64, sy / m as f64);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &(t, d) in points.iter() {
        let (x, y) = (t - mx, d - my);
        sxy += x * y;
        sxx += x * x;
    }
    Some(sxy / sxx)
}

/// Weights g_k that give Δ from step lengths alone: Δ = Σ g_k s_k / Σ s_k for the N sample
/// times `times` (N ≥ 3, else `false` and `out` is left empty). With c_k = t̂_k − mean(t̂) the
/// least-squares slope of δ_k = s_k/Δt_k · T/L over t̂_k is Σ c_k δ_k / Σ c_k² (Σ c_k = 0), so
/// g_k = c_k T / (Δt_k Σ c_k²). The times alone fix the g_k: tracks sampled at the same times
/// share them, and measuring is then one multiply-add per step. Equals [`accel_from_steps`] up to
/// rounding (tested to 1e-12).
pub fn accel_weights_into(times: &[f64], out: &mut Vec<f64>) -> bool {
    out.clear();
    let n = times.len();
    if n < 3 {
        return false;
    }
    let m = n - 1;
    let duration = times[n - 1] - times[0];
    let mean_t = times[..m].iter().sum::<f64>() / m as f64;
    let hmax = times[..m].iter().fold(0.0f64, |a, t| a.max((t - mean_t).abs()));
    out.extend(times[..m].iter().map(|t| (t - mean_t) / hmax));
    let mx = out.iter().sum::<f64>() / m as f64;
    let mut sxx = 0.0;
    for x in out.iter_mut() {
        *x -= mx;
        sxx += *x * *x;
    }
    for (k, c) in out.iter_mut().enumerate() {
        *c *= duration / ((times[k + 1] - times[k]) * sxx);
    }
    true
}

/// Δ from step lengths `steps` and their [`accel_weights_into`] weights; `None` when the steps
/// have no length (or one is NaN).
pub fn accel_from_weighted_steps(weights: &[f64], steps: impl IntoIterator<Item = f64>) -> Option<f64> {
    let mut sums = WeightedSteps::default();
    for (&g, s) in weights.iter().zip(steps) {
        sums.add(g, s);
    }
    sums.accel()
}

/// The running sums Σ s_k and Σ g_k s_k of [`accel_from_weighted_steps`], for callers that
/// produce the steps one at a time.
#[derive(Clone, Copy, Debug, Default)]
pub struct WeightedSteps {
    length: f64,
    slope: f64,
}

impl WeightedSteps {
    /// Step length `s` with weight `g`.
    pub fn add(&mut self, g: f64, s: f64) {
        self.length += s;
        self.slope += g * s;
    }

    /// Δ of the steps so far; `None` when they have no length (or one is NaN).
    pub fn accel(&self) -> Option<f64> {
        (self.length > 0.0).then_some(self.slope / self.length)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        /// The step weights measure the same Δ as the slope computed in full.
        #[test]
        fn weights_measure_the_same_accel(gaps in proptest::collection::vec(0.01f64..1.0, 2..40),
                                          steps in proptest::collection::vec(0.0f64..3.0, 40)) {
            let mut t = vec![0.0];
            for g in &gaps { t.push(t.last().unwrap() + g); }
            let s = &steps[..t.len() - 1];
            let mut w = Vec::new();
            proptest::prop_assert!(accel_weights_into(&t, &mut w));
            let full = accel_from_steps(&t, s);
            let fast = accel_from_weighted_steps(&w, s.iter().copied());
            match (full, fast) {
                (Some(a), Some(b)) => proptest::prop_assert!((a - b).abs() <= 1e-12 * (1.0 + a.abs()), "{} vs {}", a, b),
                (a, b) => proptest::prop_assert_eq!(a, b),
            }
        }
    }

    #[test]
    fn eq2_worked_example() {
        let t: Vec<f64> = (0..10).map(|k| k as f64 / 12.0).collect();
        let th = normalized_time(&t);
        let want = [-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0];
        assert_eq!(th.len(), 9);
        for (a, b) in th.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn constant_speed_measures_zero_and_mean_one() {
        let t: Vec<f64> = (0..7).map(|k| k as f64 / 12.0).collect();
        let w: Vec<f64> = (0..7).map(|k| 0.3 * k as f64).collect();
        let d = normalized_speed(&t, &w).unwrap();
        assert!(d.iter().all(|v| (v - 1.0).abs() < 1e-12));
        assert!(measure_accel(&t, &w).unwrap().abs() < 1e-12);
    }

    #[test]
    fn streaming_slope_equals_the_textbook_one() {
        let t: Vec<f64> = (0..9).map(|k| (k as f64 * 0.7).sin() + 2.0 * k as f64).collect();
        let w: Vec<f64> = t.iter().map(|t| t * t + (3.0 * t).cos()).collect();
        let d = normalized_speed(&t, &w).unwrap();
        let want = ls_slope(&normalized_time(&t), &d);
        assert!((measure_accel(&t, &w).unwrap() - want).abs() < 1e-12);
    }

    #[test]
    fn still_and_short_subsequences_have_no_accel() {
        assert_eq!(measure_accel(&[0.0, 1.0, 2.0], &[1.0, 1.0, 1.0]), None);
        assert_eq!(measure_accel(&[0.0, 1.0], &[0.0, 1.0]), None);
    }

    #[test]
    fn accelerating_motion_has_positive_accel() {
        let t: Vec<f64> = (0..9).map(|k| k as f64).collect();
        let w: Vec<f64> = t.iter().map(|t| t * t).collect();
        assert!(measure_accel(&t, &w).unwrap() > 0.5);
    }
}
