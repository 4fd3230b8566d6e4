//! The output frame rate: `--fps` when given, else the input's own when it has one, else 24.
//!
//! A DCC export samples every frame at the scene's rate (Blender's glTF exporter by default), so
//! its keys sit at frame / fps. The input *has* a rate when every retimed channel with 4 or more
//! keys is sampled uniformly (each gap within 2 % of the median gap, as
//! [`crate::analysis::keys_one_frame_apart`] reads "one frame apart"), all at the same rate, and
//! that rate, (keys - 1) / span, is a whole number or an NTSC rate (n × 1000/1001) to 0.02 % (the
//! two differ by 0.1 %): it is then snapped to it, so f32 times 1/30 s apart give exactly 30. Channels keyed by hand (few
//! keys, or uneven) have no rate and do not vote; a file whose channels disagree keeps 24, and
//! the report says why.

use crate::analysis::keys_one_frame_apart;
use crate::gltf::animation::sampler_times;
use crate::gltf::Document;
use crate::options::DEFAULT_FPS;
use crate::plan::Plan;
use std::collections::HashSet;

/// Where the output's frame rate came from (the report's `fps_from`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RateFrom {
    /// `--fps`.
    Given,
    /// The input's sampling rate.
    Input,
    /// 24: the input has no one rate.
    Default,
}

impl RateFrom {
    pub fn as_str(self) -> &'static str {
        match self {
            RateFrom::Given => "--fps",
            RateFrom::Input => "input",
            RateFrom::Default => "default",
        }
    }
}

/// The whole-number or NTSC rate that key times `times` are sampled at, if they are sampled
/// uniformly (see the module doc).
pub fn sampling_rate(times: &[f64]) -> Option<f64> {
    if !keys_one_frame_apart(times) {
        return None;
    }
    // keys, not gaps, over the span: the f32 rounding of each time does not add up
    let raw = (times.len() - 1) as f64 / (times[times.len() - 1] - times[0]);
    let near = |r: f64| ((raw - r).abs() <= 2e-4 * r).then_some(r);
    near(raw.round()).or_else(|| near((raw * 1.001).round() * 1000.0 / 1001.0))
}

/// The output rate for `plan`'s tracks of `doc`, and where it came from. Each time accessor is
/// read once (tracks often share one); world-space paths (whose channels are their own
/// ancestors') do not vote.
pub fn output_rate(doc: &Document, plan: &Plan, given: Option<f64>) -> Result<(f64, RateFrom), String> {
    if let Some(fps) = given {
        return Ok((fps, RateFrom::Given));
    }
    let mut rate: Option<f64> = None;
    let mut seen = HashSet::new();
    for t in plan.tracks.iter().filter(|t| t.world.is_none()) {
        let input = doc.array("animations")[t.animation]["samplers"][t.sampler].get("input");
        if input.and_then(|i| i.as_u64()).is_some_and(|i| !seen.insert(i)) {
            continue; // the same times as a track seen already
        }
        let times = sampler_times(doc, t.animation, t.sampler)?;
        if times.len() < 4 {
            continue; // too few keys to say
        }
        match (sampling_rate(&times), rate) {
            (None, _) => return Ok((DEFAULT_FPS, RateFrom::Default)),
            (Some(r), Some(q)) if r != q => return Ok((DEFAULT_FPS, RateFrom::Default)),
            (Some(r), _) => rate = Some(r),
        }
    }
    Ok(rate.map_or((DEFAULT_FPS, RateFrom::Default), |r| (r, RateFrom::Input)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(fps: f64, n: usize) -> Vec<f64> {
        (0..n).map(|k| (k as f64 / fps) as f32 as f64).collect()
    }

    #[test]
    fn dcc_rates_are_read_exactly() {
        for fps in [12.0, 24.0, 25.0, 30.0, 50.0, 60.0, 120.0, 24000.0 / 1001.0, 30000.0 / 1001.0] {
            assert_eq!(sampling_rate(&frames(fps, 200)), Some(fps), "{fps}");
        }
        // a rate that is neither whole nor NTSC, hand keys, too few keys
        assert_eq!(sampling_rate(&frames(24.3, 50)), None);
        assert_eq!(sampling_rate(&[0.0, 0.5, 1.0, 1.5, 2.0]), None);
        assert_eq!(sampling_rate(&frames(30.0, 3)), None);
        let mut uneven = frames(30.0, 40);
        uneven[20] += 0.004;
        assert_eq!(sampling_rate(&uneven), None);
    }
}
