//! The spacing chart (the paper's interface): per node, its subsequences with a number of
//! frames F and an acceleration A (the model Δ). `ease-gltf chart FILE` writes it;
//! `ease-gltf FILE --chart CHART -o OUT` applies an edited one. Schema: the README, "The spacing chart".
//!
//! Applying: subsequence j keeps its key-frames on the input's clock (`start`, `end`), the
//! motion between them is re-spaced with Δ = `accel`, and it lasts `frames` / fps in the output;
//! every later key-frame moves by the change. Listing a new key-frame time (one subsequence
//! written as two that meet there) splits a subsequence.

use super::{AnalyzeOptions, FileAnalysis};
pub use crate::gltf::names::{NameOrIndex, Names};
use crate::gltf::Document;
use crate::retime::KeyTiming;
use crate::{Error, NodeTiming, SpeedModel};
use serde::{Deserialize, Serialize};

/// The chart file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Chart {
    /// Always "ease-gltf spacing chart".
    pub chart: String,
    /// Schema version (1).
    pub version: u32,
    /// The file it was made from (informative).
    #[serde(default)]
    pub file: Option<String>,
    /// Frames per second of F.
    pub fps: f64,
    pub nodes: Vec<ChartNode>,
}

/// One node's translation in one animation.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ChartNode {
    /// Node name, or index.
    pub node: NameOrIndex,
    /// Animation name, or index; absent: every animation that moves the node.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub animation: Option<NameOrIndex>,
    pub subsequences: Vec<ChartSubsequence>,
}

/// One subsequence: its key-frames on the input's clock, F and A; the other fields are
/// informative (written by `chart`, ignored when applied).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ChartSubsequence {
    /// Start key-frame time in the input (s).
    pub start: f64,
    /// End key-frame time in the input (s).
    pub end: f64,
    /// F: its duration in frames in the output (>= 2: at least one frame between its key-frames).
    pub frames: f64,
    /// A: its acceleration, the model Δ.
    pub accel: f64,
    /// Informative: Δ measured with Eq. 1-2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured_accel: Option<f64>,
    /// Informative: mean absolute difference between the speeds and the model's at `accel`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_error: Option<f64>,
    /// Informative: ease-in, even, ease-out or still.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub category: Option<String>,
}

fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// The chart of an analysis: A is the fitted model Δ (0 where the part stands still or a
/// subsequence has no frame between its key-frames).
pub fn chart_of(analysis: &FileAnalysis, names: &Names) -> Chart {
    let nodes = analysis
        .channels
        .iter()
        .map(|c| ChartNode {
            node: names.nodes.reference(c.node),
            animation: Some(names.animations.reference(c.animation)),
            subsequences: c
                .subsequences
                .iter()
                .map(|q| ChartSubsequence {
                    start: q.start,
                    end: q.end,
                    frames: round6(q.frames),
                    accel: round6(q.model_accel.unwrap_or(0.0)),
                    measured_accel: q.measured_accel.map(round6),
                    model_error: q.model_error.map(round6),
                    category: Some(q.category.as_str().into()),
                })
                .collect(),
        })
        .collect();
    Chart {
        chart: "ease-gltf spacing chart".into(),
        version: 1,
        file: Some(analysis.file.clone()),
        fps: analysis.fps,
        nodes,
    }
}

/// The timings an edited chart asks for, checked against the input document. (The output records
/// the key-frames it was eased with, as every output does, so the chart of the output has
/// exactly these key-frames.) Errors are usage errors naming the chart.
pub fn timings_from_chart(
    text: &str,
    chart_name: &str,
    doc: &Document,
    input: &std::path::Path,
    model: &SpeedModel,
) -> Result<Vec<NodeTiming>, Error> {
    let err = |m: String| Error::Usage(format!("{chart_name}: {m}"));
    let chart: Chart = serde_json::from_str(text).map_err(|e| err(format!("not a spacing chart: {e}")))?;
    if chart.chart != "ease-gltf spacing chart" || chart.version != 1 {
        return Err(err(format!(
            "not a version 1 spacing chart (\"chart\": \"{}\", \"version\": {})",
            chart.chart, chart.version
        )));
    }
    let fps = chart.fps;
    crate::options::check_fps(fps).map_err(|e| err(format!("fps {e}")))?;
    let names = Names::of(doc);
    let analysis = super::analyze_document(
        doc,
        input,
        &AnalyzeOptions { keys: crate::KeySpec::Input, fps, ..Default::default() },
    )?;
    let mut timings = Vec::new();
    let mut seen: Vec<(usize, Option<usize>)> = Vec::new();
    for cn in &chart.nodes {
        let who = format!("node {}", serde_json::to_string(&cn.node).unwrap());
        let err = |m: String| err(format!("{who}: {m}"));
        let node = names
            .nodes
            .find_ref(&cn.node)
            .ok_or_else(|| err(format!("no such node in {} (nodes: {})", input.display(), names.nodes.listing())))?;
        let anim = match &cn.animation {
            None => None,
            Some(a) => Some(names.animations.find_ref(a).ok_or_else(|| {
                err(format!(
                    "no animation {} in {} (animations: {})",
                    serde_json::to_string(a).unwrap(),
                    input.display(),
                    names.animations.listing()
                ))
            })?),
        };
        if seen.iter().any(|&(n, a)| n == node && (a.is_none() || anim.is_none() || a == anim)) {
            return Err(err("listed twice".into()));
        }
        seen.push((node, anim));
        let channels: Vec<_> =
            analysis.channels.iter().filter(|c| c.node == node && anim.is_none_or(|a| a == c.animation)).collect();
        if channels.is_empty() {
            return Err(err("has no retimable translation animation (LINEAR or CUBICSPLINE) there".into()));
        }
        let subs = &cn.subsequences;
        if subs.is_empty() {
            return Err(err("no subsequences".into()));
        }
        let (lo, hi) = model.printed_range();
        for (j, q) in subs.iter().enumerate() {
            let at = format!("subsequence {} ({} - {} s)", j + 1, q.start, q.end);
            if ![q.start, q.end, q.frames, q.accel].iter().all(|x| x.is_finite()) {
                return Err(err(format!("{at}: numbers must be finite")));
            }
            if q.end <= q.start {
                return Err(err(format!("{at}: end must be after start")));
            }
            if q.frames < 2.0 {
                return Err(err(format!(
                    "{at}: frames {} must be at least 2 (a frame between its key-frames)",
                    q.frames
                )));
            }
            if !(lo..=hi).contains(&q.accel) {
                return Err(err(format!(
                    "{at}: accel {} is outside [{lo}, {hi}], the range where the model's speed stays positive",
                    q.accel
                )));
            }
            if j > 0 {
                let prev = subs[j - 1].end;
                if (q.start - prev).abs() > 1e-6 {
                    let what = if q.start < prev {
                        "overlaps the previous one"
                    } else {
                        "leaves a gap after the previous one"
                    };
                    return Err(err(format!("{at} {what}, which ends at {prev} s: subsequences must meet")));
                }
            }
        }
        for c in &channels {
            let (first, last) = (c.key_frames[0], *c.key_frames.last().unwrap());
            let tol = 1e-3 / fps + 1e-6;
            let (s0, s1) = (subs[0].start, subs.last().unwrap().end);
            if (s0 - first).abs() > tol || (s1 - last).abs() > tol {
                return Err(err(format!(
                    "the subsequences cover {s0} - {s1} s but the translation of animation {} spans {first} - {last} s",
                    c.animation
                )));
            }
        }
        // key-frames on the input's clock: snapped to the input's keys (as --keys does)
        let mut listed: Vec<f64> = subs.iter().map(|q| q.start).collect();
        listed.push(subs.last().unwrap().end);
        for c in &channels {
            let source = crate::retime::listed_key_times(c.path.times(), &listed, fps);
            if source.len() != listed.len() {
                return Err(err("two key-frames are closer than 1/1000 frame".into()));
            }
            let mut output = vec![source[0]];
            for q in subs {
                let t = output.last().unwrap() + q.frames / fps;
                output.push(t as f32 as f64);
            }
            timings.push(NodeTiming {
                node: node.to_string(),
                animation: Some(c.animation.to_string()),
                keys: KeyTiming { source, output },
                accels: subs.iter().map(|q| q.accel).collect(),
            });
        }
    }
    Ok(timings)
}
