//! What a fit writes: the model file (the form `--model` reads, `src/model/coefficients.json`,
//! with a `fit` section the reader ignores) and the text tables.
//!
//! Absent coefficients (a fit of degree p < 3 has p + 1) are written as `[0.0]` rows, so every
//! file has d1..d4. The positive-speed range is computed by the reader's own code from the
//! written coefficients; the file is parsed back before it is written, so a table `--model`
//! would refuse (its speed not positive at Δ = 0) is an error and nothing is written.

use super::search::{by_count, Structure};
use super::FitResult;
use crate::model::{arc_fractions, SpeedModel};
use serde_json::{json, Value};
use std::fmt::Write;

/// The four coefficient rows as the model file has them.
pub fn rows4(result: &FitResult) -> Vec<Vec<f64>> {
    (0..4).map(|c| result.model.rows.get(c).cloned().unwrap_or_else(|| vec![0.0])).collect()
}

fn pct(v: Option<f64>) -> Value {
    v.map_or(Value::Null, |x| json!((x * 1000.0).round() / 10.0))
}

fn structure_json(s: Structure) -> Value {
    json!({"approx_degree": s.approx, "coefficient_degrees": &s.coef[..=s.approx], "coefficients": s.count(), "name": s.name()})
}

/// The model file, and the model it loads as (what `--model` will see).
pub fn model_file(result: &FitResult, sources: &[String], skipped: usize) -> Result<(Value, SpeedModel), String> {
    let chosen = &result.scores[result.chosen];
    let lowest = &result.scores[result.lowest];
    let thresholds = match &result.thresholds {
        Some(t) => json!({"ease_in_below": t.fit.ease_in_below, "ease_out_above": t.fit.ease_out_above}),
        None => {
            let b = SpeedModel::default().thresholds;
            json!({"ease_in_below": b.ease_in_below, "ease_out_above": b.ease_out_above})
        }
    };
    let sd: Vec<Value> = (0..4).map(|c| result.row_sd.get(c).map_or(Value::Null, |v| json!(v))).collect();
    let thresholds_fit = result.thresholds.as_ref().map_or(Value::Null, |t| {
        let a = |v: &[Option<f64>; 3]| json!({"ease_in": pct(v[0]), "even": pct(v[1]), "ease_out": pct(v[2])});
        json!({
            "labelled": t.labelled,
            "ease_in_below": t.fit.ease_in_below, "ease_in_sd": t.ease_in_sd,
            "ease_out_above": t.fit.ease_out_above, "ease_out_sd": t.ease_out_sd,
            "agreement_percent": a(&t.fit.agreement),
            "cv_agreement_percent": a(&t.cv_agreement),
            "built_in_agreement_percent": a(&t.built_in_agreement),
        })
    });
    let search: Vec<Value> = by_count(&result.scores)
        .iter()
        .map(|(n, test, train, st)| json!({"coefficients": n, "test": test, "train": train, "best": st.name()}))
        .collect();
    let mut file = json!({
        "name": format!("fit {}", chosen.structure.name()),
        "source": format!(
            "ease-gltf fit: {} subsequences from {} file(s), {}-fold cross-validation, seed {}",
            result.subsequences, sources.len(), result.folds, result.seed
        ),
        "doc": "delta(t, D) = sum_c d_c(D) * t^(c-1), c = 1..4;  d_c(D) = sum_i coefficients[c-1][i] * D^i",
        "coefficients": rows4(result),
        "sd": sd,
        "thresholds": thresholds,
    });
    let text = serde_json::to_string(&file).expect("model serializes");
    let model = SpeedModel::from_json(&text).map_err(|e| format!("the fitted table cannot be used as a model: {e}"))?;
    let (lo, hi) = model.positive_range;
    file["positive_speed_range"] = json!([(lo * 1e6).round() / 1e6, (hi * 1e6).round() / 1e6]);
    let unbounded = model.unbounded_sides();
    if unbounded.contains(&true) {
        // the ends are the search's cap, not where the speed stops: say so beside them
        file["positive_speed_range_unbounded"] = json!(unbounded);
    }
    file["fit"] = json!({
        "tool": "ease-gltf",
        "version": env!("CARGO_PKG_VERSION"),
        "structure": structure_json(chosen.structure),
        "rule": "one standard error: the fewest coefficients within one SE of the lowest CV error",
        "standard_error": result.standard_error,
        "cv_error": result.cv_error,
        "cv_error_sd": result.cv_error_sd,
        "cv_fold_sd": chosen.fold_sd(),
        "train_error": chosen.train,
        "lowest": {"structure": structure_json(lowest.structure), "cv_error": lowest.test, "cv_fold_sd": lowest.fold_sd()},
        "constant_speed_error": result.constant_error,
        "coefficient_se": result.coefficient_se,
        "folds": result.folds,
        "seed": result.seed,
        "subsequences": result.subsequences,
        "skipped_subsequences": skipped,
        "mean_speed_samples": result.mean_steps,
        "accel_5_95_percent": result.accel_range,
        "files": sources,
        "thresholds": thresholds_fit,
        "search": search,
        "learning_curve": result.learning,
        "regression": result.regression,
    });
    Ok((file, model))
}

/// Largest difference of arc-length fractions, fitted vs built-in, per grid and Δ: in the
/// calibrated spacing (the default) and in the literal one (Eq. 3-4 as printed).
pub fn spacing_difference(fitted: &SpeedModel) -> Vec<(String, f64, f64, f64)> {
    use crate::model::Spacing;
    let built = SpeedModel::default();
    let lit = |m: &SpeedModel| SpeedModel { spacing: Spacing::Literal, ..m.clone() };
    let (fitted_lit, built_lit) = (lit(fitted), lit(&built));
    let fitted = &SpeedModel { spacing: Spacing::Calibrated, ..fitted.clone() };
    let mut out = Vec::new();
    for (label, fps, secs) in [("12 fps, 0.5 s", 12.0, 0.5), ("24 fps, 0.5 s", 24.0, 0.5), ("24 fps, 1 s", 24.0, 1.0)] {
        let n = (fps * secs) as usize;
        let times: Vec<f64> = (0..=n).map(|k| k as f64 / fps).collect();
        for d in [-0.4, -0.2, 0.0, 0.2, 0.4] {
            if fitted.check_accel(d).is_err() || built.check_accel(d).is_err() {
                continue;
            }
            let diff = |a: &SpeedModel, b: &SpeedModel| {
                let (a, b) = (arc_fractions(a, &times, d), arc_fractions(b, &times, d));
                a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
            };
            out.push((label.to_string(), d, diff(fitted, &built), diff(&fitted_lit, &built_lit)));
        }
    }
    out
}

fn agree(v: &[Option<f64>; 3]) -> String {
    let f = |x: Option<f64>| x.map_or("-".into(), |x| format!("{:.1} %", 100.0 * x));
    format!("ease-in {}, even {}, ease-out {}", f(v[0]), f(v[1]), f(v[2]))
}

/// The text report.
pub fn text(result: &FitResult, model: &SpeedModel, files: usize, skipped: usize) -> String {
    let mut s = String::new();
    let chosen = &result.scores[result.chosen];
    let lowest = &result.scores[result.lowest];
    let _ = writeln!(
        s,
        "fit: {} subsequences ({:.1} speed samples each on average) from {files} file(s), {} skipped; {}-fold CV, seed {}",
        result.subsequences, result.mean_steps, skipped, result.folds, result.seed
    );
    let _ = writeln!(
        s,
        "Δ of the data: 5-95 % in [{:+.3}, {:+.3}] (the model is extrapolated beyond)",
        result.accel_range[0], result.accel_range[1]
    );
    let _ = writeln!(s, "constant speed (δ ≡ 1): error {:.4}", result.constant_error);
    let _ = writeln!(s, "coefficients  best test  best train  best structure");
    for (n, test, train, st) in by_count(&result.scores) {
        let _ = writeln!(s, "  {n:>11}  {test:>9.4}  {train:>10.4}  {}", st.name());
    }
    let _ = writeln!(
        s,
        "chosen (one-SE rule): {}: CV error {:.4} (SD {:.4} over subsequences, {:.4} over folds), train {:.4}",
        chosen.structure.name(),
        result.cv_error,
        result.cv_error_sd,
        chosen.fold_sd(),
        chosen.train
    );
    let _ = writeln!(
        s,
        "lowest CV error: {}: {:.4} (SE {:.4}: the rule's margin)",
        lowest.structure.name(),
        lowest.test,
        result.standard_error
    );
    for (c, row) in result.model.rows.iter().enumerate() {
        let terms: Vec<String> =
            row.iter().zip(&result.coefficient_se[c]).map(|(a, se)| format!("{a:+.3} ± {se:.3}")).collect();
        let _ = writeln!(s, "  d{}: {}   (SD {:.3})", c + 1, terms.join(", "), result.row_sd[c]);
    }
    let (lo, hi) = model.positive_range;
    let _ = writeln!(s, "positive-speed range: [{lo:.4}, {hi:.4}]{}", range_note(model.unbounded_sides()));
    match &result.thresholds {
        Some(t) => {
            let _ = writeln!(
                s,
                "thresholds ({} labelled): ease-in below {:+.3} (SD {:.3}), ease-out above {:+.3} (SD {:.3})",
                t.labelled, t.fit.ease_in_below, t.ease_in_sd, t.fit.ease_out_above, t.ease_out_sd
            );
            let _ = writeln!(s, "  agreement, cross-validated: {}", agree(&t.cv_agreement));
            let _ = writeln!(s, "  agreement of -0.10 / 0.11:  {}", agree(&t.built_in_agreement));
        }
        None => {
            let _ = writeln!(s, "thresholds: no labels, the built-in -0.10 / 0.11 kept");
        }
    }
    let _ = writeln!(s, "learning curve (chosen model): size  train   test");
    for p in &result.learning {
        let _ = writeln!(s, "  {:>30.0}  {:.4}  {:.4}", p.size, p.train, p.test);
    }
    let r = &result.regression;
    let _ = writeln!(
        s,
        "computed over actual speed (out of fold, {} samples): slope {:.3}, intercept {:+.3}, r {:.3}",
        r.samples, r.slope, r.intercept, r.r
    );
    let _ = writeln!(s, "spacing vs the built-in model (largest arc-length fraction difference):");
    let _ = writeln!(s, "  grid              Δ   calibrated  literal");
    for (grid, d, cal, lit) in spacing_difference(model) {
        let _ = writeln!(s, "  {grid:<14} {d:+.1}  {cal:>10.4}  {lit:>7.4}");
    }
    s
}

/// What the text report adds to a positive-speed range whose end is the search's cap.
fn range_note(unbounded: [bool; 2]) -> String {
    let bound = crate::model::coefficients::POSITIVE_SEARCH;
    match unbounded {
        [false, false] => String::new(),
        [true, true] => {
            format!("  (unbounded within the search range ±{bound}: the speed stays positive at every Δ searched)")
        }
        [true, false] => {
            format!("  (unbounded below within the search range: the speed stays positive down to -{bound})")
        }
        [false, true] => {
            format!("  (unbounded above within the search range: the speed stays positive up to +{bound})")
        }
    }
}

#[cfg(test)]
mod range_tests {
    use super::*;

    /// A table whose t̂ term hardly depends on Δ (δ = 1 + 0.1·Δ·t̂: zero only at |Δ| ≈ 8) keeps
    /// a positive speed to the search's cap on both sides: its range is reported as unbounded
    /// there, not as the range [-4, 4]; the built-in table's ends are zeros of the speed.
    #[test]
    fn a_degenerate_range_is_reported_as_unbounded() {
        let m = SpeedModel::from_json(r#"{"coefficients": [[1.0], [0.0, 0.1], [0.0], [0.0]]}"#).unwrap();
        assert_eq!(m.unbounded_sides(), [true, true]);
        assert!(m.positive_range.1 > 3.99 && m.positive_range.0 < -3.99, "{:?}", m.positive_range);
        assert!(range_note(m.unbounded_sides()).contains("unbounded within the search range ±4"));
        let built_in = SpeedModel::default();
        assert_eq!(built_in.unbounded_sides(), [false, false]);
        assert_eq!(range_note(built_in.unbounded_sides()), "");
    }
}
