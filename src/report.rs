//! The report: per channel and subsequence, what was done and what was measured.

use crate::model::Category;
use crate::retime::Subsequence;
use serde::Serialize;
use std::fmt::Write;

/// One translation channel.
#[derive(Clone, Debug, Serialize)]
pub struct ChannelReport {
    pub animation: usize,
    pub animation_name: Option<String>,
    pub channel: usize,
    pub node: usize,
    pub node_name: Option<String>,
    pub interpolation: String,
    /// The path the channel animates when it is not a translation (`rotation`, `scale`,
    /// `weights`: `--path`); absent for translations.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<&'static str>,
    /// The unit of `length` when it is not the scene's: `rad` (rotation: the geodesic angle),
    /// `log-scale` (scale: the distance of the logarithms), `weight` (morph weights, Euclidean).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit: Option<&'static str>,
    /// "retimed" or "kept".
    pub status: &'static str,
    pub reason: Option<String>,
    /// Number of output samples.
    pub samples: usize,
    /// Counts and measured-Δ statistics over the subsequences.
    pub summary: ChannelSummary,
    /// Output times as written: the f32 values, widened exactly to f64 (so a JSON reader
    /// gets the stored value, not the shortest f32 text).
    pub times: Vec<f64>,
    pub subsequences: Vec<Subsequence>,
}

/// Running count, minimum, maximum and sum of some values; tallies of channels merge into the
/// tally of a file.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tally {
    pub n: usize,
    pub min: f64,
    pub max: f64,
    pub sum: f64,
}

impl Tally {
    pub fn add(&mut self, x: f64) {
        self.merge(&Tally { n: 1, min: x, max: x, sum: x });
    }

    pub fn merge(&mut self, o: &Tally) {
        if o.n == 0 {
            return;
        }
        if self.n == 0 {
            *self = *o;
            return;
        }
        self.n += o.n;
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
        self.sum += o.sum;
    }
}

/// Δ tallies over a channel's subsequences: kept whatever the report's detail, so that a
/// batch report has them for files of any size.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DeltaTally {
    pub requested: Tally,
    pub measured: Tally,
    /// The input's Δ at the same times (measured in detailed reports only).
    pub measured_before: Tally,
    /// measured − requested.
    pub error: Tally,
}

impl DeltaTally {
    pub fn merge(&mut self, o: &DeltaTally) {
        self.requested.merge(&o.requested);
        self.measured.merge(&o.measured);
        self.measured_before.merge(&o.measured_before);
        self.error.merge(&o.error);
    }
}

/// Per-channel statistics over its subsequences.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ChannelSummary {
    /// Not in the JSON report (its subsequences are, in detail).
    #[serde(skip)]
    pub delta: DeltaTally,
    pub subsequences: usize,
    pub ease_in: usize,
    pub even: usize,
    pub ease_out: usize,
    pub still: usize,
    /// Measured Δ over the subsequences that have one.
    pub measured_accel_min: Option<f64>,
    pub measured_accel_mean: Option<f64>,
    pub measured_accel_max: Option<f64>,
    /// The requested Δ of every subsequence and the measured Δ of those that have one, kept for
    /// medians over a file's channels (a batch's report); not in the JSON report.
    #[serde(skip)]
    pub requested: Vec<f64>,
    #[serde(skip)]
    pub measured: Vec<f64>,
}

impl ChannelSummary {
    /// Summarizes `subs`.
    pub fn of(subs: &[Subsequence]) -> Self {
        let mut s = ChannelSummary { subsequences: subs.len(), ..Default::default() };
        for q in subs {
            match q.category {
                Category::EaseIn => s.ease_in += 1,
                Category::Even => s.even += 1,
                Category::EaseOut => s.ease_out += 1,
                Category::Still => s.still += 1,
            }
            s.delta.requested.add(q.accel);
            s.requested.push(q.accel);
            if let Some(m) = q.measured_accel {
                s.delta.measured.add(m);
                s.measured.push(m);
                s.delta.error.add(m - q.accel);
            }
            if let Some(b) = q.measured_accel_before {
                s.delta.measured_before.add(b);
            }
        }
        let m = s.delta.measured;
        if m.n > 0 {
            (s.measured_accel_min, s.measured_accel_max) = (Some(m.min), Some(m.max));
            s.measured_accel_mean = Some(m.sum / m.n as f64);
        }
        s
    }
}

/// A time warp τ and the channels that follow it (`--warp node`, `--driver`).
#[derive(Clone, Debug, Serialize)]
pub struct WarpReport {
    pub animation: usize,
    pub animation_name: Option<String>,
    /// The node whose trajectory defines τ.
    pub node: usize,
    pub node_name: Option<String>,
    /// "node": the node's own channels follow; "driver": every channel of the animation.
    pub mode: &'static str,
    /// "local": the node's translation channel; "world": its path in world space.
    pub space: &'static str,
    /// Output samples of τ.
    pub samples: usize,
    /// The most source time one output step covers, in output steps (1: the input's pace);
    /// large where the trajectory pauses inside a subsequence (the eased motion does not, so
    /// the followers skip the pause).
    pub largest_leap: f64,
    /// Output time at which that step starts.
    pub largest_leap_at: f64,
    /// Output times of τ's samples (f32 values widened) and τ there, when the report lists
    /// times (`--json`).
    pub times: Vec<f64>,
    pub source_times: Vec<f64>,
    /// World space: the subsequences of the world-space trajectory (local: see `channels`).
    pub subsequences: Vec<Subsequence>,
    pub followers: Vec<FollowerReport>,
}

/// A channel resampled through τ.
#[derive(Clone, Debug, Serialize)]
pub struct FollowerReport {
    pub channel: usize,
    /// `target.node`; `None` for KHR_animation_pointer channels.
    pub node: Option<usize>,
    /// `rotation`, `scale`, `weights`, `translation`, or the pointer.
    pub target: String,
    /// Interpolation of the input and of the output.
    pub interpolation: String,
    pub written: String,
    pub samples: usize,
}

/// The whole run.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub tool: &'static str,
    pub version: &'static str,
    pub input: String,
    pub output: String,
    /// The output frame rate.
    pub fps: f64,
    /// Where it came from: `--fps`, `input` (the input is sampled uniformly at it) or
    /// `default` (24: the input has no one rate).
    pub fps_from: &'static str,
    pub on: u32,
    pub accel: f64,
    pub keys: serde_json::Value,
    pub channels: Vec<ChannelReport>,
    /// Time warps and the channels resampled through them.
    pub warps: Vec<WarpReport>,
    /// Whether `channels[].subsequences` are filled (else only the summaries).
    pub detailed: bool,
    /// Channels of other paths, left as they are.
    pub untouched_channels: usize,
    pub accessors_removed: usize,
    pub warnings: Vec<String>,
}

/// One row per subsequence: times, frames, length, Δ asked / before / written, category.
fn subsequence_table(s: &mut String, subs: &[Subsequence]) {
    let _ = writeln!(s, "      start     end  frames    length  Δ asked  Δ before  Δ written  category");
    for q in subs {
        let _ = writeln!(
            s,
            "    {:>6.3}  {:>6.3}  {:>6.2}  {:>8.4}  {:>+7.3}  {:>8}  {:>9}  {}",
            q.start,
            q.end,
            q.frames,
            q.length,
            q.accel,
            opt(q.measured_accel_before),
            opt(q.measured_accel),
            q.category.as_str()
        );
    }
}

fn opt(v: Option<f64>) -> String {
    // Round first so that -0.0004 prints as +0.000, not -0.000.
    v.map_or("-".into(), |x| format!("{:+.3}", (x * 1000.0).round() / 1000.0 + 0.0))
}

impl Report {
    /// The human-readable report (stderr).
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let on = match self.on {
            1 => "every frame",
            2 => "on twos",
            _ => "on threes",
        };
        let _ = writeln!(
            s,
            "ease-gltf: {} -> {}  (Δ {}, {} fps{}, {on}, keys: {})",
            self.input,
            self.output,
            self.accel,
            self.fps,
            crate::rate::rate_note(self.fps_from),
            self.keys_text()
        );
        for c in &self.channels {
            let anim = c.animation_name.clone().unwrap_or_else(|| format!("animation {}", c.animation));
            let node = c.node_name.clone().unwrap_or_else(|| format!("node {}", c.node));
            if c.status != "retimed" {
                let _ =
                    writeln!(s, "  {anim} / {node}: {}: {}", c.interpolation, c.reason.as_deref().unwrap_or("kept"));
                continue;
            }
            let along = match (c.path, c.unit) {
                (Some(p), Some(u)) => format!(" ({p}, lengths in {u})"),
                _ => String::new(),
            };
            let _ = writeln!(
                s,
                "  {anim} / {node}: {} -> {} samples, {} subsequences{along}",
                c.interpolation, c.samples, c.summary.subsequences
            );
            if !self.detailed {
                let m = &c.summary;
                let _ = writeln!(
                    s,
                    "      measured Δ {} .. {} (mean {}); {} ease-in, {} even, {} ease-out, {} still",
                    opt(m.measured_accel_min),
                    opt(m.measured_accel_max),
                    opt(m.measured_accel_mean),
                    m.ease_in,
                    m.even,
                    m.ease_out,
                    m.still
                );
                continue;
            }
            subsequence_table(&mut s, &c.subsequences);
        }
        for w in &self.warps {
            self.warp_text(w, &mut s);
        }
        if self.untouched_channels > 0 {
            let _ = writeln!(s, "  {} channel(s) of other paths left as they are", self.untouched_channels);
        }
        for w in &self.warnings {
            let _ = writeln!(s, "warning: {w}");
        }
        s
    }

    fn warp_text(&self, w: &WarpReport, s: &mut String) {
        let anim = w.animation_name.clone().unwrap_or_else(|| format!("animation {}", w.animation));
        let node = w.node_name.clone().unwrap_or_else(|| format!("node {}", w.node));
        let mut by_target: Vec<(String, usize)> = Vec::new();
        for f in &w.followers {
            let key = if f.target.starts_with('/') { "pointer".to_string() } else { f.target.clone() };
            match by_target.iter_mut().find(|(k, _)| *k == key) {
                Some((_, n)) => *n += 1,
                None => by_target.push((key, 1)),
            }
        }
        let list: Vec<String> = by_target.iter().map(|(k, n)| format!("{n} {k}")).collect();
        let _ = writeln!(
            s,
            "  {anim} / {node}: τ ({} {}, {} samples) carries {} channel(s): {}; largest leap {:.2} steps at {:.3} s",
            w.mode,
            w.space,
            w.samples,
            w.followers.len(),
            list.join(", "),
            w.largest_leap,
            w.largest_leap_at
        );
        if self.detailed && !w.subsequences.is_empty() {
            subsequence_table(s, &w.subsequences);
        }
    }

    fn keys_text(&self) -> String {
        match &self.keys {
            serde_json::Value::String(k) => k.clone(),
            v => v.to_string(),
        }
    }
}
