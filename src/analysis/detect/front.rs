//! The detector's front end on an even grid (a baked channel): the fits of [`super::noise_sigma`],
//! [`super::projected_arclen`] and [`super::change_scores`] over windows of a fixed shape, with
//! what depends on the shape alone computed once.
//!
//! On an even grid a least-squares fit over a window of m samples, in the window's own
//! coordinates, is the same linear map of the window's values at every sample: its value at a
//! sample is a fixed weighted sum (weights from the general path's normal equations, solved once
//! on the ideal grid), and its RSS is
//!
//! ```text
//! RSS = y · y - Σ_j (q_j · y)²,   q_0 … q_{D-1} orthonormal polynomials on the m points
//! ```
//!
//! (Gram–Schmidt, twice, on 1, x, x², … over x in [-1, 1]). O(m D) per window instead of the
//! normal equations' O(m D² + D³). Not the general path's bits: equal to it within a few units
//! of rounding of y · y (tests below, 1e-9).

/// The step of `times` when they are even: every step within 1e-3 of a step of the mean.
/// The one rule for the front end and FractionCache (the dynamic program's costs), and what
/// f32 key times of a baked clip are: k / 24 rounded to f32 is off its ideal by up to ~2e-4 of
/// a step at 100 s. The fast paths place the samples on the ideal grid, which moves each
/// window coordinate by at most that: far less than the noise floor (2% of a step) the fits
/// are compared against.
pub(super) fn even_step(times: &[f64]) -> Option<f64> {
    let n = times.len();
    if n < 2 {
        return None;
    }
    let step = (times[n - 1] - times[0]) / (n - 1) as f64;
    let even = step > 0.0 && times.windows(2).all(|p| ((p[1] - p[0]) - step).abs() <= 1e-3 * step);
    even.then_some(step)
}

/// Orthonormal polynomials of degree < D on `m` ≥ D evenly spaced points: row i holds q_j(x_i).
pub(super) fn orthonormal<const D: usize>(m: usize) -> Vec<[f64; D]> {
    assert!(m >= D, "{D} polynomials need {D} points");
    let half = ((m - 1) as f64 / 2.0).max(1.0);
    let mut q: Vec<[f64; D]> = (0..m)
        .map(|i| {
            let x = (i as f64 - (m - 1) as f64 / 2.0) / half;
            let mut row = [1.0; D];
            for j in 1..D {
                row[j] = row[j - 1] * x;
            }
            row
        })
        .collect();
    for j in 0..D {
        // modified Gram–Schmidt, repeated: orthogonal to rounding
        for _ in 0..2 {
            for k in 0..j {
                let dot: f64 = q.iter().map(|r| r[j] * r[k]).sum();
                for r in &mut q {
                    r[j] -= dot * r[k];
                }
            }
        }
        let norm = q.iter().map(|r| r[j] * r[j]).sum::<f64>().sqrt();
        for r in &mut q {
            r[j] /= norm;
        }
    }
    q
}

/// RSS of the least-squares polynomial of degree < D through `ws` - `origin` on even points,
/// `q` from [`orthonormal`] for `ws.len()` points.
pub(super) fn rss_even<const D: usize>(q: &[[f64; D]], ws: &[f64], origin: f64) -> f64 {
    let mut yy = 0.0;
    let mut dots = [0.0; D];
    for (row, &w) in q.iter().zip(ws) {
        let y = w - origin;
        yy += y * y;
        for j in 0..D {
            dots[j] += row[j] * y;
        }
    }
    (yy - dots.iter().map(|d| d * d).sum::<f64>()).max(0.0)
}

/// [`super::change_scores`] on an even grid (`w.len()` ≥ 2h + 1): the cubic's RSS over each
/// centred window, and each quadratic's RSS once per window of h + 1 samples (the window right
/// of c is the one left of c + h; an RSS does not depend on the origin or the scale of x).
pub(super) fn change_scores_even(w: &[f64], h: usize) -> Vec<f64> {
    let n = w.len();
    let mut out = vec![0.0; n];
    let one = orthonormal::<4>(2 * h + 1);
    let piece = orthonormal::<3>(h + 1);
    let pieces: Vec<f64> = (0..n - h).map(|s| rss_even(&piece, &w[s..=s + h], w[s + h / 2])).collect();
    for c in h..n - h {
        let one = rss_even(&one, &w[c - h..=c + h], w[c]);
        out[c] = (one - pieces[c - h] - pieces[c]).max(0.0);
    }
    out
}

/// The weights of [`super::projected_arclen`]'s quadratic over 7 even samples, at the middle
/// one: its normal equations solved on the ideal grid as the general path solves them.
pub(super) fn smoothing_weights() -> [f64; 7] {
    let xs: [f64; 7] = std::array::from_fn(|k| (k as f64 - 3.0) / 3.0);
    let (mut s0, mut s1, mut s2, mut s3, mut s4) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for x in xs {
        s0 += 1.0;
        s1 += x;
        s2 += x * x;
        s3 += x * x * x;
        s4 += x * x * x * x;
    }
    let m = glam::DMat3::from_cols_array(&[s0, s1, s2, s1, s2, s3, s2, s3, s4]).inverse();
    // the fit's value at x = 0 is its constant coefficient, Σ_k p_k (m_00 + m_01 x_k + m_02 x_k²)
    xs.map(|x| m.col(0)[0] + m.col(1)[0] * x + m.col(2)[0] * x * x)
}

/// The weights of [`super::noise_sigma`]'s cubic over 7 even samples at the middle one, and
/// 1 / √(1 - its leverage): the residual there is Σ_k h_k (w_k - w_c) times that, in size.
pub(super) fn noise_weights() -> ([f64; 7], f64) {
    let rows: [glam::DVec4; 7] = std::array::from_fn(|k| {
        let x = (k as f64 - 3.0) / 3.0;
        glam::DVec4::new(1.0, x, x * x, x * x * x)
    });
    let mut ata = glam::DMat4::ZERO;
    for v in rows {
        ata += glam::DMat4::from_cols(v * v.x, v * v.y, v * v.z, v * v.w);
    }
    let inv = ata.inverse();
    // the fit at the middle (row (1, 0, 0, 0)) is Σ_k (inv v_k).x y_k; its leverage h_3
    let h = rows.map(|v| (inv * v).x);
    (h, 1.0 / (1.0 - h[3]).sqrt())
}

#[cfg(test)]
mod tests {
    use super::super::{
        change_scores_general, key_candidates, key_candidates_by, noise_residual, position_noise, projected_arclen,
        projected_arclen_by, smooth_at, DetectOptions,
    };
    use super::*;
    use crate::analysis::synth::{generate, SynthSpec};
    use crate::SpeedModel;
    use glam::DVec3;
    use proptest::prelude::*;

    /// A smooth trajectory (sum of random sinusoids) plus white noise, sampled at `fps`.
    fn trajectory(n: usize, fps: f64, seed: u64, noise: f64) -> (Vec<f64>, Vec<DVec3>) {
        let mut rng = fastrand::Rng::with_seed(seed);
        let waves: Vec<(DVec3, f64, f64)> = (0..4)
            .map(|_| {
                let a = DVec3::new(rng.f64(), rng.f64(), rng.f64()) * 2.0 - DVec3::ONE;
                (a, 0.2 + 3.0 * rng.f64(), 6.0 * rng.f64())
            })
            .collect();
        let times: Vec<f64> = (0..n).map(|k| k as f64 / fps).collect();
        let points = times
            .iter()
            .map(|&t| {
                let smooth: DVec3 = waves.iter().map(|&(a, f, p)| a * (f * t + p).sin()).sum();
                smooth + noise * DVec3::new(rng.f64() - 0.5, rng.f64() - 0.5, rng.f64() - 0.5)
            })
            .collect();
        (times, points)
    }

    fn arclen(points: &[DVec3]) -> Vec<f64> {
        let mut acc = 0.0;
        std::iter::once(0.0)
            .chain(points.windows(2).map(|p| {
                acc += p[1].distance(p[0]);
                acc
            }))
            .collect()
    }

    #[test]
    fn orthonormal_polynomials_are_orthonormal_and_span_the_monomials() {
        for m in [4usize, 6, 7, 11, 25, 121] {
            let q = orthonormal::<4>(m);
            for j in 0..4 {
                for k in 0..4 {
                    let dot: f64 = q.iter().map(|r| r[j] * r[k]).sum();
                    assert!((dot - f64::from(j == k)).abs() < 1e-13, "m {m}: q{j}·q{k} = {dot}");
                }
            }
            // a cubic through the points has no residual
            let ys: Vec<f64> = (0..m).map(|i| (i as f64).powi(3) - 2.0 * i as f64 + 1.0).collect();
            assert!(rss_even(&q, &ys, 0.0) <= 1e-12 * ys.iter().map(|y| y * y).sum::<f64>());
        }
    }

    #[test]
    fn even_grids_are_those_within_a_thousandth_of_a_step() {
        let baked: Vec<f64> = (0..2400).map(|k| (k as f32 / 24.0) as f64).collect();
        assert_eq!(even_step(&baked).map(|s| (s * 24.0 - 1.0).abs() < 1e-6), Some(true));
        assert_eq!(even_step(&[0.0, 0.1, 0.3]), None);
        assert_eq!(even_step(&[0.0, 0.1, 0.2003]), None);
        assert!(even_step(&[0.0, 0.1, 0.2001]).is_some());
        assert_eq!(even_step(&[0.0, 0.0]), None);
        assert_eq!(even_step(&[1.0]), None);
    }

    #[test]
    fn the_weights_are_the_savitzky_golay_ones() {
        // the centre of a quadratic (or cubic) over 7 samples: (-2, 3, 6, 7, 6, 3, -2) / 21
        let sg = [-2.0, 3.0, 6.0, 7.0, 6.0, 3.0, -2.0].map(|x: f64| x / 21.0);
        let (h, scale) = noise_weights();
        for k in 0..7 {
            assert!((smoothing_weights()[k] - sg[k]).abs() < 1e-14);
            assert!((h[k] - sg[k]).abs() < 1e-14);
        }
        assert!((scale - 1.5f64.sqrt()).abs() < 1e-14);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// The change scores' fast path against the normal equations: each score within 1e-9
        /// of its window's y · y (the RSSs' size before cancellation).
        #[test]
        fn even_change_scores_are_the_general_ones(
            seed in 0u64..1_000_000, n in 7usize..400, h in 3usize..12, fps in 6.0f64..120.0, noise in 0.0f64..0.2,
        ) {
            let (times, points) = trajectory(n, fps, seed, noise);
            let w = arclen(&points);
            prop_assume!(n > 2 * h);
            let fast = change_scores_even(&w, h);
            let general = change_scores_general(&times, &w, h);
            for c in 0..n {
                let yy: f64 = if (h..n - h).contains(&c) {
                    w[c - h..=c + h].iter().map(|x| (x - w[c]).powi(2)).sum()
                } else {
                    0.0
                };
                prop_assert!((fast[c] - general[c]).abs() <= 1e-9 * yy, "c {}: {} vs {}", c, fast[c], general[c]);
            }
        }

        /// The smoothed path of projected_arclen: each interior point within 1e-12 of the
        /// window's largest coordinate; noise_sigma's residuals within 1e-9 of the window's
        /// largest |w - w_c|.
        #[test]
        fn even_window_fits_are_the_general_ones(
            seed in 0u64..1_000_000, n in 8usize..300, fps in 6.0f64..120.0, noise in 0.0f64..0.2,
        ) {
            let (times, points) = trajectory(n, fps, seed, noise);
            let weights = smoothing_weights();
            let (h, scale) = noise_weights();
            let w = arclen(&points);
            for c in 3..n - 3 {
                let window = &points[c - 3..=c + 3];
                let fast: DVec3 = window.iter().zip(weights).map(|(p, k)| *p * k).sum();
                let size = window.iter().map(|p| p.abs().max_element()).fold(0.0, f64::max);
                prop_assert!((fast - smooth_at(&times, &points, c)).abs().max_element() <= 1e-12 * size);
                let fast = w[c - 3..=c + 3].iter().zip(h).map(|(x, k)| k * (x - w[c])).sum::<f64>().abs() * scale;
                let general = noise_residual(&times, &w, c).expect("a cubic fits 7 even samples");
                let size = w[c - 3..=c + 3].iter().map(|x| (x - w[c]).abs()).fold(0.0, f64::max);
                prop_assert!((fast - general).abs() <= 1e-9 * size, "c {}: {} vs {}", c, fast, general);
            }
        }
    }

    /// projected_arclen's search as it was written first: each sample against the 6 segments
    /// around it, the first nearest.
    fn nearest_points(smooth: &[DVec3], points: &[DVec3]) -> Vec<f64> {
        let n = points.len();
        let mut cum = vec![0.0];
        for i in 1..n {
            cum.push(cum[i - 1] + smooth[i].distance(smooth[i - 1]));
        }
        (0..n)
            .map(|i| {
                let mut best = (f64::INFINITY, cum[i]);
                for s in i.saturating_sub(3)..(i + 3).min(n - 1) {
                    let (a, b) = (smooth[s], smooth[s + 1]);
                    let ab = b - a;
                    let len2 = ab.length_squared();
                    let u = if len2 > 0.0 { ((points[i] - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
                    let d = (a + ab * u).distance_squared(points[i]);
                    if d < best.0 {
                        best = (d, cum[s] + u * len2.sqrt());
                    }
                }
                best.1
            })
            .collect()
    }

    #[test]
    fn projected_arclen_is_the_nearest_point_search_it_was() {
        for seed in 0..20 {
            let (mut times, points) = trajectory(300, 24.0, seed, 0.05);
            let general: Vec<DVec3> = (0..points.len()).map(|c| smooth_at(&times, &points, c)).collect();
            let reference = nearest_points(&general, &points);
            // on an even grid: within rounding of the path's length
            let fast = projected_arclen(&times, &points, 0.01);
            let total = reference[reference.len() - 1];
            assert!(fast.iter().zip(&reference).all(|(a, b)| (a - b).abs() <= 1e-12 * total), "seed {seed}");
            // on an uneven one (the general smoothing): the same bits
            for (k, t) in times.iter_mut().enumerate() {
                *t += 0.004 * ((k * 7 + seed as usize) % 5) as f64 / 24.0;
            }
            let general: Vec<DVec3> = (0..points.len()).map(|c| smooth_at(&times, &points, c)).collect();
            let reference = nearest_points(&general, &points);
            let w = projected_arclen(&times, &points, 0.01);
            assert!(w.iter().zip(&reference).all(|(a, b)| a.to_bits() == b.to_bits()), "seed {seed}");
        }
    }

    /// The candidate key-frames of the front end as it was (the normal equations everywhere)
    /// and as it is, on `positions` at `times`: (before, after).
    fn candidates(times: &[f64], positions: &[DVec3]) -> (Vec<usize>, Vec<usize>) {
        let opts = DetectOptions::default();
        let sigma = position_noise(positions);
        let var = |w: &[f64]| {
            let floor = opts.floor * (w[w.len() - 1] - w[0]) / (w.len() - 1) as f64;
            sigma * sigma + floor * floor
        };
        let w = projected_arclen_by(times, positions, sigma, None);
        let before = key_candidates_by(times, &w, var(&w), &opts, change_scores_general);
        let w = projected_arclen(times, positions, sigma);
        (before, key_candidates(times, &w, var(&w), &opts))
    }

    #[test]
    fn the_evaluation_trajectories_keep_their_candidates() {
        // scripts/eval-keys's trajectories (seed 2024, 200 per row), as generated and as a baked
        // file holds them (times and positions rounded to f32)
        let model = SpeedModel::default();
        let mut changed = Vec::new();
        for fps in [12.0f64, 24.0] {
            for noise in [0.0, 0.05, 0.1, 0.125, 0.15, 0.2, 0.3] {
                let mut rng = fastrand::Rng::with_seed(2024 ^ (fps as u64) << 32 ^ (noise * 1e6) as u64);
                for k in 0..200 {
                    let s = generate(&SynthSpec { fps, noise, subsequences: 8 }, &model, &mut rng);
                    let (before, after) = candidates(&s.times, &s.positions);
                    assert_eq!(before, after, "{fps} samples/s, noise {noise}, trajectory {k}");
                    let times: Vec<f64> = s.times.iter().map(|&t| t as f32 as f64).collect();
                    let positions: Vec<DVec3> = s.positions.iter().map(|p| p.as_vec3().as_dvec3()).collect();
                    let (before, after) = candidates(&times, &positions);
                    if before != after {
                        changed.push((fps, noise, k));
                    }
                }
            }
        }
        assert!(changed.is_empty(), "rounded to f32: {changed:?}");
    }

    #[test]
    fn position_noise_is_the_median_a_sort_finds() {
        for (n, seed) in [(4usize, 1u64), (5, 2), (100, 3), (2400, 4)] {
            let (_, points) = trajectory(n, 24.0, seed, 0.1);
            let mut d = super::super::abs_third_differences(&points);
            d.sort_by(f64::total_cmp);
            assert_eq!(position_noise(&points).to_bits(), (1.4826 * d[d.len() / 2] / 20f64.sqrt()).to_bits());
        }
    }
}
