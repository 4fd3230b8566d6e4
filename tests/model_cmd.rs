//! End-to-end tests of `ease-gltf model`: what it prints is what the library computes (the
//! Blender add-on takes its slider range and category thresholds from it).

mod common;
use common::*;
use ease_gltf::SpeedModel;
use serde_json::Value;
use std::ffi::OsStr;

fn model_json(extra: &[&OsStr]) -> Value {
    let mut args: Vec<&OsStr> = vec!["model".as_ref(), "--json".as_ref()];
    args.extend_from_slice(extra);
    let out = run(&args);
    assert!(out.status.success(), "ease-gltf model failed: {}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stderr.is_empty(), "nothing on stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("model --json prints one JSON document")
}

fn pair(v: &Value) -> (f64, f64) {
    let a = v.as_array().expect("a [lo, hi] pair");
    assert_eq!(a.len(), 2);
    (a[0].as_f64().unwrap(), a[1].as_f64().unwrap())
}

/// The JSON's fields against the library's model: every number exactly (serde_json prints f64
/// so that it reads back to the same value).
fn assert_is(json: &Value, model: &SpeedModel) {
    assert_eq!(pair(&json["positive_range"]), model.positive_range);
    assert_eq!(pair(&json["accepted_range"]), model.printed_range());
    assert_eq!(json["thresholds"]["ease_in_below"].as_f64(), Some(model.thresholds.ease_in_below));
    assert_eq!(json["thresholds"]["ease_out_above"].as_f64(), Some(model.thresholds.ease_out_above));
    let rows: Vec<Vec<f64>> = serde_json::from_value(json["coefficients"].clone()).unwrap();
    assert_eq!(rows, model.coefficients.to_vec());
    assert_eq!(json["name"].as_str(), Some(model.name.as_str()));
}

#[test]
fn built_in_model_is_the_librarys() {
    let json = model_json(&[]);
    let model = SpeedModel::default();
    assert_is(&json, &model);
    assert_eq!(json["tool"], "ease-gltf");
    assert_eq!(json["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(json["origin"], "built-in");
    assert!(json["file"].is_null());
    // the exact bounds, not MODEL.md's rounded ones, and the range --accel accepts
    let (lo, hi) = pair(&json["positive_range"]);
    assert!((lo - -0.682386).abs() < 1e-6 && (hi - 0.693564).abs() < 1e-6, "{lo} {hi}");
    assert_eq!(pair(&json["accepted_range"]), (-0.682, 0.693));
}

#[test]
fn model_file_is_reported_as_loaded() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("linear.json");
    let text = r#"{"name": "linear", "coefficients": [[1.0], [0.0, 1.0], [0.0], [0.0]],
                   "thresholds": {"ease_in_below": -0.2, "ease_out_above": 0.3}}"#;
    std::fs::write(&path, text).unwrap();
    let json = model_json(&["--model".as_ref(), path.as_os_str()]);
    let model = SpeedModel::from_json(text).unwrap();
    assert_is(&json, &model);
    assert_ne!(model.positive_range, SpeedModel::default().positive_range, "the file's range, not the built-in one");
    assert_eq!(json["origin"], "file");
    assert_eq!(json["file"].as_str(), Some(path.to_str().unwrap()));
}

#[test]
fn bad_model_file_is_one_line_and_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\"coefficients\": [1]}").unwrap();
    let missing = dir.path().join("missing.json");
    for path in [&bad, &missing] {
        let out = run(&["model".as_ref(), "--json".as_ref(), "--model".as_ref(), path.as_os_str()]);
        // as every other subcommand gives for a bad --model (tests/cli.rs: model_file_is_used)
        assert_eq!(out.status.code(), Some(2), "{}", path.display());
        assert!(out.stdout.is_empty(), "no partial output");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with(&format!("error: {}: ", path.display())), "{err}");
    }
}

#[test]
fn text_output_shows_the_ranges() {
    let out = run(&["model".as_ref()]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let (lo, hi) = SpeedModel::default().positive_range;
    assert!(text.contains(&format!("[{lo}, {hi}]")), "{text}");
    assert!(text.contains("--accel accepts: [-0.682, 0.693]"), "{text}");
}
