//! Writing retimed tracks into the document: new accessors (identical time tracks share one),
//! samplers pointed at them (a copy when channels that are not retimed share the sampler), each
//! recording the rate it was written at ([`crate::rate::record_rate`]).

use super::hash::{hash_f32s, same_bits};
use super::tracks::DeferredTrack;
use crate::gltf::accessor::{add_deferred_f32, add_f32_accessor, add_f32_data, layout, F32Data};
use crate::gltf::animation::{duplicate_sampler, set_channel_sampler, set_sampler, Interpolation};
use crate::gltf::Document;
use crate::plan::{Follower, TrackPlan};
use crate::retime::resample::Resampled;
use serde_json::Value;
use std::collections::HashMap;
use std::sync::Arc;

/// Writes baked tracks into the document: new accessors (identical time tracks share one),
/// samplers pointed at them.
pub(crate) struct TrackWriter {
    interpolation: Interpolation,
    /// The output rate, recorded in every sampler written.
    fps: f64,
    /// Time accessors written so far, by the hash of their times (with the times, to compare).
    time_accessors: HashMap<u64, Vec<(SharedTimes, usize)>>,
    /// Per animation (read from the document on first use, then kept up to date here) the
    /// sampler of each channel: whether other channels share a follower's sampler is asked
    /// once per follower, and a scan of the channels' JSON each time made files with many
    /// channels quadratic.
    channel_samplers: HashMap<usize, Vec<Option<usize>>>,
    dropped: Vec<usize>,
}

/// Output times, shared by the tracks that have the same.
pub(crate) type SharedTimes = Arc<Vec<f32>>;

impl TrackWriter {
    pub(crate) fn new(on: u32, fps: f64) -> Self {
        let interpolation = if on == 1 { Interpolation::Linear } else { Interpolation::Step };
        TrackWriter {
            interpolation,
            fps,
            time_accessors: HashMap::new(),
            channel_samplers: HashMap::new(),
            dropped: Vec::new(),
        }
    }

    /// The accessor of these times: one already written with the same times, or a new one
    /// (with the `name` and `extras` of `old`, the input accessor it replaces).
    pub(crate) fn times_accessor(
        &mut self,
        doc: &mut Document,
        times: Arc<Vec<f32>>,
        hash: u64,
        old: Option<usize>,
    ) -> usize {
        let same = |a: &SharedTimes| Arc::ptr_eq(a, &times) || same_bits(a, &times);
        let list = self.time_accessors.entry(hash).or_default();
        if let Some((_, i)) = list.iter().find(|(t, _)| same(t)) {
            return *i;
        }
        let i = add_f32_accessor(doc, times.to_vec(), 1);
        keep_identity(doc, old, i);
        list.push((times, i));
        i
    }

    pub(crate) fn write(
        &mut self,
        doc: &mut Document,
        t: &TrackPlan,
        times: Arc<Vec<f32>>,
        times_hash: u64,
        values: F32Data,
    ) {
        let (old_input, old_output) = sampler_accessors(doc, t.animation, t.sampler);
        let input = self.times_accessor(doc, times, times_hash, old_input);
        let output = add_f32_data(doc, values);
        keep_identity(doc, old_output, output);
        self.point_sampler(doc, t, input, output);
    }

    /// [`TrackWriter::write`] for a track baked later into the deferred view `id`.
    pub(crate) fn write_deferred(&mut self, doc: &mut Document, t: &TrackPlan, id: usize, d: &DeferredTrack) {
        let (old_input, old_output) = sampler_accessors(doc, t.animation, t.sampler);
        let input = self.times_accessor(doc, d.grid.times.clone(), d.grid.times_hash, old_input);
        let output = add_deferred_f32(doc, d.grid.times.len(), 3, id);
        keep_identity(doc, old_output, output);
        self.point_sampler(doc, t, input, output);
    }

    /// Points the track's sampler (or its own copy, when channels share it) at new accessors.
    pub(crate) fn point_sampler(&mut self, doc: &mut Document, t: &TrackPlan, input: usize, output: usize) {
        let sampler = if t.shared {
            let s = duplicate_sampler(doc, t.animation, t.sampler);
            for &(c, _) in &t.channels {
                self.set_channel_sampler(doc, t.animation, c, s);
            }
            s
        } else {
            t.sampler
        };
        let old = set_sampler(doc, t.animation, sampler, input, output, self.interpolation);
        self.record_rate(doc, t.animation, sampler);
        if !t.shared {
            self.dropped.extend(old);
        }
    }

    /// Writes a follower: its own copy of the sampler when channels that do not follow still
    /// use it, else the sampler itself (its old accessors may become unused).
    pub(crate) fn write_follower(&mut self, doc: &mut Document, a: usize, f: &Follower, r: Resampled) {
        let (old_input, old_output) = sampler_accessors(doc, a, f.sampler);
        // Keep the output's element type (SCALAR for weights, VEC3, VEC4, a pointer's type).
        let components = old_output.and_then(|o| layout(doc, o).ok()).map_or(r.width, |l| l.components).clamp(1, 4);
        let components = if r.width % components == 0 { components } else { 1 };
        let hash = hash_f32s(&r.times);
        let input = self.times_accessor(doc, Arc::new(r.times), hash, old_input);
        let output = add_f32_accessor(doc, r.values, components);
        keep_identity(doc, old_output, output);
        let ours: Vec<usize> = f.channels.iter().map(|c| c.0).collect();
        let others_use_it =
            self.channel_samplers(doc, a).iter().enumerate().any(|(c, &s)| s == Some(f.sampler) && !ours.contains(&c));
        let sampler = if others_use_it {
            let s = duplicate_sampler(doc, a, f.sampler);
            for &c in &ours {
                self.set_channel_sampler(doc, a, c, s);
            }
            s
        } else {
            f.sampler
        };
        let old = set_sampler(doc, a, sampler, input, output, r.interpolation);
        self.record_rate(doc, a, sampler);
        if !others_use_it {
            self.dropped.extend(old);
        }
    }

    /// Records the output rate in sampler `s` of animation `a`, so that easing and the analysis
    /// read it back when its keys sit on no grid (key-frames between frames).
    fn record_rate(&self, doc: &mut Document, a: usize, s: usize) {
        if let Some(sampler) = doc.array_mut("animations")[a]["samplers"][s].as_object_mut() {
            crate::rate::record_rate(sampler, self.fps);
        }
    }

    /// The sampler of each channel of animation `a`.
    fn channel_samplers(&mut self, doc: &Document, a: usize) -> &[Option<usize>] {
        self.channel_samplers.entry(a).or_insert_with(|| {
            let channels = doc.array("animations").get(a).and_then(|an| an.get("channels")).and_then(Value::as_array);
            channels
                .into_iter()
                .flatten()
                .map(|ch| ch.get("sampler").and_then(Value::as_u64).map(|s| s as usize))
                .collect()
        })
    }

    /// Points channel `c` of animation `a` at sampler `s`, in the document and in the cache.
    fn set_channel_sampler(&mut self, doc: &mut Document, a: usize, c: usize, s: usize) {
        set_channel_sampler(doc, a, c, s);
        if let Some(slot) = self.channel_samplers.get_mut(&a).and_then(|list| list.get_mut(c)) {
            *slot = Some(s);
        }
    }

    pub(crate) fn finish(mut self) -> Vec<usize> {
        self.dropped.sort_unstable();
        self.dropped.dedup();
        self.dropped
    }
}

/// The input and output accessors sampler `s` of animation `a` points at now.
fn sampler_accessors(doc: &Document, a: usize, s: usize) -> (Option<usize>, Option<usize>) {
    let sampler = doc.array("animations").get(a).and_then(|an| an.get("samplers")).and_then(|ss| ss.get(s));
    let get = |key: &str| sampler.and_then(|v| v.get(key)).and_then(Value::as_u64).map(|i| i as usize);
    (get("input"), get("output"))
}

/// A new accessor keeps the `name` and `extras` of the one it replaces (`old`): they are the
/// asset's, not the tool's.
fn keep_identity(doc: &mut Document, old: Option<usize>, new: usize) {
    let Some(old) = old.and_then(|o| doc.array("accessors").get(o)) else { return };
    let kept: Vec<(&str, Value)> =
        ["name", "extras"].into_iter().filter_map(|k| old.get(k).map(|v| (k, v.clone()))).collect();
    if let Some(acc) = doc.array_mut("accessors").get_mut(new).and_then(Value::as_object_mut) {
        for (k, v) in kept {
            acc.insert(k.into(), v);
        }
    }
}
