//! Shared test helpers: run the binary, validate with the real Khronos validator, read outputs
//! with the independent `gltf` crate.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn fixture(name: &str) -> PathBuf {
    repo().join("fixtures").join(name)
}

pub fn corpus_dir() -> PathBuf {
    let dir = std::env::var_os("EASE_GLTF_CORPUS").map(PathBuf::from).unwrap_or_else(|| repo().join("tests/corpus"));
    assert!(dir.is_dir(), "corpus folder {} is missing (set EASE_GLTF_CORPUS)", dir.display());
    dir
}

pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_ease-gltf"))
}

pub fn run(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(bin()).args(args).output().expect("run ease-gltf")
}

/// Runs the tool with `--json` and returns the parsed report (panics on failure).
pub fn ease(input: &Path, output: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args: Vec<&std::ffi::OsStr> =
        vec![input.as_os_str(), "-o".as_ref(), output.as_os_str(), "--json".as_ref(), "-q".as_ref()];
    args.extend(extra.iter().map(|s| std::ffi::OsStr::new(*s)));
    let out = run(&args);
    assert!(
        out.status.success(),
        "ease-gltf {} failed ({:?}): {}",
        input.display(),
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("report is JSON")
}

#[derive(Debug, Clone, serde::Deserialize)]
pub struct Validation {
    pub file: String,
    pub errors: usize,
    pub warnings: usize,
    pub infos: usize,
    pub hints: usize,
    pub messages: Vec<serde_json::Value>,
}

/// Validates files with the real Khronos validator (npm gltf-validator). Fails loudly when the
/// validator is not installed: the test command installs it.
pub fn validate(files: &[PathBuf]) -> Vec<Validation> {
    let script = repo().join("tests/validator/validate.mjs");
    assert!(
        repo().join("tests/validator/node_modules/gltf-validator").is_dir(),
        "the Khronos validator is not installed: run `npm ci --prefix tests/validator` (scripts/test does)"
    );
    let out =
        Command::new("node").arg(&script).args(files).output().expect("node must be installed to run the validator");
    assert!(out.status.success(), "validator failed: {}", String::from_utf8_lossy(&out.stderr));
    let list: Vec<Validation> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("validator line is JSON"))
        .collect();
    assert_eq!(list.len(), files.len(), "one validator result per file");
    list
}

/// Asserts that every file has zero validator errors.
pub fn assert_valid(files: &[PathBuf]) {
    for v in validate(files) {
        assert_eq!(v.errors, 0, "{}: validator errors {:?}", v.file, v.messages);
    }
}

/// A node's translation track read independently with the `gltf` crate: (times, values).
pub fn read_translation(
    path: &Path,
    anim: usize,
    node: usize,
) -> (Vec<f32>, Vec<[f32; 3]>, gltf::animation::Interpolation) {
    let (doc, buffers, _) =
        gltf::import(path).unwrap_or_else(|e| panic!("gltf crate cannot read {}: {e}", path.display()));
    let a = doc.animations().nth(anim).expect("animation");
    for ch in a.channels() {
        if ch.target().node().index() == node && ch.target().property() == gltf::animation::Property::Translation {
            let reader = ch.reader(|b| Some(&buffers[b.index()]));
            let times: Vec<f32> = reader.read_inputs().unwrap().collect();
            let values = match reader.read_outputs().unwrap() {
                gltf::animation::util::ReadOutputs::Translations(t) => t.collect(),
                _ => unreachable!(),
            };
            return (times, values, ch.sampler().interpolation());
        }
    }
    panic!("no translation channel for node {node} in animation {anim} of {}", path.display());
}

/// Evaluates a LINEAR/STEP/CUBICSPLINE translation track at time t (spec formulas, f64).
pub fn eval(times: &[f32], values: &[[f32; 3]], interp: gltf::animation::Interpolation, t: f64) -> [f64; 3] {
    use gltf::animation::Interpolation::*;
    let n = times.len();
    let v = |i: usize| -> [f64; 3] {
        let k = if interp == CubicSpline { 3 * i + 1 } else { i };
        [values[k][0] as f64, values[k][1] as f64, values[k][2] as f64]
    };
    if t <= times[0] as f64 {
        return v(0);
    }
    if t >= times[n - 1] as f64 {
        return v(n - 1);
    }
    let i = times.iter().rposition(|&x| x as f64 <= t).unwrap();
    let (t0, t1) = (times[i] as f64, times[i + 1] as f64);
    let u = (t - t0) / (t1 - t0);
    match interp {
        Step => v(i),
        Linear => {
            let (a, b) = (v(i), v(i + 1));
            [0, 1, 2].map(|c| (1.0 - u) * a[c] + u * b[c])
        }
        CubicSpline => {
            let dt = t1 - t0;
            let g = |k: usize| [values[k][0] as f64, values[k][1] as f64, values[k][2] as f64];
            let (p0, b0, a1, p1) = (g(3 * i + 1), g(3 * i + 2), g(3 * i + 3), g(3 * i + 4));
            let (u2, u3) = (u * u, u * u * u);
            [0, 1, 2].map(|c| {
                (2.0 * u3 - 3.0 * u2 + 1.0) * p0[c]
                    + (u3 - 2.0 * u2 + u) * dt * b0[c]
                    + (-2.0 * u3 + 3.0 * u2) * p1[c]
                    + (u3 - u2) * dt * a1[c]
            })
        }
    }
}

pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Δ measured from sampled positions (docs/CLI.md's formula), written here again on purpose:
/// the tests check the tool against an independent statement of the measure.
pub fn measured_accel(times: &[f64], pos: &[[f64; 3]]) -> Option<f64> {
    let n = times.len();
    if n < 3 {
        return None;
    }
    let d: Vec<f64> = pos.windows(2).map(|p| dist(p[0], p[1])).collect();
    let l: f64 = d.iter().sum();
    if l <= 0.0 {
        return None;
    }
    let total = times[n - 1] - times[0];
    let delta: Vec<f64> = (0..n - 1).map(|k| d[k] / (times[k + 1] - times[k]) / (l / total)).collect();
    let mean_t = times[..n - 1].iter().sum::<f64>() / (n - 1) as f64;
    let h: Vec<f64> = times[..n - 1].iter().map(|t| t - mean_t).collect();
    let hmax = h.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let th: Vec<f64> = h.iter().map(|x| x / hmax).collect();
    let (mx, my) = (th.iter().sum::<f64>() / th.len() as f64, delta.iter().sum::<f64>() / delta.len() as f64);
    let sxy: f64 = th.iter().zip(&delta).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = th.iter().map(|x| (x - mx).powi(2)).sum();
    Some(sxy / sxx)
}

pub fn sha(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap()
}
