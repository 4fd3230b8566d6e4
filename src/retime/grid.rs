//! The output grid of a bake: its sample times, each key-frame's place in them, one Δ per
//! subsequence, and what follows from those alone, whatever the path:
//!
//! - ẇ, the model's arc-length fraction of every sample within its subsequence (Eq. 4,
//!   [`crate::model::spacing`]);
//! - the weights g_k that measure a subsequence's Δ from its step lengths s_k,
//!   Δ = Σ g_k s_k / Σ s_k ([`crate::model::normalize::accel_weights_into`]).
//!
//! Tracks with the same output times and Δs (channels keyed at the same times, a `--keys` list,
//! one `--accel`) can share one grid: that work is then done once for all of them.

use super::samples::sample_times;
use crate::model::normalize::accel_weights_into;
use crate::model::spacing::arc_fractions_into;
use crate::model::SpeedModel;
use std::sync::Arc;

/// Sample times, key-frames and Δs of a bake, with the model's fractions and the Δ weights.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Output times as the file stores them (f32, strictly increasing).
    times: Arc<Vec<f32>>,
    /// The same, widened (exactly) to compute with.
    wide: Vec<f64>,
    /// Index of each key-frame in the times.
    key_index: Vec<usize>,
    /// Δ of each subsequence.
    accels: Vec<f64>,
    /// ẇ of each sample inside its subsequence (0 at the key-frames, which are not eased).
    fractions: Vec<f64>,
    /// g_k of each step (from sample k to k + 1) within its subsequence; 0 in subsequences of
    /// fewer than 3 samples (Δ is not measured there).
    weights: Vec<f64>,
}

impl Grid {
    /// The grid of output times `times` (f32 values; `key_index` their key-frames) and one Δ per
    /// subsequence.
    pub fn new(times: Arc<Vec<f32>>, key_index: Vec<usize>, accels: Vec<f64>, model: &SpeedModel) -> Self {
        assert_eq!(accels.len() + 1, key_index.len(), "one Δ per subsequence");
        let wide: Vec<f64> = times.iter().map(|&t| t as f64).collect();
        let n = wide.len();
        let mut fractions = vec![0.0; n];
        let mut weights = vec![0.0; n.saturating_sub(1)];
        let mut scratch = Vec::new();
        for (j, pair) in key_index.windows(2).enumerate() {
            let (a, b) = (pair[0], pair[1]);
            if b - a < 2 {
                continue; // no sample between the key-frames
            }
            let ts = &wide[a..=b];
            arc_fractions_into(model, ts, accels[j], &mut scratch);
            fractions[a + 1..b].copy_from_slice(&scratch[1..b - a]);
            accel_weights_into(ts, &mut scratch);
            weights[a..b].copy_from_slice(&scratch);
        }
        Grid { times, wide, key_index, accels, fractions, weights }
    }

    /// The grid of every output frame (or drawing, `on`) and key-frame for the output key-frame
    /// times `keys` ([`sample_times`]).
    pub fn for_keys(keys: &[f64], accels: Vec<f64>, fps: f64, on: u32, model: &SpeedModel) -> Self {
        let (times, key_index) = sample_times(keys, fps, on);
        Self::new(Arc::new(times.iter().map(|&t| t as f32).collect()), key_index, accels, model)
    }

    /// Output times as stored.
    pub fn times(&self) -> &Arc<Vec<f32>> {
        &self.times
    }

    /// Output times, widened.
    pub fn wide(&self) -> &[f64] {
        &self.wide
    }

    /// Index of each key-frame in the times.
    pub fn key_index(&self) -> &[usize] {
        &self.key_index
    }

    /// Δ of each subsequence.
    pub fn accels(&self) -> &[f64] {
        &self.accels
    }

    /// ẇ of the interior samples of the subsequence between key-frames `a` and `b` (indices).
    pub fn fractions(&self, a: usize, b: usize) -> &[f64] {
        &self.fractions[a + 1..b]
    }

    /// Δ weights of the steps of the subsequence between samples `a` and `b`.
    pub fn weights(&self, a: usize, b: usize) -> &[f64] {
        &self.weights[a..b]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::normalize::{accel_from_steps, accel_from_weighted_steps};
    use crate::model::spacing::arc_fractions;

    #[test]
    fn fractions_and_weights_are_those_of_each_subsequence() {
        let m = SpeedModel::default();
        let keys = [0.0, 0.5, 0.54, 1.3];
        let accels = vec![0.3, -0.2, 0.1];
        let g = Grid::for_keys(&keys, accels.clone(), 24.0, 1, &m);
        assert_eq!(g.key_index().len(), 4);
        for (j, p) in g.key_index().windows(2).enumerate() {
            let (a, b) = (p[0], p[1]);
            let ts = &g.wide()[a..=b];
            let w = arc_fractions(&m, ts, accels[j]);
            assert_eq!(g.fractions(a, b), &w[1..w.len() - 1], "subsequence {j}");
            if b - a >= 2 {
                let steps: Vec<f64> = (a..b).map(|i| (i as f64 * 0.7).sin().abs() + 0.1).collect();
                let full = accel_from_steps(ts, &steps).unwrap();
                let fast = accel_from_weighted_steps(g.weights(a, b), steps.iter().copied()).unwrap();
                assert!((full - fast).abs() < 1e-12, "subsequence {j}: {full} vs {fast}");
            }
        }
    }
}
