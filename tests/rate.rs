//! The output's frame rate: by default the input's when it is sampled uniformly (a DCC export
//! samples every frame at its scene rate), else 24; `--fps N` overrides; the report says which
//! rate was used and why.

mod common;

use common::*;
use std::path::{Path, PathBuf};

/// Writes a baked .gltf (+ .bin) whose one node moves along a bent line, one key every 1/`fps` s
/// for `frames` frames (times as a DCC writes them: frame / fps in f32).
fn baked_file(dir: &Path, name: &str, fps: f64, frames: usize) -> PathBuf {
    let times: Vec<f32> = (0..=frames).map(|k| (k as f64 / fps) as f32).collect();
    let mut bin = Vec::new();
    for t in &times {
        bin.extend_from_slice(&t.to_le_bytes());
    }
    let n = times.len();
    for k in 0..n {
        let u = k as f64 / frames as f64;
        // ease in and out along an L: a path with a corner, speed varying
        let s = 3.0 * u * u - 2.0 * u * u * u;
        let p = if s < 0.5 { [4.0 * s, 0.0, 0.0] } else { [2.0, 4.0 * (s - 0.5), 0.0] };
        for c in p {
            bin.extend_from_slice(&(c as f32).to_le_bytes());
        }
    }
    let bin_name = format!("{name}.bin");
    std::fs::write(dir.join(&bin_name), &bin).unwrap();
    let t_max = *times.last().unwrap();
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "Ball"}],
        "buffers": [{"uri": bin_name, "byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 4 * n},
            {"buffer": 0, "byteOffset": 4 * n, "byteLength": 12 * n}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "SCALAR", "min": [0.0], "max": [t_max]},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3",
             "min": [0.0, 0.0, 0.0], "max": [2.0, 2.0, 0.0]}
        ],
        "animations": [{"samplers": [{"input": 0, "output": 1, "interpolation": "LINEAR"}],
                        "channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}]}]
    });
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap()).unwrap();
    path
}

/// The output's key times as frames of `fps`: every one on a frame (to f32 rounding).
fn frames_of(out: &Path, fps: f64) -> Vec<f64> {
    let (times, _, _) = read_translation(out, 0, 0);
    let frames: Vec<f64> = times.iter().map(|&t| t as f64 * fps).collect();
    for f in &frames {
        assert!((f - f.round()).abs() < 1e-3, "{}: time {} is not on a frame of {fps} fps", out.display(), f / fps);
    }
    frames
}

#[test]
fn a_uniformly_sampled_input_keeps_its_rate() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    for fps in [24.0, 25.0, 30.0, 60.0] {
        let input = baked_file(dir, &format!("ball{fps}"), fps, (2.0 * fps) as usize);
        let out = dir.join(format!("ball{fps}_out.glb"));
        let report = ease(&input, &out, &["--accel", "0.3"]);
        assert_eq!(report["fps"].as_f64(), Some(fps), "{report}");
        assert_eq!(report["fps_from"], "input", "{report}");
        let frames = frames_of(&out, fps);
        assert_eq!(frames.len(), (2.0 * fps) as usize + 1, "one key per frame at the input's rate");
        assert_valid(&[out]);
    }
}

#[test]
fn fps_overrides_and_an_unevenly_keyed_input_gets_24() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let input = baked_file(dir, "ball30", 30.0, 60);
    let out = dir.join("ball30_at_24.glb");
    // key-frames at the ends only: every output time is a frame of the rate asked for
    let report = ease(&input, &out, &["--accel", "0.3", "--fps", "24", "--keys", "0,2"]);
    assert_eq!((report["fps"].as_f64(), report["fps_from"].as_str()), (Some(24.0), Some("--fps")));
    assert_eq!(frames_of(&out, 24.0).len(), 49);
    // a hand-keyed input (keys 0.5 s and more apart): the default rate
    let hand = fixture("bouncing_ball.glb");
    let out = dir.join("ball_default.glb");
    let report = ease(&hand, &out, &["--accel", "0.2"]);
    assert_eq!((report["fps"].as_f64(), report["fps_from"].as_str()), (Some(24.0), Some("default")), "{report}");
}

/// `analyze`, `chart` and `plot` take the frame rate by the easing's rule: a baked file at 30 or
/// 60 fps is counted in its own frames (the subsequences' frames add up to its span × its rate,
/// as the easing report's do), the chart records that rate, the plot's spacing chart labels its
/// frames; `--fps` still overrides (and a file keyed by hand gets 24, as for easing).
#[test]
fn analysis_counts_frames_at_the_rate_easing_uses() {
    let dir = tempfile::tempdir().unwrap();
    let json = |args: &[&str]| -> serde_json::Value {
        let a: Vec<&std::ffi::OsStr> = args.iter().map(std::ffi::OsStr::new).collect();
        let o = run(&a);
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let frames = |j: &serde_json::Value| -> f64 {
        j["channels"][0]["subsequences"].as_array().unwrap().iter().map(|q| q["frames"].as_f64().unwrap()).sum()
    };
    for fps in [30.0, 60.0] {
        let input = baked_file(dir.path(), &format!("ball{fps}"), fps, 2 * fps as usize);
        let i = input.to_str().unwrap();
        let report = ease(&input, &dir.path().join("out.glb"), &[]);
        assert_eq!((report["fps"].as_f64(), report["fps_from"].as_str()), (Some(fps), Some("input")));
        let a = json(&["analyze", i, "--json"]);
        assert_eq!((a["fps"].as_f64(), a["fps_from"].as_str()), (Some(fps), Some("input")), "{fps}");
        assert!((frames(&a) - 2.0 * fps).abs() < 1e-3, "{fps}: {}", frames(&a));
        let given = json(&["analyze", i, "--json", "--fps", "24"]);
        assert_eq!((given["fps"].as_f64(), given["fps_from"].as_str()), (Some(24.0), Some("--fps")));
        assert!((frames(&given) - 48.0).abs() < 1e-3, "{}", frames(&given));
        let analysis = String::from_utf8(run(&["analyze".as_ref(), input.as_os_str()]).stdout).unwrap();
        assert!(analysis.contains(&format!("({fps} fps as the input,")), "{analysis}");
        let chart = json(&["chart", i]);
        assert_eq!(chart["fps"].as_f64(), Some(fps), "{chart}");
        let svg = dir.path().join("plot.svg");
        let o = run(&[
            "plot".as_ref(),
            input.as_os_str(),
            "--node".as_ref(),
            "Ball".as_ref(),
            "-o".as_ref(),
            svg.as_os_str(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let svg = std::fs::read_to_string(&svg).unwrap();
        let labelled: f64 = svg
            .lines()
            .filter(|l| l.contains("class=\"chart-label\""))
            .map(|l| l.split("F ").nth(1).unwrap().split_whitespace().next().unwrap().parse::<f64>().unwrap())
            .sum();
        assert!((labelled - 2.0 * fps).abs() < 0.5, "{fps}: {labelled}");
    }
    // keyed by hand: 24, as easing
    let j = json(&["analyze", fixture("bouncing_ball.glb").to_str().unwrap(), "--json"]);
    assert_eq!((j["fps"].as_f64(), j["fps_from"].as_str()), (Some(24.0), Some("default")));
}

/// The `--json` output of an analysis command (panics on failure).
fn analysis_json(args: &[&std::ffi::OsStr]) -> serde_json::Value {
    let o = run(args);
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn analyze(file: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["analyze".as_ref(), file.as_os_str(), "--json".as_ref()];
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    analysis_json(&args)
}

fn rate_of(j: &serde_json::Value) -> (Option<f64>, Option<&str>) {
    (j["fps"].as_f64(), j["fps_from"].as_str())
}

/// Whether every key time of `out`'s translation sits on a frame of `fps` (to 1/1000 frame).
fn on_grid(out: &Path, fps: f64) -> bool {
    let (times, _, _) = read_translation(out, 0, 0);
    times.iter().all(|&t| {
        let f = t as f64 * fps;
        (f - f.round()).abs() <= 1e-3
    })
}

fn gltf_json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// An output whose key-frames fall between its frames (24 fps key-frames in a 30 or 60 fps
/// output, `--keys` times off the frames) sits on no grid of its rate: it records the rate in
/// its samplers and is analyzed and eased again at it (before, 24 "default", and 24 fps
/// key-frames in a 60 fps output read as 120).
#[test]
fn an_output_with_key_frames_between_frames_is_read_at_its_recorded_rate() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // 2 s baked at 24 fps, its key-frames found at 24 fps frames (0.125 s, 0.708 s...)
    let input = fixture("baked.glb");
    for (fps, keys) in [(30.0, "auto"), (60.0, "auto"), (25.0, "0,0.77,2"), (24.0, "0,1.01,2")] {
        let out = dir.join(format!("out{fps}.gltf"));
        let fps_arg = fps.to_string();
        let report = ease(&input, &out, &["--accel", "0.3", "--fps", &fps_arg, "--keys", keys]);
        let key_frames = |r: &serde_json::Value| -> Vec<f64> {
            let subs = r["channels"][0]["subsequences"].as_array().unwrap();
            let mut k: Vec<f64> = subs.iter().map(|q| q["start"].as_f64().unwrap()).collect();
            k.push(subs.last().unwrap()["end"].as_f64().unwrap());
            k
        };
        let key_times = key_frames(&report);
        assert!(!on_grid(&out, fps), "{fps} {keys}: the case needs key-frames between frames");
        let sampler = &gltf_json(&out)["animations"][0]["samplers"][0];
        assert_eq!(sampler["extras"]["ease-gltf"]["fps"].as_f64(), Some(fps), "{sampler}");
        // analyzed at the recorded rate: its subsequences' frames add up to its span × fps
        let a = analyze(&out, &[]);
        assert_eq!(rate_of(&a), (Some(fps), Some("recorded")), "{fps} {keys}");
        let frames: f64 =
            a["channels"][0]["subsequences"].as_array().unwrap().iter().map(|q| q["frames"].as_f64().unwrap()).sum();
        assert!((frames - 2.0 * fps).abs() < 1e-3, "{fps}: {frames}");
        let text = String::from_utf8(run(&["analyze".as_ref(), out.as_os_str()]).stdout).unwrap();
        assert!(text.contains(&format!("({fps} fps as recorded in the input,")), "{text}");
        let chart = analysis_json(&["chart".as_ref(), out.as_os_str()]);
        assert_eq!(chart["fps"].as_f64(), Some(fps), "{chart}");
        // --fps still wins
        assert_eq!(rate_of(&analyze(&out, &["--fps", "12"])), (Some(12.0), Some("--fps")));
        // eased again: at the same rate, on its frames plus the same key-frame times
        let again = dir.join(format!("again{fps}.glb"));
        let report = ease(&out, &again, &["--accel", "-0.2"]);
        assert_eq!(rate_of(&report), (Some(fps), Some("recorded")), "{report}");
        assert_eq!(key_frames(&report), key_times, "the recorded key-frames");
        let (times, _, _) = read_translation(&again, 0, 0);
        for t in times {
            let f = t as f64 * fps;
            let is_key = key_times.iter().any(|k| (k - t as f64).abs() < 1e-6);
            assert!(is_key || (f - f.round()).abs() < 1e-3, "{fps}: {t} is neither a frame nor a key-frame");
        }
        assert_valid(&[out, again]);
    }
}

/// The record merges into the sampler's extras (every other extra kept, the record's other
/// members too); extras that are not an object are left as they are (no record: the rate is
/// detected); a record that is not a rate, or whose frames hold fewer than two thirds of the
/// keys (a stale one), is ignored.
#[test]
fn the_recorded_rate_merges_into_extras_and_is_read_as_input() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let input = baked_file(dir, "ball24", 24.0, 48);
    let with_extras = |name: &str, extras: serde_json::Value| -> PathBuf {
        let mut j = gltf_json(&input);
        j["animations"][0]["samplers"][0]["extras"] = extras;
        let path = dir.join(format!("{name}.gltf"));
        std::fs::write(&path, serde_json::to_string(&j).unwrap()).unwrap();
        path
    };
    let theirs = with_extras("theirs", serde_json::json!({"take": 3, "ease-gltf": {"note": "x", "fps": 12}}));
    // a stale record does not decide: the keys sit on 24 fps frames, about half on 12 fps's
    assert_eq!(rate_of(&analyze(&theirs, &[])), (Some(24.0), Some("input")), "a stale record (12)");
    let stale = with_extras("stale", serde_json::json!({"ease-gltf": {"fps": 30}}));
    assert_eq!(rate_of(&analyze(&stale, &[])), (Some(24.0), Some("input")), "a stale record (30)");
    let out = dir.join("merged.gltf");
    let before = std::fs::read(&theirs).unwrap();
    ease(&theirs, &out, &["--fps", "30", "--accel", "0.3"]);
    let extras = &gltf_json(&out)["animations"][0]["samplers"][0]["extras"];
    assert_eq!(extras, &serde_json::json!({"take": 3, "ease-gltf": {"note": "x", "fps": 30.0}}));
    assert_eq!(std::fs::read(&theirs).unwrap(), before, "the input is not modified");
    // extras that are not an object: kept as they are, the rate detected (a key-frame between
    // frames: none)
    let text = with_extras("text", serde_json::json!("take 3"));
    let out = dir.join("text_out.gltf");
    ease(&text, &out, &["--fps", "30", "--accel", "0.3", "--keys", "0,0.77,2"]);
    assert_eq!(gltf_json(&out)["animations"][0]["samplers"][0]["extras"], "take 3");
    assert_eq!(rate_of(&analyze(&out, &[])), (Some(24.0), Some("default")));
    // records that are no rate --fps accepts: ignored, the rate detected from the keys
    for bad in [serde_json::json!(-30), serde_json::json!("30"), serde_json::json!(1e9), serde_json::json!(null)] {
        let file = with_extras("bad", serde_json::json!({"ease-gltf": {"fps": bad}}));
        assert_eq!(rate_of(&analyze(&file, &[])), (Some(24.0), Some("input")), "{bad}");
    }
}
