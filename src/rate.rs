//! The output frame rate: `--fps` when given, else the rate the tool recorded in the input,
//! else the input's own sampling rate when it has one, else 24.
//!
//! Precedence, per sampler and then for the file: `--fps` > recorded > detected from the key
//! grid > 24.
//!
//! *Recorded*: every sampler ease-gltf writes carries the rate it was written at, in
//! `extras["ease-gltf"].fps` ([`record_rate`]; the sampler's other extras are kept). Its keys
//! are the frames of that rate plus every key-frame time exactly, so they sit on no grid when
//! a key-frame falls between frames (`--fps` other than the key-frames' own rate, `--keys`
//! times, a chart's fractional frames, hand keys off the frames): detection alone then gave
//! 24, or a finer rate the key-frames happen to fill (24 fps key-frames in a 60 fps output
//! read as 120). A record that is not a rate `--fps` accepts is ignored, and so is one whose
//! frames hold fewer than two thirds of the sampler's keys (stale: another tool resampled the
//! keys and kept the extras).
//!
//! *Detected*: a DCC export samples every frame at the scene's rate (Blender's glTF exporter by
//! default), so its keys sit at frame / fps; some exporters then drop keys where nothing moves,
//! leaving gaps. A channel *has* a rate when its keys (4 or more) all sit on the frames of one
//! whole or NTSC rate (n × 1000/1001) of 10 or more per second, to 1/1000 frame, fill at least
//! half of its frames (24 fps frames with off-frame key-frames between them are not 120 fps),
//! with two neighbouring frames somewhere (the rate is then 1 / the smallest gap, snapped: f32
//! times 1/30 s apart give exactly 30; a whole rate is tried before its NTSC neighbour, and
//! over a second or more the 0.1 % between them moves the frames apart by more than the
//! tolerance). Channels keyed by hand (keys 0.1 s or more apart) have none.
//!
//! The input has a rate when every retimed channel (a driver's world path: the channels that
//! follow it) that has one, recorded or detected, has the same, and no channel without a record
//! and with 4 or more keys has none. A file whose channels disagree keeps 24, and the report
//! says why.
//!
//! One rule for every command: easing ([`crate::ease_file`]) and the analysis (`analyze`,
//! `chart`, `plot`, `fit`) count frames in the rate [`plan_rate`] gives.

use crate::gltf::animation::sampler_times;
use crate::gltf::Document;
use crate::options::{check_fps, DEFAULT_FPS};
use crate::plan::Plan;
use serde_json::{Map, Value};
use std::collections::HashSet;
use std::sync::Arc;

/// Where the output's frame rate came from (the report's `fps_from`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RateFrom {
    /// `--fps`.
    Given,
    /// Recorded by ease-gltf in the samplers it wrote (and any others agreeing by their grid).
    Recorded,
    /// The input's sampling rate.
    Input,
    /// 24: the input has no one rate.
    Default,
}

impl RateFrom {
    pub fn as_str(self) -> &'static str {
        match self {
            RateFrom::Given => "--fps",
            RateFrom::Recorded => "recorded",
            RateFrom::Input => "input",
            RateFrom::Default => "default",
        }
    }
}

/// What the text reports say after "N fps" for a rate from `fps_from` ([`RateFrom::as_str`]).
pub fn rate_note(fps_from: &str) -> &'static str {
    match fps_from {
        "input" => " as the input",
        "recorded" => " as recorded in the input",
        "default" => " (the input has no one frame rate)",
        _ => "",
    }
}

/// The whole-number or NTSC rate whose frames key times `times` sit on, if any (see the
/// module doc).
pub fn sampling_rate(times: &[f64]) -> Option<f64> {
    if times.len() < 4 {
        return None;
    }
    let gap = times.windows(2).map(|p| p[1] - p[0]).fold(f64::INFINITY, f64::min);
    if !(gap > 0.0 && gap <= 0.1 + 1e-9) {
        return None; // fewer than 10 frames per second: keyed by hand
    }
    // two neighbouring frames somewhere: the rate is about 1 / the smallest gap (f32 times
    // round each gap by up to 2 ulp: 0.1 % at 100 s and 60 fps)
    let raw = 1.0 / gap;
    [raw.round(), (raw * 1.001).round() * 1000.0 / 1001.0]
        .into_iter()
        .filter(|r| (raw - r).abs() <= 2e-3 * r)
        .find(|&r| on_frames(times, r) && mostly_filled(times, r))
}

/// Whether the keys fill at least half the frames of their span at `rate`: an exporter drops
/// keys where nothing moves, but frames of 24 fps with key-frames between them (an eased file
/// with key-frames off the frames) are not a 120 fps sampling.
fn mostly_filled(times: &[f64], rate: f64) -> bool {
    let frames = (times[times.len() - 1] - times[0]) * rate + 1.0;
    2.0 * times.len() as f64 >= frames
}

/// Whether every time is a whole frame of `rate` (to 1/1000 frame, and f32 rounding).
fn on_frames(times: &[f64], rate: f64) -> bool {
    times.iter().all(|&t| {
        let f = t * rate;
        (f - f.round()).abs() <= 1e-3 + 1e-6 * f.abs()
    })
}

/// Whether two thirds of the keys or more sit on frames of `rate` (as [`on_frames`]): a
/// recorded rate counts only then. ease-gltf writes every frame plus the key-frame times (a
/// few); a tool that later resampled the keys at another rate but copied the extras along left
/// a stale record (every frame of 24 fps puts half its keys on 12 fps's frames).
fn mostly_on_frames(times: &[f64], rate: f64) -> bool {
    3 * times.iter().filter(|&&t| on_frames(&[t], rate)).count() >= 2 * times.len()
}

/// The member of a sampler's `extras` that holds what ease-gltf records about it.
const RECORD: &str = "ease-gltf";

/// Records in `sampler` (a sampler's JSON object) that its keys were written at `fps`: its
/// `extras["ease-gltf"].fps`, every other extra kept. An `extras` or record that is not an
/// object is left as it is (nothing can be added to it without losing it): that sampler's rate
/// is then detected from its keys.
pub fn record_rate(sampler: &mut Map<String, Value>, fps: f64) {
    let extras = sampler.entry("extras").or_insert_with(|| Value::Object(Map::new()));
    let Some(extras) = extras.as_object_mut() else { return };
    let record = extras.entry(RECORD).or_insert_with(|| Value::Object(Map::new()));
    if let Some(record) = record.as_object_mut() {
        record.insert("fps".into(), Value::from(fps));
    }
}

/// The rate recorded in sampler `s` of animation `a` ([`record_rate`]), when it is one `--fps`
/// accepts (the record is the file's, so it is read as input).
pub fn recorded_rate(doc: &Document, a: usize, s: usize) -> Option<f64> {
    let sampler = doc.array("animations").get(a)?.get("samplers")?.get(s)?;
    let fps = sampler.get("extras")?.get(RECORD)?.get("fps")?.as_f64()?;
    check_fps(fps).is_ok().then_some(fps)
}

/// The frame rate for `plan`'s tracks of `doc`, and where it came from: `given`, else the rate
/// every sampler has, recorded or else detected (4 or more keys; see the module doc), else
/// [`DEFAULT_FPS`]. A world path votes with the channels that follow it. `times_of(animation,
/// sampler)` reads a sampler's times, and says whether they are kept (then equal kept times,
/// the same `Arc`, of samplers without a record are looked at once).
pub fn plan_rate(
    doc: &Document,
    plan: &Plan,
    given: Option<f64>,
    mut times_of: impl FnMut(usize, usize) -> Result<(Arc<Vec<f64>>, bool), String>,
) -> Result<(f64, RateFrom), String> {
    if let Some(fps) = given {
        return Ok((fps, RateFrom::Given));
    }
    let mut rate: Option<(f64, RateFrom)> = None;
    let mut seen = HashSet::new();
    let mut same_times = HashSet::new();
    // a world path's own samplers are its node's and ancestors' channels: its followers
    let samplers = plan.tracks.iter().flat_map(|t| match t.world {
        None => vec![(t.animation, t.sampler)],
        Some(_) => t.followers.iter().map(|f| (t.animation, f.sampler)).collect(),
    });
    for (a, s) in samplers {
        let recorded = recorded_rate(doc, a, s);
        // equal times detect the same rate: a sampler without a record is looked at once
        let input = doc.array("animations")[a]["samplers"][s].get("input");
        if recorded.is_none() && input.and_then(|i| i.as_u64()).is_some_and(|i| !seen.insert(i)) {
            continue; // the same times as a track seen already
        }
        let (times, kept) = times_of(a, s)?;
        // kept times live as long as their keeper, so their address names them; others are
        // dropped below and their address may be reused
        if recorded.is_none() && kept && !same_times.insert(Arc::as_ptr(&times)) {
            continue; // the same times as a sampler seen already
        }
        let vote = match recorded.filter(|&r| mostly_on_frames(&times, r)) {
            Some(r) => (r, RateFrom::Recorded),
            None if times.len() < 4 => continue, // too few keys to say
            None => match sampling_rate(&times) {
                Some(r) => (r, RateFrom::Input),
                None => return Ok((DEFAULT_FPS, RateFrom::Default)),
            },
        };
        rate = match rate {
            Some((q, _)) if q != vote.0 => return Ok((DEFAULT_FPS, RateFrom::Default)),
            Some((_, RateFrom::Recorded)) => rate, // one record is enough to name the source
            _ => Some(vote),
        };
    }
    Ok(rate.unwrap_or((DEFAULT_FPS, RateFrom::Default)))
}

/// [`plan_rate`] reading each sampler's times from `doc` (nothing kept).
pub fn input_rate(doc: &Document, plan: &Plan, given: Option<f64>) -> Result<(f64, RateFrom), String> {
    plan_rate(doc, plan, given, |a, s| Ok((Arc::new(sampler_times(doc, a, s)?), false)))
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
        // 24 fps frames and key-frames between them (an eased file): not 120 fps
        let mut eased = frames(24.0, 60);
        eased.extend([0.8f32 as f64, 1.6f32 as f64]);
        eased.sort_by(f64::total_cmp);
        assert_eq!(sampling_rate(&eased), None);
        // an exporter that drops keys where nothing moves: still on the frames (Fox.glb's Run)
        let mut sparse = frames(24.0, 60);
        sparse.drain(10..15);
        assert_eq!(sampling_rate(&sparse), Some(24.0));
        let mut uneven = frames(30.0, 40);
        uneven[20] += 0.004;
        assert_eq!(sampling_rate(&uneven), None);
    }
}
