//! Evaluation of speed key-frame detection on synthetic trajectories with known key-frames
//! (see `ease_gltf::analysis::synth`): the dynamic-programming detector (`--keys auto`) and the
//! paper's windowed F-test scan, per sampling rate and noise level. Deterministic (seeded).
//!
//! ```text
//! cargo run --release --example eval_keys -- [--count N] [--seed S] [--fps 12,24] [--noise 0,0.1,...] [--json]
//!     [--spacing calibrated|literal] [--penalty P] [--length-penalty Q] [--min-duration S] [--floor F] [--window W] [--reach R] [--temperature T] [--exhaustive]
//! ```

use ease_gltf::analysis::synth::{evaluate, table};
use ease_gltf::analysis::{BaselineOptions, DetectOptions};

fn list(v: &str) -> Vec<f64> {
    v.split(',').map(|x| x.trim().parse().expect("a number")).collect()
}

fn main() {
    let mut count = 200usize;
    let mut seed = 2024u64;
    let mut fps = vec![12.0, 24.0];
    let mut noise = vec![0.0, 0.05, 0.1, 0.125, 0.15, 0.2, 0.3];
    let mut json = false;
    let mut detect = DetectOptions::default();
    let mut model = ease_gltf::SpeedModel::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut val = || args.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--count" => count = val().parse().expect("a count"),
            "--seed" => seed = val().parse().expect("a seed"),
            "--fps" => fps = list(&val()),
            "--noise" => noise = list(&val()),
            "--penalty" => detect.penalty = val().parse().expect("a number"),
            "--length-penalty" => detect.length_penalty = val().parse().expect("a number"),
            "--min-duration" => detect.min_duration = val().parse().expect("a number"),
            "--floor" => detect.floor = val().parse().expect("a number"),
            "--window" => detect.window = val().parse().expect("a number"),
            "--reach" => detect.reach = val().parse().expect("a number"),
            "--temperature" => detect.temperature = val().parse().expect("a number"),
            "--spacing" => {
                model.spacing = match val().as_str() {
                    "literal" => ease_gltf::model::Spacing::Literal,
                    "calibrated" => ease_gltf::model::Spacing::Calibrated,
                    other => panic!("unknown spacing {other}"),
                }
            }
            "--exhaustive" => detect.exhaustive = true,
            "--json" => json = true,
            other => panic!("unknown argument {other} (see the source's doc comment)"),
        }
    }
    let rows = evaluate(&model, &fps, &noise, count, seed, &detect, &BaselineOptions::default());
    if json {
        println!("{}", serde_json::to_string_pretty(&rows).unwrap());
    } else {
        print!("{}", table(&rows));
    }
}
