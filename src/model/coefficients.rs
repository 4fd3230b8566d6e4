//! The coefficient table of Eq. 3 (paper's Table 2, reconstructed in `docs/MODEL.md`).
//!
//! δ(t̂, Δ) = Σ_c d_c(Δ) t̂^(c-1),  d_c(Δ) = Σ_i a_{c,i} Δ^i,  c = 1..4.

use serde::Deserialize;

/// How far from 0 the positive-speed range is searched (|Δ|).
pub const POSITIVE_SEARCH: f64 = 4.0;

/// The table the paper published (reconstructed), compiled in.
const BUILT_IN: &str = include_str!("coefficients.json");

/// Classification thresholds on Δ (paper 5.3).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
pub struct Thresholds {
    /// Δ below this is ease-in (decelerating into a key-frame).
    pub ease_in_below: f64,
    /// Δ above this is ease-out (accelerating away from a key-frame).
    pub ease_out_above: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TableFile {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    #[allow(dead_code)]
    source: Option<String>,
    #[serde(default)]
    #[allow(dead_code)]
    doc: Option<String>,
    coefficients: Vec<Vec<f64>>,
    #[serde(default)]
    #[allow(dead_code)]
    sd: Option<Vec<Option<f64>>>,
    #[serde(default)]
    thresholds: Option<Thresholds>,
    #[serde(default)]
    positive_speed_range: Option<[f64; 2]>,
    /// What `ease-gltf fit` found (CV errors, SEs, the search): read past, not used.
    #[serde(default)]
    #[allow(dead_code)]
    fit: Option<serde::de::IgnoredAny>,
}

/// The speed model: four coefficient polynomials and the classification thresholds.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedModel {
    /// Human-readable name of the table.
    pub name: String,
    /// `coefficients[c][i]` = a_{c+1,i}: the coefficient of Δ^i in d_{c+1}.
    pub coefficients: [Vec<f64>; 4],
    /// Category thresholds.
    pub thresholds: Thresholds,
    /// The Δ interval on which δ(t̂, Δ) > 0 for all t̂ ∈ [-1, 1], computed from the table.
    /// Both spacings accept the same Δ range (see [`SpeedModel::check_accel`]).
    pub positive_range: (f64, f64),
    /// How Δ becomes spacing ([`super::Spacing`]).
    pub spacing: super::Spacing,
}

impl Default for SpeedModel {
    /// The built-in table, parsed (and its positive-speed range scanned) once per process:
    /// option defaults ask for it once per file of a batch.
    fn default() -> Self {
        static BUILT: std::sync::OnceLock<SpeedModel> = std::sync::OnceLock::new();
        BUILT.get_or_init(|| Self::from_json(BUILT_IN).expect("built-in coefficient table is valid")).clone()
    }
}

impl SpeedModel {
    /// Reads the table in the file at `path` (`--model`, a batch config's `model`), and returns
    /// it with the file's bytes (a batch stamps their hash). The error names the file.
    pub fn read(path: &std::path::Path) -> Result<(Self, Vec<u8>), String> {
        let bytes = std::fs::read(path).map_err(|e| {
            format!("{}: cannot read the coefficient table: {}", path.display(), crate::gltf::read::io_reason(&e))
        })?;
        let model =
            Self::from_json(&String::from_utf8_lossy(&bytes)).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok((model, bytes))
    }

    /// Parses a table in the form of `src/model/coefficients.json` (the built-in one).
    ///
    /// The positive-speed range is always computed from the coefficients (a stated
    /// `positive_speed_range` must agree with it to 0.005), so a custom table cannot
    /// claim a range where its own speed runs backwards.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let file: TableFile = serde_json::from_str(text).map_err(|e| format!("not a coefficient table: {e}"))?;
        if file.coefficients.len() != 4 {
            return Err(format!("expected 4 coefficient rows (d1..d4), found {}", file.coefficients.len()));
        }
        for (c, row) in file.coefficients.iter().enumerate() {
            if row.is_empty() || row.len() > 8 {
                return Err(format!("coefficient row {} has {} entries (1 to 8 allowed)", c + 1, row.len()));
            }
            if row.iter().any(|a| !a.is_finite()) {
                return Err(format!("coefficient row {} has a non-finite entry", c + 1));
            }
        }
        let thresholds = file.thresholds.unwrap_or(Thresholds { ease_in_below: -0.10, ease_out_above: 0.11 });
        if thresholds.ease_in_below > thresholds.ease_out_above {
            return Err("thresholds: ease_in_below must not exceed ease_out_above".into());
        }
        let mut rows = file.coefficients.into_iter();
        let coefficients = [(); 4].map(|_| rows.next().unwrap());
        let mut model = SpeedModel {
            name: file.name.unwrap_or_else(|| "custom".into()),
            coefficients,
            thresholds,
            positive_range: (0.0, 0.0),
            spacing: super::Spacing::default(),
        };
        if model.min_speed(0.0) <= 0.0 {
            return Err("the model's speed is not positive at Δ = 0".into());
        }
        model.positive_range = (model.positive_bound(-1.0), model.positive_bound(1.0));
        if let Some([lo, hi]) = file.positive_speed_range {
            let (clo, chi) = model.positive_range;
            if (lo - clo).abs() > 0.005 || (hi - chi).abs() > 0.005 {
                return Err(format!(
                    "positive_speed_range [{lo}, {hi}] disagrees with the coefficients, which give [{clo:.4}, {chi:.4}]"
                ));
            }
        }
        Ok(model)
    }

    /// d_c(Δ) for c = 1..4 (Horner).
    pub fn d(&self, c: usize, delta: f64) -> f64 {
        self.coefficients[c - 1].iter().rev().fold(0.0, |acc, &a| acc * delta + a)
    }

    /// Eq. 3: the model's normalized speed at normalized time `t_hat` for Δ = `delta`.
    pub fn speed(&self, t_hat: f64, delta: f64) -> f64 {
        eval_cubic(&self.cubic(delta), t_hat)
    }

    /// The cubic's coefficients d1..d4 for Δ = `delta` (evaluate with [`eval_cubic`]).
    pub fn cubic(&self, delta: f64) -> [f64; 4] {
        [self.d(1, delta), self.d(2, delta), self.d(3, delta), self.d(4, delta)]
    }

    /// min over t̂ ∈ [-1, 1] of δ(t̂, Δ): the cubic's minimum is at an end or a critical point.
    pub fn min_speed(&self, delta: f64) -> f64 {
        let (b, c, d) = (self.d(2, delta), self.d(3, delta), self.d(4, delta));
        // the ends, then the critical points: no allocation, as every model load calls this
        // about 1,500 times (the positive-speed range's scan)
        let mut candidates = [-1.0, 1.0, f64::NAN, f64::NAN];
        // δ'(t̂) = b + 2c t̂ + 3d t̂²
        if d.abs() > 1e-300 {
            let disc = 4.0 * c * c - 12.0 * d * b;
            if disc >= 0.0 {
                let r = disc.sqrt();
                candidates[2] = (-2.0 * c + r) / (6.0 * d);
                candidates[3] = (-2.0 * c - r) / (6.0 * d);
            }
        } else if c.abs() > 1e-300 {
            candidates[2] = -b / (2.0 * c);
        }
        let cubic = self.cubic(delta);
        candidates
            .into_iter()
            .filter(|t| (-1.0..=1.0).contains(t)) // NaN is in no range
            .map(|t| eval_cubic(&cubic, t))
            .fold(f64::INFINITY, f64::min)
    }

    /// The last Δ in direction `dir` (±1) from 0 where the speed stays positive, by bisection
    /// after a 0.001 scan (to 1e-9); capped at |Δ| = [`POSITIVE_SEARCH`].
    fn positive_bound(&self, dir: f64) -> f64 {
        self.positive_scan(dir).0
    }

    /// Whether the speed stays positive all the way to the search bound on each side (-, +): the
    /// positive range's end there is then the cap, not a zero of the speed. A degenerate table
    /// does that: one whose t̂ terms hardly depend on Δ (d2's Δ slope small against d1), so no
    /// Δ within ±4 stops the motion; a fit of nearly even motion can choose one.
    pub fn unbounded_sides(&self) -> [bool; 2] {
        [self.positive_scan(-1.0).1, self.positive_scan(1.0).1]
    }

    /// [`Self::positive_bound`] and whether it stopped at the cap.
    fn positive_scan(&self, dir: f64) -> (f64, bool) {
        let step = 0.001;
        let mut inside = 0.0;
        loop {
            let next = inside + dir * step;
            if next.abs() > POSITIVE_SEARCH {
                return (inside, true);
            }
            if self.min_speed(next) <= 0.0 {
                let (mut a, mut b) = (inside, next);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if self.min_speed(m) > 0.0 {
                        a = m
                    } else {
                        b = m
                    }
                }
                return (a, false);
            }
            inside = next;
        }
    }

    /// The category of a measured (or requested) Δ.
    pub fn category(&self, delta: f64) -> super::Category {
        if delta < self.thresholds.ease_in_below {
            super::Category::EaseIn
        } else if delta > self.thresholds.ease_out_above {
            super::Category::EaseOut
        } else {
            super::Category::Even
        }
    }

    /// Checks that Δ lies in the positive-speed range, rounded inward to 3 decimals: exactly
    /// the range the error message prints ([-0.682, 0.693] for the built-in table, whose exact
    /// bounds are -0.682386 and 0.693564). The same in both spacings: the calibrated one could
    /// reach further (its speed is positive for every Δ), but the range is what the add-on's
    /// slider, the chart's A and the fit share, and beyond it the speed ratio from the first
    /// to the last step passes about 5.
    pub fn check_accel(&self, delta: f64) -> Result<(), String> {
        let (lo, hi) = self.printed_range();
        if delta >= lo && delta <= hi {
            Ok(())
        } else {
            Err(format!(
                "acceleration {delta} is outside [{lo}, {hi}], the range where the model's speed stays positive"
            ))
        }
    }

    /// The positive range rounded inward to 3 decimals.
    pub fn printed_range(&self) -> (f64, f64) {
        let (lo, hi) = self.positive_range;
        ((lo * 1000.0).ceil() / 1000.0, (hi * 1000.0).floor() / 1000.0)
    }
}

/// d1 + d2 t + d3 t² + d4 t³ (Horner).
pub fn eval_cubic(d: &[f64; 4], t: f64) -> f64 {
    ((d[3] * t + d[2]) * t + d[1]) * t + d[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_table_is_model_md() {
        let m = SpeedModel::default();
        assert_eq!(m.coefficients[3], vec![0.01, -0.69, -0.13, 11.23]);
        assert_eq!(m.thresholds.ease_in_below, -0.10);
        assert_eq!(m.thresholds.ease_out_above, 0.11);
    }

    #[test]
    fn positive_range_matches_model_md() {
        let m = SpeedModel::default();
        let (lo, hi) = m.positive_range;
        assert!((lo - -0.682).abs() < 1e-3, "lo {lo}");
        assert!((hi - 0.694).abs() < 1e-3, "hi {hi}");
        assert!(m.min_speed(lo + 1e-6) > 0.0 && m.min_speed(lo - 1e-3) <= 0.0);
        assert!(m.min_speed(hi - 1e-6) > 0.0 && m.min_speed(hi + 1e-3) <= 0.0);
        // the 0.694 sometimes quoted is rounded up: at 0.694 the speed already dips below zero.
        assert!(m.min_speed(0.694) < 0.0);
        assert_eq!(m.printed_range(), (-0.682, 0.693));
    }

    #[test]
    fn accel_outside_range_is_refused_with_the_range() {
        let m = SpeedModel::default();
        assert!(m.check_accel(0.69).is_ok());
        assert!(m.check_accel(-0.68).is_ok());
        let err = m.check_accel(0.7).unwrap_err();
        assert!(err.contains("[-0.682, 0.693]"), "{err}");
        assert!(m.check_accel(0.6935).is_err(), "only the printed range is accepted");
        assert!(m.check_accel(f64::NAN).is_err());
    }

    #[test]
    fn bad_tables_are_refused() {
        assert!(SpeedModel::from_json("{\"coefficients\": [[1.0]]}").unwrap_err().contains("4 coefficient rows"));
        assert!(SpeedModel::from_json("{\"coefficients\": [[0.0],[0.0],[0.0],[0.0]]}").is_err());
        assert!(SpeedModel::from_json("{\"coefficients\": [[1.0],[0.0],[0.0],[0.0]], \"bogus\": 1}").is_err());
        let wrong_range = BUILT_IN.replace("[-0.682, 0.694]", "[-0.9, 0.694]");
        assert!(SpeedModel::from_json(&wrong_range).unwrap_err().contains("disagrees"));
    }

    #[test]
    fn categories_follow_thresholds() {
        use crate::model::Category::*;
        let m = SpeedModel::default();
        assert_eq!(m.category(-0.2), EaseIn);
        assert_eq!(m.category(-0.1), Even);
        assert_eq!(m.category(0.11), Even);
        assert_eq!(m.category(0.12), EaseOut);
    }
}
