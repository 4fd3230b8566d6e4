//! Subsequences drawn from a speed model with the paper's statistics, for the parameter
//! recovery test and the benchmark.
//!
//! The paper's data: 605 subsequences (148 ease-in, 310 even, 147 ease-out), 0.55 s long on
//! average with 80 % under 0.7 s, drawn on twos (12 drawings per second). Here: a duration from
//! the log-normal with that mean and that 80th percentile (median 0.514 s, σ = 0.366), rounded
//! to whole drawings (at least 2 steps); a category with the paper's proportions and Δ uniform in
//! it (ease-in [-0.45, -0.10], even [-0.10, 0.11], ease-out [0.11, 0.45]); the model's speeds
//! δ(t̂_k, Δ) at the drawings, shifted to mean 1 as Eq. 4 shifts them, plus Gaussian noise of SD
//! `noise` per step (kept above 0.02, so the part never stops or runs back); arc lengths their
//! running sum. The label an annotator gives is the category of the measured Δ plus Gaussian
//! noise of SD `label_noise` (0.05 gives about the paper's 80 % agreement). Seeded.

use super::data::Subsequence;
use crate::analysis::synth::gauss;
use crate::model::normalize::{ls_slope, normalized_speed, normalized_time};
use crate::SpeedModel;

/// What to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperSpec {
    pub subsequences: usize,
    /// Drawings per second.
    pub rate: f64,
    /// SD of the noise on each normalized speed.
    pub noise: f64,
    /// SD of the annotators' error in Δ.
    pub label_noise: f64,
    pub seed: u64,
}

impl Default for PaperSpec {
    fn default() -> Self {
        PaperSpec { subsequences: 605, rate: 12.0, noise: 0.05, label_noise: 0.05, seed: 1 }
    }
}

/// The subsequences (each from time 0).
pub fn paper_like(model: &SpeedModel, spec: &PaperSpec) -> Vec<Subsequence> {
    let mut rng = fastrand::Rng::with_seed(spec.seed);
    let thresholds = model.thresholds;
    (0..spec.subsequences)
        .map(|_| {
            let duration = (0.514f64.ln() + 0.366 * gauss(&mut rng)).exp();
            let steps = ((duration * spec.rate).round() as usize).max(2);
            let times: Vec<f64> = (0..=steps).map(|k| k as f64 / spec.rate).collect();
            let u = rng.f64() * 605.0;
            let accel = match u {
                u if u < 148.0 => -0.45 + 0.35 * rng.f64(),
                u if u < 458.0 => -0.10 + 0.21 * rng.f64(),
                _ => 0.11 + 0.34 * rng.f64(),
            };
            let t_hat = normalized_time(&times);
            let speeds: Vec<f64> = t_hat.iter().map(|&t| model.speed(t, accel)).collect();
            let shift = speeds.iter().sum::<f64>() / speeds.len() as f64 - 1.0;
            let mut arclen = vec![0.0];
            for (k, v) in speeds.iter().enumerate() {
                let v = (v - shift + spec.noise * gauss(&mut rng)).max(0.02);
                arclen.push(arclen[k] + v / spec.rate);
            }
            let measured = ls_slope(&t_hat, &normalized_speed(&times, &arclen).expect("moves"));
            let seen = measured + spec.label_noise * gauss(&mut rng);
            let label = Some(if seen < thresholds.ease_in_below {
                crate::model::Category::EaseIn
            } else if seen > thresholds.ease_out_above {
                crate::model::Category::EaseOut
            } else {
                crate::model::Category::Even
            });
            Subsequence { times, arclen, label, origin: 0 }
        })
        .collect()
}

/// `subs` as CSV trajectories of `per_file` subsequences each, laid end to end along x (the
/// form [`super::csv`] reads: a key-frame mark at every boundary, each label on the row its
/// subsequence starts at).
pub fn to_csv(subs: &[Subsequence], per_file: usize) -> Vec<String> {
    let name = |s: Option<&Subsequence>| s.and_then(|s| s.label).map_or("", crate::model::Category::as_str);
    subs.chunks(per_file.max(1))
        .map(|chunk| {
            let mut out = String::from("t,x,y,key,label\n");
            let (mut t0, mut w0) = (0.0, 0.0);
            for (j, sub) in chunk.iter().enumerate() {
                let n = sub.times.len();
                for k in usize::from(j > 0)..n {
                    let (key, label) = match k {
                        0 => (1, name(Some(sub))),
                        k if k == n - 1 => (1, name(chunk.get(j + 1))),
                        _ => (0, ""),
                    };
                    out += &format!("{},{},0,{key},{label}\n", t0 + sub.times[k], w0 + sub.arclen[k]);
                }
                t0 += sub.times[n - 1];
                w0 += sub.arclen[n - 1];
            }
            out
        })
        .collect()
}
