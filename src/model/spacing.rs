//! Eq. 4: from the model's speeds back to arc-length fractions ẇ_1..ẇ_N of a subsequence.
//!
//! With model speeds δ_k = δ(t̂_k, Δ) and step durations Δt_k (T = t_N - t_1):
//!
//!   s_k = (δ_k - c) Δt_k / T,   c chosen so that Σ s_k = 1,   ẇ_i = Σ_{k<i} s_k.
//!
//! On a uniform grid this is the paper's Eq. 4 (`docs/MODEL.md`), s_k = (δ_k - (mean δ - 1))/(N-1): the shift
//! keeps the slope. If a step still comes out negative, the guard uses max(δ_k, 0),
//! time-weighted and renormalized. ẇ_1 = 0 and ẇ_N = 1 exactly, and ẇ never decreases.
//!
//! That is [`Spacing::Literal`]. The model carries its spacing: [`Spacing::Calibrated`] gives
//! the fractions of [`super::calibrated`] instead (measured Δ = requested Δ on every grid),
//! through the same functions.

use super::coefficients::eval_cubic;
use super::SpeedModel;

/// How the model's Δ becomes the spacing of a subsequence.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Spacing {
    /// Eq. 3-4 evaluated at every sample (the paper's equations as printed, on any grid).
    Literal,
    /// The cubic where it was learned, its parameter calibrated so that the spacing measures
    /// the requested Δ on the subsequence's own grid ([`super::calibrated`]). The default.
    #[default]
    Calibrated,
}

impl Spacing {
    /// As the flag, the reports and the batch stamp name it.
    pub fn as_str(self) -> &'static str {
        match self {
            Spacing::Literal => "literal",
            Spacing::Calibrated => "calibrated",
        }
    }
}

/// The model's normalized speed of each step of the grid `times` for Δ = `delta`, in the
/// model's spacing: what a fit of Δ compares measured speeds with.
pub fn model_speeds(model: &SpeedModel, times: &[f64], delta: f64) -> Vec<f64> {
    match model.spacing {
        Spacing::Calibrated => super::calibrated::model_speeds(model, times, delta),
        Spacing::Literal => super::polynomial::model_speed_polys(model, times)
            .iter()
            .map(|p| super::polynomial::eval_poly(p, delta))
            .collect(),
    }
}

/// ẇ_1..ẇ_N for the N sample times `times` (strictly increasing, N ≥ 2) and Δ = `delta`.
pub fn arc_fractions(model: &SpeedModel, times: &[f64], delta: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(times.len());
    arc_fractions_into(model, times, delta, &mut out);
    out
}

/// [`arc_fractions`] into a reused vector (no other allocation).
pub fn arc_fractions_into(model: &SpeedModel, times: &[f64], delta: f64, out: &mut Vec<f64>) {
    let n = times.len();
    assert!(n >= 2, "a subsequence has at least its two key-frames");
    out.clear();
    if n == 2 {
        out.extend([0.0, 1.0]);
        return;
    }
    if model.spacing == Spacing::Calibrated {
        super::calibrated::steps_into(model, times, delta, out);
        cumulate_in_place(out);
        return;
    }
    let m = n - 1;
    let total = times[n - 1] - times[0];
    // step durations / T, each divided once (a subsequence rarely has more than 64 steps)
    let mut small = [0.0; 64];
    let mut large = Vec::new();
    let dt: &mut [f64] = if m <= small.len() {
        &mut small[..m]
    } else {
        large.resize(m, 0.0);
        &mut large
    };
    for (k, d) in dt.iter_mut().enumerate() {
        *d = (times[k + 1] - times[k]) / total;
    }
    // Eq. 2 normalized time of step k, and the model's speed there (Eq. 3)
    let mean_t = times[..m].iter().sum::<f64>() / m as f64;
    let hmax = times[..m].iter().fold(0.0f64, |a, t| a.max((t - mean_t).abs()));
    let cubic = model.cubic(delta);
    // out[k] = δ_k for now
    out.extend((0..m).map(|k| eval_cubic(&cubic, (times[k] - mean_t) / hmax)));
    // Σ (δ_k - c) dt_k = 1 with Σ dt_k = 1  ⇒  c = Σ δ_k dt_k - 1
    let c = out.iter().zip(dt.iter()).map(|(d, t)| d * t).sum::<f64>() - 1.0;
    let negative = out.iter().zip(dt.iter()).any(|(d, t)| (d - c) * t < 0.0);
    if negative {
        let sum: f64 = out.iter().zip(dt.iter()).map(|(d, t)| d.max(0.0) * t).sum();
        for (d, t) in out.iter_mut().zip(dt.iter()) {
            *d = if sum > 0.0 { d.max(0.0) * t / sum } else { *t };
        }
    } else {
        for (d, t) in out.iter_mut().zip(dt.iter()) {
            *d = (*d - c) * t;
        }
    }
    cumulate_in_place(out);
}

/// Steps s_1..s_{N-1} → partial sums 0, s_1, s_1+s_2, …, clamped to [0, 1] and
/// non-decreasing, ending at exactly 1 (N values).
fn cumulate_in_place(v: &mut Vec<f64>) {
    let mut acc = 0.0f64;
    let mut prev = 0.0f64;
    for x in v.iter_mut() {
        let s = *x;
        *x = prev;
        acc = (acc + s).clamp(prev, 1.0);
        prev = acc;
    }
    v.push(1.0);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::measure_accel;
    use proptest::prelude::*;

    /// These tests are of Eq. 3-4 as printed: the literal spacing, whatever the default.
    fn literal() -> SpeedModel {
        SpeedModel { spacing: Spacing::Literal, ..SpeedModel::default() }
    }

    fn uniform(n: usize) -> Vec<f64> {
        (0..n).map(|k| k as f64 / 12.0).collect()
    }

    /// The reference values of `docs/MODEL.md` (an independent implementation), to 1e-6.
    #[test]
    fn reference_values() {
        let m = literal();
        let cases: &[(usize, f64, &[f64], f64)] = &[
            (5, -0.3, &[0.0, 0.331708, 0.573514, 0.789442, 1.0], -0.2336),
            (5, 0.0, &[0.0, 0.244167, 0.497407, 0.750833, 1.0], 0.0091),
            (5, 0.3, &[0.0, 0.203725, 0.413567, 0.656125, 1.0], 0.2719),
            (
                13,
                -0.3,
                &[
                    0.0, 0.113131, 0.215144, 0.308412, 0.395012, 0.476727, 0.555048, 0.631168, 0.705989, 0.780118,
                    0.853866, 0.927252, 1.0,
                ],
                -0.2132,
            ),
            (
                13,
                0.1,
                &[
                    0.0, 0.076415, 0.152985, 0.230374, 0.309096, 0.389518, 0.471861, 0.556197, 0.642452, 0.730404,
                    0.819681, 0.909768, 1.0,
                ],
                0.0975,
            ),
            (
                13,
                0.3,
                &[
                    0.0, 0.070793, 0.142063, 0.213711, 0.285923, 0.359170, 0.434206, 0.512068, 0.594079, 0.681846,
                    0.777258, 0.882490, 1.0,
                ],
                0.2522,
            ),
        ];
        for &(n, delta, want, measured) in cases {
            let t = uniform(n);
            let w = arc_fractions(&m, &t, delta);
            assert_eq!(w.len(), n);
            for (a, b) in w.iter().zip(want) {
                assert!((a - b).abs() < 1e-6, "N={n} Δ={delta}: {a} vs {b}");
            }
            let got = measure_accel(&t, &w).unwrap();
            assert!((got - measured).abs() < 1e-4, "N={n} Δ={delta}: measured {got} vs {measured}");
        }
    }

    /// `docs/MODEL.md`: on a 24 fps grid Δ = 0.2 measures 0.18 and Δ = 0.4 measures 0.30.
    #[test]
    fn measured_accel_on_24fps_grid() {
        let m = literal();
        let t = uniform(13);
        let at = |d: f64| measure_accel(&t, &arc_fractions(&m, &t, d)).unwrap();
        assert!((at(0.2) - 0.18).abs() < 0.006, "{}", at(0.2));
        assert!((at(0.4) - 0.30).abs() < 0.006, "{}", at(0.4));
    }

    #[test]
    fn guard_keeps_steps_non_negative_outside_range() {
        let m = literal();
        let t = uniform(13);
        for d in [-1.5, -0.9, 0.9, 1.5] {
            let w = arc_fractions(&m, &t, d);
            assert!(w.windows(2).all(|p| p[1] >= p[0]), "Δ={d}: {w:?}");
        }
    }

    fn times_strategy() -> impl Strategy<Value = Vec<f64>> {
        prop::collection::vec(0.001f64..1.0, 1..40).prop_map(|gaps| {
            let mut t = vec![0.0];
            for g in gaps {
                t.push(t.last().unwrap() + g);
            }
            t
        })
    }

    proptest! {
        /// Steps sum to 1; arc length never decreases; ẇ_1 = 0 and ẇ_N = 1 exactly.
        #[test]
        fn fractions_are_a_monotone_partition(times in times_strategy(), delta in -0.682f64..0.694) {
            let m = literal();
            let w = arc_fractions(&m, &times, delta);
            prop_assert_eq!(w.len(), times.len());
            prop_assert_eq!(w[0], 0.0);
            prop_assert_eq!(*w.last().unwrap(), 1.0);
            prop_assert!(w.windows(2).all(|p| p[1] >= p[0]));
        }

        /// On a uniform grid the time-weighted form is exactly Eq. 4 as printed.
        #[test]
        fn time_weighted_form_is_eq4_on_uniform_grid(n in 3usize..30, delta in -0.682f64..0.694) {
            let m = literal();
            let t = uniform(n);
            let w = arc_fractions(&m, &t, delta);
            let speeds: Vec<f64> = crate::model::normalize::normalized_time(&t).iter().map(|&x| m.speed(x, delta)).collect();
            let mean = speeds.iter().sum::<f64>() / speeds.len() as f64;
            // where Eq. 4 itself would step backwards the guard takes over (tested above)
            prop_assume!(speeds.iter().all(|d| d - (mean - 1.0) >= 0.0));
            let mut acc = 0.0;
            for k in 0..n - 1 {
                prop_assert!((w[k] - acc).abs() < 1e-12);
                acc += (speeds[k] - (mean - 1.0)) / (n - 1) as f64;
            }
            prop_assert!((acc - 1.0).abs() < 1e-12);
        }
    }
}
