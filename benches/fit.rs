//! Criterion benchmark of `ease-gltf fit`'s model selection: the 775 structures × 10 folds on
//! 605 subsequences drawn with the paper's statistics (`fit::synth`), and the whole fit after
//! reading (search, refit, thresholds, learning curve, regression). `cargo bench --bench fit`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use ease_gltf::fit::normalize::Normalized;
use ease_gltf::fit::search::{folds, search};
use ease_gltf::fit::synth::{paper_like, PaperSpec};
use ease_gltf::fit::{fit_normalized, FitOptions};
use ease_gltf::SpeedModel;

fn fit(c: &mut Criterion) {
    let data: Vec<Normalized> =
        paper_like(&SpeedModel::default(), &PaperSpec::default()).iter().filter_map(Normalized::of).collect();
    let fold = folds(data.len(), 10, 1);
    let mut g = c.benchmark_group("fit");
    g.sample_size(20);
    g.bench_function("search 775 x 10 folds, 605 subsequences", |b| b.iter(|| search(black_box(&data), &fold, 10)));
    g.bench_function("whole fit, 605 subsequences", |b| {
        b.iter(|| fit_normalized(black_box(&data), &FitOptions::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, fit);
criterion_main!(benches);
