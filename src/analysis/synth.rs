//! Synthetic trajectories with known speed key-frames, and the evaluation of key-frame
//! detection on them (`scripts/eval-keys`, `cargo run --release --example eval_keys`).
//!
//! A trajectory: `subsequences` subsequences, each with a duration drawn uniformly in
//! [0.2, 1.2] s and rounded to whole frames (at least 2), a Δ drawn uniformly in [-0.4, 0.4] and
//! a mean speed drawn log-uniformly in [0.4, 2.5] units/s (independently, so a key-frame may
//! change the speed a lot or hardly at all), spaced by the model (Eq. 4) on the frame grid, along
//! a bent 3D path (a random smooth curve: three random sinusoids per axis plus a drift, radius
//! of curvature mostly above 0.3 units). Key-frames fall on frames. Position noise: independent
//! Gaussian per coordinate with SD `noise` × the mean step of a 24 fps sampling of the same
//! motion (so a noise level means the same absolute jitter at 12 and 24 samples/s). Everything
//! is drawn from a seeded generator: the same spec gives the same trajectories.

use super::dcc::detect_keys_auto;
use super::detect::{detect_keys_baseline, BaselineOptions, DetectOptions};
use super::Samples;
use crate::geometry::Path;
use crate::model::{arc_fractions, SpeedModel};
use glam::DVec3;
use serde::Serialize;

/// A standard normal deviate (Box–Muller).
pub fn gauss(rng: &mut fastrand::Rng) -> f64 {
    let u1 = 1.0 - rng.f64();
    let u2 = rng.f64();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// What to generate.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthSpec {
    /// Samples per second.
    pub fps: f64,
    /// Position noise SD as a fraction of the mean 24 fps step.
    pub noise: f64,
    /// Subsequences per trajectory.
    pub subsequences: usize,
}

/// A trajectory with its true key-frames.
#[derive(Clone, Debug)]
pub struct Synthetic {
    pub times: Vec<f64>,
    /// Noisy positions.
    pub positions: Vec<DVec3>,
    /// Sample indices of the key-frames, first and last included.
    pub keys: Vec<usize>,
    /// Δ of each subsequence.
    pub accels: Vec<f64>,
}

/// A smooth random curve, sampled densely and parameterized by arc length.
fn bent_path(rng: &mut fastrand::Rng, length: f64) -> Path {
    let mut terms = Vec::new();
    for _ in 0..3 {
        let amp = DVec3::new(gauss(rng), gauss(rng), gauss(rng)) * 0.35;
        let freq = 0.6 + 1.4 * rng.f64();
        let phase = DVec3::new(rng.f64(), rng.f64(), rng.f64()) * std::f64::consts::TAU;
        terms.push((amp, freq, phase));
    }
    let drift = DVec3::new(gauss(rng), gauss(rng), gauss(rng)).normalize_or(DVec3::X);
    let curve = |u: f64| {
        let mut p = drift * u;
        for (amp, f, ph) in &terms {
            p += DVec3::new(amp.x * (f * u + ph.x).sin(), amp.y * (f * u + ph.y).sin(), amp.z * (f * u + ph.z).sin());
        }
        p
    };
    // sample until the curve is long enough
    let du = 0.002;
    let mut pts = vec![curve(0.0)];
    let mut len = 0.0;
    let mut u = 0.0;
    while len < length * 1.01 + 1e-9 {
        u += du;
        let p = curve(u);
        len += p.distance(*pts.last().unwrap());
        pts.push(p);
    }
    let times: Vec<f64> = (0..pts.len()).map(|i| i as f64).collect();
    Path::linear(times, &pts)
}

/// One trajectory.
pub fn generate(spec: &SynthSpec, model: &SpeedModel, rng: &mut fastrand::Rng) -> Synthetic {
    let mut keys = vec![0usize];
    let mut accels = Vec::new();
    let mut w = vec![0.0f64];
    for _ in 0..spec.subsequences {
        let frames = ((0.2 + rng.f64()) * spec.fps).round().max(2.0) as usize;
        let accel = -0.4 + 0.8 * rng.f64();
        let speed = (0.4f64.ln() + rng.f64() * (2.5f64.ln() - 0.4f64.ln())).exp();
        let grid: Vec<f64> = (0..=frames).map(|k| k as f64 / spec.fps).collect();
        let length = speed * frames as f64 / spec.fps;
        let start = *w.last().unwrap();
        let fr = arc_fractions(model, &grid, accel);
        w.extend(fr[1..].iter().map(|f| start + length * f));
        keys.push(w.len() - 1);
        accels.push(accel);
    }
    let times: Vec<f64> = (0..w.len()).map(|k| k as f64 / spec.fps).collect();
    let total = *w.last().unwrap();
    let path = bent_path(rng, total);
    let mut positions = path.points_at_arclens(&w);
    let sigma = spec.noise * total / (times.last().unwrap() * 24.0);
    if sigma > 0.0 {
        for p in &mut positions {
            *p += DVec3::new(gauss(rng), gauss(rng), gauss(rng)) * sigma;
        }
    }
    Synthetic { times, positions, keys, accels }
}

/// Matching of found key-frames to true ones (interior key-frames only: the first and last
/// samples are key-frames by definition).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Score {
    pub truth: usize,
    pub found: usize,
    pub matched: usize,
    /// Sum of |t_found - t_true| over matched pairs (s).
    pub time_error_sum: f64,
}

impl Score {
    pub fn recall(&self) -> f64 {
        self.matched as f64 / self.truth.max(1) as f64
    }
    pub fn precision(&self) -> f64 {
        if self.found == 0 {
            1.0
        } else {
            self.matched as f64 / self.found as f64
        }
    }
    pub fn mean_error(&self) -> f64 {
        self.time_error_sum / self.matched.max(1) as f64
    }
    pub fn add(&mut self, o: &Score) {
        self.truth += o.truth;
        self.found += o.found;
        self.matched += o.matched;
        self.time_error_sum += o.time_error_sum;
    }
}

/// One-to-one matching within `tolerance` samples, closest pairs first.
pub fn score(times: &[f64], truth: &[usize], found: &[usize], tolerance: usize) -> Score {
    let n = times.len();
    let inner = |v: &[usize]| v.iter().copied().filter(|&i| i > 0 && i + 1 < n).collect::<Vec<_>>();
    let (truth, found) = (inner(truth), inner(found));
    let mut pairs: Vec<(usize, usize, usize)> = Vec::new();
    for (i, &t) in truth.iter().enumerate() {
        for (j, &f) in found.iter().enumerate() {
            let d = t.abs_diff(f);
            if d <= tolerance {
                pairs.push((d, i, j));
            }
        }
    }
    pairs.sort_unstable();
    let (mut used_t, mut used_f) = (vec![false; truth.len()], vec![false; found.len()]);
    let mut s = Score { truth: truth.len(), found: found.len(), ..Score::default() };
    for (_, i, j) in pairs {
        if !used_t[i] && !used_f[j] {
            used_t[i] = true;
            used_f[j] = true;
            s.matched += 1;
            s.time_error_sum += (times[truth[i]] - times[found[j]]).abs();
        }
    }
    s
}

/// One row of the evaluation: a method at a noise level and sampling rate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalRow {
    pub method: &'static str,
    pub fps: f64,
    pub noise: f64,
    pub trajectories: usize,
    pub score: Score,
}

/// Evaluates both detectors (`--keys auto`: [`detect_keys_auto`], and the paper's scan) on
/// `count` trajectories per (fps, noise), seeded by `seed`, made and detected with `model` (its
/// spacing writes the trajectories and is the detectors' template).
pub fn evaluate(
    model: &SpeedModel,
    fps_list: &[f64],
    noise_list: &[f64],
    count: usize,
    seed: u64,
    detect: &DetectOptions,
    baseline: &BaselineOptions,
) -> Vec<EvalRow> {
    let mut rows = Vec::new();
    for &fps in fps_list {
        for &noise in noise_list {
            let mut rng = fastrand::Rng::with_seed(seed ^ (fps as u64) << 32 ^ (noise * 1e6) as u64);
            let (mut ours, mut paper) = (Score::default(), Score::default());
            for _ in 0..count {
                let spec = SynthSpec { fps, noise, subsequences: 8 };
                let s = generate(&spec, model, &mut rng);
                let samples = Samples::from_positions(s.times.clone(), s.positions.clone());
                let found = detect_keys_auto(&s.times, &s.positions, model, detect);
                ours.add(&score(&s.times, &s.keys, &found, 2));
                let found = detect_keys_baseline(&samples.times, &samples.arclen, model, baseline);
                paper.add(&score(&s.times, &s.keys, &found, 2));
            }
            rows.push(EvalRow { method: "dp", fps, noise, trajectories: count, score: ours });
            rows.push(EvalRow { method: "paper-scan", fps, noise, trajectories: count, score: paper });
        }
    }
    rows
}

/// The evaluation as a Markdown table.
pub fn table(rows: &[EvalRow]) -> String {
    let mut s = String::from(
        "| method | samples/s | noise | trajectories | key-frames | recall | precision | mean error (s) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {:.1}% | {:.1}% | {:.3} |\n",
            r.method,
            r.fps,
            r.noise,
            r.trajectories,
            r.score.truth,
            100.0 * r.score.recall(),
            100.0 * r.score.precision(),
            r.score.mean_error()
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generation_is_deterministic_and_keys_are_on_frames() {
        let m = SpeedModel::default();
        let spec = SynthSpec { fps: 24.0, noise: 0.1, subsequences: 5 };
        let a = generate(&spec, &m, &mut fastrand::Rng::with_seed(3));
        let b = generate(&spec, &m, &mut fastrand::Rng::with_seed(3));
        assert_eq!(a.positions, b.positions);
        assert_eq!(a.keys.len(), 6);
        for p in a.keys.windows(2) {
            let frames = p[1] - p[0];
            assert!((4..=29).contains(&frames), "{frames}");
        }
    }

    #[test]
    fn noise_free_generation_follows_the_model() {
        let m = SpeedModel::default();
        let spec = SynthSpec { fps: 24.0, noise: 0.0, subsequences: 3 };
        let s = generate(&spec, &m, &mut fastrand::Rng::with_seed(11));
        let samples = Samples::from_positions(s.times.clone(), s.positions.clone());
        for (j, p) in s.keys.windows(2).enumerate() {
            let fit = crate::analysis::fit_model(&m, &s.times[p[0]..=p[1]], &samples.arclen[p[0]..=p[1]]).unwrap();
            // chords of a bent path are a little shorter than its arc: close, not exact
            assert!((fit.accel - s.accels[j]).abs() < 0.02, "{} vs {}", fit.accel, s.accels[j]);
        }
    }

    #[test]
    fn scoring_matches_one_to_one_within_tolerance() {
        let t: Vec<f64> = (0..20).map(|k| k as f64 / 24.0).collect();
        let s = score(&t, &[0, 5, 10, 19], &[0, 6, 7, 14, 19], 2);
        assert_eq!((s.truth, s.found, s.matched), (2, 3, 1));
        assert!((s.time_error_sum - 1.0 / 24.0).abs() < 1e-12);
    }
}
