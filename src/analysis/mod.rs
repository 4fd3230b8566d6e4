//! Analysis of the spacing of a motion: what the speed model sees in it.
//!
//! - [`fit`]: the best-fitting model Δ of a subsequence (least squares of the model's curve to
//!   the normalized speeds, inside the positive-speed range) and the model error.
//! - [`dcc`]: the key poses of DCC-sampled curves (breaks of a per-axis piecewise cubic in
//!   time), and the `--keys auto` detector that uses them, else [`detect`]'s.
//! - [`detect`]: speed key-frames of a dense (baked) trajectory: penalized least squares over
//!   segmentations, solved by dynamic programming, and the paper's windowed F-test scan
//!   (section 5.3) as the baseline it is measured against.
//! - [`synth`]: synthetic trajectories with known key-frames, and the detection evaluation.
//! - [`chart`]: the spacing chart (per subsequence its frames F and acceleration A) as JSON, and
//!   its reading back into per-node timings.
//! - [`plot`]: SVG plots: normalized speed with the model curve, the spacing chart, the path.
//!
//! Samples: a channel whose keys are one frame apart (baked) is analyzed at its keys; any other
//! at every frame of `fps` plus its keys (what the tool would write), positions and arc lengths
//! taken from the channel's path.

pub mod chart;
pub mod dcc;
pub mod detect;
pub mod fit;
pub mod keys;
pub mod plot;
pub mod preview;
pub mod synth;

use crate::geometry::Path;
use crate::gltf::Document;
use crate::model::normalize::measure_accel;
use crate::model::{Category, SpeedModel};
use crate::plan::Selection;
use crate::retime::samples::sample_times;
use crate::KeySpec;
use glam::DVec3;
use serde::Serialize;

pub use dcc::{dcc_keys, detect_keys_auto, DccOptions};
pub use detect::{detect_keys, detect_keys_baseline, detect_keys_in_positions, BaselineOptions, DetectOptions};
pub use fit::{fit_model, ModelFit};

/// True when the keys are one frame apart: at least 4 keys, evenly spaced (every gap within
/// 2% of the median gap, plus 1e-5 s for f32 rounding) at 10 or more keys per second. This is
/// what exporters write when they sample every frame (Blender's default).
pub fn keys_one_frame_apart(times: &[f64]) -> bool {
    if times.len() < 4 {
        return false;
    }
    let mut gaps: Vec<f64> = times.windows(2).map(|p| p[1] - p[0]).collect();
    gaps.sort_by(f64::total_cmp);
    let median = gaps[gaps.len() / 2];
    median > 0.0 && median <= 0.1 + 1e-9 && gaps.iter().all(|g| (g - median).abs() <= 0.02 * median + 1e-5)
}

/// The samples a channel is analyzed at: times, positions, cumulative arc lengths along the path.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples {
    pub times: Vec<f64>,
    pub positions: Vec<DVec3>,
    /// Arc length along the path at each time (for a baked channel: the chords between keys).
    pub arclen: Vec<f64>,
}

impl Samples {
    /// The samples of `path`: its keys when they are one frame apart, else every frame of `fps`
    /// plus every key (f32 times, as the tool writes them).
    pub fn of_path(path: &Path, fps: f64) -> Self {
        let times = if keys_one_frame_apart(path.times()) {
            path.times().to_vec()
        } else {
            sample_times(path.times(), fps, 1).0
        };
        Self::at(path, times)
    }

    /// The samples of `path` at `times` (strictly increasing).
    pub fn at(path: &Path, times: Vec<f64>) -> Self {
        let positions = times.iter().map(|&t| path.point_at_time(t)).collect();
        let arclen = times.iter().map(|&t| path.arclen_at_time(t)).collect();
        Samples { times, positions, arclen }
    }

    /// Samples from measured positions (arc length: the cumulative distance between them).
    pub fn from_positions(times: Vec<f64>, positions: Vec<DVec3>) -> Self {
        let mut arclen = Vec::with_capacity(positions.len());
        let mut acc = 0.0;
        for (i, p) in positions.iter().enumerate() {
            if i > 0 {
                acc += p.distance(positions[i - 1]);
            }
            arclen.push(acc);
        }
        Samples { times, positions, arclen }
    }

    /// These samples with the key-frame times `keys` added (positions from `path`), and the index
    /// of every key-frame in the result. A key-frame within 1/1000 of a frame of a sample is that
    /// sample.
    pub fn with_keys(&self, path: &Path, keys: &[f64], fps: f64) -> (Samples, Vec<usize>) {
        let tol = 1e-3 / fps;
        let mut times = self.times.clone();
        for &k in keys {
            let i = times.partition_point(|&t| t < k - tol);
            if times.get(i).is_none_or(|&t| (t - k).abs() > tol) {
                times.insert(i, k);
            }
        }
        let index = keys
            .iter()
            .map(|&k| {
                let i = times.partition_point(|&t| t < k - tol);
                i.min(times.len() - 1)
            })
            .collect();
        (Samples::at(path, times), index)
    }
}

/// One subsequence as the analysis sees it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SubsequenceAnalysis {
    /// Start and end key-frame times (s).
    pub start: f64,
    pub end: f64,
    /// Samples N, both key-frames included.
    pub samples: usize,
    /// Duration in frames at the analysis fps.
    pub frames: f64,
    /// Arc length between the key-frames.
    pub length: f64,
    /// Δ measured with Eq. 1-2 (least-squares slope of δ over t̂); `None` when still or N < 3.
    pub measured_accel: Option<f64>,
    /// The best-fitting model Δ; `None` when still or N < 3.
    pub model_accel: Option<f64>,
    /// Mean absolute difference between the normalized speeds and the model's at `model_accel`.
    pub model_error: Option<f64>,
    /// Category of the measured Δ (paper 5.3), or `still`.
    pub category: Category,
}

/// Analyzes the subsequence of samples `a..=b`.
pub fn analyze_subsequence(s: &Samples, a: usize, b: usize, fps: f64, model: &SpeedModel) -> SubsequenceAnalysis {
    let (t, w) = (&s.times[a..=b], &s.arclen[a..=b]);
    let length = w[w.len() - 1] - w[0];
    let measured = if length > 0.0 { measure_accel(t, w) } else { None };
    let fit = if length > 0.0 { fit_model(model, t, w) } else { None };
    let category = if length <= 0.0 { Category::Still } else { measured.map_or(Category::Even, |d| model.category(d)) };
    SubsequenceAnalysis {
        start: t[0],
        end: t[t.len() - 1],
        samples: t.len(),
        frames: (t[t.len() - 1] - t[0]) * fps,
        length,
        measured_accel: measured,
        model_accel: fit.map(|f| f.accel),
        model_error: fit.map(|f| f.error),
        category,
    }
}

/// Analyzes samples between the key-frames at sample indices `keys` (first and last included).
pub fn analyze_samples(s: &Samples, keys: &[usize], fps: f64, model: &SpeedModel) -> Vec<SubsequenceAnalysis> {
    keys.windows(2).map(|p| analyze_subsequence(s, p[0], p[1], fps, model)).collect()
}

/// The speed key-frames found in `path` (the `--keys auto` rule): when its keys are one frame
/// apart, the detector's key-frames ([`detect_keys_auto`]: a DCC curve's key poses, else the
/// speed-model segmentation); otherwise every key of the path.
pub fn auto_keys(path: &Path, fps: f64, model: &SpeedModel) -> Vec<f64> {
    let _ = fps; // baked keys are analyzed at their own times
    auto_keys_at(path, path.times(), model)
}

/// [`auto_keys`] for a channel keyed at `times` whose `path` may have knots between its keys
/// (a rotation's angle table, [`crate::geometry::measure`]): the key-frames are chosen among
/// the keys, and found in the arc length sampled there.
pub fn auto_keys_at(path: &Path, times: &[f64], model: &SpeedModel) -> Vec<f64> {
    if !keys_one_frame_apart(times) {
        return times.to_vec();
    }
    let s = Samples::at(path, times.to_vec());
    detect_keys_auto(&s.times, &s.positions, model, &DetectOptions::default()).iter().map(|&i| s.times[i]).collect()
}

/// What to analyze and how.
#[derive(Clone, Debug)]
pub struct AnalyzeOptions {
    /// Speed key-frames (`Auto`: the ones recorded by a chart run, else detected in baked
    /// channels, else the input keys).
    pub keys: KeySpec,
    /// Frame rate for sampling non-baked channels and for counting frames: the fallback when
    /// `fps_from_input` is set.
    pub fps: f64,
    /// Take the frame rate from the input as easing does ([`crate::rate::input_rate`]: the rate
    /// recorded in its samplers, else the one its keys sit on, else 24) instead of `fps` (the
    /// analysis commands without `--fps`).
    pub fps_from_input: bool,
    pub selection: Selection,
    pub model: SpeedModel,
    /// What the file may name and ask for, as when easing ([`crate::gltf::limits::Limits`]).
    pub limits: crate::gltf::limits::Limits,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        AnalyzeOptions {
            keys: KeySpec::Auto,
            fps: 24.0,
            fps_from_input: false,
            selection: Selection::default(),
            model: SpeedModel::default(),
            limits: crate::gltf::limits::Limits::default(),
        }
    }
}

/// One analyzed translation channel.
#[derive(Clone, Debug, Serialize)]
pub struct ChannelAnalysis {
    pub animation: usize,
    pub animation_name: Option<String>,
    pub channel: usize,
    pub node: usize,
    pub node_name: Option<String>,
    pub interpolation: String,
    /// Keys one frame apart (baked).
    pub baked: bool,
    /// Where the key-frames come from: "detected", "input", "listed" or "recorded" (by the
    /// chart run that wrote the file).
    pub keys_from: &'static str,
    /// Key-frame times (s).
    pub key_frames: Vec<f64>,
    /// The samples analyzed (times, positions, arc lengths).
    #[serde(skip)]
    pub samples: Samples,
    /// Index of each key-frame in `samples`.
    #[serde(skip)]
    pub key_index: Vec<usize>,
    /// The channel's path (for a rotation, scale or weights channel: its arc length over
    /// time in x, [`measured_path`]).
    #[serde(skip)]
    pub path: Path,
    /// `rotation`, `scale` or `weights` when the channel is not a translation (`--path`).
    #[serde(rename = "path", skip_serializing_if = "Option::is_none")]
    pub path_kind: Option<&'static str>,
    /// The unit of the lengths when not the scene's (`rad` for a rotation).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit: Option<&'static str>,
    pub subsequences: Vec<SubsequenceAnalysis>,
}

/// The arc length over time of a rotation, scale or weights track, as a 1-D path through its
/// key times ([`crate::geometry::measure`]): exact where the length is linear between keys
/// (LINEAR rotations and weights); a CUBICSPLINE or LINEAR scale table is integrated with knots
/// between the keys, and the analysis takes its values at the keys, linear between them.
pub fn measured_path(
    doc: &Document,
    t: &crate::plan::TrackPlan,
    fps: f64,
) -> Result<(Path, crate::geometry::measure::Measure), String> {
    use crate::geometry::measure::{arclen_path, Measure, ValueKeys};
    let keys = crate::gltf::animation::read_keys(doc, t.animation, t.sampler)?;
    let cubic = keys.interpolation == crate::gltf::animation::Interpolation::CubicSpline;
    let vk = ValueKeys { times: &keys.times, values: &keys.values, width: keys.width, cubic };
    let measure = match t.path {
        crate::plan::Driving::Rotation if keys.width == 4 => Measure::Rotation,
        crate::plan::Driving::Rotation => {
            return Err(format!("animation {} sampler {}: a rotation needs 4 numbers per key", t.animation, t.sampler))
        }
        crate::plan::Driving::Scale => Measure::for_scale(&vk.key_values()),
        _ => Measure::Euclidean,
    };
    let fine = arclen_path(measure, vk, 4.0 * fps);
    if fine.times().len() == keys.times.len() {
        return Ok((fine, measure));
    }
    let points: Vec<DVec3> = keys.times.iter().map(|&k| DVec3::new(fine.arclen_at_time(k), 0.0, 0.0)).collect();
    Ok((Path::linear(keys.times.clone(), &points), measure))
}

/// A whole file.
#[derive(Clone, Debug, Serialize)]
pub struct FileAnalysis {
    pub tool: &'static str,
    pub version: &'static str,
    pub file: String,
    pub fps: f64,
    /// Where `fps` came from: "--fps" (given), "input" (the rate its keys sit on) or "default" (24).
    pub fps_from: &'static str,
    pub keys: serde_json::Value,
    pub channels: Vec<ChannelAnalysis>,
    /// Translation channels not analyzed (STEP, a single key), with the reason.
    pub skipped: Vec<String>,
}

/// Analyzes every selected translation channel of the file at `path`.
pub fn analyze_file(path: &std::path::Path, opts: &AnalyzeOptions) -> crate::Result<FileAnalysis> {
    let doc = crate::gltf::read::read_limited(path, crate::gltf::read::FILE_BACKED_MIN, &opts.limits)
        .map_err(|m| crate::Error::file(path, m))?;
    analyze_document(&doc, path, opts)
}

/// Analyzes a document read from `path` (for messages).
pub fn analyze_document(doc: &Document, path: &std::path::Path, opts: &AnalyzeOptions) -> crate::Result<FileAnalysis> {
    let plan = crate::plan::plan(doc, &opts.selection, &crate::plan::Coherence::None, path)?;
    // the rule easing applies, before any channel is sampled (analysis is in local space)
    crate::pipeline::rate::check_frames(doc, &plan, opts.fps, 1, &opts.limits, false)
        .map_err(|m| crate::Error::file(path, m))?;
    let recorded = keys::KeyFrames::recorded_in(doc);
    let (fps, fps_from) = if opts.fps_from_input {
        crate::rate::input_rate(doc, &plan, None).map_err(|m| crate::Error::file(path, m))?
    } else {
        (opts.fps, crate::rate::RateFrom::Given)
    };
    let mut channels = Vec::new();
    for t in &plan.tracks {
        let (traj, unit) = match t.path {
            crate::plan::Driving::Translation => {
                let track = crate::gltf::animation::read_track(doc, t.animation, t.sampler)
                    .map_err(|m| crate::Error::file(path, m))?;
                (crate::trajectory(track), None)
            }
            _ => {
                let (p, m) = measured_path(doc, t, fps).map_err(|m| crate::Error::file(path, m))?;
                (p, Some(m.unit()))
            }
        };
        let baked = keys_one_frame_apart(traj.times());
        for &(c, node) in &t.channels {
            let rec = recorded.get(&(t.animation, node)).map(Vec::as_slice);
            let (from, keys) = keys::key_frames(&opts.keys, &traj, rec, fps, &opts.model);
            let keys_from = from.as_str();
            let (samples, key_index) = Samples::of_path(&traj, fps).with_keys(&traj, &keys, fps);
            let subsequences = analyze_samples(&samples, &key_index, fps, &opts.model);
            channels.push(ChannelAnalysis {
                animation: t.animation,
                animation_name: doc.name("animations", t.animation),
                channel: c,
                node,
                node_name: doc.name("nodes", node),
                interpolation: t.interpolation.as_str().into(),
                baked,
                keys_from,
                key_frames: keys,
                samples,
                key_index,
                path: traj.clone(),
                path_kind: (t.path != crate::plan::Driving::Translation).then(|| t.path.as_str()),
                unit,
                subsequences,
            });
        }
    }
    channels.sort_by_key(|c| (c.animation, c.channel));
    let skipped = plan
        .kept
        .iter()
        .map(|k| {
            let node = doc.name("nodes", k.node).unwrap_or_else(|| format!("node {}", k.node));
            format!("animation {} / {node}: {}", k.animation, k.reason)
        })
        .collect();
    Ok(FileAnalysis {
        tool: "ease-gltf",
        version: env!("CARGO_PKG_VERSION"),
        file: path.display().to_string(),
        fps,
        fps_from: fps_from.as_str(),
        keys: opts.keys.to_json(),
        channels,
        skipped,
    })
}

fn opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{:+.3}", (x * 1000.0).round() / 1000.0 + 0.0))
}

impl FileAnalysis {
    /// The human-readable table.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let note = crate::rate::rate_note(self.fps_from);
        let _ = writeln!(s, "{}  ({} fps{note}, keys: {})", self.file, self.fps, self.keys);
        for c in &self.channels {
            let anim = c.animation_name.clone().unwrap_or_else(|| format!("animation {}", c.animation));
            let node = c.node_name.clone().unwrap_or_else(|| format!("node {}", c.node));
            let _ = writeln!(
                s,
                "  {anim} / {node}: {}{}, {} samples, {} key-frames ({}){}",
                c.interpolation,
                if c.baked { " baked" } else { "" },
                c.samples.times.len(),
                c.key_frames.len(),
                c.keys_from,
                match (c.path_kind, c.unit) {
                    (Some(p), Some(u)) => format!(" ({p}, lengths in {u})"),
                    _ => String::new(),
                }
            );
            let _ = writeln!(s, "      start     end  frames    length  Δ measured  Δ model  model error  category");
            for q in &c.subsequences {
                let _ = writeln!(
                    s,
                    "    {:>6.3}  {:>6.3}  {:>6.2}  {:>8.4}  {:>10}  {:>7}  {:>11}  {}",
                    q.start,
                    q.end,
                    q.frames,
                    q.length,
                    opt(q.measured_accel),
                    opt(q.model_accel),
                    q.model_error.map_or("-".into(), |e| format!("{e:.3}")),
                    q.category.as_str()
                );
            }
        }
        for k in &self.skipped {
            let _ = writeln!(s, "  skipped: {k}");
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_frame_apart() {
        let baked: Vec<f64> = (0..49).map(|k| (k as f32 / 24.0) as f64).collect();
        assert!(keys_one_frame_apart(&baked));
        let thirty: Vec<f64> = (0..10).map(|k| (k as f32 / 30.0) as f64).collect();
        assert!(keys_one_frame_apart(&thirty));
        assert!(!keys_one_frame_apart(&[0.0, 0.5, 1.0, 1.5, 2.0]));
        assert!(!keys_one_frame_apart(&[0.0, 1.0 / 24.0, 2.0 / 24.0]));
        let mut gap = baked.clone();
        gap.remove(10);
        assert!(!keys_one_frame_apart(&gap));
    }

    #[test]
    fn with_keys_inserts_off_grid_key_frames() {
        let times: Vec<f64> = (0..5).map(|k| k as f64 * 0.25).collect();
        let pts: Vec<DVec3> = times.iter().map(|&t| DVec3::new(t, 0.0, 0.0)).collect();
        let p = Path::linear(times.clone(), &pts);
        let s = Samples::at(&p, times);
        let (s2, idx) = s.with_keys(&p, &[0.0, 0.6, 1.0], 24.0);
        assert_eq!(s2.times.len(), 6);
        assert_eq!(idx, vec![0, 3, 5]);
        assert_eq!(s2.times[3], 0.6);
        assert!((s2.arclen[3] - 0.6).abs() < 1e-12);
    }
}
