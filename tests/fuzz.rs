//! The fuzz corpus under `cargo test` (issue 17): every regression file gives its expected
//! answer, and every target takes every seed, as it is and mutated (a fixed number of cases
//! from a fixed seed), without a panic. The long runs are `examples/fuzz.rs` (`scripts/fuzz`).

#[path = "fuzz/harness.rs"]
mod harness;

use harness::{Rng, Scratch, TARGETS};

#[test]
fn regression_files_give_their_expected_answer() {
    let dir = harness::repo().join("tests/fuzz/regressions");
    let manifest = std::fs::read_to_string(dir.join("expected.txt")).unwrap();
    let lines: Vec<Vec<&str>> = manifest
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split('\t').collect())
        .collect();
    let listed: Vec<&str> = lines.iter().map(|l| l[0]).collect();
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        if name.ends_with(".gltf") || name.ends_with(".glb") {
            assert!(listed.contains(&name.as_str()), "{name} has no line in expected.txt");
        }
    }
    let out_dir = tempfile::tempdir().unwrap();
    for l in &lines {
        let out = out_dir.path().join("out.glb");
        let mut opts = ease_gltf::EaseOptions::default();
        if let Some(node) = l.get(3).and_then(|f| f.strip_prefix("driver-world ")) {
            opts.coherence = ease_gltf::Coherence::Driver { node: node.into(), world: true };
        }
        let r = ease_gltf::ease_file(&dir.join(l[0]), &out, &opts);
        match (l[1], r) {
            ("ok", Ok(_)) => assert!(out.exists(), "{}", l[0]),
            ("error", Err(e)) => {
                let msg = e.to_string();
                assert!(msg.contains(l[2]) && msg.lines().count() == 1, "{}: '{}' not in: {msg}", l[0], l[2]);
                assert!(!out.exists(), "{}: output after an error", l[0]);
            }
            (want, got) => panic!("{}: expected {want}, got {got:?}", l[0]),
        }
        let _ = std::fs::remove_file(&out);
    }
    assert!(lines.len() >= 13, "the issue's crashes are all listed");
}

#[test]
fn every_target_takes_every_seed_as_it_is_and_mutated() {
    let seeds = harness::load_seeds(&harness::seed_dirs());
    assert!(seeds.len() >= 40, "{} seeds", seeds.len());
    let mut scratch = Scratch::new();
    let mut rng = Rng(17);
    for target in TARGETS {
        for s in &seeds {
            harness::run_case(target, &s.raw, &s.dir, &mut scratch, &mut rng);
        }
        for _ in 0..150 {
            let s = rng.pick(&seeds).clone();
            let case = harness::mutate(&mut rng, &s, target);
            harness::run_case(target, &case, &s.dir, &mut scratch, &mut rng);
        }
    }
}
