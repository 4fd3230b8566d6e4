//! Criterion: the whole single-file path in one process (`ease_file`: read, plan, retime, write
//! the output atomically), per key, on the assets of `scripts/make-bench-file` with 10^4 ..
//! 10^7 keys (2,400 keys per node: 4, 42, 417 and 4,167 nodes) and `--keys` every 0.5 s, plus a
//! 1-node 2-key asset for the fixed cost of a file. In one process the cost per key is what a
//! batch pays; `scripts/bench` measures whole processes (with their start and exit) beside it.
//!
//! `cargo bench --bench file` (the assets are made in target/bench/ when missing).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use ease_gltf::{ease_file, EaseOptions, KeySpec};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The benchmark asset with `nodes` nodes of `keys` keys, made by the project script if missing.
fn asset(name: &str, nodes: usize, keys: usize) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let path = root.join("target/bench").join(name);
    if !path.exists() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        let status = std::process::Command::new("python3")
            .arg(root.join("scripts/make-bench-file"))
            .args(["--nodes", &nodes.to_string(), "--keys", &keys.to_string()])
            .arg(&path)
            .status()
            .expect("python3 runs scripts/make-bench-file");
        assert!(status.success(), "scripts/make-bench-file failed");
    }
    path
}

fn files(c: &mut Criterion) {
    let opts = EaseOptions {
        keys: KeySpec::Times((0..=200).map(|i| i as f64 * 0.5).collect()),
        accel: 0.2,
        // the same work per key at every size: without this, files of up to 256 channels also
        // measure every subsequence of their input for a detailed report (as `-q` skips it)
        detail: Some(false),
        ..EaseOptions::default()
    };
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("out.glb");
    let mut g = c.benchmark_group("file");
    g.sample_size(10).warm_up_time(Duration::from_secs(2)).measurement_time(Duration::from_secs(6));
    let fixed = asset("scale-fixed.glb", 1, 2);
    g.throughput(Throughput::Elements(2));
    g.bench_function("fixed cost (1 node, 2 keys)", |b| b.iter(|| ease_file(&fixed, &out, &opts).unwrap()));
    for nodes in [4usize, 42, 417, 4167] {
        let input = asset(&format!("scale-{nodes}.glb"), nodes, 2400);
        let keys = nodes * 2400;
        g.throughput(Throughput::Elements(keys as u64));
        g.bench_with_input(BenchmarkId::new("keys", keys), &input, |b, input| {
            b.iter(|| ease_file(input, &out, &opts).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, files);
criterion_main!(benches);
