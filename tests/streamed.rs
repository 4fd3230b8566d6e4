//! Tracks baked straight into the output file (a .glb or a .gltf with .bin files) give the same
//! file content as tracks baked in memory (a .gltf with embedded buffers, which needs every
//! byte before it can be written): same JSON, same accessor data, same report.

mod common;
use common::*;
use ease_gltf::{ease_file, EaseOptions, KeySpec};
use serde_json::Value;
use std::path::Path;

/// Every accessor's values (decoded; sparse applied), by accessor index. Read with the
/// project's reader, which also reads files the `gltf` crate cannot (KHR_animation_pointer).
fn accessor_values(path: &Path) -> Vec<Vec<u64>> {
    let doc = ease_gltf::gltf::read::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (0..doc.array("accessors").len())
        .map(|i| ease_gltf::gltf::accessor::read_f64(&doc, i).unwrap().0.iter().map(|x| x.to_bits()).collect())
        .collect()
}

/// The JSON without what depends on the container (buffers, views, image URIs).
fn json_of(path: &Path) -> Value {
    let mut json = ease_gltf::gltf::read::read(path).unwrap().json;
    for key in ["buffers", "bufferViews", "images"] {
        json.as_object_mut().unwrap().remove(key);
    }
    json
}

fn compare(input: &Path, name: &str, opts: &EaseOptions) {
    let dir = tempfile::tempdir().unwrap();
    let (streamed, split, memory) =
        (dir.path().join("s.glb"), dir.path().join("split.gltf"), dir.path().join("m.gltf"));
    let rs = ease_file(input, &streamed, opts).unwrap();
    let rt = ease_file(input, &split, opts).unwrap();
    let rm = ease_file(input, &memory, &EaseOptions { embed: true, ..opts.clone() }).unwrap();
    let want = accessor_values(&memory);
    assert!(!want.is_empty(), "{name}: has accessors");
    for (what, out, r) in [("glb", &streamed, &rs), ("gltf + bin", &split, &rt)] {
        assert_eq!(accessor_values(out), want, "{name} ({what}): accessor data");
        assert_eq!(json_of(out), json_of(&memory), "{name} ({what}): JSON");
        let (a, b) = (serde_json::to_value(&r.channels).unwrap(), serde_json::to_value(&rm.channels).unwrap());
        assert_eq!(a, b, "{name} ({what}): report");
    }
    assert_valid(&[streamed, split]);
}

#[test]
fn baking_into_the_file_equals_baking_in_memory() {
    let opts = EaseOptions { accel: 0.2, ..EaseOptions::default() };
    for name in ["bouncing_ball.glb", "preserve.glb", "hierarchy.glb", "baked.glb", "two_animations.glb"] {
        compare(&fixture(name), name, &opts);
    }
    for name in ["bent_linear.gltf", "sparse.gltf", "cubic.gltf", "step.gltf"] {
        compare(&fixture(name), name, &opts);
    }
    let on_twos = EaseOptions { on: 2, ..opts.clone() };
    compare(&fixture("bouncing_ball.glb"), "bouncing_ball.glb on twos", &on_twos);
    let corpus = corpus_dir();
    // skinned characters (rotations follow translations), a camera, shared samplers
    for name in ["CesiumMan.glb", "Fox.glb", "BoxAnimated.glb", "animated_camera_and_light.glb"] {
        compare(&corpus.join(name), name, &opts);
    }
    let keys = EaseOptions { keys: KeySpec::parse("0.5,1,1.5").unwrap(), ..opts };
    compare(&corpus.join("RiggedFigure.glb"), "RiggedFigure.glb --keys", &keys);
}

/// The JSON chunk of a GLB holds its JSON and spaces only: its length was reserved for the
/// widest bounds text, and the real bounds are shorter.
#[test]
fn the_glb_json_chunk_is_json_then_spaces() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ball.glb");
    ease(&fixture("bouncing_ball.glb"), &out, &["--accel", "0.2"]);
    let bytes = std::fs::read(&out).unwrap();
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let chunk = &bytes[20..20 + len];
    let text = std::str::from_utf8(chunk).unwrap();
    let json = text.trim_end_matches(' ');
    assert!(serde_json::from_str::<Value>(json).is_ok());
    assert!(json.ends_with('}'));
    // the padding is about a bound's worth of text per bound, not more
    let bounds = serde_json::from_str::<Value>(json).unwrap()["accessors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["min"].as_array().map_or(0, Vec::len) * 2)
        .sum::<usize>();
    assert!(chunk.len() - json.len() <= 24 * bounds + 3, "{} spaces for {bounds} bounds", chunk.len() - json.len());
}

/// A large output (deferred views over 8 MiB: written back while it is baked) equals the
/// in-memory one too.
#[test]
fn a_large_output_written_back_while_baked_equals_the_in_memory_one() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("big.glb");
    let made = std::process::Command::new("python3")
        .arg(repo().join("scripts/make-bench-file"))
        .args(["--nodes", "320", "--keys", "2400"])
        .arg(&input)
        .output()
        .expect("python3 runs scripts/make-bench-file");
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let keys = KeySpec::parse(&(0..=200).map(|i| (i as f64 * 0.5).to_string()).collect::<Vec<_>>().join(",")).unwrap();
    let opts = EaseOptions { accel: 0.2, keys, ..EaseOptions::default() };
    compare(&input, "big.glb", &opts);
    // 320 tracks x 2,401 samples x 12 bytes = 9.2 MB of deferred views, over the 8 MiB threshold
    let size = std::fs::metadata(&input).unwrap().len();
    assert!(size > 12_000_000, "the input is as large as expected: {size} bytes");
}
