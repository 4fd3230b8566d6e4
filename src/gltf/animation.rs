//! Animation objects: channels, samplers and the translation tracks they hold, validated.

use super::accessor::{placed, read_f64, Layout, Placed, FLOAT};
use super::document::{get_usize, Buffer, Document};
use crate::geometry::Path;
use glam::DVec3;
use serde_json::{Map, Value};
use std::borrow::Cow;

/// Sampler interpolation (glTF 2.0 spec, 3.11).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    Linear,
    Step,
    CubicSpline,
}

impl Interpolation {
    /// The glTF name.
    pub fn as_str(self) -> &'static str {
        match self {
            Interpolation::Linear => "LINEAR",
            Interpolation::Step => "STEP",
            Interpolation::CubicSpline => "CUBICSPLINE",
        }
    }
}

/// One animation channel.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    pub animation: usize,
    pub index: usize,
    pub sampler: usize,
    /// `target.node`; absent for KHR_animation_pointer channels.
    pub node: Option<usize>,
    /// `target.path`.
    pub path: String,
}

/// Every channel of animation `a`, with sampler and node indices checked.
pub fn channels(doc: &Document, a: usize) -> Result<Vec<Channel>, String> {
    let anim = &doc.array("animations")[a];
    let nsamplers = anim.get("samplers").and_then(Value::as_array).map_or(0, Vec::len);
    let nnodes = doc.array("nodes").len();
    let mut out = Vec::new();
    for (i, ch) in anim.get("channels").and_then(Value::as_array).into_iter().flatten().enumerate() {
        let what = format!("animation {a} channel {i}");
        let sampler = get_usize(ch, "sampler").ok_or_else(|| format!("{what} has no sampler"))?;
        if sampler >= nsamplers {
            return Err(format!("{what} refers to sampler {sampler}, which does not exist"));
        }
        let target = ch.get("target").ok_or_else(|| format!("{what} has no target"))?;
        let node = get_usize(target, "node");
        if let Some(n) = node {
            if n >= nnodes {
                return Err(format!("{what} targets node {n}, which does not exist"));
            }
        }
        let path = target.get("path").and_then(Value::as_str).unwrap_or("").to_string();
        out.push(Channel { animation: a, index: i, sampler, node, path });
    }
    Ok(out)
}

/// The interpolation of sampler `s` of animation `a` (LINEAR when absent, as the spec says).
pub fn interpolation(doc: &Document, a: usize, s: usize) -> Result<Interpolation, String> {
    let sampler = &doc.array("animations")[a]["samplers"][s];
    match sampler.get("interpolation").and_then(Value::as_str).unwrap_or("LINEAR") {
        "LINEAR" => Ok(Interpolation::Linear),
        "STEP" => Ok(Interpolation::Step),
        "CUBICSPLINE" => Ok(Interpolation::CubicSpline),
        other => Err(format!("animation {a} sampler {s}: unknown interpolation '{other}'")),
    }
}

/// The number of keys of sampler `s` of animation `a` (its input accessor's count).
pub fn key_count(doc: &Document, a: usize, s: usize) -> Result<usize, String> {
    let sampler = &doc.array("animations")[a]["samplers"][s];
    let input = get_usize(sampler, "input").ok_or_else(|| format!("animation {a} sampler {s} has no input"))?;
    Ok(super::accessor::layout(doc, input).map_err(|e| format!("animation {a} sampler {s} input: {e}"))?.count)
}

/// The key times of a sampler's input accessor, checked to be finite and strictly increasing
/// (and FLOAT when `float_only`: the tracks the tool rewrites).
fn read_times(doc: &Document, what: &str, input: usize, float_only: bool) -> Result<Vec<f64>, String> {
    let (times, tl) = read_f64(doc, input).map_err(|e| format!("{what} input: {e}"))?;
    check_times(what, input, times, &tl, float_only)
}

fn check_times(what: &str, input: usize, times: Vec<f64>, tl: &Layout, float_only: bool) -> Result<Vec<f64>, String> {
    if tl.components != 1 || (float_only && tl.component_type != FLOAT) {
        let kind = if float_only { "SCALAR FLOAT" } else { "SCALAR" };
        return Err(format!("{what}: input accessor {input} must be {kind}"));
    }
    // one branch-free pass for the usual case; the loop below only finds what is wrong
    let fine = times.iter().all(|t| t.is_finite()) && times.windows(2).all(|p| p[1] > p[0]);
    if fine {
        return Ok(times);
    }
    for (k, t) in times.iter().enumerate() {
        if !t.is_finite() {
            return Err(format!("{what}: input time {k} is {t} (times must be finite)"));
        }
        if k > 0 && *t <= times[k - 1] {
            return Err(format!(
                "{what}: input times are not strictly increasing (key {k} at {t} s follows {} s)",
                times[k - 1]
            ));
        }
    }
    Ok(times)
}

/// A translation track as stored: key times and values (with tangents for CUBICSPLINE).
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    pub times: Vec<f64>,
    pub values: Vec<DVec3>,
    pub in_tangents: Vec<DVec3>,
    pub out_tangents: Vec<DVec3>,
    pub interpolation: Interpolation,
}

/// Reads the translation track of sampler `s` of animation `a`, checking that times are finite
/// and strictly increasing and that the output count matches.
pub fn read_track(doc: &Document, a: usize, s: usize) -> Result<Track, String> {
    let (what, input, output, interpolation) = sampler_parts(doc, a, s)?;
    let times = read_times(doc, &what, input, true)?;
    let (flat, ol) = read_f64(doc, output).map_err(|e| format!("{what} output: {e}"))?;
    check_output(&what, output, interpolation, times.len(), &ol)?;
    let points = flat.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect();
    assemble(&what, interpolation, times, points)
}

/// Sampler `s` of animation `a`: a name for messages, its input and output accessors, its
/// interpolation.
fn sampler_parts(doc: &Document, a: usize, s: usize) -> Result<(String, usize, usize, Interpolation), String> {
    let what = format!("animation {a} sampler {s}");
    let sampler = &doc.array("animations")[a]["samplers"][s];
    let input = get_usize(sampler, "input").ok_or_else(|| format!("{what} has no input"))?;
    let output = get_usize(sampler, "output").ok_or_else(|| format!("{what} has no output"))?;
    Ok((what, input, output, interpolation(doc, a, s)?))
}

/// Checks that a translation output accessor has one VEC3 per key (three for CUBICSPLINE).
fn check_output(
    what: &str,
    output: usize,
    interpolation: Interpolation,
    keys: usize,
    ol: &Layout,
) -> Result<(), String> {
    if ol.components != 3 {
        return Err(format!("{what}: translation output accessor {output} must be VEC3"));
    }
    let per_key = if interpolation == Interpolation::CubicSpline { 3 } else { 1 };
    if ol.count != keys * per_key {
        return Err(format!(
            "{what}: {keys} input times but {} output values ({} expected for {})",
            ol.count,
            keys * per_key,
            interpolation.as_str()
        ));
    }
    Ok(())
}

/// A track from its checked times and its output values (checked by [`check_output`]).
fn assemble(what: &str, interpolation: Interpolation, times: Vec<f64>, v: Vec<DVec3>) -> Result<Track, String> {
    let per_key = if interpolation == Interpolation::CubicSpline { 3 } else { 1 };
    if times.is_empty() {
        // glTF wants count >= 1; a path needs a key (found by fuzzing: a panic in Path)
        return Err(format!("{what} has no keys (its input accessor's count is 0)"));
    }
    if let Some(k) = v.iter().position(|p| !p.is_finite()) {
        return Err(format!("{what}: output value {k} is not finite"));
    }
    let (in_tangents, values, out_tangents) = if per_key == 3 {
        let pick = |o: usize| v.iter().skip(o).step_by(3).copied().collect::<Vec<_>>();
        (pick(0), pick(1), pick(2))
    } else {
        (Vec::new(), v, Vec::new())
    };
    Ok(Track { times, values, in_tangents, out_tangents, interpolation })
}

/// A translation track located in the buffers ([`Placed`] accessors): read later from the
/// buffers alone, after the document's JSON has been rewritten.
#[derive(Clone, Debug)]
pub struct TrackSource {
    what: String,
    input: usize,
    output: usize,
    interpolation: Interpolation,
    times: Placed,
    values: Placed,
}

/// Sampler `s` of animation `a` as a [`TrackSource`]; `None` when an accessor is sparse or has
/// no bufferView (read those with [`read_track`]).
pub fn track_source(doc: &Document, a: usize, s: usize) -> Result<Option<TrackSource>, String> {
    let (what, input, output, interpolation) = sampler_parts(doc, a, s)?;
    let times = placed(doc, input).map_err(|e| format!("{what} input: {e}"))?;
    let values = placed(doc, output).map_err(|e| format!("{what} output: {e}"))?;
    Ok(times.zip(values).map(|(times, values)| TrackSource { what, input, output, interpolation, times, values }))
}

impl TrackSource {
    /// The key times, checked as [`read_track`] checks them.
    pub fn times(&self, buffers: &[Buffer]) -> Result<Vec<f64>, String> {
        self.times_from_bytes(&self.time_bytes(buffers)?)
    }

    /// The key times' bytes as stored (equal bytes are equal times).
    pub fn time_bytes<'b>(&self, buffers: &'b [Buffer]) -> Result<Cow<'b, [u8]>, String> {
        self.times.bytes(buffers).map_err(|e| format!("{} input: {e}", self.what))
    }

    /// [`TrackSource::times`] from [`TrackSource::time_bytes`].
    pub fn times_from_bytes(&self, bytes: &[u8]) -> Result<Vec<f64>, String> {
        check_times(&self.what, self.input, self.times.decode_bytes(bytes), &self.times.layout, true)
    }

    /// The whole track, checked as [`read_track`] checks it.
    pub fn read(&self, buffers: &[Buffer]) -> Result<Track, String> {
        self.read_with_times(buffers, self.times(buffers)?)
    }

    /// [`TrackSource::read`] with the key times already read by [`TrackSource::times`].
    pub fn read_with_times(&self, buffers: &[Buffer], times: Vec<f64>) -> Result<Track, String> {
        check_output(&self.what, self.output, self.interpolation, times.len(), &self.values.layout)?;
        let points = self.values.decode_points(buffers).map_err(|e| format!("{} output: {e}", self.what))?;
        assemble(&self.what, self.interpolation, times, points)
    }
}

/// Points sampler `s` of animation `a` at new accessors with a new interpolation, keeping its
/// other properties (extras, extensions). Returns the accessors it used before.
pub fn set_sampler(
    doc: &mut Document,
    a: usize,
    s: usize,
    input: usize,
    output: usize,
    interp: Interpolation,
) -> [usize; 2] {
    let sampler = doc.array_mut("animations")[a]["samplers"][s].as_object_mut().unwrap();
    let old = [get_usize_map(sampler, "input"), get_usize_map(sampler, "output")];
    sampler.insert("input".into(), Value::from(input));
    sampler.insert("output".into(), Value::from(output));
    sampler.insert("interpolation".into(), Value::from(interp.as_str()));
    old
}

fn get_usize_map(m: &Map<String, Value>, key: &str) -> usize {
    m.get(key).and_then(Value::as_u64).unwrap_or(0) as usize
}

/// Appends a copy of sampler `s` of animation `a` (for channels that must stop sharing it).
pub fn duplicate_sampler(doc: &mut Document, a: usize, s: usize) -> usize {
    let samplers = doc.array_mut("animations")[a]["samplers"].as_array_mut().unwrap();
    let copy = samplers[s].clone();
    samplers.push(copy);
    samplers.len() - 1
}

/// Points channel `c` of animation `a` at sampler `s`.
pub fn set_channel_sampler(doc: &mut Document, a: usize, c: usize, s: usize) {
    doc.array_mut("animations")[a]["channels"][c]["sampler"] = Value::from(s);
}

/// The keys of any sampler, as stored: times and flat output values, `width` numbers per value
/// (3 for translation and scale, 4 for rotation, the morph target count for weights, the
/// pointed-at type's size for KHR_animation_pointer). CUBICSPLINE stores in-tangent, value and
/// out-tangent per key (`3 * width` numbers per key, in that order).
#[derive(Clone, Debug, PartialEq)]
pub struct Keys {
    pub times: Vec<f64>,
    pub values: Vec<f64>,
    pub width: usize,
    pub interpolation: Interpolation,
}

/// Reads sampler `s` of animation `a` whatever it animates, checking that times are finite and
/// strictly increasing, that the outputs divide into one value (three for CUBICSPLINE) per key
/// and that every number is finite.
pub fn read_keys(doc: &Document, a: usize, s: usize) -> Result<Keys, String> {
    let what = format!("animation {a} sampler {s}");
    let sampler = &doc.array("animations")[a]["samplers"][s];
    let input = get_usize(sampler, "input").ok_or_else(|| format!("{what} has no input"))?;
    let output = get_usize(sampler, "output").ok_or_else(|| format!("{what} has no output"))?;
    let interpolation = interpolation(doc, a, s)?;
    let times = read_times(doc, &what, input, false)?;
    let (values, _) = read_f64(doc, output).map_err(|e| format!("{what} output: {e}"))?;
    let per_key = if interpolation == Interpolation::CubicSpline { 3 } else { 1 };
    let slots = times.len() * per_key;
    if slots == 0 || values.is_empty() || values.len() % slots != 0 {
        return Err(format!(
            "{what}: {} input times but {} output numbers (not a whole number of values per key for {})",
            times.len(),
            values.len(),
            interpolation.as_str()
        ));
    }
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(format!("{what}: output number {k} is not finite"));
    }
    Ok(Keys { width: values.len() / slots, times, values, interpolation })
}

/// The key times of sampler `s` of animation `a`, checked as every reader checks them (finite,
/// strictly increasing).
pub fn sampler_times(doc: &Document, a: usize, s: usize) -> Result<Vec<f64>, String> {
    let what = format!("animation {a} sampler {s}");
    let sampler = &doc.array("animations")[a]["samplers"][s];
    let input = get_usize(sampler, "input").ok_or_else(|| format!("{what} has no input"))?;
    read_times(doc, &what, input, false)
}

/// What channel `c` of animation `a` animates: `target.path` (`translation`, `rotation`,
/// `scale`, `weights`), or for a KHR_animation_pointer channel its JSON pointer (e.g.
/// `/nodes/3/rotation`, `/materials/0/pbrMetallicRoughness/baseColorFactor`).
pub fn target_of(doc: &Document, a: usize, c: usize) -> String {
    let target = &doc.array("animations")[a]["channels"][c]["target"];
    let path = target.get("path").and_then(Value::as_str).unwrap_or("");
    if path == "pointer" {
        if let Some(p) = target.pointer("/extensions/KHR_animation_pointer/pointer").and_then(Value::as_str) {
            return p.to_string();
        }
    }
    path.to_string()
}

/// The node and TRS property a KHR_animation_pointer pointer animates (`/nodes/3/rotation` →
/// (3, "rotation")), if it is one.
pub fn pointer_node_trs(pointer: &str) -> Option<(usize, &str)> {
    let rest = pointer.strip_prefix("/nodes/")?;
    let (n, prop) = rest.split_once('/')?;
    let n = n.parse().ok()?;
    matches!(prop, "translation" | "rotation" | "scale").then_some((n, prop))
}
/// The trajectory a track traces.
pub fn trajectory(track: Track) -> Path {
    match track.interpolation {
        Interpolation::CubicSpline => Path::cubic(track.times, &track.in_tangents, &track.values, &track.out_tangents),
        _ => Path::polyline(track.times, track.values),
    }
}
