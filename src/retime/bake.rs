//! Baking: per subsequence, Eq. 4's arc-length fractions → arc lengths → points on the path.
//!
//! The part sits exactly on each key position at its key time (those positions are evaluated
//! from the path, not inverted), stays on the original path in between, and never moves
//! backwards (arc lengths are non-decreasing and the path walk is monotone).

use super::grid::Grid;
use super::warp::{subsequence_source_times, Warp};
use crate::geometry::path::{ArclenCursor, TimeCursor};
use crate::geometry::steps::for_each_step;
use crate::geometry::Path;
use crate::model::normalize::WeightedSteps;
use crate::model::{Category, SpeedModel};
use glam::DVec3;
use serde::Serialize;
use std::sync::Arc;

/// What happened in one subsequence (between two speed key-frames).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Subsequence {
    /// Start key-frame time (s).
    pub start: f64,
    /// End key-frame time (s).
    pub end: f64,
    /// Samples N, both key-frames included.
    pub samples: usize,
    /// Duration in frames at the output fps.
    pub frames: f64,
    /// Arc length of the path between the key-frames.
    pub length: f64,
    /// Requested Δ.
    pub accel: f64,
    /// Δ measured from the written (f32) data; `None` when still or N < 3.
    pub measured_accel: Option<f64>,
    /// Δ of the input motion sampled at the same times.
    pub measured_accel_before: Option<f64>,
    /// Category of the measured Δ.
    pub category: Category,
}

/// A retimed track, ready to be written.
#[derive(Clone, Debug)]
pub struct Baked {
    /// Output times (f32, strictly increasing; shared with the grid they were baked on).
    pub times: Arc<Vec<f32>>,
    /// Output positions, x y z per time.
    pub values: Vec<f32>,
    /// τ: for each output time, the source time at which the input had travelled as far along
    /// its path (the key-frames' source times exactly; linear where the part stands still).
    pub source_times: Vec<f64>,
    /// One entry per subsequence.
    pub subsequences: Vec<Subsequence>,
}

impl Baked {
    /// The time warp τ of this bake (output time → source time).
    pub fn warp(&self) -> Warp {
        Warp::new(self.times.iter().map(|&t| t as f64).collect(), self.source_times.clone())
    }
}

/// Key-frames of a bake: where they are on the input's clock, and when they happen in the output.
#[derive(Clone, Debug, PartialEq)]
pub struct KeyTiming {
    /// Key-frame times of the input motion (the positions and arc lengths are taken there).
    pub source: Vec<f64>,
    /// Key-frame times in the output; equal to `source` unless a subsequence's duration changes.
    pub output: Vec<f64>,
}

impl KeyTiming {
    /// Key-frames that keep their times.
    pub fn same(keys: Vec<f64>) -> Self {
        KeyTiming { output: keys.clone(), source: keys }
    }
}

/// Bakes `path` between the key-frames `keys` with one Δ per subsequence (`accels`).
pub fn bake(path: &Path, keys: &KeyTiming, accels: &[f64], fps: f64, on: u32, model: &SpeedModel) -> Baked {
    bake_with(path, keys, accels, fps, on, model, Extras { tau: true, before: true })
}

/// What a bake computes besides positions and the measured Δ.
#[derive(Clone, Copy, Debug)]
pub struct Extras {
    /// τ for every sample (`source_times`): needed only when other channels follow this one.
    pub tau: bool,
    /// The input's Δ at the same times (`measured_accel_before`): for detailed reports.
    pub before: bool,
}

/// [`bake`], computing only the `extras` asked for (the others are left empty / `None`).
pub fn bake_with(
    path: &Path,
    keys: &KeyTiming,
    accels: &[f64],
    fps: f64,
    on: u32,
    model: &SpeedModel,
    extras: Extras,
) -> Baked {
    let grid = Grid::for_keys(&keys.output, accels.to_vec(), fps, on, model);
    bake_at(path, keys, &grid, fps, model, extras)
}

/// [`bake_with`] on a grid already made for `keys.output` (its times, key-frames and Δs).
pub fn bake_at(path: &Path, keys: &KeyTiming, grid: &Grid, fps: f64, model: &SpeedModel, extras: Extras) -> Baked {
    let with_tau = extras.tau;
    let (times, key_index) = (grid.wide(), grid.key_index());
    assert_eq!(keys.source.len(), keys.output.len(), "as many source as output key-frames");
    assert_eq!(key_index.len(), keys.output.len(), "one index per key-frame");
    // exact size: these values are kept until the file is written
    let mut values = vec![0.0f32; 3 * times.len()];
    let mut source_times = if with_tau { vec![0.0; times.len()] } else { Vec::new() };
    let mut scratch = Scratch::default();
    // each key-frame's place on the path, found once (a subsequence shares its ends)
    let mut at_key = path.cursor();
    let ends: Vec<End> =
        keys.source.iter().map(|&t| End { arclen: at_key.arclen_at(t), point: at_key.point_at(t) }).collect();
    // the arc lengths only grow from one subsequence to the next: one walk along the path
    let mut walk = path.arclen_cursor();
    let mut cursor = path.cursor();
    let mut subsequences = Vec::with_capacity(key_index.len().saturating_sub(1));
    for (j, pair) in key_index.windows(2).enumerate() {
        let (a, b) = (pair[0], pair[1]);
        let source = (keys.source[j], keys.source[j + 1]);
        scratch.arclens.clear();
        let span = (ends[j], ends[j + 1]);
        let mut points = std::mem::take(&mut scratch.eased);
        points.resize(b - a + 1, DVec3::ZERO);
        ease_subsequence(&mut walk, span, grid.fractions(a, b), &mut points, &mut scratch);
        for (v, p) in values[3 * a..3 * b + 3].chunks_exact_mut(3).zip(&points) {
            v.copy_from_slice(&[p.x as f32, p.y as f32, p.z as f32]);
        }
        scratch.eased = points;
        // The eased arc lengths of the interior samples, when the part moves (left empty when
        // it stands still: τ is linear there).
        if with_tau {
            let w = (scratch.arclens.len() + 2 == b - a + 1).then_some(&scratch.arclens[..]);
            let tau = subsequence_source_times(path, source, &times[a..=b], w);
            source_times[a..=b].copy_from_slice(&tau);
        }
        let length = span.1.arclen - span.0.arclen;
        let sub = Sub { source, length, range: (a, b), delta: grid.accels()[j], before: extras.before };
        subsequences.push(report(&mut cursor, times, grid.weights(a, b), &values, sub, fps, model, &mut scratch));
    }
    Baked { times: grid.times().clone(), values, source_times, subsequences }
}

/// Measures each subsequence of `baked` (made on `grid`) again from `steps`, the distances
/// between consecutive output samples in the eased path's own measure (the angles between the
/// rotations as written, for a rotation eased along its angle table): Δ and category.
pub fn measure_steps(baked: &mut Baked, grid: &Grid, steps: &[f64], model: &SpeedModel) {
    let key_index = grid.key_index();
    for (j, sub) in baked.subsequences.iter_mut().enumerate() {
        let (a, b) = (key_index[j], key_index[j + 1]);
        if sub.category == Category::Still || b - a < 2 || b > steps.len() {
            continue;
        }
        let weights = grid.weights(a, b);
        let mut sums = WeightedSteps::default();
        for (k, &s) in steps[a..b].iter().enumerate() {
            sums.add(weights[k], s);
        }
        sub.measured_accel = sums.accel();
        sub.category = sub.measured_accel.map_or(Category::Even, |d| model.category(d));
    }
}

/// Buffers reused from one subsequence to the next.
#[derive(Default)]
struct Scratch {
    arclens: Vec<f64>,
    /// The eased positions of one subsequence.
    eased: Vec<DVec3>,
    points: Vec<DVec3>,
}

/// A key-frame on the input path: its arc length and position.
#[derive(Clone, Copy, Debug)]
struct End {
    arclen: f64,
    point: DVec3,
}

/// Positions for the output samples of one subsequence between the key-frames `span`, whose
/// interior samples have the arc-length fractions `fractions`.
fn ease_subsequence(
    walk: &mut ArclenCursor,
    span: (End, End),
    fractions: &[f64],
    out: &mut [DVec3],
    scratch: &mut Scratch,
) {
    let n = out.len();
    let (start, end) = (span.0.arclen, span.1.arclen);
    let length = end - start;
    out[0] = span.0.point;
    out[n - 1] = span.1.point;
    if n <= 2 {
        return;
    }
    if is_still(length, out[0], out[n - 1]) {
        // The part stands still (or moves less than f32 can resolve): it stays still.
        let first = out[0];
        out[1..n - 1].fill(first);
        return;
    }
    scratch.arclens.clear();
    scratch.arclens.extend(fractions.iter().map(|f| start + f * length));
    walk.points_into(&scratch.arclens, &mut out[1..n - 1]);
}

/// Motion shorter than this, relative to the coordinates' magnitude (at least 1), is below
/// what f32 positions resolve reliably (~8 ulps): the spacing would be rounding noise.
const STILL_RELATIVE_LENGTH: f64 = 1e-6;

/// Whether a subsequence of this length between these end points counts as standing still.
fn is_still(length: f64, from: DVec3, to: DVec3) -> bool {
    let scale = from.abs().max_element().max(to.abs().max_element()).max(1.0);
    length <= STILL_RELATIVE_LENGTH * scale
}

/// Δ of the `n` points `at(0..n)` with the grid's weights (Σ g_k s_k / Σ s_k over the steps s_k).
fn weighted_steps(weights: &[f64], n: usize, at: impl Fn(usize) -> DVec3) -> Option<f64> {
    let (mut sums, mut k) = (WeightedSteps::default(), 0);
    for_each_step(n, at, |s| {
        sums.add(weights[k], s);
        k += 1;
    });
    sums.accel()
}

/// One subsequence: its key-frames on the input's clock, its samples, its Δ.
struct Sub {
    source: (f64, f64),
    /// Arc length of the path between the key-frames.
    length: f64,
    range: (usize, usize),
    delta: f64,
    /// Measure the input too.
    before: bool,
}

#[allow(clippy::too_many_arguments)]
fn report(
    cursor: &mut TimeCursor,
    times: &[f64],
    weights: &[f64],
    values: &[f32],
    sub: Sub,
    fps: f64,
    model: &SpeedModel,
    scratch: &mut Scratch,
) -> Subsequence {
    let (a, b) = sub.range;
    let ts = &times[a..=b];
    let (t0, t1) = (ts[0], ts[ts.len() - 1]);
    let length = sub.length;
    let at = |i: usize| DVec3::new(values[3 * i] as f64, values[3 * i + 1] as f64, values[3 * i + 2] as f64);
    let still = is_still(length, at(a), at(b));
    // Δ needs N ≥ 3 samples
    let (measured, before) = if !still && b - a >= 2 {
        let measured = weighted_steps(weights, b - a + 1, |k| at(a + k));
        let before = sub.before.then(|| {
            // The input motion at the same relative times of the subsequence.
            let to_source = |t: f64| sub.source.0 + (t - t0) / (t1 - t0) * (sub.source.1 - sub.source.0);
            scratch.points.clear();
            scratch.points.extend(ts.iter().map(|&t| cursor.point_at(to_source(t))));
            weighted_steps(weights, scratch.points.len(), |k| scratch.points[k])
        });
        (measured, before.flatten())
    } else {
        (None, None)
    };
    let category = if still { Category::Still } else { measured.map_or(Category::Even, |d| model.category(d)) };
    Subsequence {
        start: t0,
        end: t1,
        samples: ts.len(),
        frames: (t1 - t0) * fps,
        length,
        accel: sub.delta,
        measured_accel: measured,
        measured_accel_before: before,
        category,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn bent_path() -> Path {
        Path::linear(
            vec![0.0, 0.5, 1.3, 2.0],
            &[DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0), DVec3::new(1.0, 2.0, 0.5), DVec3::new(-1.0, 2.0, 1.0)],
        )
    }

    #[test]
    fn keys_are_hit_exactly_and_motion_is_eased() {
        let p = bent_path();
        let m = SpeedModel::default();
        let keys = p.times().to_vec();
        let baked = bake(&p, &KeyTiming::same(keys.clone()), &[0.3, 0.3, 0.3], 24.0, 1, &m);
        let t: Vec<f64> = baked.times.iter().map(|&x| x as f64).collect();
        for (k, &kt) in keys.iter().enumerate() {
            let i = t.iter().position(|&x| x == kt as f32 as f64).unwrap();
            let want = p.point_at_time(kt);
            let got =
                DVec3::new(baked.values[3 * i] as f64, baked.values[3 * i + 1] as f64, baked.values[3 * i + 2] as f64);
            assert!((got - want).length() < 1e-6, "key {k}");
        }
        for s in &baked.subsequences {
            assert!(s.measured_accel.unwrap() > 0.11, "{s:?}");
            assert_eq!(s.category, Category::EaseOut);
        }
    }

    #[test]
    fn a_longer_subsequence_moves_later_keys() {
        let p = bent_path();
        let keys = KeyTiming { source: vec![0.0, 0.5, 1.3, 2.0], output: vec![0.0, 1.0, 1.8, 2.5] };
        let baked = bake(&p, &keys, &[0.0, 0.0, 0.0], 24.0, 1, &SpeedModel::default());
        assert_eq!(*baked.times.last().unwrap(), 2.5);
        let s = &baked.subsequences[0];
        assert_eq!((s.start, s.end, s.samples), (0.0, 1.0, 25));
        let i = baked.times.iter().position(|&t| t == 1.0).unwrap();
        assert_eq!(&baked.values[3 * i..3 * i + 3], &[1.0, 0.0, 0.0], "key position at its new time");
    }

    #[test]
    fn motion_below_f32_resolution_counts_as_still() {
        let a = DVec3::new(0.145, 1.0, 2.0);
        let p = Path::linear(vec![0.0, 0.5], &[a, a + DVec3::new(1e-7, 0.0, 0.0)]);
        let baked = bake(&p, &KeyTiming::same(vec![0.0, 0.5]), &[0.3], 24.0, 1, &SpeedModel::default());
        assert_eq!(baked.subsequences[0].category, Category::Still);
        assert_eq!(baked.subsequences[0].measured_accel, None);
        let q = Path::linear(vec![0.0, 0.5], &[a, a + DVec3::new(1e-4, 0.0, 0.0)]);
        let eased = bake(&q, &KeyTiming::same(vec![0.0, 0.5]), &[0.3], 24.0, 1, &SpeedModel::default());
        assert_eq!(eased.subsequences[0].category, Category::EaseOut);
    }

    #[test]
    fn tau_puts_the_input_where_the_output_is() {
        let p = bent_path();
        // Output key-frames moved (a chart changed durations); the middle part eases out.
        let keys = KeyTiming { source: vec![0.0, 0.5, 1.3, 2.0], output: vec![0.0, 0.75, 1.5, 2.5] };
        let baked = bake(&p, &keys, &[0.0, 0.4, -0.3], 24.0, 1, &SpeedModel::default());
        assert_eq!(baked.source_times.len(), baked.times.len());
        for (k, &out) in keys.output.iter().enumerate() {
            let i = baked.times.iter().position(|&t| t as f64 == out).unwrap();
            assert_eq!(baked.source_times[i], keys.source[k], "τ is the key-frame's source time");
        }
        let w = baked.warp();
        assert!(w.source_times().windows(2).all(|q| q[1] >= q[0]));
        for (i, &tau) in baked.source_times.iter().enumerate() {
            let got =
                DVec3::new(baked.values[3 * i] as f64, baked.values[3 * i + 1] as f64, baked.values[3 * i + 2] as f64);
            assert!((p.point_at_time(tau) - got).length() < 1e-6, "sample {i}");
        }
    }

    #[test]
    fn still_subsequence_stays_still() {
        let p = Path::linear(vec![0.0, 1.0], &[DVec3::ONE, DVec3::ONE]);
        let baked = bake(&p, &KeyTiming::same(vec![0.0, 1.0]), &[0.2], 24.0, 1, &SpeedModel::default());
        assert!(baked.values.iter().all(|&v| v == 1.0));
        assert_eq!(baked.subsequences[0].category, Category::Still);
        assert_eq!(baked.subsequences[0].measured_accel, None);
        let n = baked.times.len();
        for i in 0..n {
            assert!((baked.source_times[i] - baked.times[i] as f64).abs() < 1e-12, "τ is linear when still");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// On the path, never backwards, monotone arc length; keys exact.
        #[test]
        fn baked_motion_stays_on_path_and_never_reverses(delta in -0.68f64..0.69, fps in 10.0f64..60.0,
                                                        gaps in prop::collection::vec(0.05f64..1.0, 1..6),
                                                        pts in prop::collection::vec((-5.0f64..5.0, -5.0f64..5.0, -5.0f64..5.0), 7)) {
            let mut times = vec![0.0];
            for g in &gaps { times.push(((times.last().unwrap() + g) as f32) as f64); }
            let points: Vec<DVec3> = pts.iter().take(times.len()).map(|&(x, y, z)| DVec3::new(x, y, z)).collect();
            let p = Path::linear(times.clone(), &points);
            let accels = vec![delta; times.len() - 1];
            let baked = bake(&p, &KeyTiming::same(times.clone()), &accels, fps, 1, &SpeedModel::default());
            let scale = 1e-6 * (1.0 + p.length());
            // Project each output point onto the path: the arc length of the projection must not
            // decrease and the point must lie on the path (f32 rounding only).
            let mut last_w = 0.0f64;
            for i in 0..baked.times.len() {
                let q = DVec3::new(baked.values[3*i] as f64, baked.values[3*i+1] as f64, baked.values[3*i+2] as f64);
                // nearest point on the polyline near the previous arc length
                let (mut best, mut best_w) = (f64::INFINITY, 0.0);
                for s in 0..points.len() - 1 {
                    let (a, b) = (points[s], points[s + 1]);
                    let ab = b - a;
                    let len2 = ab.length_squared();
                    let u = if len2 > 0.0 { ((q - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
                    let d = (a + u * ab).distance(q);
                    let w = p.key_arclens()[s] + u * len2.sqrt();
                    if d < best - 1e-12 || (d <= best + 1e-12 && (w - last_w).abs() < (best_w - last_w).abs()) {
                        best = d; best_w = w;
                    }
                }
                prop_assert!(best <= scale, "off the path by {}", best);
                prop_assert!(best_w + 2.0 * scale >= last_w, "moved backwards at sample {}", i);
                last_w = last_w.max(best_w);
            }
            prop_assert!(baked.times.windows(2).all(|w| w[1] > w[0]));
        }
    }

    fn quat_angle(a: &[f64], b: &[f64]) -> f64 {
        crate::geometry::measure::rotation_angle(a, b)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// A LINEAR rotation eased along its angle table and written at τ: every output rotation
        /// on the slerp arc of its key segment, the angle from the segment's first key never
        /// decreasing, key rotations exact, the measured Δ (on the written angles) the request.
        #[test]
        fn eased_rotations_stay_on_their_arcs(delta in -0.6f64..0.6,
                                             gaps in prop::collection::vec(0.3f64..1.2, 1..4),
                                             axes in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, 0.2f64..2.5), 5)) {
            use crate::geometry::measure::{arclen_path, Measure, ValueKeys};
            use crate::gltf::animation::{Interpolation, Keys};
            use crate::gltf::sampling::Kind;
            use glam::DQuat;
            let mut times = vec![0.0];
            for g in &gaps { times.push(((times.last().unwrap() + g) as f32) as f64); }
            let mut q = DQuat::IDENTITY;
            let mut values = Vec::new();
            for &(x, y, z, a) in axes.iter().take(times.len()) {
                let axis = DVec3::new(x, y, z);
                let axis = if axis.length() < 1e-2 { DVec3::Y } else { axis.normalize() };
                q = (DQuat::from_axis_angle(axis, a) * q).normalize();
                values.extend_from_slice(&[q.x, q.y, q.z, q.w]);
            }
            let keys = Keys { times: times.clone(), values: values.clone(), width: 4, interpolation: Interpolation::Linear };
            let vk = ValueKeys { times: &times, values: &values, width: 4, cubic: false };
            let path = arclen_path(Measure::Rotation, vk, 96.0);
            let model = SpeedModel::default();
            let kt = KeyTiming::same(times.clone());
            let grid = Grid::for_keys(&kt.output, vec![delta; times.len() - 1], 24.0, 1, &model);
            let mut baked = bake_at(&path, &kt, &grid, 24.0, &model, Extras { tau: true, before: false });
            let own = crate::retime::resample::resample(&keys, Kind::Rotation, &baked.warp(), false);
            prop_assert_eq!(own.times.len(), baked.times.len());
            let v = |k: usize| own.values[4 * k..4 * k + 4].iter().map(|&x| x as f64).collect::<Vec<f64>>();
            let steps: Vec<f64> = (1..own.times.len()).map(|k| Measure::Rotation.step(&v(k - 1), &v(k))).collect();
            measure_steps(&mut baked, &grid, &steps, &model);
            let key_index = grid.key_index();
            for j in 0..times.len() - 1 {
                let (a, b) = (&values[4 * j..4 * j + 4], &values[4 * j + 4..4 * j + 8]);
                let span = quat_angle(a, b);
                let mut last = 0.0;
                for k in key_index[j]..=key_index[j + 1] {
                    let from_a = quat_angle(&v(k), a);
                    prop_assert!((from_a + quat_angle(&v(k), b) - span).abs() < 1e-5, "off the arc at sample {}", k);
                    prop_assert!(from_a >= last - 1e-5, "backwards at sample {}", k);
                    last = from_a;
                }
                prop_assert!(quat_angle(&v(key_index[j]), a) < 1e-6 && quat_angle(&v(key_index[j + 1]), b) < 1e-6);
                let m = baked.subsequences[j].measured_accel.unwrap();
                prop_assert!((m - delta).abs() < 5e-3, "measured {} for {}", m, delta);
            }
        }
    }
}
