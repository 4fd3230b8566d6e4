//! Key poses survive easing: a world-space driver's key-frames are chosen among its channels' key
//! times (not its dense polyline's samples), and every output records the key-frames it was
//! eased with, so analysing or easing an eased file again starts from the same key poses.

mod common;

use common::*;
use serde_json::Value;
use std::path::Path;

/// Per time warp of the report: (its subsequences, the shortest one in frames).
fn warp_subsequences(report: &Value) -> Vec<(usize, f64)> {
    let warps = report["warps"].as_array().expect("warps");
    warps
        .iter()
        .map(|w| {
            let subs = w["subsequences"].as_array().unwrap();
            let shortest = subs.iter().map(|s| s["frames"].as_f64().unwrap()).fold(f64::INFINITY, f64::min);
            (subs.len(), shortest)
        })
        .collect()
}

#[test]
fn a_world_space_driver_gets_key_poses_not_pieces_of_frames() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // the Fox's hips and CesiumMan's right hand, moved by their ancestors' rotations; before,
    // their 4-per-frame polyline samples were taken for baked keys (373 pieces of 0.2 frames)
    for (file, driver) in [("Fox.glb", "b_Hip_01"), ("CesiumMan.glb", "Skeleton_arm_joint_R__3_")] {
        let out = dir.join(file);
        let report = ease(&corpus_dir().join(file), &out, &["--driver", driver, "--space", "world", "--accel", "0.2"]);
        let warps = warp_subsequences(&report);
        assert!(!warps.is_empty(), "{file}: no time warp");
        for (n, shortest) in warps {
            assert!((1..=40).contains(&n), "{file} / {driver}: {n} subsequences");
            assert!(shortest >= 1.0 - 1e-4, "{file} / {driver}: a subsequence of {shortest} frames");
        }
        assert_valid(&[out]);
    }
}

/// A node's output translation as (time, position) pairs.
fn track(path: &Path) -> Vec<(f32, [f32; 3])> {
    let (times, values, _) = read_translation(path, 0, 0);
    times.into_iter().zip(values).collect()
}

#[test]
fn easing_an_eased_file_again_is_easing_the_original() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // hand-keyed LINEAR paths with a bend: the key-frames are the input's keys
    for fixture_name in ["bent_linear.gltf", "bouncing_ball.glb"] {
        let original = fixture(fixture_name);
        let once = dir.join(format!("once_{fixture_name}.glb"));
        let first = ease(&original, &once, &["--accel", "0.3"]);
        let twice = dir.join(format!("twice_{fixture_name}.glb"));
        let second = ease(&once, &twice, &["--accel", "-0.2"]);
        let direct = dir.join(format!("direct_{fixture_name}.glb"));
        let reference = ease(&original, &direct, &["--accel", "-0.2"]);
        // the same key-frames as the original's, read from the record
        let subs = |r: &Value| r["channels"][0]["subsequences"].as_array().unwrap().len();
        assert_eq!(subs(&second), subs(&reference), "{fixture_name}: {second}");
        assert_eq!(subs(&first), subs(&reference));
        let (a, b) = (track(&twice), track(&direct));
        assert_eq!(a.len(), b.len(), "{fixture_name}: output times");
        let extent = b.iter().map(|(_, p)| dist([0.0; 3], p.map(f64::from))).fold(0.0, f64::max).max(1.0);
        for ((ta, pa), (tb, pb)) in a.iter().zip(&b) {
            assert_eq!(ta, tb, "{fixture_name}: times");
            let d = dist(pa.map(f64::from), pb.map(f64::from));
            assert!(d <= 4.0 * f32::EPSILON as f64 * extent, "{fixture_name}: at {ta} s the positions are {d} apart");
        }
    }
}

#[test]
fn analysis_of_an_output_finds_the_key_frames_it_was_eased_with() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let original = fixture("bouncing_ball.glb");
    let out = dir.join("ball.glb");
    ease(&original, &out, &["--accel", "0.3"]);
    let analysis = |p: &Path| -> Value {
        let o = run(&["analyze".as_ref(), p.as_os_str(), "--json".as_ref()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let (before, after) = (analysis(&original), analysis(&out));
    let keys = |a: &Value| a["channels"][0]["key_frames"].clone();
    assert_eq!(after["channels"][0]["keys_from"], "recorded");
    let (k0, k1) = (keys(&before), keys(&after));
    let (k0, k1) = (k0.as_array().unwrap(), k1.as_array().unwrap());
    assert_eq!(k0.len(), k1.len(), "the eased ball has its 6 subsequences, not 12");
    for (a, b) in k0.iter().zip(k1) {
        assert!((a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-6);
    }
}

#[test]
fn a_broken_record_in_the_input_is_ignored_not_trusted() {
    // the record is the file's: times out of order (an edit, a hostile file) must neither
    // panic nor be used; the channel's key-frames are then its input keys, as with no record
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let once = dir.join("once.gltf");
    ease(&fixture("bent_linear.gltf"), &once, &["--accel", "0.3"]);
    let mut json: Value = serde_json::from_slice(&std::fs::read(&once).unwrap()).unwrap();
    let record = &mut json["asset"]["extras"]["ease-gltf"]["key_frames"];
    for group in record.as_array_mut().expect("the output records its key-frames") {
        group["times"] = serde_json::json!([0.0, 1.5, 0.7, 1.0, 1e308, -3.0]);
    }
    let broken = dir.join("broken.gltf");
    std::fs::write(&broken, serde_json::to_vec(&json).unwrap()).unwrap();
    let out = dir.join("out.glb");
    let report = ease(&broken, &out, &["--accel", "0.2"]);
    let o = run(&["analyze".as_ref(), broken.as_os_str(), "--json".as_ref()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let analysis: Value = serde_json::from_slice(&o.stdout).unwrap();
    for c in analysis["channels"].as_array().unwrap() {
        assert_ne!(c["keys_from"], "recorded", "{c}");
    }
    assert!(!report["channels"].as_array().unwrap().is_empty());
    assert_valid(&[out]);
}

/// `asset.extras["ease-gltf"].key_frames` as (animation, node) → times.
fn recorded_key_frames(gltf: &Path) -> std::collections::BTreeMap<(u64, u64), Vec<f64>> {
    let j: Value = serde_json::from_slice(&std::fs::read(gltf).unwrap()).unwrap();
    let mut out = std::collections::BTreeMap::new();
    for g in j["asset"]["extras"]["ease-gltf"]["key_frames"].as_array().expect("a record") {
        let times: Vec<f64> = g["times"].as_array().unwrap().iter().map(|t| t.as_f64().unwrap()).collect();
        for p in g["nodes"].as_array().unwrap() {
            out.insert((p[0].as_u64().unwrap(), p[1].as_u64().unwrap()), times.clone());
        }
    }
    out
}

/// A run that eases one animation keeps what an earlier run recorded for the others: easing a
/// file's two animations one run each records the key-frames of both, those of the first as
/// the first run wrote them.
#[test]
fn a_run_on_one_animation_keeps_the_record_of_the_others() {
    let tmp = tempfile::tempdir().unwrap();
    let (first, second) = (tmp.path().join("first.gltf"), tmp.path().join("second.gltf"));
    ease(&fixture("two_animations.glb"), &first, &["--animation", "0", "--accel", "0.2"]);
    ease(&first, &second, &["--animation", "1", "--accel", "-0.2"]);
    let (once, twice) = (recorded_key_frames(&first), recorded_key_frames(&second));
    assert!(!once.is_empty() && once.keys().all(|(a, _)| *a == 0), "{once:?}");
    assert!(twice.keys().any(|(a, _)| *a == 1), "the second run's own: {twice:?}");
    for (pair, times) in &once {
        assert_eq!(twice.get(pair), Some(times), "{pair:?} kept");
    }
}
