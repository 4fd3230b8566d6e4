//! Criterion benchmarks of the single-file path's inner loops: arc-length table build and
//! inverse (LINEAR and CUBICSPLINE paths), the speed model's evaluation (Eq. 3 and Eq. 4), and
//! baking per output sample, and the key-frame detector's front end (the noise SDs, the arc
//! lengths along the smoothed path, the candidate key-frames). `cargo bench` (or
//! `cargo bench --bench core -- arclen`).

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use ease_gltf::geometry::Path;
use ease_gltf::model::spacing::arc_fractions;
use ease_gltf::retime::grid::Grid;
use ease_gltf::retime::{bake, bake_at, listed_key_times, Extras, KeyTiming};
use ease_gltf::SpeedModel;
use glam::DVec3;

/// A smooth non-linear motion sampled at 24 fps (as scripts/make-bench-file writes).
fn motion(keys: usize) -> (Vec<f64>, Vec<DVec3>) {
    let times: Vec<f64> = (0..keys).map(|k| k as f64 / 24.0).collect();
    let points = times
        .iter()
        .map(|&t| {
            DVec3::new(
                t.mul_add(0.002, (0.21 * t).sin()),
                0.5 * (0.17 * t).sin() * (0.05 * t).sin(),
                0.3 * (0.1 * t).sin(),
            )
        })
        .collect();
    (times, points)
}

fn cubic(keys: usize) -> Path {
    let (times, points) = motion(keys);
    let tangents: Vec<DVec3> =
        points.windows(2).map(|w| (w[1] - w[0]) * 24.0).chain(std::iter::once(DVec3::X)).collect();
    Path::cubic(times, &tangents, &points, &tangents)
}

fn arclen(c: &mut Criterion) {
    let mut g = c.benchmark_group("arclen");
    for keys in [2_400usize, 24_000] {
        let (times, points) = motion(keys);
        g.throughput(Throughput::Elements(keys as u64));
        g.bench_with_input(BenchmarkId::new("build linear", keys), &keys, |b, _| {
            b.iter(|| Path::linear(black_box(times.clone()), black_box(&points)))
        });
        g.bench_with_input(BenchmarkId::new("build cubic", keys), &keys, |b, &k| b.iter(|| cubic(black_box(k))));
        for (name, path) in [("linear", Path::linear(times.clone(), &points)), ("cubic", cubic(keys))] {
            let l = path.length();
            // one inverse per key, in increasing order (as baking asks)
            let w: Vec<f64> = (0..keys).map(|i| l * (i as f64 + 0.5) / keys as f64).collect();
            g.bench_with_input(BenchmarkId::new(format!("inverse {name}"), keys), &keys, |b, _| {
                b.iter(|| path.points_at_arclens(black_box(&w)))
            });
        }
    }
    g.finish();
}

fn model(c: &mut Criterion) {
    let m = SpeedModel::default();
    let mut g = c.benchmark_group("model");
    g.throughput(Throughput::Elements(1));
    g.bench_function("speed (Eq. 3)", |b| b.iter(|| m.speed(black_box(0.37), black_box(0.2))));
    for n in [13usize, 121] {
        let ts: Vec<f64> = (0..n).map(|k| k as f64 / 24.0).collect();
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("arc fractions (Eq. 4)", n), &n, |b, _| {
            b.iter(|| arc_fractions(&m, black_box(&ts), black_box(0.2)))
        });
    }
    g.finish();
    // analyze's model Δ in the calibrated spacing: the exact search against the family's start
    let mut g = c.benchmark_group("model Δ fit (calibrated)");
    let cal = SpeedModel { spacing: ease_gltf::model::Spacing::Calibrated, ..SpeedModel::default() };
    for n in [7usize, 25, 121] {
        let ts: Vec<f64> = (0..n).map(|k| k as f64 / 24.0).collect();
        let w: Vec<f64> = arc_fractions(&cal, &ts, 0.3)
            .iter()
            .enumerate()
            .map(|(i, x)| x * (1.0 + 0.05 * (i as f64).sin()))
            .collect();
        let y = ease_gltf::model::normalize::normalized_speed(&ts, &w).unwrap();
        g.bench_with_input(BenchmarkId::new("exact search", n), &n, |b, _| {
            b.iter(|| ease_gltf::model::calibrated::fit(&cal, black_box(&ts), black_box(&y)))
        });
        g.bench_with_input(BenchmarkId::new("family, then exact near it", n), &n, |b, _| {
            b.iter(|| ease_gltf::analysis::fit_model(&cal, black_box(&ts), black_box(&w)))
        });
        let family = ease_gltf::model::family::Family::of(&cal);
        g.bench_with_input(BenchmarkId::new("family alone", n), &n, |b, _| {
            b.iter(|| family.fit_speeds(&cal, black_box(&ts), black_box(&y)))
        });
    }
    g.finish();
}

fn baking(c: &mut Criterion) {
    let m = SpeedModel::default();
    let mut g = c.benchmark_group("bake");
    let (times, points) = motion(2_400);
    let path = Path::linear(times, &points);
    let keys = listed_key_times(path.times(), &(0..=200).map(|i| i as f64 * 0.5).collect::<Vec<_>>(), 24.0);
    let timing = KeyTiming::same(keys.clone());
    let accels = vec![0.2; keys.len() - 1];
    let samples = bake(&path, &timing, &accels, 24.0, 1, &m).times.len();
    // throughput per output sample: 2,400 samples, 200 subsequences of 0.5 s
    g.throughput(Throughput::Elements(samples as u64));
    g.bench_function("linear 2400 keys, 0.5 s subsequences", |b| {
        b.iter(|| bake(black_box(&path), &timing, &accels, 24.0, 1, &m))
    });
    let cpath = cubic(2_400);
    g.bench_function("cubic 2400 keys, 0.5 s subsequences", |b| {
        b.iter(|| bake(black_box(&cpath), &timing, &accels, 24.0, 1, &m))
    });
    // what each track costs once its grid is shared (a file's tracks with the same times and
    // Δs): the path walk, the f32 values, the measured Δ
    let grid = Grid::for_keys(&timing.output, accels.clone(), 24.0, 1, &m);
    let extras = Extras { tau: false, before: false };
    g.bench_function("linear 2400 keys on a shared grid", |b| {
        b.iter(|| bake_at(black_box(&path), &timing, &grid, 24.0, &m, extras))
    });
    g.bench_function("grid for 2400 samples, 200 subsequences", |b| {
        b.iter(|| Grid::for_keys(black_box(&timing.output), accels.clone(), 24.0, 1, &m))
    });
    g.finish();
}

/// `--keys auto` before its dynamic program, on one baked channel: 2,400 samples at 24 fps,
/// key times and positions rounded to f32 as the file holds them (the rounding is the noise).
fn detect_front_end(c: &mut Criterion) {
    use ease_gltf::analysis::detect::{key_candidates, noise_sigma, position_noise, projected_arclen};
    let (times, points) = motion(2_400);
    let times: Vec<f64> = times.iter().map(|&t| t as f32 as f64).collect();
    let points: Vec<DVec3> = points.iter().map(|p| p.as_vec3().as_dvec3()).collect();
    let opts = ease_gltf::analysis::DetectOptions::default();
    let sigma = position_noise(&points);
    let w = projected_arclen(&times, &points, sigma);
    let floor = opts.floor * (w[w.len() - 1] - w[0]) / (w.len() - 1) as f64;
    let var = sigma * sigma + floor * floor;
    let mut g = c.benchmark_group("detect front end");
    g.throughput(Throughput::Elements(times.len() as u64));
    g.bench_function("position_noise 2400", |b| b.iter(|| position_noise(black_box(&points))));
    g.bench_function("projected_arclen 2400", |b| {
        b.iter(|| projected_arclen(black_box(&times), black_box(&points), sigma))
    });
    g.bench_function("key_candidates 2400", |b| {
        b.iter(|| key_candidates(black_box(&times), black_box(&w), var, &opts))
    });
    g.bench_function("noise_sigma 2400", |b| b.iter(|| noise_sigma(black_box(&times), black_box(&w))));
    g.finish();
    // the whole detector on the same channel (front end, both passes, placement): its segment
    // costs are most of it
    let model = ease_gltf::SpeedModel::default();
    let mut g = c.benchmark_group("detect");
    g.sample_size(10);
    g.throughput(Throughput::Elements(times.len() as u64));
    g.bench_function("detect_keys_in_positions 2400", |b| {
        b.iter(|| ease_gltf::analysis::detect_keys_in_positions(black_box(&times), black_box(&points), &model, &opts))
    });
    g.finish();
}

criterion_group!(benches, arclen, model, baking, detect_front_end);
criterion_main!(benches);
