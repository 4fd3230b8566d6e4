//! Eq. 1-2 per subsequence: the normalized speeds δ_k at the normalized times t̂_k, and Δ, the
//! least-squares slope of δ over t̂ (`model::normalize`, the same functions easing measures
//! with). What the search fits is these points, one subsequence each.

use super::data::Subsequence;
use crate::model::normalize::{ls_slope, normalized_speed, normalized_time};
use crate::model::Category;

/// One subsequence as the fit sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct Normalized {
    /// t̂_1..t̂_{N-1} (Eq. 2).
    pub t_hat: Vec<f64>,
    /// δ_1..δ_{N-1} (Eq. 1).
    pub delta: Vec<f64>,
    /// Δ: the least-squares slope of δ over t̂.
    pub accel: f64,
    /// The category an annotator gave it, if any.
    pub label: Option<Category>,
}

impl Normalized {
    /// Eq. 1-2 of `s`; `None` when it has fewer than 3 samples or does not move.
    pub fn of(s: &Subsequence) -> Option<Self> {
        if s.times.len() < 3 {
            return None;
        }
        let delta = normalized_speed(&s.times, &s.arclen)?;
        let t_hat = normalized_time(&s.times);
        let accel = ls_slope(&t_hat, &delta);
        (accel.is_finite() && delta.iter().all(|d| d.is_finite())).then_some(Normalized {
            t_hat,
            delta,
            accel,
            label: s.label,
        })
    }

    /// Speed samples (N - 1).
    pub fn len(&self) -> usize {
        self.delta.len()
    }

    /// Never true (a subsequence has at least 2 speed samples).
    pub fn is_empty(&self) -> bool {
        self.delta.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_speed_is_one_with_no_acceleration() {
        let times: Vec<f64> = (0..7).map(|k| k as f64 / 12.0).collect();
        let s = Subsequence { arclen: times.iter().map(|t| 3.0 * t).collect(), times, label: None, origin: 0 };
        let n = Normalized::of(&s).unwrap();
        assert!(n.delta.iter().all(|d| (d - 1.0).abs() < 1e-12));
        assert!(n.accel.abs() < 1e-12);
        assert_eq!(n.t_hat[0], -1.0);
        assert_eq!(n.t_hat[5], 1.0);
    }

    #[test]
    fn still_and_short_subsequences_have_none() {
        let still = Subsequence { times: vec![0.0, 0.1, 0.2], arclen: vec![1.0; 3], label: None, origin: 0 };
        assert!(Normalized::of(&still).is_none());
        let short = Subsequence { times: vec![0.0, 0.1], arclen: vec![0.0, 1.0], label: None, origin: 0 };
        assert!(Normalized::of(&short).is_none());
    }
}
