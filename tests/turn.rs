//! Easing what turns (issue 19): a node animated by rotation, scale or morph weights alone is
//! eased along its own path (`--path auto`). Outputs are read back with the `gltf` crate and
//! checked against the input's keys with formulas written again here (glam's quaternions).

mod common;
use common::*;
use glam::{DQuat, DVec3};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// A glTF with one node per channel (LINEAR, keys at `times`): node 0 rotation, node 1 scale,
/// node 2 morph weights (2 targets), node 3 a CUBICSPLINE rotation; a data-URI buffer.
fn write_asset(dir: &Path, times: &[f32], rotations: &[DQuat], scales: &[[f32; 3]], weights: &[[f32; 2]]) -> PathBuf {
    let mut bytes: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut push = |data: &[f32], ty: &str, count: usize, bounds: Option<(Value, Value)>| {
        let offset = bytes.len();
        for v in data {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4}));
        let mut acc = json!({"bufferView": views.len() - 1, "componentType": 5126, "count": count, "type": ty});
        if let Some((lo, hi)) = bounds {
            acc["min"] = lo;
            acc["max"] = hi;
        }
        accessors.push(acc);
        accessors.len() - 1
    };
    let n = times.len();
    let t = push(times, "SCALAR", n, Some((json!([times[0]]), json!([times[n - 1]]))));
    let rot: Vec<f32> = rotations.iter().flat_map(|q| [q.x as f32, q.y as f32, q.z as f32, q.w as f32]).collect();
    let r = push(&rot, "VEC4", n, None);
    let sc: Vec<f32> = scales.iter().flatten().cloned().collect();
    let s = push(&sc, "VEC3", n, None);
    let wt: Vec<f32> = weights.iter().flatten().cloned().collect();
    let w = push(&wt, "SCALAR", 2 * n, None);
    // the cubic: zero tangents around each key rotation
    let cubic: Vec<f32> = rot.chunks(4).flat_map(|q| [[0.0; 4], [q[0], q[1], q[2], q[3]], [0.0; 4]].concat()).collect();
    let c = push(&cubic, "VEC4", 3 * n, None);
    // a morph target mesh (one triangle, two targets) for the weights node
    let b = |lo: [f64; 3], hi: [f64; 3]| Some((json!(lo), json!(hi)));
    let pos = push(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3", 3, b([0.0; 3], [1.0, 1.0, 0.0]));
    let d1 = push(&[0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "VEC3", 3, b([0.0; 3], [0.0, 0.0, 0.5]));
    let d2 = push(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0], "VEC3", 3, b([0.0; 3], [0.0, 0.0, 0.5]));
    use base64::Engine;
    let uri =
        format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&bytes));
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3]}],
        "nodes": [{"name": "Door"}, {"name": "Blink"}, {"name": "Face", "mesh": 0}, {"name": "Pan"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos}, "targets": [{"POSITION": d1}, {"POSITION": d2}]}],
                    "weights": [0.0, 0.0]}],
        "buffers": [{"byteLength": bytes.len(), "uri": uri}],
        "bufferViews": views,
        "accessors": accessors,
        "animations": [{"name": "turns",
            "samplers": [{"input": t, "output": r}, {"input": t, "output": s}, {"input": t, "output": w},
                         {"input": t, "output": c, "interpolation": "CUBICSPLINE"}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}},
                         {"sampler": 1, "target": {"node": 1, "path": "scale"}},
                         {"sampler": 2, "target": {"node": 2, "path": "weights"}},
                         {"sampler": 3, "target": {"node": 3, "path": "rotation"}}]}]
    });
    let path = dir.join("turns.gltf");
    std::fs::write(&path, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
    path
}

/// The rotation angle between two rotations (q and -q the same).
fn angle(a: DQuat, b: DQuat) -> f64 {
    let (a, b) = (a.normalize(), b.normalize());
    let b = if a.dot(b) < 0.0 { -b } else { b };
    4.0 * (a - b).length().atan2((a + b).length())
}

/// A node's channel read back with the gltf crate: times and flat values.
fn read_channel(path: &Path, node: usize) -> (Vec<f64>, Vec<f64>, gltf::animation::Interpolation) {
    use gltf::animation::util::ReadOutputs;
    let (doc, buffers, _) = gltf::import(path).unwrap();
    let a = doc.animations().next().unwrap();
    let ch = a.channels().find(|c| c.target().node().index() == node).unwrap();
    let r = ch.reader(|b| Some(&buffers[b.index()]));
    let times = r.read_inputs().unwrap().map(|t| t as f64).collect();
    let values = match r.read_outputs().unwrap() {
        ReadOutputs::Rotations(v) => v.into_f32().flatten().map(|x| x as f64).collect(),
        ReadOutputs::Scales(v) => v.flatten().map(|x| x as f64).collect(),
        ReadOutputs::MorphTargetWeights(v) => v.into_f32().map(|x| x as f64).collect(),
        ReadOutputs::Translations(v) => v.flatten().map(|x| x as f64).collect(),
    };
    (times, values, ch.sampler().interpolation())
}

fn door_keys() -> (Vec<f32>, Vec<DQuat>) {
    // closed, open 100° about a tilted axis, swung back past closed, turned about another axis
    let axis = DVec3::new(0.1, 1.0, 0.05).normalize();
    let q = vec![
        DQuat::IDENTITY,
        DQuat::from_axis_angle(axis, 100f64.to_radians()),
        DQuat::from_axis_angle(axis, -20f64.to_radians()),
        DQuat::from_axis_angle(DVec3::X, 45f64.to_radians()) * DQuat::from_axis_angle(axis, -20f64.to_radians()),
    ];
    (vec![0.0, 1.0, 1.75, 2.5], q)
}

fn channel(report: &Value, node: usize) -> &Value {
    report["channels"].as_array().unwrap().iter().find(|c| c["node"] == node).unwrap()
}

#[test]
fn rotation_scale_and_weights_ease_along_their_own_paths() {
    let dir = tempfile::tempdir().unwrap();
    let (times, rots) = door_keys();
    let scales = [[1.0, 1.0, 1.0], [1.0, 0.1, 1.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]];
    let weights = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 0.0]];
    let input = write_asset(dir.path(), &times, &rots, &scales, &weights);
    let out = dir.path().join("eased.glb");
    let report = ease(&input, &out, &["--accel", "0.3", "--keys", "input"]);
    assert_valid(&[input.clone(), out.clone()]);

    // the door: every output rotation on the slerp arc of its subsequence, the angle from the
    // subsequence's first key never decreasing, key rotations exact, Δ as asked
    let door = channel(&report, 0);
    assert_eq!(door["status"], "retimed");
    assert_eq!(door["path"], "rotation");
    assert_eq!(door["unit"], "rad");
    let (ot, ov, interp) = read_channel(&out, 0);
    assert_eq!(interp, gltf::animation::Interpolation::Linear);
    let q = |k: usize| DQuat::from_slice(&ov[4 * k..4 * k + 4]);
    let subs = door["subsequences"].as_array().unwrap();
    assert_eq!(subs.len(), 3);
    for (j, sub) in subs.iter().enumerate() {
        let (a, b) = (rots[j], rots[j + 1]);
        let span = angle(a, b);
        let length = sub["length"].as_f64().unwrap();
        assert!((length - span).abs() < 1e-6, "subsequence {j}: length {length} rad vs {span}");
        let measured = sub["measured_accel"].as_f64().unwrap();
        assert!((measured - 0.3).abs() < 2e-3, "subsequence {j}: measured Δ {measured}");
        let (t0, t1) = (times[j] as f64, times[j + 1] as f64);
        let mut last = 0.0;
        for k in (0..ot.len()).filter(|&k| ot[k] >= t0 && ot[k] <= t1) {
            let (from_a, to_b) = (angle(q(k), a), angle(q(k), b));
            assert!((from_a + to_b - span).abs() < 2e-6, "t {}: off the arc by {}", ot[k], from_a + to_b - span);
            assert!(from_a >= last - 2e-6, "t {}: the door turned back ({from_a} < {last})", ot[k]);
            last = from_a;
        }
    }
    for (k, &t) in times.iter().enumerate() {
        let i = ot.iter().position(|&x| x == t as f64).expect("a sample at every key time");
        assert!(angle(q(i), rots[k]) < 1e-6, "key {k}: {:?} vs {:?}", q(i), rots[k]);
    }
    // eased, not the input's even spacing: an ease-out's first step is shorter than its middle ones
    let first = angle(q(0), q(1));
    let mid = angle(q(12), q(13));
    assert!(first < 0.95 * mid, "first step {first} vs mid {mid}");

    // the scale: lengths in log-scale, key scales exact, every scale between its keys' (a lerp)
    let blink = channel(&report, 1);
    assert_eq!((blink["path"].as_str(), blink["unit"].as_str()), (Some("scale"), Some("log-scale")));
    let l0 = blink["subsequences"][0]["length"].as_f64().unwrap();
    assert!((l0 - (0.1f32 as f64).ln().abs()).abs() < 1e-6, "{l0}");
    let l2 = blink["subsequences"][2]["length"].as_f64().unwrap();
    assert!((l2 - 3f64.sqrt() * 2f64.ln()).abs() < 1e-6, "{l2}");
    let (st, sv, _) = read_channel(&out, 1);
    for (k, &t) in times.iter().enumerate() {
        let i = st.iter().position(|&x| x == t as f64).unwrap();
        assert_eq!(&sv[3 * i..3 * i + 3], &scales[k].map(|x| x as f64), "key {k}");
    }
    // the measured Δ is the one asked for, in the log measure
    for sub in blink["subsequences"].as_array().unwrap() {
        let m = sub["measured_accel"].as_f64().unwrap();
        assert!((m - 0.3).abs() < 2e-3, "scale measured Δ {m}");
    }

    // the weights: Euclidean lengths 1, 1, √2
    let face = channel(&report, 2);
    assert_eq!(face["path"], "weights");
    let lengths: Vec<f64> =
        face["subsequences"].as_array().unwrap().iter().map(|s| s["length"].as_f64().unwrap()).collect();
    assert!(
        (lengths[0] - 1.0).abs() < 1e-9 && (lengths[1] - 1.0).abs() < 1e-9 && (lengths[2] - 2f64.sqrt()).abs() < 1e-9
    );
    let (wt, wv, _) = read_channel(&out, 2);
    assert_eq!(wv.len(), 2 * wt.len(), "two weights per output time");

    // the CUBICSPLINE rotation (zero tangents): on the normalized cubic, keys exact, Δ as asked
    let pan = channel(&report, 3);
    assert_eq!(pan["interpolation"], "CUBICSPLINE");
    let (pt, pv, pi) = read_channel(&out, 3);
    assert_eq!(pi, gltf::animation::Interpolation::Linear);
    let pq = |k: usize| DQuat::from_slice(&pv[4 * k..4 * k + 4]);
    for (j, sub) in pan["subsequences"].as_array().unwrap().iter().enumerate() {
        let m = sub["measured_accel"].as_f64().unwrap();
        assert!((m - 0.3).abs() < 5e-3, "cubic subsequence {j}: measured Δ {m}");
        // zero tangents: the cubic is a blend of the two keys, normalized, so it stays on their arc
        let (a, b) = (rots[j], rots[j + 1]);
        let span = angle(a, b);
        let (t0, t1) = (times[j] as f64, times[j + 1] as f64);
        let mut last = 0.0;
        for k in (0..pt.len()).filter(|&k| pt[k] >= t0 && pt[k] <= t1) {
            let from_a = angle(pq(k), a);
            assert!((from_a + angle(pq(k), b) - span).abs() < 2e-6, "cubic t {}", pt[k]);
            assert!(from_a >= last - 2e-6, "cubic t {}: backwards", pt[k]);
            last = from_a;
        }
    }
}

#[test]
fn path_translation_leaves_turning_nodes_as_they_were() {
    let dir = tempfile::tempdir().unwrap();
    let (times, rots) = door_keys();
    let scales = [[1.0; 3]; 4];
    let weights = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 0.0]];
    let input = write_asset(dir.path(), &times, &rots, &scales, &weights);
    let out = dir.path().join("same.glb");
    let report = ease(&input, &out, &["--path", "translation"]);
    assert!(report["channels"].as_array().unwrap().is_empty(), "{report}");
    assert_eq!(report["untouched_channels"], 4);
    let (t_in, v_in, _) = read_channel(&input, 0);
    let (t_out, v_out, _) = read_channel(&out, 0);
    assert_eq!((t_in, v_in), (t_out, v_out));
    // --path weights: only the face is eased
    let out = dir.path().join("weights.glb");
    let report = ease(&input, &out, &["--path", "weights"]);
    let retimed: Vec<u64> =
        report["channels"].as_array().unwrap().iter().map(|c| c["node"].as_u64().unwrap()).collect();
    assert_eq!(retimed, vec![2]);
    // a bad --path is a usage error
    let bad = run(&[input.as_os_str(), "-o".as_ref(), out.as_os_str(), "--path".as_ref(), "spin".as_ref()]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn analyze_measures_rotations_in_radians() {
    let dir = tempfile::tempdir().unwrap();
    let (times, rots) = door_keys();
    let input = write_asset(dir.path(), &times, &rots, &[[1.0; 3]; 4], &[[0.0; 2]; 4]);
    let out = run(&["analyze".as_ref(), input.as_os_str(), "--json".as_ref(), "--path".as_ref(), "rotation".as_ref()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let a: Value = serde_json::from_slice(&out.stdout).unwrap();
    let door = a["channels"].as_array().unwrap().iter().find(|c| c["node"] == 0).unwrap();
    assert_eq!(door["unit"], "rad");
    let first = door["subsequences"][0]["length"].as_f64().unwrap();
    assert!((first - 100f64.to_radians()).abs() < 1e-5, "{first}");
}

#[test]
fn a_turning_track_longer_than_the_frame_limit_is_refused_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let (_, rots) = door_keys();
    let input = write_asset(dir.path(), &[0.0, 1.0, 2.0, 1.0e6], &rots, &[[1.0; 3]; 4], &[[0.0; 2]; 4]);
    let out = dir.path().join("long.glb");
    let o = run(&[input.as_os_str(), "-o".as_ref(), out.as_os_str()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--max-frames"), "{err}");
    assert!(!out.exists());
    // --path with --driver is a usage error
    let o = run(&[
        input.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--driver".as_ref(),
        "0".as_ref(),
        "--path".as_ref(),
        "rotation".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn corpus_files_that_only_turn_or_morph_are_eased_validly() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("AnimatedTriangle.gltf", "rotation"),
        ("CesiumMilkTruck.gltf", "rotation"),
        ("SimpleSkin.gltf", "rotation"),
        ("SimpleMorph.gltf", "weights"),
        ("AnimatedMorphCube.gltf", "weights"),
    ];
    let mut outputs = Vec::new();
    for (name, path) in cases {
        let input = corpus_dir().join(name);
        let out = dir.path().join(name.replace(".gltf", ".glb"));
        let report = ease(&input, &out, &["--accel", "0.2"]);
        let rows: Vec<&Value> =
            report["channels"].as_array().unwrap().iter().filter(|c| c["status"] == "retimed").collect();
        assert!(!rows.is_empty() && rows.iter().all(|c| c["path"] == path), "{name}: {rows:?}");
        for c in rows {
            for s in c["subsequences"].as_array().unwrap() {
                if let Some(m) = s["measured_accel"].as_f64() {
                    assert!((m - 0.2).abs() < 1e-2, "{name}: measured Δ {m}: {s}");
                }
            }
        }
        outputs.push(out);
    }
    assert_valid(&outputs);
}

/// A 2-key CUBICSPLINE rotation of `degrees` about `axis` over 1 s, both keys' tangents
/// `tangent` × (q1 - q0) (0: zero tangents), written as a .gltf with a data-URI buffer.
fn write_cubic_turn(path: &Path, degrees: f64, axis: DVec3, tangent: f64) {
    let (q0, q1) = (DQuat::IDENTITY, DQuat::from_axis_angle(axis.normalize(), degrees.to_radians()));
    let t = (q1 - q0) * tangent;
    let values: Vec<f32> = [t, q0, t, t, q1, t].iter().flat_map(|q| [q.x, q.y, q.z, q.w]).map(|v| v as f32).collect();
    let mut bytes: Vec<u8> = [0.0f32, 1.0].iter().flat_map(|v| v.to_le_bytes()).collect();
    bytes.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    use base64::Engine;
    let uri =
        format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&bytes));
    let doc = json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"name": "Spin"}],
        "buffers": [{"byteLength": bytes.len(), "uri": uri}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 8}, {"buffer": 0, "byteOffset": 8, "byteLength": 96}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [1.0]},
                      {"bufferView": 1, "componentType": 5126, "count": 6, "type": "VEC4"}],
        "animations": [{"samplers": [{"input": 0, "output": 1, "interpolation": "CUBICSPLINE"}],
                        "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}]}]
    });
    std::fs::write(path, serde_json::to_vec(&doc).unwrap()).unwrap();
}

/// A CUBICSPLINE rotation of 200° (beyond a half turn, so the angle is not read back from the
/// start, where it would fold at 180°), with zero and non-zero tangents, eased at 0.3: the
/// report and `analyze --path rotation` both measure 0.3 (to the f32 rounding). A 0.24 reading
/// is the literal spacing, which falls short on fine grids as documented (0.247 here at 24 fps,
/// 0.243 at 120 samples): pinned too.
#[test]
fn a_cubic_rotation_beyond_a_half_turn_measures_its_delta() {
    let dir = tempfile::tempdir().unwrap();
    for (i, (axis, tangent)) in
        [(DVec3::Z, 0.0), (DVec3::Z, 1.0), (DVec3::new(1.0, 2.0, 0.5), 2.0)].into_iter().enumerate()
    {
        let input = dir.path().join(format!("spin{i}.gltf"));
        write_cubic_turn(&input, 200.0, axis, tangent);
        for (spacing, lo, hi) in [("calibrated", 0.2995, 0.3005), ("literal", 0.24, 0.25)] {
            let out = dir.path().join(format!("spin{i}-{spacing}.glb"));
            let report = ease(&input, &out, &["--path", "rotation", "--accel", "0.3", "--spacing", spacing]);
            let sub = &channel(&report, 0)["subsequences"][0];
            assert!((sub["length"].as_f64().unwrap() - 200f64.to_radians()).abs() < 1e-5, "{sub}");
            let written = sub["measured_accel"].as_f64().unwrap();
            assert!(written > lo && written < hi, "{spacing}, tangents {tangent}: {sub}");
            let o =
                run(&["analyze".as_ref(), out.as_os_str(), "--path".as_ref(), "rotation".as_ref(), "--json".as_ref()]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let j: Value = serde_json::from_slice(&o.stdout).unwrap();
            let measured = j["channels"][0]["subsequences"][0]["measured_accel"].as_f64().unwrap();
            assert!((measured - written).abs() < 1e-9, "{spacing}, tangents {tangent}: {measured} against {written}");
        }
    }
}
