//! Buffers read from their files on demand (large assets) give byte-identical outputs to
//! buffers loaded into memory, and so does an input whose bytes were read already
//! (`ease_read`, as a batch does).

mod common;
use common::*;
use ease_gltf::{ease_file, ease_read, EaseOptions, KeySpec};

fn both_ways(input: &std::path::Path, name: &str, opts: EaseOptions) {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join(format!("mem_{name}")), dir.path().join(format!("file_{name}")));
    let mem = EaseOptions { file_backed_min: usize::MAX, ..opts.clone() };
    let file = EaseOptions { file_backed_min: 0, ..opts };
    let ra = ease_file(input, &a, &mem).unwrap();
    let rb = ease_file(input, &b, &file).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "{name}: outputs differ");
    assert_eq!(serde_json::to_value(&ra.channels).unwrap(), serde_json::to_value(&rb.channels).unwrap());
}

#[test]
fn file_backed_buffers_give_the_same_output() {
    let opts = EaseOptions { accel: 0.2, ..EaseOptions::default() };
    for name in ["bouncing_ball.glb", "preserve.glb", "hierarchy.glb", "baked.glb"] {
        both_ways(&fixture(name), name, opts.clone());
    }
    for name in ["bent_linear.gltf", "sparse.gltf", "space name.gltf", "cubic.gltf"] {
        both_ways(&fixture(name), &name.replace(".gltf", ".glb"), opts.clone());
    }
    let corpus = corpus_dir();
    for name in ["CesiumMan.glb", "Fox.glb", "BoxAnimated.glb", "robot.glb"] {
        let keys = EaseOptions { keys: KeySpec::parse("0.5,1,1.5").unwrap(), ..opts.clone() };
        both_ways(&corpus.join(name), name, keys);
    }
}

#[test]
fn an_input_changed_while_processing_is_not_written() {
    // The check itself: a file-backed buffer whose file has changed refuses to be written.
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("ball.glb");
    std::fs::copy(fixture("bouncing_ball.glb"), &copy).unwrap();
    let mut doc = ease_gltf::gltf::read::read_with(&copy, 0).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(20));
    let mut bytes = std::fs::read(&copy).unwrap();
    bytes.push(0);
    std::fs::write(&copy, &bytes).unwrap();
    let out = dir.path().join("out.glb");
    let err = ease_gltf::gltf::write::write(&mut doc, &[], &out, ease_gltf::gltf::write::Container::Glb).unwrap_err();
    assert!(err.contains("changed"), "{err}");
    assert!(!out.exists());
}

#[test]
fn an_input_read_already_gives_what_the_file_gives() {
    let dir = tempfile::tempdir().unwrap();
    let opts = EaseOptions { accel: 0.2, ..EaseOptions::default() };
    // a .gltf's external buffers are still read from beside it (and a .gltf output names its
    // .bin after itself: the same name in two folders)
    let (da, db) = (dir.path().join("file"), dir.path().join("read"));
    for name in ["bouncing_ball.glb", "baked.glb", "bent_linear.gltf", "space name.gltf"] {
        let input = fixture(name);
        let (a, b) = (da.join(name), db.join(name));
        let ra = ease_file(&input, &a, &opts).unwrap();
        let rb = ease_read(&input, std::fs::read(&input).unwrap(), &b, &opts).unwrap();
        let same = |p: &std::path::Path, q: &std::path::Path| std::fs::read(p).unwrap() == std::fs::read(q).unwrap();
        assert!(same(&a, &b), "{name}: outputs differ");
        let bin = |p: &std::path::Path| p.with_extension("bin");
        assert_eq!(bin(&a).exists(), name.ends_with(".gltf"), "{name}");
        assert!(!bin(&a).exists() || same(&bin(&a), &bin(&b)), "{name}: buffers differ");
        assert_eq!(serde_json::to_value(&ra.channels).unwrap(), serde_json::to_value(&rb.channels).unwrap());
    }
    // a GLB over file_backed_min is read from its file, as ease_file reads it
    let input = fixture("bouncing_ball.glb");
    let backed = EaseOptions { file_backed_min: 0, ..opts.clone() };
    let (a, b) = (da.join("backed.glb"), db.join("backed.glb"));
    ease_file(&input, &a, &backed).unwrap();
    ease_read(&input, std::fs::read(&input).unwrap(), &b, &backed).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "file-backed: outputs differ");
    // bad bytes: the same one-line error, naming the file, and nothing written
    let input = fixture("bouncing_ball.glb");
    let cut = std::fs::read(&input).unwrap()[..300].to_vec();
    let out = dir.path().join("cut.glb");
    let err = ease_read(&input, cut, &out, &opts).unwrap_err().to_string();
    assert!(err.starts_with(&input.display().to_string()) && err.contains("truncated"), "{err}");
    assert!(!out.exists());
}
