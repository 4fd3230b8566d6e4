//! The output frame rate of a run ([`crate::rate`]: the rule, shared with the analysis), read
//! through the run's shared input times, and the bound it puts on the work: [`check_frames`]
//! refuses a channel whose span holds more output frames than `--max-frames` before anything is
//! allocated for them.

use super::times::InputTimes;
use crate::gltf::animation::{sampler_times, track_source};
use crate::gltf::document::get_usize;
use crate::gltf::limits::Limits;
use crate::gltf::Document;
use crate::plan::Plan;
pub use crate::rate::RateFrom;
use serde_json::Value;
use std::sync::Arc;

/// The output rate for `plan`'s tracks of `doc`, and where it came from ([`crate::rate::plan_rate`]).
/// Each time accessor is read once (tracks often share one), into `input_times`, which the
/// planning then uses.
pub(crate) fn output_rate(
    doc: &Document,
    plan: &Plan,
    given: Option<f64>,
    input_times: &InputTimes,
) -> Result<(f64, RateFrom), String> {
    // read through the run's shared input times: equal time accessors are decoded once, and
    // the planning that follows finds them decoded (a rate costs a hash of the bytes)
    crate::rate::plan_rate(doc, plan, given, |a, s| match track_source(doc, a, s)? {
        Some(source) => input_times.get(&source, &doc.buffers),
        None => Ok((Arc::new(sampler_times(doc, a, s)?), false)), // sparse
    })
}

/// Checks every translation channel's output frames (its span at `fps`, a frame every `on`)
/// against `limits.max_frames`, before anything is allocated for them. With `world` (a
/// world-space driver) the rotation, scale and pointer channels too: the driver's path is
/// sampled over the key times of every channel that moves it (found by fuzzing: a rotation
/// key at 1e30 s made the path ask for more memory than there is). Channels whose times
/// cannot be read are left to the reader, which says what is wrong.
pub(crate) fn check_frames(
    doc: &Document,
    plan: &Plan,
    fps: f64,
    on: u32,
    limits: &Limits,
    world: bool,
) -> Result<(), String> {
    // rotation, scale and weights tracks that drive a node are baked like translations
    for t in plan.tracks.iter().filter(|t| t.path != crate::plan::Driving::Translation) {
        let samplers = doc.array("animations").get(t.animation).and_then(|a| a.get("samplers"));
        let Some(input) = samplers.and_then(|s| s.get(t.sampler)).and_then(|s| get_usize(s, "input")) else { continue };
        let Some((first, last)) = span(doc, input) else { continue };
        let frames = crate::retime::samples::frame_count(first, last, fps, on);
        if frames > limits.max_frames as f64 {
            return Err(format!(
                "animation {} sampler {}: times {first} s to {last} s are {frames:.0} frames at {fps} fps, more than the limit of {} frames per channel (--max-frames raises it)",
                t.animation, t.sampler, limits.max_frames
            ));
        }
    }
    for (a, anim) in doc.array("animations").iter().enumerate() {
        let samplers = anim.get("samplers").and_then(Value::as_array).map(Vec::as_slice).unwrap_or(&[]);
        let channels = anim.get("channels").and_then(Value::as_array).map(Vec::as_slice).unwrap_or(&[]);
        for ch in channels {
            let path = ch.get("target").and_then(|t| t.get("path")).and_then(Value::as_str);
            let moves = match path {
                Some("translation") => true,
                Some("rotation" | "scale" | "pointer") => world,
                _ => false,
            };
            if !moves {
                continue;
            }
            let Some(s) = get_usize(ch, "sampler") else { continue };
            let Some(input) = samplers.get(s).and_then(|s| get_usize(s, "input")) else { continue };
            let Some((first, last)) = span(doc, input) else { continue };
            let frames = crate::retime::samples::frame_count(first, last, fps, on);
            if frames > limits.max_frames as f64 {
                return Err(format!(
                    "animation {a} sampler {s}: times {first} s to {last} s are {frames:.0} frames at {fps} fps, more than the limit of {} frames per channel (--max-frames raises it)",
                    limits.max_frames
                ));
            }
        }
    }
    Ok(())
}

/// The first and last values of a SCALAR accessor (`None` when they cannot be read).
fn span(doc: &Document, input: usize) -> Option<(f64, f64)> {
    let (t, l) = crate::gltf::accessor::read_ends(doc, input).ok()?;
    (l.components == 1).then_some(t)
}
