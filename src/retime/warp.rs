//! The time warp τ: for every output time h, the source time τ(h) at which the original motion
//! had reached the arc length the eased motion has at h.
//!
//! Easing a translation re-spaces it along its own path: at output time h the part is at arc
//! length w(h) (Eq. 4), which the input reached at τ(h) = s⁻¹(w(h)), s(t) being the input's arc
//! length over time. Evaluating any other channel at τ(h) keeps it in step with the position:
//! the head turns when the body has arrived where it turned before.
//!
//! - At a key-frame τ is the key-frame's source time exactly ([`super::KeyTiming::source`]),
//!   also when the output moves the key-frame ([`super::KeyTiming::output`]).
//! - In a subsequence where the part stands still (arc length zero) τ is linear between the
//!   key-frames' source times.
//! - τ is non-decreasing; between output samples it is linear (the channels are written
//!   LINEAR at those samples); before the first and after the last sample it runs at the
//!   input's speed (slope 1), so keys outside the driver's span keep their spacing.

use crate::geometry::Path;

/// A monotone map from output time to source time, known at the output samples and linear
/// between them.
#[derive(Clone, Debug, PartialEq)]
pub struct Warp {
    /// Output times, strictly increasing (the f32 values written, widened to f64).
    h: Vec<f64>,
    /// Source times τ(h), non-decreasing.
    tau: Vec<f64>,
}

impl Warp {
    /// A warp through the samples (h_k, τ_k).
    ///
    /// # Panics
    /// When the lengths differ, there is no sample, `h` is not strictly increasing or `tau`
    /// decreases.
    pub fn new(h: Vec<f64>, tau: Vec<f64>) -> Self {
        assert_eq!(h.len(), tau.len(), "one source time per output time");
        assert!(!h.is_empty(), "a warp needs a sample");
        assert!(h.windows(2).all(|p| p[1] > p[0]), "output times must increase");
        assert!(tau.windows(2).all(|p| p[1] >= p[0]), "τ must not decrease");
        Warp { h, tau }
    }

    /// The identity on the samples `h`.
    pub fn identity(h: Vec<f64>) -> Self {
        Warp { tau: h.clone(), h }
    }

    /// Output times of the samples.
    pub fn output_times(&self) -> &[f64] {
        &self.h
    }

    /// τ at the samples.
    pub fn source_times(&self) -> &[f64] {
        &self.tau
    }

    /// τ(h): exact at the samples, linear between them, slope 1 outside.
    pub fn at(&self, h: f64) -> f64 {
        let n = self.h.len();
        if h <= self.h[0] {
            return self.tau[0] - (self.h[0] - h);
        }
        if h >= self.h[n - 1] {
            return self.tau[n - 1] + (h - self.h[n - 1]);
        }
        let i = self.h.partition_point(|&x| x <= h) - 1;
        if h == self.h[i] {
            return self.tau[i];
        }
        let u = (h - self.h[i]) / (self.h[i + 1] - self.h[i]);
        (self.tau[i] + u * (self.tau[i + 1] - self.tau[i])).clamp(self.tau[i], self.tau[i + 1])
    }

    /// The first output time at which τ reaches `t` (exact at the samples' τ, linear between,
    /// slope 1 outside).
    pub fn inverse(&self, t: f64) -> f64 {
        let n = self.tau.len();
        if t < self.tau[0] {
            return self.h[0] - (self.tau[0] - t);
        }
        if t > self.tau[n - 1] {
            return self.h[n - 1] + (t - self.tau[n - 1]);
        }
        let j = self.tau.partition_point(|&x| x < t);
        if self.tau[j] == t || j == 0 {
            return self.h[j];
        }
        let u = (t - self.tau[j - 1]) / (self.tau[j] - self.tau[j - 1]);
        (self.h[j - 1] + u * (self.h[j] - self.h[j - 1])).clamp(self.h[j - 1], self.h[j])
    }

    /// The output time (as f32) at which a held (STEP) key at source time `t` must start so
    /// that, at every sample h_j, the key is showing exactly when t ≤ τ(h_j): inside
    /// (h_{j-1}, h_j] for the first j with τ_j ≥ t, whatever the rounding. A key within
    /// rounding (1e-9 s) of a sample's τ starts exactly at that sample.
    pub fn inverse_f32(&self, t: f64) -> f32 {
        let n = self.tau.len();
        let tol = 1e-9 * t.abs().max(1.0);
        let j = self.tau.partition_point(|&v| v < t - tol);
        if j < n && self.tau[j] <= t + tol {
            return self.h[j] as f32;
        }
        let x = self.inverse(t) as f32;
        let upper = if j < n { Some(self.h[j] as f32) } else { None };
        let lower = if j > 0 { Some(next_up(self.h[j - 1] as f32)) } else { None };
        let x = upper.map_or(x, |u| x.min(u));
        lower.map_or(x, |l| x.max(l))
    }

    /// The largest source time covered by one output step, as a multiple of the step: 1 for
    /// the identity, large where τ leaps over motion (a part that paused in the middle of a
    /// subsequence: its eased motion does not pause, so the other channels skip the pause).
    pub fn largest_leap(&self) -> (f64, f64) {
        let mut best = (0.0, self.h[0]);
        for k in 1..self.h.len() {
            let r = (self.tau[k] - self.tau[k - 1]) / (self.h[k] - self.h[k - 1]);
            if r > best.0 {
                best = (r, self.h[k - 1]);
            }
        }
        best
    }
}

/// The next f32 above `x` (finite `x`).
fn next_up(x: f32) -> f32 {
    if x == 0.0 {
        return f32::from_bits(1);
    }
    let b = x.to_bits();
    f32::from_bits(if x > 0.0 { b + 1 } else { b - 1 })
}

/// τ at the output samples `ts` of one subsequence (both key-frames included) whose key-frames
/// are at the source times `source`; `w` holds the eased arc lengths of the interior samples
/// (`ts[1..n-1]`), `None` when the part stands still (τ is then linear).
pub fn subsequence_source_times(path: &Path, source: (f64, f64), ts: &[f64], w: Option<&[f64]>) -> Vec<f64> {
    let n = ts.len();
    let mut out = Vec::with_capacity(n);
    out.push(source.0);
    if n == 1 {
        return out;
    }
    match w {
        Some(w) if n > 2 => {
            assert_eq!(w.len(), n - 2, "one arc length per interior sample");
            let mut last = source.0;
            for t in path.times_at_arclens(w) {
                last = t.clamp(last, source.1);
                out.push(last);
            }
        }
        _ => {
            let (t0, t1) = (ts[0], ts[n - 1]);
            // Same duration: a shift, exact (the identity when the key-frames keep their times).
            let same = source.1 - source.0 == t1 - t0;
            let mut last = source.0;
            for &t in &ts[1..n - 1] {
                let x =
                    if same { source.0 + (t - t0) } else { source.0 + (t - t0) / (t1 - t0) * (source.1 - source.0) };
                last = x.clamp(last, source.1);
                out.push(last);
            }
        }
    }
    out.push(source.1);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;
    use proptest::prelude::*;

    #[test]
    fn exact_at_samples_linear_between_slope_one_outside() {
        let w = Warp::new(vec![0.0, 1.0, 2.0], vec![0.0, 0.25, 2.0]);
        assert_eq!(w.at(1.0), 0.25);
        assert_eq!(w.at(0.5), 0.125);
        assert_eq!(w.at(1.5), 1.125);
        assert_eq!(w.at(3.0), 3.0);
        assert_eq!(w.at(-1.0), -1.0);
        assert_eq!(w.inverse(0.25), 1.0);
        assert_eq!(w.inverse(1.125), 1.5);
        assert_eq!(w.inverse(2.5), 2.5);
        assert_eq!(w.largest_leap(), (1.75, 1.0));
    }

    #[test]
    fn inverse_of_a_flat_stretch_is_its_first_time() {
        let w = Warp::new(vec![0.0, 1.0, 2.0, 3.0], vec![0.0, 1.0, 1.0, 2.0]);
        assert_eq!(w.inverse(1.0), 1.0);
        assert_eq!(w.at(1.5), 1.0);
    }

    #[test]
    fn held_keys_start_in_the_right_step() {
        // h: 0, 1/24, 2/24 as f32; τ jumps almost exactly onto a key.
        let h: Vec<f64> = (0..3).map(|k| (k as f32 / 24.0) as f64).collect();
        let w = Warp::new(h.clone(), vec![0.0, 0.5, 1.0]);
        // A key just above τ_1 must start after h_1; one at τ_1 (to rounding) starts at h_1.
        assert_eq!(w.inverse_f32(0.5 + 1e-12) as f64, h[1]);
        let just_above = 0.5 + 1e-6;
        assert!(w.inverse_f32(just_above) as f64 > h[1]);
        assert!(w.inverse_f32(just_above) as f64 <= h[2]);
        assert_eq!(w.inverse_f32(0.5) as f64, h[1]);
        assert!(w.inverse_f32(0.0) as f64 <= h[0]);
        assert!(w.inverse_f32(1.0 + 1e-6) as f64 > h[2]);
    }

    #[test]
    fn still_subsequence_is_linear_and_keys_are_exact() {
        let p = Path::linear(vec![0.0, 1.0], &[DVec3::ONE, DVec3::ONE]);
        let ts = [0.0, 0.25, 0.5, 1.0];
        let tau = subsequence_source_times(&p, (0.2, 0.6), &ts, None);
        assert_eq!(tau[0], 0.2);
        assert!((tau[1] - 0.3).abs() < 1e-15 && (tau[2] - 0.4).abs() < 1e-15);
        assert_eq!(tau[3], 0.6);
        // Key-frames that keep their times: exactly the identity.
        let ts: Vec<f64> = (0..13).map(|k| (1.5 + k as f64 / 24.0) as f32 as f64).collect();
        let (a, b) = (ts[0], ts[12]);
        assert_eq!(subsequence_source_times(&p, (a, b), &ts, None), ts);
    }

    #[test]
    fn moving_subsequence_inverts_the_arc_length() {
        // Constant speed 2 for 1 s, then still for 1 s, then speed 1.
        let p = Path::linear(
            vec![0.0, 1.0, 2.0, 3.0],
            &[DVec3::ZERO, DVec3::new(2.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0), DVec3::new(3.0, 0.0, 0.0)],
        );
        let ts = [0.0, 1.0, 2.0, 3.0];
        let tau = subsequence_source_times(&p, (0.0, 3.0), &ts, Some(&[1.0, 2.5]));
        assert_eq!(tau, vec![0.0, 0.5, 2.5, 3.0]);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]
        /// τ from eased arc lengths is monotone, exact at the key-frames, and the original motion
        /// at τ is where the eased motion is.
        #[test]
        fn tau_is_monotone_and_consistent_with_positions(
            gaps in prop::collection::vec(0.05f64..1.0, 1..6),
            pts in prop::collection::vec((-5.0f64..5.0, -5.0f64..5.0, -5.0f64..5.0), 7),
            still in prop::collection::vec(any::<bool>(), 7),
            fractions in prop::collection::vec(0.0f64..1.0, 1..30),
        ) {
            let mut times = vec![0.0];
            for g in &gaps { times.push(times.last().unwrap() + g); }
            let mut points: Vec<DVec3> = Vec::new();
            for (k, &(x, y, z)) in pts.iter().take(times.len()).enumerate() {
                // Some keys repeat the previous position: still stretches inside the path.
                let p = if k > 0 && still[k] { points[k - 1] } else { DVec3::new(x, y, z) };
                points.push(p);
            }
            let p = Path::linear(times.clone(), &points);
            let (s0, s1) = (times[0], *times.last().unwrap());
            let mut f = fractions.clone();
            f.sort_by(f64::total_cmp);
            let (a, b) = (p.arclen_at_time(s0), p.arclen_at_time(s1));
            let w: Vec<f64> = f.iter().map(|x| a + x * (b - a)).collect();
            let ts: Vec<f64> = (0..w.len() + 2).map(|k| k as f64 / 24.0).collect();
            let tau = subsequence_source_times(&p, (s0, s1), &ts, Some(&w));
            prop_assert_eq!(tau[0], s0);
            prop_assert_eq!(*tau.last().unwrap(), s1);
            prop_assert!(tau.windows(2).all(|q| q[1] >= q[0]));
            let eased = p.points_at_arclens(&w);
            let scale = 1e-9 * (1.0 + p.length());
            for (k, q) in eased.iter().enumerate() {
                let at_tau = p.point_at_time(tau[k + 1]);
                prop_assert!((at_tau - *q).length() <= scale, "sample {}: {:?} vs {:?}", k, at_tau, q);
                prop_assert!((p.arclen_at_time(tau[k + 1]) - w[k]).abs() <= scale);
            }
            let warp = Warp::new(ts.clone(), tau.clone());
            for (k, &h) in ts.iter().enumerate() {
                prop_assert_eq!(warp.at(h), tau[k]);
            }
            // τ⁻¹ lands where τ reaches the time.
            for x in [s0, (s0 + s1) / 2.0, s1] {
                let hh = warp.inverse(x);
                prop_assert!(warp.at(hh) >= x - 1e-9);
            }
        }
    }
}
