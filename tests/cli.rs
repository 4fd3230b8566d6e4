//! End-to-end tests of the binary on the project's fixtures; every output is checked by the
//! real Khronos validator and read back with the independent `gltf` crate.

mod common;
use common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn channel<'a>(report: &'a Value, node_name: &str) -> &'a Value {
    report["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["node_name"] == node_name)
        .unwrap_or_else(|| panic!("no channel for {node_name}"))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// Checks an eased channel against the input: times = frames + keys, key positions exact,
/// measured Δ from the file equals the report, motion on the input path and never backwards.
fn check_eased_channel(
    input: &Path,
    output: &Path,
    report: &Value,
    node_name: &str,
    anim: usize,
    node: usize,
    fps: f64,
) {
    let c = channel(report, node_name);
    assert_eq!(c["status"], "retimed", "{node_name}");
    let (in_t, in_v, in_i) = read_translation(input, anim, node);
    let (t, v, interp) = read_translation(output, anim, node);
    assert_eq!(interp, gltf::animation::Interpolation::Linear);
    let times: Vec<f64> = t.iter().map(|&x| x as f64).collect();
    let report_times: Vec<f64> = c["times"].as_array().unwrap().iter().map(f).collect();
    assert_eq!(times, report_times, "report times are the file's times");
    // every frame inside the span is there (or a key-frame within 1/1000 frame of it)
    let (t0, t1) = (in_t[0] as f64, *in_t.last().unwrap() as f64);
    let mut k = (t0 * fps).ceil() as i64;
    while (k as f64) / fps <= t1 + 1e-9 {
        let ft = k as f64 / fps;
        assert!(times.iter().any(|&x| (x - ft).abs() < 1e-3 / fps + 1e-6), "frame {k} missing");
        k += 1;
    }
    assert!(times.windows(2).all(|p| p[1] > p[0]), "times strictly increasing");
    let pos: Vec<[f64; 3]> = v.iter().map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]).collect();
    let extent = in_v.iter().flat_map(|p| p.iter()).fold(1.0f64, |m, x| m.max(x.abs() as f64));
    for s in c["subsequences"].as_array().unwrap() {
        let (start, end) = (f(&s["start"]), f(&s["end"]));
        let a = times.iter().position(|&x| x == start).expect("key-frame time present exactly");
        let b = times.iter().position(|&x| x == end).expect("key-frame time present exactly");
        for (i, kt) in [(a, start), (b, end)] {
            let want = eval(&in_t, &in_v, in_i, kt);
            assert!(dist(pos[i], want) <= 1e-6 * extent, "{node_name}: key position at {kt} moved");
        }
        let measured = measured_accel(&times[a..=b], &pos[a..=b]);
        match (measured, s["measured_accel"].as_f64()) {
            (Some(m), Some(r)) => assert!((m - r).abs() < 1e-9, "{node_name}: measured {m} vs report {r}"),
            (None, None) => {}
            other => panic!("{node_name}: measured Δ mismatch {other:?}"),
        }
    }
    // on the input path (LINEAR input: distance to the polyline) and never backwards
    if in_i == gltf::animation::Interpolation::Linear {
        let mut last_w = 0.0;
        for (i, p) in pos.iter().enumerate() {
            let (d, w) = project(&in_v, *p, last_w);
            assert!(d <= 1e-6 * extent, "{node_name}: sample {i} is {d} off the path");
            assert!(w + 1e-6 * extent >= last_w, "{node_name}: sample {i} moves backwards");
            last_w = last_w.max(w);
        }
    }
}

/// Distance from p to the polyline and the arc length of the nearest point (closest to `near`).
fn project(poly: &[[f32; 3]], p: [f64; 3], near: f64) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0);
    let mut cum = 0.0;
    for s in poly.windows(2) {
        let a = [s[0][0] as f64, s[0][1] as f64, s[0][2] as f64];
        let b = [s[1][0] as f64, s[1][1] as f64, s[1][2] as f64];
        let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let len2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
        let u = if len2 > 0.0 {
            (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1] + (p[2] - a[2]) * ab[2]) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = [a[0] + u * ab[0], a[1] + u * ab[1], a[2] + u * ab[2]];
        let d = dist(p, q);
        let w = cum + u * len2.sqrt();
        if d < best.0 - 1e-9 || (d <= best.0 + 1e-9 && (w - near).abs() < (best.1 - near).abs()) {
            best = (d, w);
        }
        cum += len2.sqrt();
    }
    best
}

#[test]
fn bouncing_ball_eases_and_validates() {
    let dir = tmp();
    let out = dir.path().join("ball.glb");
    let input = fixture("bouncing_ball.glb");
    let before = sha(&input);
    let report = ease(&input, &out, &["--accel", "0.2"]);
    assert_eq!(sha(&input), before, "input unchanged");
    check_eased_channel(&input, &out, &report, "Ball", 0, node_index(&input, "Ball"), 24.0);
    for s in channel(&report, "Ball")["subsequences"].as_array().unwrap() {
        let m = f(&s["measured_accel"]);
        assert!((m - 0.2).abs() < 1e-3, "the calibrated spacing measures the request on 13 samples, got {m}");
        assert_eq!(s["category"], "ease-out");
        assert_eq!(s["accel"], 0.2);
    }
    assert_valid(&[out]);
}

fn node_index(path: &Path, name: &str) -> usize {
    let (doc, _, _) = gltf::import(path).unwrap();
    let n = doc.nodes().find(|n| n.name() == Some(name)).unwrap_or_else(|| panic!("node {name}"));
    n.index()
}

#[test]
fn every_fixture_eases_into_a_valid_file() {
    let dir = tmp();
    let mut outs = Vec::new();
    let cases: &[(&str, &[&str])] = &[
        ("bent_linear.gltf", &["--accel", "0.3"]),
        ("bent_linear.gltf", &["--accel", "-0.3", "--fps", "30"]),
        ("cubic.gltf", &["--accel", "0.25"]),
        ("step.gltf", &["--accel", "0.2"]),
        ("hierarchy.glb", &["--accel", "-0.2"]),
        ("two_animations.glb", &["--accel", "0.1"]),
        ("sparse.gltf", &["--accel", "0.2"]),
        ("space name.gltf", &["--accel", "0.2"]),
        ("data_uri.gltf", &["--accel", "0.2"]),
        ("preserve.glb", &["--accel", "0.2"]),
        ("baked.glb", &["--keys", "0,1,2"]),
        ("bouncing_ball.glb", &["--on", "2", "--accel", "0.3"]),
    ];
    for (i, (name, args)) in cases.iter().enumerate() {
        for ext in ["glb", "gltf"] {
            let out = dir.path().join(format!("{i}_out.{ext}"));
            ease(&fixture(name), &out, args);
            outs.push(out);
        }
    }
    assert_valid(&outs);
}

#[test]
fn linear_paths_with_key_between_frames_still_and_pause() {
    let dir = tmp();
    let input = fixture("bent_linear.gltf");
    for (accel, fps) in [("0.3", 24.0), ("-0.3", 30.0), ("0.0", 24.0)] {
        let out = dir.path().join(format!("bent_{accel}.glb"));
        let report = ease(&input, &out, &["--accel", accel, "--fps", &fps.to_string()]);
        check_eased_channel(&input, &out, &report, "Mover", 0, node_index(&input, "Mover"), fps);
        check_eased_channel(&input, &out, &report, "Pause", 0, node_index(&input, "Pause"), fps);
        // 1.3 s lies between frames: it is a sample exactly
        let times: Vec<f64> = channel(&report, "Mover")["times"].as_array().unwrap().iter().map(f).collect();
        assert!(times.contains(&(1.3f32 as f64)));
        let still = channel(&report, "Still");
        assert!(still["subsequences"].as_array().unwrap().iter().all(|s| s["category"] == "still"));
        let (_, v, _) = read_translation(&out, 0, node_index(&input, "Still"));
        assert!(v.iter().all(|p| *p == v[0]), "a part that stands still stays still");
        let pause = channel(&report, "Pause")["subsequences"].as_array().unwrap().clone();
        assert_eq!(pause[2]["category"], "still");
        assert_eq!(pause[2]["length"], 0.0);
    }
}

#[test]
fn cubic_spline_follows_the_hermite_curve() {
    let dir = tmp();
    let input = fixture("cubic.gltf");
    let out = dir.path().join("cubic.glb");
    let report = ease(&input, &out, &["--accel", "0.25"]);
    let c = channel(&report, "Spline");
    assert_eq!(c["interpolation"], "CUBICSPLINE");
    let node = node_index(&input, "Spline");
    let (in_t, in_v, in_i) = read_translation(&input, 0, node);
    let (t, v, interp) = read_translation(&out, 0, node);
    assert_eq!(interp, gltf::animation::Interpolation::Linear, "written LINEAR");
    // every output point lies on the Hermite curve: distance to a dense sampling of it
    let dense: Vec<[f64; 3]> = (0..=200_000)
        .map(|i| {
            eval(&in_t, &in_v, in_i, in_t[0] as f64 + (*in_t.last().unwrap() - in_t[0]) as f64 * i as f64 / 200_000.0)
        })
        .collect();
    for p in &v {
        let p = [p[0] as f64, p[1] as f64, p[2] as f64];
        let d = dense.iter().map(|q| dist(p, *q)).fold(f64::INFINITY, f64::min);
        assert!(d < 2e-4, "off the Hermite curve by {d}");
    }
    for &kt in &in_t {
        let i = t.iter().position(|&x| x == kt).expect("key time kept");
        let want = eval(&in_t, &in_v, in_i, kt as f64);
        assert!(dist([v[i][0] as f64, v[i][1] as f64, v[i][2] as f64], want) < 1e-6);
    }
    for s in c["subsequences"].as_array().unwrap() {
        assert!(f(&s["measured_accel"]) > 0.15, "{s}");
    }
}

#[test]
fn step_channels_are_left_exactly_as_they_are() {
    let dir = tmp();
    let input = fixture("step.gltf");
    let out = dir.path().join("step.gltf");
    let report = ease(&input, &out, &["--accel", "0.2"]);
    let c = channel(&report, "Stepper");
    assert_eq!(c["status"], "kept");
    assert!(c["reason"].as_str().unwrap().contains("STEP"));
    let node = node_index(&input, "Stepper");
    assert_eq!(read_translation(&input, 0, node), read_translation(&out, 0, node));
    assert_eq!(channel(&report, "Linear")["status"], "retimed");
}

#[test]
fn hierarchy_two_animations_sparse_and_uris() {
    let dir = tmp();
    let cases: &[(&str, &[(&str, usize)])] = &[
        ("hierarchy.glb", &[("Parent", 0), ("Child", 0)]),
        ("two_animations.glb", &[("A", 0), ("A", 1), ("B", 1)]),
        ("sparse.gltf", &[("SparseMover", 0), ("ZeroBase", 0)]),
        ("space name.gltf", &[("Spaced", 0)]),
        ("data_uri.gltf", &[("Embedded", 0)]),
    ];
    for (name, nodes) in cases {
        let input = fixture(name);
        let out = dir.path().join(format!("{name}.gltf"));
        let report = ease(&input, &out, &["--accel", "0.2"]);
        for &(node_name, anim) in *nodes {
            let c = report["channels"]
                .as_array()
                .unwrap()
                .iter()
                .find(|c| c["node_name"] == node_name && c["animation"] == anim)
                .unwrap()
                .clone();
            let one = serde_json::json!({"channels": [c]});
            check_eased_channel(&input, &out, &one, node_name, anim, node_index(&input, node_name), 24.0);
        }
    }
}

#[test]
fn parent_rotation_sharing_the_time_accessor_is_untouched() {
    let dir = tmp();
    let input = fixture("hierarchy.glb");
    let out = dir.path().join("h.glb");
    ease(&input, &out, &["--accel", "0.2", "--warp", "none"]);
    let read_rot = |p: &Path| {
        let (doc, buffers, _) = gltf::import(p).unwrap();
        let a = doc.animations().next().unwrap();
        let ch = a.channels().find(|c| c.target().property() == gltf::animation::Property::Rotation).unwrap();
        let r = ch.reader(|b| Some(&buffers[b.index()]));
        let t: Vec<f32> = r.read_inputs().unwrap().collect();
        let v: Vec<[f32; 4]> = match r.read_outputs().unwrap() {
            gltf::animation::util::ReadOutputs::Rotations(q) => q.into_f32().collect(),
            _ => unreachable!(),
        };
        (t, v)
    };
    assert_eq!(read_rot(&input), read_rot(&out));
}

#[test]
fn preservation_of_everything_not_touched() {
    let dir = tmp();
    let input = fixture("preserve.glb");
    let out = dir.path().join("p.glb");
    // translation only: node 0's rotation (no translation) would be eased along its angle by default
    ease(&input, &out, &["--accel", "0.2", "--path", "translation"]);
    let a = glb_json(&input);
    let mut b = glb_json(&out);
    // the asset as it was, plus the record of the key-frames used (every other extra kept)
    let extras = b["asset"]["extras"].as_object_mut().expect("the output records its key-frames");
    assert!(extras.remove("ease-gltf").is_some_and(|r| r["key_frames"].is_array()));
    if extras.is_empty() && a["asset"].get("extras").is_none() {
        b["asset"].as_object_mut().unwrap().remove("extras");
    }
    for key in [
        "asset",
        "scene",
        "scenes",
        "nodes",
        "meshes",
        "materials",
        "skins",
        "images",
        "textures",
        "samplers",
        "extensionsUsed",
    ] {
        assert_eq!(a.get(key), b.get(key), "{key} changed");
    }
    // animation object: name, extras, extensions, pointer channel and other samplers unchanged
    let (aa, ba) = (&a["animations"][0], &b["animations"][0]);
    for key in ["name", "extras", "extensions"] {
        assert_eq!(aa.get(key), ba.get(key), "animation {key}");
    }
    assert_eq!(aa["channels"], ba["channels"], "channels keep their targets, extras and samplers");
    let samplers = aa["samplers"].as_array().unwrap();
    let mover_sampler = aa["channels"].as_array().unwrap().iter().find(|c| c["target"]["node"] == 3).unwrap()["sampler"]
        .as_u64()
        .unwrap() as usize;
    for (i, s) in samplers.iter().enumerate() {
        if i == mover_sampler {
            // every extra kept, plus the rate the sampler was written at
            let mut extras = ba["samplers"][i]["extras"].clone();
            let record = extras.as_object_mut().unwrap().remove("ease-gltf");
            assert_eq!(record, Some(serde_json::json!({"fps": 24.0})), "the retimed sampler records its rate");
            assert_eq!(s["extras"], extras, "retimed sampler keeps its extras");
        } else {
            assert_eq!(s, &ba["samplers"][i]);
        }
    }
    // lossless number text inside extras
    let text = String::from_utf8_lossy(&std::fs::read(&out).unwrap()).into_owned();
    assert!(text.contains("12345678901234567") && text.contains("3.14159265358979323846"));
    // the texture image bytes are the same
    assert_eq!(image_bytes(&input), image_bytes(&out));
}

fn glb_json(path: &Path) -> Value {
    let bytes = std::fs::read(path).unwrap();
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&bytes[20..20 + len]).unwrap()
}

fn glb_bin(path: &Path) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap();
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let at = 20 + len;
    let blen = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    bytes[at + 8..at + 8 + blen].to_vec()
}

fn image_bytes(path: &Path) -> Vec<u8> {
    let json = glb_json(path);
    let bin = glb_bin(path);
    let view = &json["bufferViews"][json["images"][0]["bufferView"].as_u64().unwrap() as usize];
    let off = view["byteOffset"].as_u64().unwrap_or(0) as usize;
    bin[off..off + view["byteLength"].as_u64().unwrap() as usize].to_vec()
}

#[test]
fn unused_animation_data_is_removed_and_new_accessors_are_clean() {
    let dir = tmp();
    let input = fixture("bouncing_ball.glb");
    let out = dir.path().join("b.glb");
    let report = ease(&input, &out, &["--accel", "0.2"]);
    assert!(report["accessors_removed"].as_u64().unwrap() >= 2, "old times and values removed");
    let json = glb_json(&out);
    let bin = glb_bin(&out);
    let nviews = json["bufferViews"].as_array().unwrap().len();
    let mut used = vec![false; nviews];
    for acc in json["accessors"].as_array().unwrap() {
        if let Some(v) = acc["bufferView"].as_u64() {
            used[v as usize] = true;
        }
    }
    for img in json["images"].as_array().into_iter().flatten() {
        if let Some(v) = img["bufferView"].as_u64() {
            used[v as usize] = true;
        }
    }
    assert!(used.iter().all(|u| *u), "no unreferenced bufferView is left");
    let total: u64 = json["bufferViews"].as_array().unwrap().iter().map(|v| v["byteLength"].as_u64().unwrap()).sum();
    assert!(bin.len() as u64 <= total + 4 * nviews as u64 + 3, "no dead bytes between views");
    let anim = &json["animations"][0];
    for s in anim["samplers"].as_array().unwrap() {
        for key in ["input", "output"] {
            let acc = &json["accessors"][s[key].as_u64().unwrap() as usize];
            assert!(acc.get("min").is_some() && acc.get("max").is_some(), "min/max");
            let view = &json["bufferViews"][acc["bufferView"].as_u64().unwrap() as usize];
            assert!(view.get("byteStride").is_none());
            let off = view["byteOffset"].as_u64().unwrap_or(0) + acc["byteOffset"].as_u64().unwrap_or(0);
            assert_eq!(off % 4, 0, "4-byte aligned");
        }
    }
    let inb = std::fs::metadata(&input).unwrap().len();
    let outb = std::fs::metadata(&out).unwrap().len();
    assert!(outb < inb + 73 * 16 + 1024, "old data does not linger ({inb} -> {outb} bytes)");
}

#[test]
fn keys_list_and_baked_warning() {
    let dir = tmp();
    let input = fixture("baked.glb");
    let out = dir.path().join("baked.glb");
    let o = run(&[input.as_os_str(), "-o".as_ref(), out.as_os_str(), "--keys".as_ref(), "input".as_ref()]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("warning:") && err.contains("--keys"), "baked warning points to --keys: {err}");
    let report = ease(&input, &out, &["--keys", "0,1,2", "--accel", "0.3"]);
    let c = channel(&report, "Baked");
    let subs = c["subsequences"].as_array().unwrap();
    assert_eq!(subs.len(), 2);
    assert_eq!((f(&subs[0]["start"]), f(&subs[0]["end"]), f(&subs[1]["end"])), (0.0, 1.0, 2.0));
    assert_eq!(subs[0]["samples"], 25);
    assert!(report["warnings"].as_array().unwrap().is_empty());
    check_eased_channel(&input, &out, &report, "Baked", 0, node_index(&input, "Baked"), 24.0);
}

#[test]
fn on_twos_holds_each_drawing_for_two_frames() {
    let dir = tmp();
    let input = fixture("bouncing_ball.glb");
    let out = dir.path().join("twos.glb");
    let report = ease(&input, &out, &["--on", "2", "--accel", "0.3"]);
    let (t, _, interp) = read_translation(&out, 0, node_index(&input, "Ball"));
    assert_eq!(interp, gltf::animation::Interpolation::Step);
    assert_eq!(t.len(), 37, "a drawing every 2 frames over 3 s, plus the end");
    for w in t.windows(2) {
        assert!(((w[1] - w[0]) as f64 - 2.0 / 24.0).abs() < 1e-6);
    }
    for s in channel(&report, "Ball")["subsequences"].as_array().unwrap() {
        assert_eq!(s["samples"], 7);
        assert!(f(&s["measured_accel"]) > 0.2);
    }
}

#[test]
fn per_subsequence_accels_and_selection() {
    let dir = tmp();
    let input = fixture("bent_linear.gltf");
    let out = dir.path().join("sel.glb");
    let report = ease(&input, &out, &["--nodes", "Mover", "--accels", "0.3,-0.3,0.0,0.2"]);
    let subs = channel(&report, "Mover")["subsequences"].as_array().unwrap().clone();
    let m: Vec<f64> = subs.iter().map(|s| f(&s["measured_accel"])).collect();
    assert!(m[0] > 0.2 && m[1] < -0.2 && m[2].abs() < 0.05 && m[3] > 0.1, "{m:?}");
    assert_eq!(report["channels"].as_array().unwrap().len(), 1, "only the selected node");
    let still = node_index(&input, "Still");
    assert_eq!(read_translation(&input, 0, still), read_translation(&out, 0, still));
    // wrong count is a usage error
    let o = run(&[
        input.as_os_str(),
        "-o".as_ref(),
        dir.path().join("x.glb").as_os_str(),
        "--accels".as_ref(),
        "0.1,0.2".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&[
        input.as_os_str(),
        "-o".as_ref(),
        dir.path().join("x.glb").as_os_str(),
        "--nodes".as_ref(),
        "Nobody".as_ref(),
    ]);
    // the file's property, as for --driver: exit 1, one line naming the file
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.starts_with(&format!("error: {}: --nodes: no node 'Nobody' (nodes: ", input.display())), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!dir.path().join("x.glb").exists());
}

#[test]
fn animation_selection_by_name() {
    let dir = tmp();
    let input = fixture("two_animations.glb");
    let out = dir.path().join("jump.glb");
    let report = ease(&input, &out, &["--animation", "Jump", "--accel", "0.2"]);
    assert!(report["channels"].as_array().unwrap().iter().all(|c| c["animation_name"] == "Jump"));
    let a = node_index(&input, "A");
    assert_eq!(read_translation(&input, 0, a), read_translation(&out, 0, a), "Walk untouched");
}

/// Issue 17: an animation the file lacks is the file's property, as a node is for --nodes and
/// --driver: exit 1, one line naming the file, the animation asked for and those there are; in
/// the analysis commands (one rule: plan.rs) as in the single-file command.
#[test]
fn an_animation_the_file_lacks_is_the_files_error() {
    let dir = tmp();
    let input = fixture("two_animations.glb");
    let out = dir.path().join("x.glb");
    let want = format!("error: {}: --animation: no animation 'Run' (animations: 'Walk', 'Jump')", input.display());
    for args in [
        vec![input.as_os_str(), "-o".as_ref(), out.as_os_str(), "--animation".as_ref(), "Run".as_ref()],
        vec!["analyze".as_ref(), input.as_os_str(), "--animation".as_ref(), "Run".as_ref()],
        vec!["chart".as_ref(), input.as_os_str(), "--animation".as_ref(), "Run".as_ref()],
    ] {
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.trim_end(), want, "{args:?}");
    }
    // an index past the end is the same error
    let o = run(&[input.as_os_str(), "-o".as_ref(), out.as_os_str(), "--animation".as_ref(), "2".as_ref()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no animation '2'"));
    assert!(!out.exists(), "no output");
}

/// The id of a process that ran and is gone (the tool's own `--version`, waited for).
fn dead_pid() -> u32 {
    let mut child =
        std::process::Command::new(bin()).arg("--version").stdout(std::process::Stdio::null()).spawn().unwrap();
    let pid = child.id();
    child.wait().unwrap();
    pid
}

fn hidden(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    n.sort();
    n
}

/// Issue 17: a single-file run removes the temporary files dead processes left beside its
/// output, for its output's names (the .gltf, its .bin files), as `batch` does, and says how
/// many (unless -q); a live process's file (here the test's own) stays.
#[test]
fn a_single_file_run_removes_leftovers_of_dead_runs_only() {
    let dir = tmp();
    let out = dir.path().join("a.gltf");
    let (dead, live) = (dead_pid(), std::process::id());
    let make = |names: &[String]| names.iter().for_each(|n| std::fs::write(dir.path().join(n), "old").unwrap());
    let theirs = format!(".a.gltf.ease-gltf-{live}-0.tmp");
    make(&[format!(".a.gltf.ease-gltf-{dead}-0.tmp"), format!(".a.bin.ease-gltf-{dead}-3.tmp"), theirs.clone()]);
    let o = run(&[fixture("bouncing_ball.glb").as_os_str(), "-o".as_ref(), out.as_os_str()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let note = format!("ease-gltf: {}: removed 2 temporary files killed runs had left beside it", out.display());
    assert_eq!(err.lines().next(), Some(note.as_str()), "{err}");
    assert_eq!(hidden(dir.path()), [theirs.as_str()], "the live process's file stays");
    // -q: removed without a word
    make(&[format!(".a.bin.ease-gltf-{dead}-1.tmp")]);
    let o = run(&[fixture("bouncing_ball.glb").as_os_str(), "-o".as_ref(), out.as_os_str(), "-q".as_ref()]);
    assert_eq!((o.status.code(), o.stderr.as_slice()), (Some(0), b"".as_slice()));
    assert_eq!(hidden(dir.path()), [theirs]);
}

/// Issue 17: a run writing an output set whose commit a kill interrupted (its journal there,
/// part of the new set in place: as the module doc of gltf/write.rs describes after step 4)
/// puts the previous set back, removes the other temporary files dead runs left, and says so
/// in one line naming the set (unless -q), before it reads its input: even a run that then
/// fails leaves the previous set, whole. (The journal is an earlier version's, without the
/// writer's PID: taken for a dead writer's.)
#[test]
fn a_rolled_back_output_set_is_named_on_stderr() {
    let dir = tmp();
    let (main, bin) = (dir.path().join("a.gltf"), dir.path().join("a.bin"));
    let killed_mid_commit = || {
        let (dead, d) = (dead_pid(), dir.path());
        std::fs::write(d.join(format!(".a_1.bin.ease-gltf-{dead}-7.tmp")), "x").unwrap();
        let backup = |n: &str, k: usize| d.join(format!(".{n}.ease-gltf-{dead}-{k}.tmp"));
        std::fs::hard_link(&main, backup("a.gltf", 2)).unwrap();
        std::fs::hard_link(&bin, backup("a.bin", 0)).unwrap();
        // the new a.bin and a_1.bin renamed into place, the new a.gltf not yet
        for n in ["a.bin", "a_1.bin"] {
            std::fs::write(d.join("new"), "new").unwrap();
            std::fs::rename(d.join("new"), d.join(n)).unwrap();
        }
        let entry = |n: &str, k: usize, existed: bool| serde_json::json!({"dst": d.join(n), "backup": backup(n, k), "existed": existed});
        let journal =
            serde_json::json!([entry("a.bin", 0, true), entry("a_1.bin", 1, false), entry("a.gltf", 2, true)]);
        std::fs::write(d.join(".a.gltf.ease-gltf-journal"), journal.to_string()).unwrap();
    };
    let o = run(&[fixture("bouncing_ball.glb").as_os_str(), "-o".as_ref(), main.as_os_str(), "-q".as_ref()]);
    assert!(o.status.success());
    let previous = (std::fs::read(&main).unwrap(), std::fs::read(&bin).unwrap());
    killed_mid_commit();
    let truncated = repo().join("fixtures/bad/truncated.glb");
    let o = run(&[truncated.as_os_str(), "-o".as_ref(), main.as_os_str()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let note = format!(
        "ease-gltf: {}: rolled back the output set a killed run was committing to its previous state; removed 1 temporary file killed runs had left beside it",
        main.display()
    );
    assert_eq!(err.lines().collect::<Vec<_>>(), [note.as_str(), err.lines().nth(1).unwrap()], "{err}");
    assert!(err.lines().nth(1).unwrap().starts_with("error: "), "then the input's error: {err}");
    assert_eq!((std::fs::read(&main).unwrap(), std::fs::read(&bin).unwrap()), previous, "the previous set");
    assert!(!dir.path().join("a_1.bin").exists(), "the new file that had no previous one is gone");
    assert_eq!(hidden(dir.path()), Vec::<String>::new(), "no journal, no backup left");
    // -q: the same repair, silently
    killed_mid_commit();
    let o = run(&[truncated.as_os_str(), "-o".as_ref(), main.as_os_str(), "-q".as_ref()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!((o.status.code(), err.lines().count()), (Some(1), 1), "the error only: {err}");
    assert_eq!((std::fs::read(&main).unwrap(), std::fs::read(&bin).unwrap()), previous);
    assert_eq!(hidden(dir.path()), Vec::<String>::new());
}

/// Issue 17: a journal whose writer still runs (here this test's process) is that run's commit
/// in progress: a run writing the same output neither rolls it back nor writes over it, and
/// fails (exit code 1) with one line naming the output and that run's PID.
#[test]
fn an_output_set_another_run_is_committing_is_left_alone() {
    let dir = tmp();
    let (main, bin) = (dir.path().join("a.gltf"), dir.path().join("a.bin"));
    let o = run(&[fixture("bouncing_ball.glb").as_os_str(), "-o".as_ref(), main.as_os_str(), "-q".as_ref()]);
    assert!(o.status.success());
    let live = std::process::id();
    let backup = dir.path().join(format!(".a.bin.ease-gltf-{live}-0.tmp"));
    std::fs::hard_link(&bin, &backup).unwrap();
    let entry = serde_json::json!({"dst": bin, "backup": backup, "existed": true});
    let journal = serde_json::json!({"pid": live, "entries": [entry]});
    std::fs::write(dir.path().join(".a.gltf.ease-gltf-journal"), journal.to_string()).unwrap();
    let before = (std::fs::read(&main).unwrap(), hidden(dir.path()));
    let o = run(&[fixture("bouncing_ball.glb").as_os_str(), "-o".as_ref(), main.as_os_str()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let line = format!(
        "error: {}: another run (process {live}) is writing this output set; nothing was written",
        main.display()
    );
    assert_eq!(err.lines().collect::<Vec<_>>(), [line.as_str()], "{err}");
    assert_eq!((std::fs::read(&main).unwrap(), hidden(dir.path())), before, "its journal and backup untouched");
}

#[test]
fn bad_inputs_fail_cleanly_without_output() {
    let dir = tmp();
    let bad = repo().join("fixtures/bad");
    let mut n = 0;
    for entry in std::fs::read_dir(&bad).unwrap() {
        let path = entry.unwrap().path();
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        if ext != "glb" && ext != "gltf" {
            continue;
        }
        n += 1;
        let before = sha(&path);
        let out = dir.path().join("out.glb");
        let o = run(&[path.as_os_str(), "-o".as_ref(), out.as_os_str()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{}: {err}", path.display());
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(err.starts_with("error: ") && err.contains(path.file_name().unwrap().to_str().unwrap()), "{err}");
        assert!(!err.contains("panicked"));
        assert!(!out.exists(), "no output for {}", path.display());
        assert_eq!(sha(&path), before);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "no temporary files left");
    }
    assert!(n >= 9, "all bad fixtures tried");
    let o = run(&[dir.path().join("missing.glb").as_os_str(), "-o".as_ref(), dir.path().join("o.glb").as_os_str()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.glb: cannot read: no such file"));
}

#[test]
fn usage_errors_exit_2() {
    let dir = tmp();
    let input = fixture("bouncing_ball.glb");
    let out = dir.path().join("o.glb");
    let cases: &[(&[&str], &str)] = &[
        (&["--accel", "0.8"], "[-0.682, 0.693]"),
        (&["--accel", "-0.7"], "[-0.682, 0.693]"),
        (&["--on", "4"], "--on"),
        (&["--fps", "0"], "--fps"),
        (&["--keys", "soon"], "--keys"),
    ];
    for (args, needle) in cases {
        let mut a: Vec<&std::ffi::OsStr> = vec![input.as_os_str(), "-o".as_ref(), out.as_os_str()];
        a.extend(args.iter().map(|s| std::ffi::OsStr::new(*s)));
        let o = run(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(needle),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(!out.exists());
    }
    let o = run(&[input.as_os_str(), "-o".as_ref(), dir.path().join("o.obj").as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn output_equal_to_input_needs_in_place() {
    let dir = tmp();
    let copy = dir.path().join("ball.glb");
    std::fs::copy(fixture("bouncing_ball.glb"), &copy).unwrap();
    let before = sha(&copy);
    let o = run(&[copy.as_os_str(), "-o".as_ref(), copy.as_os_str(), "--accel".as_ref(), "0.2".as_ref()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--in-place"));
    assert_eq!(sha(&copy), before);
    let o = run(&[
        copy.as_os_str(),
        "-o".as_ref(),
        copy.as_os_str(),
        "--accel".as_ref(),
        "0.2".as_ref(),
        "--in-place".as_ref(),
    ]);
    assert!(o.status.success());
    assert_ne!(sha(&copy), before);
    assert_valid(&[copy]);
    // a .gltf whose .bin would be overwritten is refused too
    let g = dir.path().join("bent_linear.gltf");
    std::fs::copy(fixture("bent_linear.gltf"), &g).unwrap();
    std::fs::copy(fixture("bent_linear.bin"), dir.path().join("bent_linear.bin")).unwrap();
    let o = run(&[g.as_os_str(), "-o".as_ref(), dir.path().join("bent_linear.gltf").as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn gltf_output_writes_bin_beside_or_embeds() {
    let dir = tmp();
    let input = fixture("bouncing_ball.glb");
    let out = dir.path().join("sub dir/ball out.gltf");
    ease(&input, &out, &["--accel", "0.2"]);
    assert!(dir.path().join("sub dir/ball out.bin").exists());
    let json: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(json["buffers"][0]["uri"], "ball%20out.bin");
    let emb = dir.path().join("emb.gltf");
    ease(&input, &emb, &["--accel", "0.2", "--embed"]);
    assert!(!dir.path().join("emb.bin").exists());
    let json: Value = serde_json::from_slice(&std::fs::read(&emb).unwrap()).unwrap();
    assert!(json["buffers"][0]["uri"].as_str().unwrap().starts_with("data:"));
    assert_valid(&[out, emb]);
}

#[test]
fn external_images_follow_the_output() {
    let dir = tmp();
    let input = corpus_dir().join("CesiumMilkTruck.gltf");
    let gl = dir.path().join("truck.gltf");
    let glb = dir.path().join("truck.glb");
    ease(&input, &gl, &[]);
    ease(&input, &glb, &[]);
    assert!(dir.path().join("CesiumMilkTruck.png").exists(), "image copied beside the .gltf");
    let json = glb_json(&glb);
    assert!(json["images"][0].get("bufferView").is_some(), "image embedded in the .glb");
    assert_valid(&[gl, glb]);
}

#[test]
fn model_file_is_used() {
    let dir = tmp();
    let input = fixture("bouncing_ball.glb");
    let shared = repo().join("src/model/coefficients.json");
    let a = ease(&input, &dir.path().join("a.glb"), &["--accel", "0.2", "--model", shared.to_str().unwrap()]);
    let b = ease(&input, &dir.path().join("b.glb"), &["--accel", "0.2"]);
    assert_eq!(a["channels"], b["channels"], "the built-in table is the shared one");
    let custom = dir.path().join("flat.json");
    std::fs::write(&custom, r#"{"coefficients": [[1.0], [0.0, 1.0], [0.0], [0.0]]}"#).unwrap();
    let c = ease(&input, &dir.path().join("c.glb"), &["--accel", "0.2", "--model", custom.to_str().unwrap()]);
    let m = f(&c["channels"][0]["subsequences"][0]["measured_accel"]);
    assert!((m - 0.2).abs() < 0.02, "a linear-speed model measures its own Δ: {m}");
    // --keys auto fits the given table when it looks for speed key-frames in baked motion
    let baked = fixture("baked.glb");
    let keys_of = |r: &Value| -> Vec<f64> {
        let subs = r["channels"][0]["subsequences"].as_array().unwrap();
        subs.iter().map(|s| f(&s["start"])).collect()
    };
    let own = ease(&baked, &dir.path().join("e.glb"), &["--accel", "0.2"]);
    let flat = ease(&baked, &dir.path().join("f.glb"), &["--accel", "0.2", "--model", custom.to_str().unwrap()]);
    assert_ne!(keys_of(&own), keys_of(&flat), "the detector used the --model table");
    std::fs::write(&custom, "{\"coefficients\": [1]}").unwrap();
    let o = run(&[
        input.as_os_str(),
        "-o".as_ref(),
        dir.path().join("d.glb").as_os_str(),
        "--model".as_ref(),
        custom.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn spacing_flag_selects_the_spacing() {
    let dir = tmp();
    let input = fixture("bouncing_ball.glb");
    let measured = |r: &Value| -> Vec<f64> {
        r["channels"][0]["subsequences"].as_array().unwrap().iter().map(|s| f(&s["measured_accel"])).collect()
    };
    // 0.5 s subsequences at 24 fps (13 samples): the literal cubic measures short of 0.4
    let lit = ease(&input, &dir.path().join("l.glb"), &["--accel", "0.4", "--spacing", "literal"]);
    assert!(measured(&lit).iter().all(|m| (m - 0.299).abs() < 0.002), "{:?}", measured(&lit));
    let out = dir.path().join("c.glb");
    let cal = ease(&input, &out, &["--accel", "0.4", "--spacing", "calibrated"]);
    assert!(measured(&cal).iter().all(|m| (m - 0.4).abs() < 1e-3), "{:?}", measured(&cal));
    // --model works with both
    let custom = dir.path().join("flat.json");
    std::fs::write(&custom, r#"{"coefficients": [[1.0], [0.0, 1.0], [0.0], [0.0]]}"#).unwrap();
    let c = ease(
        &input,
        &dir.path().join("m.glb"),
        &["--accel", "-0.5", "--spacing", "calibrated", "--model", custom.to_str().unwrap()],
    );
    assert!(measured(&c).iter().all(|m| (m + 0.5).abs() < 1e-3), "{:?}", measured(&c));
    // analyze fits the calibrated spacing back to its Δ
    let o = run(&[
        "analyze".as_ref(),
        out.as_os_str(),
        "--keys".as_ref(),
        "0,0.5,1,1.5,2,2.5,3".as_ref(),
        "--spacing".as_ref(),
        "calibrated".as_ref(),
        "--json".as_ref(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a: Value = serde_json::from_slice(&o.stdout).unwrap();
    for s in a["channels"][0]["subsequences"].as_array().unwrap() {
        assert!((f(&s["model_accel"]) - 0.4).abs() < 0.01, "{s}");
    }
    let bad = run(&[
        input.as_os_str(),
        "-o".as_ref(),
        dir.path().join("x.glb").as_os_str(),
        "--spacing".as_ref(),
        "exact".as_ref(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn json_report_matches_the_documented_schema() {
    let dir = tmp();
    let r = ease(&fixture("bent_linear.gltf"), &dir.path().join("r.glb"), &["--accel", "0.2"]);
    for key in ["tool", "version", "input", "output", "fps", "on", "accel", "keys", "channels", "warnings"] {
        assert!(r.get(key).is_some(), "{key}");
    }
    let c = &r["channels"][0];
    for key in [
        "animation",
        "animation_name",
        "channel",
        "node",
        "node_name",
        "interpolation",
        "status",
        "reason",
        "times",
        "subsequences",
    ] {
        assert!(c.get(key).is_some(), "channel.{key}");
    }
    for key in
        ["start", "end", "samples", "frames", "length", "accel", "measured_accel", "measured_accel_before", "category"]
    {
        assert!(c["subsequences"][0].get(key).is_some(), "subsequence.{key}");
    }
    let _unused: Option<PathBuf> = None;
}

/// SIGKILL while the output is being written leaves nothing beside it: until the rename the
/// output is an unnamed file (O_TMPFILE). The run is killed once it is seen holding a file of
/// the output folder open, so the kill lands inside the write.
#[cfg(target_os = "linux")]
#[test]
fn a_run_killed_while_writing_leaves_no_file() {
    let t = tmp();
    let input = t.path().join("big.glb");
    let made = std::process::Command::new("python3")
        .arg(repo().join("scripts/make-bench-file"))
        .args(["--nodes", "400"])
        .arg(&input)
        .output()
        .expect("python3 runs scripts/make-bench-file");
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let out_dir = t.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let out_dir = out_dir.canonicalize().unwrap();
    let keys: Vec<String> = (0..=200).map(|i| format!("{}", i as f64 / 2.0)).collect();
    let mut child = std::process::Command::new(bin())
        .arg(&input)
        .arg("-o")
        .arg(out_dir.join("out.glb"))
        .args(["-q", "--keys", &keys.join(",")])
        .spawn()
        .unwrap();
    let fds = PathBuf::from(format!("/proc/{}/fd", child.id()));
    let writing = || {
        std::fs::read_dir(&fds)
            .into_iter()
            .flatten()
            .filter_map(|e| std::fs::read_link(e.ok()?.path()).ok())
            .any(|target| target.starts_with(&out_dir))
    };
    let t0 = std::time::Instant::now();
    while !writing() {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it was seen writing");
        assert!(t0.elapsed().as_secs() < 60, "never seen writing");
        std::thread::sleep(std::time::Duration::from_micros(200));
    }
    child.kill().unwrap(); // SIGKILL
    assert!(!child.wait().unwrap().success());
    let left: Vec<_> = std::fs::read_dir(&out_dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(left.is_empty(), "a killed run left {left:?}");
}
