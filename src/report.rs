//! The report: per channel and subsequence, what was done and what was measured.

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
    /// "retimed" or "kept".
    pub status: &'static str,
    pub reason: Option<String>,
    /// Output times as written: the f32 values, widened exactly to f64 (so a JSON reader
    /// gets the stored value, not the shortest f32 text).
    pub times: Vec<f64>,
    pub subsequences: Vec<Subsequence>,
}

/// The whole run.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub tool: &'static str,
    pub version: &'static str,
    pub input: String,
    pub output: String,
    pub fps: f64,
    pub on: u32,
    pub accel: f64,
    pub keys: serde_json::Value,
    pub channels: Vec<ChannelReport>,
    /// Channels of other paths, left as they are.
    pub untouched_channels: usize,
    pub accessors_removed: usize,
    pub warnings: Vec<String>,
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
            "ease-gltf: {} -> {}  (Δ {}, {} fps, {on}, keys: {})",
            self.input,
            self.output,
            self.accel,
            self.fps,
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
            let _ = writeln!(
                s,
                "  {anim} / {node}: {} -> {} samples, {} subsequences",
                c.interpolation,
                c.times.len(),
                c.subsequences.len()
            );
            let _ = writeln!(s, "      start     end  frames    length  Δ asked  Δ before  Δ written  category");
            for q in &c.subsequences {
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
        if self.untouched_channels > 0 {
            let _ = writeln!(s, "  {} channel(s) of other paths left as they are", self.untouched_channels);
        }
        for w in &self.warnings {
            let _ = writeln!(s, "warning: {w}");
        }
        s
    }

    fn keys_text(&self) -> String {
        match &self.keys {
            serde_json::Value::String(k) => k.clone(),
            v => v.to_string(),
        }
    }
}
