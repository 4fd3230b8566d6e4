//! `ease-gltf fit`: parameter recovery on data drawn from the built-in table with the paper's
//! statistics, the command end to end on a CSV library (the model it writes works wherever a
//! model is read), and bad CSV input.

mod common;
use common::*;
use ease_gltf::fit::normalize::Normalized;
use ease_gltf::fit::search::Structure;
use ease_gltf::fit::synth::{paper_like, to_csv, PaperSpec};
use ease_gltf::fit::{fit_normalized, report, FitOptions};
use ease_gltf::model::polynomial::eval_poly;
use ease_gltf::SpeedModel;
use std::ffi::OsStr;
use std::path::Path;

/// 605 subsequences on twos, 0.55 s on average, noise SD 0.05 on each normalized speed: the
/// search picks the paper's structure, its CV error is the noise's mean absolute value (0.05 ·
/// √(2/π) = 0.040), and each coefficient polynomial d_c(Δ) lies within the paper's SD of the
/// built-in one over |Δ| ≤ 0.2 (d3, whose SD the text lost: within d2's). The coefficients
/// a_{c,i} themselves are not the table's within their SEs: the table is not a fixed point of
/// its own method (docs/MODEL.md, "Fitting a model"); the spacing they give is the built-in
/// one's to 0.005 of the length in the default (calibrated) spacing.
#[test]
fn the_paper_s_structure_is_recovered_from_its_table() {
    let built = SpeedModel::default();
    let data: Vec<Normalized> = paper_like(&built, &PaperSpec::default()).iter().filter_map(Normalized::of).collect();
    assert_eq!(data.len(), 605);
    let fit = fit_normalized(&data, &FitOptions::default()).unwrap();
    assert_eq!(fit.scores.len(), 775);
    assert_eq!(fit.model.structure, Structure::PAPER, "picked {}", fit.model.structure.name());
    let noise_mae = 0.05 * (2.0 / std::f64::consts::PI).sqrt();
    assert!((fit.cv_error - noise_mae).abs() < 0.1 * noise_mae, "CV error {} vs noise {noise_mae}", fit.cv_error);
    assert!(fit.constant_error > 2.0 * fit.cv_error);
    let sd = [0.04, 0.14, 0.14, 0.21];
    for (c, (row, sd)) in fit.model.rows.iter().zip(sd).enumerate() {
        for i in -20..=20 {
            let d = i as f64 / 100.0;
            let (got, want) = (eval_poly(row, d), built.d(c + 1, d));
            assert!((got - want).abs() < sd, "d{}({d}) = {got}, built-in {want}", c + 1);
        }
    }
    let (_, model) = report::model_file(&fit, &[], 0).unwrap();
    for (grid, d, calibrated, _) in report::spacing_difference(&model) {
        assert!(calibrated < 0.005, "{grid} Δ {d}: {calibrated}");
    }
    // labels: the category of the measured Δ seen with noise 0.05
    let t = fit.thresholds.as_ref().expect("labelled data fit thresholds");
    assert_eq!(t.labelled, 605);
    assert!((t.fit.ease_in_below - -0.10).abs() < 0.03 && (t.fit.ease_out_above - 0.11).abs() < 0.03, "{t:?}");
    assert!(t.ease_in_sd < 0.02 && t.ease_out_sd < 0.02);
    assert!(t.cv_agreement.iter().all(|a| a.unwrap() > 0.75), "{t:?}");
    // the model predicts speeds it has not seen: computed over actual with a slope near 1
    assert!(fit.regression.slope > 0.8 && fit.regression.slope < 1.0 && fit.regression.r > 0.9, "{:?}", fit.regression);
    // more data helps, then stops helping
    let (first, last) = (fit.learning[0], fit.learning[fit.learning.len() - 1]);
    assert!(first.test > last.test && last.test - last.train < 0.002, "{:?}", fit.learning);
}

/// Without noise in the labels, the thresholds separate the categories: every label agrees.
#[test]
fn thresholds_from_exact_labels_agree_everywhere() {
    let spec = PaperSpec { label_noise: 0.0, subsequences: 200, ..PaperSpec::default() };
    let data: Vec<Normalized> = paper_like(&SpeedModel::default(), &spec).iter().filter_map(Normalized::of).collect();
    let fit = fit_normalized(&data, &FitOptions::default()).unwrap();
    let t = fit.thresholds.unwrap();
    assert_eq!(t.fit.agreement, [Some(1.0), Some(1.0), Some(1.0)]);
    assert!((t.fit.ease_in_below - -0.10).abs() < 0.02 && (t.fit.ease_out_above - 0.11).abs() < 0.02, "{t:?}");
}

fn library(dir: &Path, spec: &PaperSpec) {
    for (i, text) in to_csv(&paper_like(&SpeedModel::default(), spec), 5).iter().enumerate() {
        std::fs::write(dir.join(format!("t{i:03}.csv")), text).unwrap();
    }
}

fn fit_cmd(args: &[&OsStr]) -> std::process::Output {
    let mut all: Vec<&OsStr> = vec!["fit".as_ref()];
    all.extend_from_slice(args);
    run(&all)
}

/// The command on a CSV folder: deterministic, the model loads in `model`, eases a file, drives
/// `analyze`; the figures are written.
#[test]
fn fit_writes_a_model_every_command_reads() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    library(&data, &PaperSpec { subsequences: 150, ..PaperSpec::default() });
    let (a, b) = (dir.path().join("a.json"), dir.path().join("b.json"));
    let out = fit_cmd(&[data.as_os_str(), "-o".as_ref(), a.as_os_str(), "--figures".as_ref(), dir.path().as_os_str()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("150 subsequences") && text.contains("chosen (one-SE rule)"), "{text}");
    let glob = format!("{}/*.csv", data.display());
    let out = fit_cmd(&[glob.as_ref(), "-o".as_ref(), b.as_os_str(), "-q".as_ref()]);
    assert!(out.status.success() && out.stdout.is_empty());
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "same data, same seed: same file");

    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&a).unwrap()).unwrap();
    assert_eq!(json["fit"]["subsequences"], 150);
    assert_eq!(json["fit"]["search"].as_array().unwrap().len(), 19, "2..20 coefficients");
    let model = SpeedModel::read(&a).unwrap().0;
    let rows: Vec<Vec<f64>> = serde_json::from_value(json["coefficients"].clone()).unwrap();
    assert_eq!(model.coefficients.to_vec(), rows);
    for svg in ["search.svg", "learning.svg", "regression.svg"] {
        let s = std::fs::read_to_string(dir.path().join(svg)).unwrap();
        assert!(s.starts_with("<svg") && s.contains("class=\"series-"), "{svg}");
    }
    assert!(std::fs::read_to_string(dir.path().join("search.svg")).unwrap().contains("class=\"chosen\""));

    let out = run(&["model".as_ref(), "--json".as_ref(), "--model".as_ref(), a.as_os_str()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let eased = dir.path().join("ball.glb");
    let report = ease(&fixture("bouncing_ball.glb"), &eased, &["--model", a.to_str().unwrap(), "--accel", "0.2"]);
    assert!(report["channels"].as_array().is_some_and(|c| !c.is_empty()));
    let out = run(&["analyze".as_ref(), eased.as_os_str(), "--model".as_ref(), a.as_os_str(), "--json".as_ref()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// A glTF library: the fixtures' channels cut at their keys.
#[test]
fn fit_reads_gltf_channels() {
    let dir = tempfile::tempdir().unwrap();
    let out_file = dir.path().join("m.json");
    let out = fit_cmd(&[repo().join("tests/corpus").as_os_str(), "-o".as_ref(), out_file.as_os_str(), "-q".as_ref()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&out_file).unwrap()).unwrap();
    assert!(json["fit"]["subsequences"].as_u64().unwrap() >= 20);
    assert!(SpeedModel::read(&out_file).is_ok());
}

/// Bad CSVs: one line naming the file and the row, exit 1, nothing written.
#[test]
fn bad_csv_is_one_line_naming_file_and_row() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("few.csv", "t,x,y,key\n0,0,0,1\n0.1,1,0,0\n", "few.csv: 2 samples: a trajectory needs at least 3"),
        ("order.csv", "t,x,y,key\n0,0,0,1\n0.2,1,0,0\n0.1,2,0,1\n", "order.csv: row 4: time 0.1 is not after"),
        ("nan.csv", "t,x,y,key\n0,0,0,1\n0.1,1,nan,0\n0.2,2,0,1\n", "nan.csv: row 3: y is nan, not a finite number"),
        ("nokeys.csv", "t,x,y\n0,0,0\n0.1,1,0\n0.2,2,0\n", "nokeys.csv: no key-frame marks"),
    ];
    let model = dir.path().join("m.json");
    for (name, text, want) in cases {
        let f = dir.path().join(name);
        std::fs::write(&f, text).unwrap();
        let out = fit_cmd(&[f.as_os_str(), "-o".as_ref(), model.as_os_str()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with("error: ") && err.contains(want), "{name}: {err}");
        assert!(!model.exists());
    }
    let out = fit_cmd(&[dir.path().join("missing").as_os_str(), "-o".as_ref(), model.as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    // -o naming one of the data files: refused, the file kept
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    library(&data, &PaperSpec { subsequences: 30, ..PaperSpec::default() });
    let victim = data.join("t000.csv");
    let before = std::fs::read(&victim).unwrap();
    let out = fit_cmd(&[data.as_os_str(), "-o".as_ref(), victim.as_os_str()]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("one of the data files"));
    assert_eq!(std::fs::read(&victim).unwrap(), before);
}
