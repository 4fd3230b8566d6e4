//! Key poses of DCC-sampled curves: where a per-axis piecewise cubic in time breaks.
//!
//! **What a DCC writes.** A Bezier F-curve with auto or auto-clamped handles (Blender; Maya's
//! and 3ds Max's spline tangents alike) is, per axis, one cubic in time between two keys
//! (handles a third of the way), continuous in value and slope at a key; LINEAR keys make it
//! piecewise linear, a hold is constant: all are cubics per piece. An exporter that samples every
//! frame (Blender's default) writes p_i = c_j(i) on the frame grid i, with c_j the cubic of the
//! piece holding frame i, rounded to f32. At a key k the difference of the two pieces is a cubic
//! D(x) = c_{j+1}(k + x) - c_j(k + x) with D(0) = 0 (a LINEAR key: D'(0) ≠ 0; a Bezier key: the
//! second derivative breaks, D''(0) ≠ 0).
//!
//! **Method** ([`cubic_pieces`]): greedy, from the first sample: a piece starts at a key-frame a
//! and takes samples a, a+1, ... while one least-squares cubic per axis (in the sample index)
//! fits them all to within the rounding: RSS ≤ ρ(m) = 3 m τ² for m samples, τ = `tolerance` ×
//! 2⁻²⁴ × the largest |coordinate| (an RMS error per coordinate some times f32's; Blender
//! evaluates its curves in f32 too). The first sample i that breaks the fit ends the piece at
//! i - 1, which starts the next one. The RSS is updated one sample at a time by Givens
//! rotations (O(1) per sample, every sample pushed at most twice: O(n)); times are the sample
//! index, so the channel must be uniformly sampled ([`super::keys_one_frame_apart`]), and x is
//! counted from the piece's start (column-wise backward-stable QR: the error of the RSS does
//! not grow with the index's magnitude).
//!
//! **Exactness.** Let the samples be exact (no rounding) on a piecewise cubic whose keys are at
//! samples at least 3 steps apart, and at each key let D(1) ≠ 0 in some axis (the left piece
//! extended one frame misses the next sample). Then the pieces found are exactly the keys.
//! Proof, by induction on the pieces: a piece starts at a key k_j. Samples k_j..k_{j+1} lie on
//! c_j (RSS 0 ≤ ρ), so the piece reaches k_{j+1}. At k_{j+1} + 1 the piece holds ≥ 4 samples
//! of c_j (k_{j+1} - k_j ≥ 3), which determine it: a cubic through them all is c_j, which misses
//! the new sample by D(1) ≠ 0, so the RSS is > 0 = ρ and the piece ends at k_{j+1} exactly. ∎
//! (Keys closer than 3 frames, and a key whose D(1) vanishes in every axis, are where it is not
//! exact: then the break is found later, where the fit first fails.)
//!
//! **With rounding.** Adding a sample whose value misses the piece's extrapolation by e raises
//! the RSS by exactly e² / (1 + h), with h the extrapolation's leverage: h ≤ 69 for 4 samples
//! (the extrapolation weights (-1, 4, -6, 4)), about 16 / m for m samples. So a key is found at
//! its own sample when |D(1)| exceeds the rounding's share by √((1 + h) ρ(m + 1)); on pieces of
//! rounding RMS ≤ τ the fit never breaks inside a piece unless the rounding's RSS exceeds ρ, 3m
//! τ² (its expectation is 3(m - 4) × the rounding's variance: τ = 16 × 2⁻²⁴ leaves a factor 16²
//! / 12 over f32's uniform rounding of the largest coordinate). On Blender exports (the
//! evaluation set of `scripts/eval-dcc-keys`) the true pieces fit to an RMS ≤ 1.2 × 2⁻²⁴ × the
//! largest |coordinate| (RSS ≤ 0.006 ρ) and the first sample past a key raises the RSS to 30 ρ
//! or more (median ~10⁶ ρ).
//!
//! **When a channel is DCC-sampled** ([`dcc_keys`]): every piece but the last has ≥ 4 steps (so
//! the fit was tested on it: 4 samples always fit a cubic) and the breaks are sharp: the median
//! break's sample raised the RSS to ≥ `sharpness` (100) × ρ. Noisy motion fails the first (its
//! fit breaks at the 5th sample of nearly every piece); smooth motion that is not piecewise
//! cubic drifts from a cubic gradually: the RSS grows like a power of the piece's length and
//! crosses ρ by a small factor (on sines, a circle, an exponential at 12-240 samples/s: median
//! 1.0-2.5, none of 200 synthetic trajectories per rate and noise of [`super::synth`] passes).
//! Blender's breaks: median ≥ 10⁴, the weakest 30 (a bounce's key where the second derivative
//! hardly changes), so a channel is judged by its median, not its weakest break. Then
//! [`detect_keys_auto`] falls back to the speed-model segmentation
//! ([`super::detect_keys_in_positions`]).

use super::detect::{detect_keys_in_positions, DetectOptions};
use crate::model::SpeedModel;
use glam::DVec3;

/// Options of [`dcc_keys`].
#[derive(Clone, Debug, PartialEq)]
pub struct DccOptions {
    /// τ: the RMS error per coordinate a piece may have, in units of 2⁻²⁴ × the largest |coordinate|.
    pub tolerance: f64,
    /// The median break must be this sharp: the sample that ended its piece raised the RSS to
    /// this × ρ or more.
    pub sharpness: f64,
    /// Fewest steps of a piece (but the last) for the channel to count as DCC-sampled.
    pub min_steps: usize,
    /// Longest piece (steps); a longer one is cut there (a forced break).
    pub max_steps: usize,
}

impl Default for DccOptions {
    fn default() -> Self {
        DccOptions { tolerance: 16.0, sharpness: 100.0, min_steps: 4, max_steps: 4096 }
    }
}

/// One break of [`cubic_pieces`]: the sample where a piece ends (and the next starts), and how
/// far the sample after it broke the fit (RSS / ρ; infinite for a forced break at `max_steps`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Break {
    pub index: usize,
    pub jump: f64,
}

/// Least-squares cubic per axis, one sample at a time: R (4×4 upper triangular) and Qᵀy per axis
/// of the QR factorization of the rows [1, x, x², x³], by Givens rotations; `rss` is the residual
/// sum of squares over the three axes.
struct CubicFit {
    r: [[f64; 4]; 4],
    z: [[f64; 4]; 3],
    rss: f64,
    count: usize,
    origin: DVec3,
}

impl CubicFit {
    fn new(origin: DVec3) -> Self {
        CubicFit { r: [[0.0; 4]; 4], z: [[0.0; 4]; 3], rss: 0.0, count: 0, origin }
    }

    /// Adds the sample at x (steps from the piece's start) with position p.
    fn push(&mut self, x: f64, p: DVec3) {
        let mut v = [1.0, x, x * x, x * x * x];
        let d = p - self.origin;
        let mut y = [d.x, d.y, d.z];
        self.count += 1;
        for k in 0..4 {
            if v[k] == 0.0 {
                continue;
            }
            if self.r[k][k] == 0.0 {
                // an empty row of R takes the rest of the new row as it is
                self.r[k][k..].copy_from_slice(&v[k..]);
                for (z, y) in self.z.iter_mut().zip(&y) {
                    z[k] = *y;
                }
                return;
            }
            let h = self.r[k][k].hypot(v[k]);
            let (c, s) = (self.r[k][k] / h, v[k] / h);
            for (r, v) in self.r[k][k..].iter_mut().zip(&mut v[k..]) {
                let (a, b) = (*r, *v);
                *r = c * a + s * b;
                *v = c * b - s * a;
            }
            for (z, y) in self.z.iter_mut().zip(y.iter_mut()) {
                let (a, b) = (z[k], *y);
                z[k] = c * a + s * b;
                *y = c * b - s * a;
            }
        }
        self.rss += y.iter().map(|e| e * e).sum::<f64>();
    }
}

/// ρ(m) for the channel whose largest |coordinate| is `scale`.
fn rss_bound(m: usize, scale: f64, opts: &DccOptions) -> f64 {
    let tau = opts.tolerance * scale * (-24f64).exp2();
    3.0 * m as f64 * tau * tau
}

/// The breaks of the greedy piecewise-cubic fit of `positions` (uniformly sampled; see the module
/// doc): the first sample (jump 0), every break, and the last sample (jump 0).
pub fn cubic_pieces(positions: &[DVec3], opts: &DccOptions) -> Vec<Break> {
    let n = positions.len();
    if n == 0 {
        return Vec::new();
    }
    let scale = positions.iter().map(|p| p.abs().max_element()).fold(0.0, f64::max);
    let mut breaks = vec![Break { index: 0, jump: 0.0 }];
    let mut a = 0;
    while a + 1 < n {
        let mut fit = CubicFit::new(positions[a]);
        let mut end = Break { index: n - 1, jump: 0.0 };
        for (i, &p) in positions.iter().enumerate().skip(a) {
            if i - a > opts.max_steps {
                end = Break { index: i - 1, jump: f64::INFINITY };
                break;
            }
            fit.push((i - a) as f64, p);
            let bound = rss_bound(fit.count, scale, opts);
            if fit.count > 4 && fit.rss > bound {
                end = Break { index: i - 1, jump: fit.rss / bound };
                break;
            }
        }
        breaks.push(end);
        a = end.index;
    }
    breaks
}

/// The key-frames (sample indices, first and last included) of a DCC-sampled channel: the breaks
/// of [`cubic_pieces`] when every piece but the last has `min_steps` or more and the median break
/// is sharp; `None` when the motion shows no such structure.
pub fn dcc_keys(positions: &[DVec3], opts: &DccOptions) -> Option<Vec<usize>> {
    if positions.len() < 2 {
        return None;
    }
    let breaks = cubic_pieces(positions, opts);
    let inner = &breaks[1..breaks.len() - 1];
    let pieces_ok = breaks.windows(2).rev().skip(1).all(|p| p[1].index - p[0].index >= opts.min_steps);
    let mut jumps: Vec<f64> = inner.iter().map(|b| b.jump).collect();
    jumps.sort_unstable_by(f64::total_cmp);
    let sharp = jumps.is_empty() || jumps[jumps.len() / 2] >= opts.sharpness;
    (pieces_ok && sharp).then(|| breaks.iter().map(|b| b.index).collect())
}

/// The `--keys auto` detector of a baked channel: the DCC key poses ([`dcc_keys`]) when the
/// motion is a sampled piecewise cubic, else the speed-model segmentation
/// ([`detect_keys_in_positions`]).
pub fn detect_keys_auto(times: &[f64], positions: &[DVec3], model: &SpeedModel, opts: &DetectOptions) -> Vec<usize> {
    dcc_keys(positions, &DccOptions::default())
        .unwrap_or_else(|| detect_keys_in_positions(times, positions, model, opts))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::synth::{generate, SynthSpec};

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Kind {
        Bezier,
        Linear,
    }

    /// The slope Blender gives an auto-clamped key: 0 at an extreme (and at the ends, whose
    /// mirrored neighbour makes them one), else the mean of the two secants, clamped so that
    /// neither handle (a third of the way) passes its neighbour's value.
    fn auto_clamped_slope(frames: &[usize], values: &[f64], k: usize) -> f64 {
        if k == 0 || k + 1 == frames.len() {
            return 0.0;
        }
        let (da, db) = (values[k] - values[k - 1], values[k + 1] - values[k]);
        if da * db <= 0.0 {
            return 0.0;
        }
        let (ha, hb) = ((frames[k] - frames[k - 1]) as f64, (frames[k + 1] - frames[k]) as f64);
        let m = 0.5 * (da / ha + db / hb);
        m.signum() * m.abs().min(3.0 * (da / ha).abs()).min(3.0 * (db / hb).abs())
    }

    /// One axis of an F-curve keyed at `frames` (the segment after key k interpolated as
    /// `kinds[k]`), evaluated at every frame from the first key to the last, rounded to f32 as the
    /// exporter writes it: a Bezier segment is the cubic in time with handles a third of the way.
    fn fcurve(frames: &[usize], values: &[f64], kinds: &[Kind]) -> Vec<f64> {
        let slopes: Vec<f64> = (0..frames.len()).map(|k| auto_clamped_slope(frames, values, k)).collect();
        let mut out = vec![values[0] as f32 as f64];
        for k in 0..frames.len() - 1 {
            let h = (frames[k + 1] - frames[k]) as f64;
            for f in frames[k] + 1..=frames[k + 1] {
                let t = (f - frames[k]) as f64 / h;
                let v = match kinds[k] {
                    Kind::Linear => values[k] + t * (values[k + 1] - values[k]),
                    Kind::Bezier => {
                        let (t2, t3) = (t * t, t * t * t);
                        (2.0 * t3 - 3.0 * t2 + 1.0) * values[k]
                            + (t3 - 2.0 * t2 + t) * h * slopes[k]
                            + (-2.0 * t3 + 3.0 * t2) * values[k + 1]
                            + (t3 - t2) * h * slopes[k + 1]
                    }
                };
                out.push(v as f32 as f64);
            }
        }
        out
    }

    /// A seeded blocking: key poses 4-24 frames apart, random positions in a box around
    /// `offset`, a hold now and then (never two in a row: the middle key of three equal poses is
    /// invisible); the samples of every frame and the key indices.
    fn blocking(seed: u64, kinds: impl Fn(&mut fastrand::Rng) -> Kind, offset: f64) -> (Vec<DVec3>, Vec<usize>) {
        let mut rng = fastrand::Rng::with_seed(seed);
        let n = rng.usize(6..14);
        let mut frames = vec![0];
        let mut poses = vec![DVec3::splat(offset)];
        for i in 1..n {
            frames.push(frames[i - 1] + rng.usize(4..=24));
            let hold = i >= 2 && poses[i - 1] != poses[i - 2] && rng.f64() < 0.25;
            let p = DVec3::new(rng.f64(), rng.f64(), rng.f64()) * 6.0 - 3.0 + offset;
            poses.push(if hold { poses[i - 1] } else { p });
        }
        let kinds: Vec<Kind> = (0..n).map(|_| kinds(&mut rng)).collect();
        let axis = |f: fn(DVec3) -> f64| fcurve(&frames, &poses.iter().map(|&p| f(p)).collect::<Vec<_>>(), &kinds);
        let (x, y, z) = (axis(|p| p.x), axis(|p| p.y), axis(|p| p.z));
        let positions = (0..x.len()).map(|i| DVec3::new(x[i], y[i], z[i])).collect();
        (positions, frames)
    }

    #[test]
    fn the_fit_adds_a_missed_extrapolation_with_its_leverage() {
        // 4 samples of a cubic, then one off by e: RSS = e² / (1 + 69), per axis
        let c = |x: f64| 0.3 - 1.2 * x + 0.7 * x * x - 0.05 * x * x * x;
        let mut fit = CubicFit::new(DVec3::ZERO);
        for i in 0..4 {
            fit.push(i as f64, DVec3::splat(c(i as f64)));
        }
        assert!(fit.rss < 1e-24);
        fit.push(4.0, DVec3::splat(c(4.0) + 0.01));
        assert!((fit.rss - 3.0 * 1e-4 / 70.0).abs() < 1e-15, "{}", fit.rss);
        // long exact cubics stay exact (x counted from the piece's start, any magnitude)
        let mut fit = CubicFit::new(DVec3::ZERO);
        for i in 0..3000 {
            fit.push(i as f64, DVec3::new(c(i as f64 / 100.0), 1e3, -c(i as f64 / 50.0)));
        }
        assert!(fit.rss < 1e-12, "{}", fit.rss);
    }

    #[test]
    fn blender_bezier_linear_and_mixed_blocking_keys_are_found_exactly() {
        type Pick = fn(&mut fastrand::Rng) -> Kind;
        let kinds: [(&str, Pick); 3] = [
            ("bezier", |_| Kind::Bezier),
            ("linear", |_| Kind::Linear),
            ("mixed", |r| if r.bool() { Kind::Bezier } else { Kind::Linear }),
        ];
        for (name, kind) in kinds {
            for seed in 0..60 {
                for offset in [0.0, 40.0] {
                    let (positions, keys) = blocking(seed, kind, offset);
                    let found = dcc_keys(&positions, &DccOptions::default());
                    assert_eq!(found.as_deref(), Some(&keys[..]), "{name}, seed {seed}, offset {offset}");
                }
            }
        }
    }

    #[test]
    fn keys_are_found_exactly_under_extra_rounding_noise() {
        // f32 rounding plus uniform noise of RMS 4 × 2⁻²⁴ × the largest |coordinate| per
        // coordinate (a quarter of τ): the pieces still fit and every key still breaks its fit
        for seed in 0..40 {
            let (mut positions, keys) = blocking(seed, |r| if r.bool() { Kind::Bezier } else { Kind::Linear }, 0.0);
            let scale = positions.iter().map(|p| p.abs().max_element()).fold(0.0, f64::max);
            let amp = 4.0 * 3f64.sqrt() * scale * (-24f64).exp2();
            let mut rng = fastrand::Rng::with_seed(seed);
            for p in &mut positions {
                *p += DVec3::new(rng.f64(), rng.f64(), rng.f64()) * (2.0 * amp) - amp;
            }
            assert_eq!(dcc_keys(&positions, &DccOptions::default()).as_deref(), Some(&keys[..]), "seed {seed}");
        }
    }

    #[test]
    fn breaks_are_sharp_on_blender_curves() {
        let (positions, keys) = blocking(5, |_| Kind::Bezier, 0.0);
        let breaks = cubic_pieces(&positions, &DccOptions::default());
        assert_eq!(breaks.iter().map(|b| b.index).collect::<Vec<_>>(), keys);
        for b in &breaks[1..breaks.len() - 1] {
            assert!(b.jump > 1e4, "{b:?}");
        }
    }

    #[test]
    fn a_long_hold_is_cut_at_the_longest_piece() {
        let positions = vec![DVec3::ONE; 20];
        let opts = DccOptions { max_steps: 8, ..DccOptions::default() };
        let breaks: Vec<usize> = cubic_pieces(&positions, &opts).iter().map(|b| b.index).collect();
        assert_eq!(breaks, vec![0, 8, 16, 19]);
        assert_eq!(dcc_keys(&positions, &DccOptions::default()), Some(vec![0, 19]));
    }

    #[test]
    fn model_spaced_and_noisy_motion_is_not_taken_for_dcc_curves() {
        let model = SpeedModel::default();
        let mut rng = fastrand::Rng::with_seed(3);
        for fps in [12.0, 24.0, 60.0] {
            for noise in [0.0, 0.01, 0.1] {
                for _ in 0..20 {
                    let s = generate(&SynthSpec { fps, noise, subsequences: 8 }, &model, &mut rng);
                    assert_eq!(dcc_keys(&s.positions, &DccOptions::default()), None, "fps {fps}, noise {noise}");
                    let auto = detect_keys_auto(&s.times, &s.positions, &model, &DetectOptions::default());
                    assert_eq!(
                        auto,
                        detect_keys_in_positions(&s.times, &s.positions, &model, &DetectOptions::default())
                    );
                }
            }
        }
    }

    #[test]
    fn smooth_motion_that_is_no_piecewise_cubic_is_not_taken_for_dcc_curves() {
        let motions: [fn(f64) -> DVec3; 3] = [
            |t| DVec3::new(t.cos(), t.sin(), 0.0),
            |t| DVec3::new((1.3 * t).sin() * 2.0, (0.7 * t + 1.0).sin(), (2.9 * t).cos() * 0.5),
            |t| DVec3::new((-t).exp(), t.powi(4) * 0.01, 0.0),
        ];
        for fps in [12.0, 24.0, 30.0, 60.0, 120.0, 240.0] {
            for (m, f) in motions.iter().enumerate() {
                let p: Vec<DVec3> =
                    (0..(10.0 * fps) as usize).map(|i| f(i as f64 / fps).as_vec3().as_dvec3()).collect();
                assert_eq!(dcc_keys(&p, &DccOptions::default()), None, "motion {m} at {fps}");
            }
        }
    }

    #[test]
    fn rest_to_rest_moves_span_key_pose_to_key_pose() {
        // slow-in slow-out out and back (smoothstep, a cubic): one subsequence per move, which
        // the one-Δ model fits poorly; the analysis reports how poorly instead of cutting it
        let frames = [0, 24, 36, 60];
        let values = [0.0, 2.0, 2.0, 0.0];
        let x = fcurve(&frames, &values, &[Kind::Bezier; 4]);
        let positions: Vec<DVec3> = x.iter().map(|&v| DVec3::new(v, 0.5 * v, 0.0)).collect();
        let times: Vec<f64> = (0..positions.len()).map(|i| i as f64 / 24.0).collect();
        let model = SpeedModel::default();
        let keys = detect_keys_auto(&times, &positions, &model, &DetectOptions::default());
        assert_eq!(keys, frames);
        let s = crate::analysis::Samples::from_positions(times, positions);
        let rows = crate::analysis::analyze_samples(&s, &keys, 24.0, &model);
        assert!(rows[0].model_error.unwrap() > 0.05, "{:?}", rows[0]);
        assert_eq!(rows[1].category, crate::model::Category::Still);
    }
}
