//! Report rows of retimed tracks: per channel its samples, summary and subsequences, the time
//! warps and their followers, the channels kept as they are.

use crate::gltf::Document;
use crate::plan::{Driving, Plan, TrackPlan};
use crate::report::{ChannelReport, ChannelSummary, FollowerReport, WarpReport};
use crate::retime::resample::Resampled;
use crate::retime::{self, Baked};
use crate::{Coherence, Report};
use serde_json::Value;

pub(crate) fn warn_if_baked(r: &TrackReport, t: &TrackPlan, report: &mut Report) {
    if r.short == 0 {
        return;
    }
    report.warnings.push(format!(
        "animation {} sampler {}: {} of {} subsequences have no frame between their key-frames (keys one frame apart, as in a baked animation): easing cannot act there; choose speed key-frames with --keys T1,T2,...",
        t.animation,
        t.sampler,
        r.short,
        r.summary.subsequences
    ));
}

/// What the report says of a retimed track: made from its bake on the worker, so that bakes
/// need not be kept until the report is written.
pub(crate) struct TrackReport {
    samples: usize,
    summary: ChannelSummary,
    /// Subsequences without a frame between their key-frames.
    short: usize,
    /// Output times (when the report lists them).
    times: Vec<f64>,
    /// Per subsequence (in detailed reports).
    subsequences: Vec<retime::Subsequence>,
    /// The unit of the lengths, when not the scene's (a rotation's radians).
    pub(crate) unit: Option<&'static str>,
}

impl TrackReport {
    pub(crate) fn of(b: &Baked, detailed: bool, times: bool) -> Self {
        TrackReport {
            samples: b.times.len(),
            summary: ChannelSummary::of(&b.subsequences),
            short: b.subsequences.iter().filter(|s| s.samples <= 2).count(),
            times: if times { b.times.iter().map(|&t| t as f64).collect() } else { Vec::new() },
            subsequences: if detailed { b.subsequences.clone() } else { Vec::new() },
            unit: None,
        }
    }
}

pub(crate) fn channel_reports(doc: &Document, t: &TrackPlan, r: &TrackReport, report: &mut Report) {
    for &(c, node) in &t.channels {
        report.channels.push(ChannelReport {
            animation: t.animation,
            animation_name: doc.name("animations", t.animation),
            channel: c,
            node,
            node_name: doc.name("nodes", node),
            interpolation: t.interpolation.as_str().into(),
            path: (t.path != Driving::Translation).then(|| t.path.as_str()),
            unit: r.unit,
            status: "retimed",
            reason: None,
            samples: r.samples,
            summary: r.summary.clone(),
            times: r.times.clone(),
            subsequences: r.subsequences.clone(),
        });
    }
}

/// The most source time one output step covers (in output steps), from 2 samples on.
pub(crate) fn largest_leap(b: &Baked) -> (f64, f64) {
    if b.times.len() < 2 {
        return (1.0, b.times.first().map_or(0.0, |&t| t as f64));
    }
    b.warp().largest_leap()
}

/// Above this leap (source time per output step, in steps) the report warns.
pub(crate) const LEAP_WARNING: f64 = 8.0;

pub(crate) fn warp_report(
    doc: &Document,
    t: &TrackPlan,
    b: &Baked,
    followers: &[Resampled],
    coherence: &Coherence,
    (detailed, report_times): (bool, bool),
    report: &mut Report,
) {
    let node = t.world.or_else(|| t.channels.first().map(|c| c.1)).unwrap_or(0);
    let (leap, at) = largest_leap(b);
    let animation_name = doc.name("animations", t.animation);
    let node_name = doc.name("nodes", node);
    if leap > LEAP_WARNING {
        report.warnings.push(format!(
            "animation {} / {}: τ covers {leap:.1} steps of the input in the output step at {at:.3} s: the trajectory pauses or crawls there inside a subsequence and the eased motion does not, so the channels that follow it hurry through that part; a speed key-frame there (--keys) avoids it",
            animation_name.as_deref().unwrap_or(&t.animation.to_string()),
            node_name.as_deref().unwrap_or(&node.to_string()),
        ));
    }
    let channel_nodes = doc.array("animations")[t.animation]["channels"].as_array().map_or(&[][..], Vec::as_slice);
    let mut list = Vec::new();
    for (f, r) in t.followers.iter().zip(followers) {
        for (c, target) in &f.channels {
            list.push(FollowerReport {
                channel: *c,
                node: channel_nodes
                    .get(*c)
                    .and_then(|ch| ch.get("target")?.get("node"))
                    .and_then(Value::as_u64)
                    .map(|n| n as usize),
                target: target.clone(),
                interpolation: f.interpolation.as_str().into(),
                written: r.interpolation.as_str().into(),
                samples: r.times.len(),
            });
        }
    }
    list.sort_by_key(|f| f.channel);
    let mode = if matches!(coherence, Coherence::Driver { .. }) { "driver" } else { "node" };
    report.warps.push(WarpReport {
        animation: t.animation,
        animation_name,
        node,
        node_name,
        mode,
        space: if t.world.is_some() { "world" } else { "local" },
        samples: b.times.len(),
        largest_leap: leap,
        largest_leap_at: at,
        times: if report_times { b.times.iter().map(|&t| t as f64).collect() } else { Vec::new() },
        source_times: if report_times { b.source_times.clone() } else { Vec::new() },
        subsequences: if t.world.is_some() && detailed { b.subsequences.clone() } else { Vec::new() },
        followers: list,
    });
}

pub(crate) fn kept_channel_reports(doc: &Document, plan: &Plan, report: &mut Report) {
    for k in &plan.kept {
        report.channels.push(ChannelReport {
            animation: k.animation,
            animation_name: doc.name("animations", k.animation),
            channel: k.channel,
            node: k.node,
            node_name: doc.name("nodes", k.node),
            interpolation: k.interpolation.map_or("?", |i| i.as_str()).into(),
            path: (k.path != Driving::Translation).then(|| k.path.as_str()),
            unit: None,
            status: "kept",
            reason: Some(k.reason.clone()),
            samples: 0,
            summary: ChannelSummary::default(),
            times: Vec::new(),
            subsequences: Vec::new(),
        });
    }
    report.channels.sort_by_key(|c| (c.animation, c.channel));
    report.untouched_channels = plan.untouched;
}
