//! ease-gltf: hand-animation easing for glTF 2.0 node translations.
//!
//! The speed of a part between two speed key-frames follows the cubic of Nowicki, Cowan & Mann
//! ("Analysis of Speed in Traditional Animation"), parameterized by one number, Δ, the average
//! normalized acceleration. Data flows one way:
//!
//! ```text
//! read (gltf::read)  →  plan (plan)  →  retime (geometry + model + retime)  →  write (gltf::write)
//! ```
//!
//! ```no_run
//! use ease_gltf::{ease_file, EaseOptions};
//! let opts = EaseOptions { accel: 0.2, ..EaseOptions::default() };
//! let report = ease_file("in.glb".as_ref(), "out.glb".as_ref(), &opts).unwrap();
//! for c in &report.channels { println!("{:?}: {} samples", c.node_name, c.times.len()); }
//! ```

pub mod analysis;
pub mod batch;
pub mod error;
pub mod geometry;
pub mod gltf;
pub mod model;
pub mod plan;
pub mod report;
pub mod retime;

pub use error::{Error, Result};
pub use model::SpeedModel;
pub use report::Report;
pub use retime::{KeySpec, KeyTiming};

use geometry::world::World;
use geometry::Path as Trajectory;
use glam::DVec3;
use gltf::accessor::{add_deferred_f32, add_f32_accessor, add_f32_data, layout, F32Data};
use gltf::animation::{duplicate_sampler, set_channel_sampler, set_sampler, Interpolation};
use gltf::animation::{read_keys, read_track, track_source, TrackSource};
use gltf::write::{planned_paths, Container, DeferredSink};
use gltf::Document;
pub use plan::Coherence;
use plan::{Follower, Plan, Selection, TrackPlan};
use rayon::prelude::*;
use report::{ChannelReport, ChannelSummary, FollowerReport, WarpReport};
use retime::resample::{resample, Resampled};
use retime::{bake_at, bake_with, Baked, Extras};
use serde_json::Value;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// Above this many retimed tracks the report keeps per-channel summaries only (unless asked).
const DETAIL_LIMIT: usize = 256;

/// Options of one easing run. Defaults: Δ 0, speed key-frames `auto` (the input keyframes, or detected ones where keys are one frame apart), 24 fps,
/// every frame (on ones), all nodes, all animations, the built-in coefficient table.
#[derive(Clone, Debug)]
pub struct EaseOptions {
    /// Δ for every subsequence.
    pub accel: f64,
    /// One Δ per subsequence (overrides `accel`); the count must match every retimed channel.
    pub accels: Option<Vec<f64>>,
    /// Speed key-frames.
    pub keys: KeySpec,
    /// Output frame rate.
    pub fps: f64,
    /// 1: every frame, LINEAR; 2 or 3: a drawing every 2 or 3 frames, held (STEP).
    pub on: u32,
    /// Which nodes and animations.
    pub selection: Selection,
    /// How the other channels keep in step: `--warp node` (default), `--warp none`,
    /// `--driver NODE [--space world]`.
    pub coherence: Coherence,
    /// The coefficient table.
    pub model: SpeedModel,
    /// `.gltf` output: embed buffers and images as data URIs.
    pub embed: bool,
    /// Allow writing over the input.
    pub in_place: bool,
    /// Per-node timing that overrides `keys`/`accel` (the spacing chart's F and A).
    pub timings: Vec<NodeTiming>,
    /// Per-subsequence rows in the report: `Some(true)` always, `Some(false)` never (only the
    /// per-channel summary), `None`: when the file has at most 256 retimed tracks.
    pub detail: Option<bool>,
    /// Output times of every channel in the report (for checking a file against its report).
    pub report_times: bool,
    /// Buffers of more than this many bytes are read from their files when needed instead of
    /// being loaded (default 16 MiB): large assets then cost about the memory of the output.
    pub file_backed_min: usize,
    /// Written to the output's `asset.extras["ease-gltf"]` when set (batch runs record the
    /// input's hash and the options there, to skip outputs that are up to date).
    pub stamp: Option<Value>,
}

/// The timing of one node's translation, as the spacing chart states it: its key-frames on the
/// input's clock, when they happen in the output, and one Δ per subsequence.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeTiming {
    /// Node name or index.
    pub node: String,
    /// Animation name or index; `None`: every animation that moves the node.
    pub animation: Option<String>,
    pub keys: KeyTiming,
    pub accels: Vec<f64>,
}

impl Default for EaseOptions {
    fn default() -> Self {
        EaseOptions {
            accel: 0.0,
            accels: None,
            keys: KeySpec::default(),
            fps: 24.0,
            on: 1,
            selection: Selection::default(),
            coherence: Coherence::default(),
            model: SpeedModel::default(),
            embed: false,
            in_place: false,
            timings: Vec::new(),
            detail: None,
            report_times: false,
            file_backed_min: gltf::read::FILE_BACKED_MIN,
            stamp: None,
        }
    }
}

impl EaseOptions {
    /// Checks the options (usage errors).
    pub fn validate(&self) -> Result<()> {
        let usage = |m: String| Err(Error::Usage(m));
        self.model.check_accel(self.accel).map_err(|e| Error::Usage(format!("--accel: {e}")))?;
        for a in self.accels.iter().flatten() {
            self.model.check_accel(*a).map_err(|e| Error::Usage(format!("--accels: {e}")))?;
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 1000.0) {
            return usage(format!("--fps {} must be a frame rate in (0, 1000]", self.fps));
        }
        if !(1..=3).contains(&self.on) {
            return usage(format!("--on {} must be 1, 2 or 3", self.on));
        }
        if matches!(self.coherence, Coherence::Driver { .. }) && self.selection.nodes.is_some() {
            return usage("--driver retimes every node of the animation: it cannot be combined with --nodes".into());
        }
        Ok(())
    }
}

/// Eases `input` into `output` (.glb or .gltf by extension). The input is never modified
/// (unless `in_place` and `output` is the input); nothing is written when an error occurs.
pub fn ease_file(input: &Path, output: &Path, opts: &EaseOptions) -> Result<Report> {
    opts.validate()?;
    let container = Container::for_path(output, opts.embed)
        .ok_or_else(|| Error::Usage(format!("{}: output must end in .glb or .gltf", output.display())))?;
    let mut doc = gltf::read::read_with(input, opts.file_backed_min).map_err(|m| Error::file(input, m))?;
    refuse_overwriting_input(&doc, input, output, container, opts.in_place)?;
    let plan = plan::plan(&doc, &opts.selection, &opts.coherence, input)?;
    let mut report = new_report(input, output, opts);
    report.warnings.extend(plan.warnings.iter().cloned());
    // Tracks are baked straight into the output file unless it embeds its buffers as text.
    let defer = container != (Container::Gltf { embed: true });
    let Retimed { dropped, deferred } = retime(&mut doc, &plan, opts, input, &mut report, defer)?;
    if let Some(stamp) = &opts.stamp {
        stamp_asset(&mut doc, stamp.clone());
    }
    let detailed = report.detailed;
    let input_error = std::sync::Mutex::new(None);
    let bakes = std::sync::Mutex::new(Vec::new());
    let fill = |sink: &DeferredSink| {
        let done = bake_deferred(&deferred, sink, opts, detailed, (input, output)).map_err(|e| {
            let m = e.to_string();
            *input_error.lock().unwrap() = Some(e);
            m
        })?;
        let bounds = done.iter().map(|(i, _, data)| (*i, data.min.clone(), data.max.clone())).collect();
        *bakes.lock().unwrap() = done;
        Ok(bounds)
    };
    let written = gltf::write::write_with(&mut doc, &dropped, output, container, Box::new(fill));
    if let Some(e) = input_error.into_inner().unwrap() {
        return Err(e);
    }
    let (stats, _) = written.map_err(|m| Error::file(output, m))?;
    for (i, r, _) in bakes.into_inner().unwrap() {
        let t = &plan.tracks[i];
        warn_if_baked(&r, t, &mut report);
        channel_reports(&doc, t, &r, &mut report);
    }
    kept_channel_reports(&doc, &plan, &mut report);
    report.accessors_removed = stats.accessors_removed;
    if let Some(ext) = stats.kept_because_of {
        if !dropped.is_empty() {
            report.warnings.push(format!(
                "the asset uses extension(s) {ext} that may refer to buffer data in ways ease-gltf cannot see: the old animation data was kept in the buffer"
            ));
        }
    }
    Ok(report)
}

fn refuse_overwriting_input(
    doc: &Document,
    input: &Path,
    output: &Path,
    container: Container,
    in_place: bool,
) -> Result<()> {
    if in_place {
        return Ok(());
    }
    let mut inputs = vec![input.to_path_buf()];
    for s in &doc.sources {
        if let gltf::document::BufferSource::File(rel) = s {
            inputs.push(doc.base_dir.join(rel));
        }
    }
    let canon = |p: &Path| p.canonicalize().ok();
    let inputs: Vec<_> = inputs.iter().filter_map(|p| canon(p)).collect();
    for p in planned_paths(doc, output, container) {
        if let Some(c) = canon(&p) {
            if inputs.contains(&c) {
                return Err(Error::Usage(format!(
                    "{}: writing it would overwrite the input; choose another -o or pass --in-place",
                    p.display()
                )));
            }
        }
    }
    Ok(())
}

fn new_report(input: &Path, output: &Path, opts: &EaseOptions) -> Report {
    Report {
        tool: "ease-gltf",
        version: env!("CARGO_PKG_VERSION"),
        input: input.display().to_string(),
        output: output.display().to_string(),
        fps: opts.fps,
        on: opts.on,
        accel: opts.accel,
        keys: match &opts.keys {
            KeySpec::Input => Value::from("input"),
            KeySpec::Auto => Value::from("auto"),
            KeySpec::Times(t) => Value::from(t.clone()),
        },
        channels: Vec::new(),
        warps: Vec::new(),
        detailed: true,
        untouched_channels: 0,
        accessors_removed: 0,
        warnings: Vec::new(),
    }
}

/// The trajectory a track traces.
pub fn trajectory(track: gltf::animation::Track) -> Trajectory {
    match track.interpolation {
        Interpolation::CubicSpline => {
            Trajectory::cubic(track.times, &track.in_tangents, &track.values, &track.out_tangents)
        }
        _ => Trajectory::polyline(track.times, track.values),
    }
}

/// Names of nodes and animations, for matching timings.
struct Names {
    nodes: Vec<Option<String>>,
    animations: Vec<Option<String>>,
}

impl Names {
    fn of(doc: &Document) -> Self {
        let names =
            |key| doc.array(key).iter().map(|v| v.get("name").and_then(Value::as_str).map(String::from)).collect();
        Names { nodes: names("nodes"), animations: names("animations") }
    }
}

fn matches(name: &str, index: usize, names: &[Option<String>]) -> bool {
    names.get(index).and_then(|n| n.as_deref()) == Some(name) || name.parse::<usize>() == Ok(index)
}

fn timing_for<'a>(names: &Names, t: &TrackPlan, timings: &'a [NodeTiming]) -> Option<&'a NodeTiming> {
    timings.iter().find(|timing| {
        t.channels.iter().map(|&(_, node)| node).chain(t.world).any(|node| matches(&timing.node, node, &names.nodes))
            && timing.animation.as_ref().is_none_or(|a| matches(a, t.animation, &names.animations))
    })
}

/// Tracks retimed in parallel per batch, then written into the document: bounds the memory
/// held by intermediate results on large files.
const TRACKS_PER_BATCH: usize = 64;

/// What [`retime`] leaves to do.
struct Retimed {
    /// Accessors no longer used by the retimed samplers.
    dropped: Vec<usize>,
    /// Tracks whose samples are baked while the output is written (by their plan index).
    deferred: Vec<(usize, DeferredTrack)>,
}

/// Retimes every planned track (in parallel) and writes the results into the document and the
/// report. With `defer`, tracks that nothing follows get their samplers and accessors now but
/// are baked later, straight into the output file ([`bake_deferred`]).
fn retime(
    doc: &mut Document,
    plan: &Plan,
    opts: &EaseOptions,
    file: &Path,
    report: &mut Report,
    defer: bool,
) -> Result<Retimed> {
    let names = Names::of(doc);
    let detailed = opts.detail.unwrap_or(plan.tracks.len() <= DETAIL_LIMIT);
    let mut writer = TrackWriter::new(opts.on);
    let mut deferred = Vec::new();
    for (b, batch) in plan.tracks.chunks(TRACKS_PER_BATCH).enumerate() {
        let done: Vec<Result<Prepared>> =
            batch.par_iter().map(|t| prepare_track(doc, t, opts, file, &names, detailed, defer)).collect();
        for (k, (t, r)) in batch.iter().zip(done).enumerate() {
            let d = match r? {
                Prepared::Now(d) => d,
                Prepared::Deferred(mut d) => {
                    let i = b * TRACKS_PER_BATCH + k;
                    writer.write_deferred(doc, t, i, &mut d);
                    deferred.push((i, d));
                    continue;
                }
            };
            let Done { baked: b, followers, values, times_hash } = d;
            let r = TrackReport::of(&b, detailed, opts.report_times);
            warn_if_baked(&r, t, report);
            channel_reports(doc, t, &r, report);
            if !t.followers.is_empty() {
                warp_report(doc, t, &b, &followers, opts, detailed, report);
            }
            if t.world.is_none() {
                writer.write(doc, t, b.times, times_hash, values);
            }
            for (f, r) in t.followers.iter().zip(followers) {
                writer.write_follower(doc, t.animation, f, r);
            }
        }
    }
    report.detailed = detailed;
    Ok(Retimed { dropped: writer.finish(), deferred })
}

/// A track baked now, or one whose bake waits for the output file.
enum Prepared {
    Now(Done),
    Deferred(DeferredTrack),
}

/// A track to be baked into the output file: where its data is, its key-frames and Δs, and its
/// output times (known before the bake: they make the accessors).
struct DeferredTrack {
    source: TrackSource,
    keys: KeyTiming,
    accels: Vec<f64>,
    /// Output times (shared by the tracks with the same times once written) and the index of
    /// each key-frame in them.
    times: Arc<Vec<f32>>,
    key_index: Vec<usize>,
    times_hash: u64,
}

/// Retimes one track now, or (`defer`, nothing follows it, a plain translation track) finds its
/// key-frames and output times only.
fn prepare_track(
    doc: &Document,
    t: &TrackPlan,
    opts: &EaseOptions,
    file: &Path,
    names: &Names,
    detailed: bool,
    defer: bool,
) -> Result<Prepared> {
    // followers need the bake's time warp, world paths the parents' motion: baked now
    let deferrable = defer && t.followers.is_empty() && t.world.is_none();
    let source =
        if deferrable { track_source(doc, t.animation, t.sampler).map_err(|m| Error::file(file, m))? } else { None };
    let Some(source) = source else {
        return Ok(Prepared::Now(retime_track(doc, t, opts, file, names, detailed)?));
    };
    let (keys, accels) = match timing_for(names, t, &opts.timings) {
        Some(timing) => (timing.keys.clone(), timing.accels.clone()),
        None => {
            let times = source.times(&doc.buffers).map_err(|m| Error::file(file, m))?;
            let keys = if opts.keys.needs_positions(&times) {
                let track = source.read(&doc.buffers).map_err(|m| Error::file(file, m))?;
                opts.keys.key_times(&trajectory(track), opts.fps, &opts.model)
            } else {
                opts.keys.key_times_of(&times, opts.fps)
            };
            let accels = accels_for(opts, t, file, keys.len())?;
            (KeyTiming::same(keys), accels)
        }
    };
    let (sample_times, key_index) = retime::samples::sample_times(&keys.output, opts.fps, opts.on);
    let times: Vec<f32> = sample_times.iter().map(|&t| t as f32).collect();
    let times_hash = hash_times(&times);
    Ok(Prepared::Deferred(DeferredTrack { source, keys, accels, times: Arc::new(times), key_index, times_hash }))
}

/// Bakes the deferred tracks (in parallel) into their views of the output; returns per track
/// its plan index, its bake (without values) and its values' bounds.
fn bake_deferred(
    deferred: &[(usize, DeferredTrack)],
    sink: &DeferredSink,
    opts: &EaseOptions,
    detailed: bool,
    (input, output): (&Path, &Path),
) -> Result<Vec<(usize, TrackReport, F32Data)>> {
    let extras = Extras { tau: false, before: detailed };
    deferred
        .par_iter()
        .map(|(i, d)| {
            let track = d.source.read(sink.buffers).map_err(|m| Error::file(input, m))?;
            // the times are f32 values: widening gives back what sample_times computed
            let times = d.times.iter().map(|&t| t as f64).collect();
            let path = trajectory(track);
            let mut baked = bake_at(&path, &d.keys, &d.accels, times, &d.key_index, opts.fps, &opts.model, extras);
            if baked.times != *d.times {
                let m = format!("internal error: track {i} baked at other times than planned; nothing was written");
                return Err(Error::file(output, m));
            }
            let data = F32Data::new(std::mem::take(&mut baked.values), 3);
            sink.write_f32(*i, &data.values).map_err(|m| Error::file(output, m))?;
            let r = TrackReport::of(&baked, detailed, opts.report_times);
            Ok((*i, r, F32Data { values: Vec::new(), ..data }))
        })
        .collect()
}

/// A baked track and its followers resampled through its τ.
struct Done {
    baked: Baked,
    followers: Vec<Resampled>,
    /// The baked positions with their bounds (moved out of `baked`), and a hash of the times:
    /// prepared on the worker so that the sequential writer only edits the document.
    values: F32Data,
    times_hash: u64,
}

/// Reads, eases and bakes one track, and resamples its followers through the bake's τ.
fn retime_track(
    doc: &Document,
    t: &TrackPlan,
    opts: &EaseOptions,
    file: &Path,
    names: &Names,
    detailed: bool,
) -> Result<Done> {
    let mut baked = bake_track(doc, t, opts, file, names, detailed)?;
    let values = F32Data::new(std::mem::take(&mut baked.values), 3);
    let times_hash = hash_times(&baked.times);
    if t.followers.is_empty() {
        return Ok(Done { baked, followers: Vec::new(), values, times_hash });
    }
    let warp = baked.warp();
    let followers = t
        .followers
        .iter()
        .map(|f| {
            let keys = read_keys(doc, t.animation, f.sampler).map_err(|m| Error::file(file, m))?;
            Ok(resample(&keys, f.kind, &warp, opts.on > 1))
        })
        .collect::<Result<_>>()?;
    Ok(Done { baked, followers, values, times_hash })
}

/// Output samples per second of a world-space trajectory's polyline, per output frame per
/// second (between keys a parent's rotation swings a child along an arc).
const WORLD_SAMPLES_PER_FRAME: f64 = 4.0;

/// Reads, eases and bakes one track; `detailed`: also measure the input for the report.
fn bake_track(
    doc: &Document,
    t: &TrackPlan,
    opts: &EaseOptions,
    file: &Path,
    names: &Names,
    detailed: bool,
) -> Result<Baked> {
    let (path, world_keys) = match t.world {
        Some(node) => {
            let world = World::new(doc, t.animation).map_err(|m| Error::file(file, m))?;
            let path = world
                .world_path(node, WORLD_SAMPLES_PER_FRAME * opts.fps)
                .ok_or_else(|| Error::file(file, format!("animation {}: nothing moves node {node}", t.animation)))?;
            (path, Some(world.key_times(node)))
        }
        None => {
            let track = read_track(doc, t.animation, t.sampler).map_err(|m| Error::file(file, m))?;
            (trajectory(track), None)
        }
    };
    // τ is needed where other channels follow this one; the input's Δ for detailed reports
    let extras = Extras { tau: !t.followers.is_empty(), before: detailed };
    if let Some(timing) = timing_for(names, t, &opts.timings) {
        return Ok(bake_with(&path, &timing.keys, &timing.accels, opts.fps, opts.on, &opts.model, extras));
    }
    let keys = match (&opts.keys, world_keys) {
        // The key times of the channels that move the node, not the polyline's samples.
        (KeySpec::Input, Some(keys)) => keys,
        _ => opts.keys.key_times(&path, opts.fps, &opts.model),
    };
    let accels = accels_for(opts, t, file, keys.len())?;
    Ok(bake_with(&path, &KeyTiming::same(keys), &accels, opts.fps, opts.on, &opts.model, extras))
}

/// The Δ of each of the subsequences between `keys` key-frames (`--accels`, else `--accel`).
fn accels_for(opts: &EaseOptions, t: &TrackPlan, file: &Path, keys: usize) -> Result<Vec<f64>> {
    match &opts.accels {
        Some(list) if list.len() != keys - 1 => Err(Error::Usage(format!(
            "{}: --accels has {} values but animation {} sampler {} has {} subsequences",
            file.display(),
            list.len(),
            t.animation,
            t.sampler,
            keys - 1
        ))),
        Some(list) => Ok(list.clone()),
        None => Ok(vec![opts.accel; keys - 1]),
    }
}

fn warn_if_baked(r: &TrackReport, t: &TrackPlan, report: &mut Report) {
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
struct TrackReport {
    samples: usize,
    summary: ChannelSummary,
    /// Subsequences without a frame between their key-frames.
    short: usize,
    /// Output times (when the report lists them).
    times: Vec<f64>,
    /// Per subsequence (in detailed reports).
    subsequences: Vec<retime::Subsequence>,
}

impl TrackReport {
    fn of(b: &Baked, detailed: bool, times: bool) -> Self {
        TrackReport {
            samples: b.times.len(),
            summary: ChannelSummary::of(&b.subsequences),
            short: b.subsequences.iter().filter(|s| s.samples <= 2).count(),
            times: if times { b.times.iter().map(|&t| t as f64).collect() } else { Vec::new() },
            subsequences: if detailed { b.subsequences.clone() } else { Vec::new() },
        }
    }
}

/// Writes baked tracks into the document: new accessors (identical time tracks share one),
/// samplers pointed at them.
struct TrackWriter {
    interpolation: Interpolation,
    /// Time accessors written so far, by the hash of their times (with the times, to compare).
    time_accessors: HashMap<u64, Vec<(SharedTimes, usize)>>,
    dropped: Vec<usize>,
}

/// Output times, shared by the tracks that have the same.
type SharedTimes = Arc<Vec<f32>>;

/// A hash of f32 times (by their bits), to find identical time tracks. Not SipHash: it only
/// groups candidates (equal times are compared in full), so a fast multiplicative mix will do.
fn hash_times(times: &[f32]) -> u64 {
    const K: u64 = 0x9E37_79B9_7F4A_7C15;
    let mix = |h: u64, x: u64| (h.rotate_left(23) ^ x).wrapping_mul(K);
    let mut pairs = times.chunks_exact(2);
    let mut h = mix(0, times.len() as u64);
    for p in &mut pairs {
        h = mix(h, (p[0].to_bits() as u64) << 32 | p[1].to_bits() as u64);
    }
    for t in pairs.remainder() {
        h = mix(h, t.to_bits() as u64);
    }
    h
}

impl TrackWriter {
    fn new(on: u32) -> Self {
        let interpolation = if on == 1 { Interpolation::Linear } else { Interpolation::Step };
        TrackWriter { interpolation, time_accessors: HashMap::new(), dropped: Vec::new() }
    }

    /// The accessor of these times: one already written with the same times, or a new one.
    fn times_accessor(&mut self, doc: &mut Document, times: Vec<f32>, hash: u64) -> usize {
        self.shared_times_accessor(doc, Arc::new(times), hash).0
    }

    /// [`TrackWriter::times_accessor`], also giving the times as kept (shared by every track
    /// with the same times).
    fn shared_times_accessor(&mut self, doc: &mut Document, times: Arc<Vec<f32>>, hash: u64) -> (usize, Arc<Vec<f32>>) {
        let same =
            |a: &[f32]| a.len() == times.len() && a.iter().zip(times.iter()).all(|(x, y)| x.to_bits() == y.to_bits());
        let list = self.time_accessors.entry(hash).or_default();
        if let Some((t, i)) = list.iter().find(|(t, _)| same(t)) {
            return (*i, t.clone());
        }
        let i = add_f32_accessor(doc, times.to_vec(), 1);
        list.push((times.clone(), i));
        (i, times)
    }

    fn write(&mut self, doc: &mut Document, t: &TrackPlan, times: Vec<f32>, times_hash: u64, values: F32Data) {
        let input = self.times_accessor(doc, times, times_hash);
        let output = add_f32_data(doc, values);
        self.point_sampler(doc, t, input, output);
    }

    /// [`TrackWriter::write`] for a track baked later into the deferred view `id`.
    fn write_deferred(&mut self, doc: &mut Document, t: &TrackPlan, id: usize, d: &mut DeferredTrack) {
        let (input, shared) = self.shared_times_accessor(doc, d.times.clone(), d.times_hash);
        d.times = shared;
        let output = add_deferred_f32(doc, d.times.len(), 3, id);
        self.point_sampler(doc, t, input, output);
    }

    /// Points the track's sampler (or its own copy, when channels share it) at new accessors.
    fn point_sampler(&mut self, doc: &mut Document, t: &TrackPlan, input: usize, output: usize) {
        let sampler = if t.shared {
            let s = duplicate_sampler(doc, t.animation, t.sampler);
            for &(c, _) in &t.channels {
                set_channel_sampler(doc, t.animation, c, s);
            }
            s
        } else {
            t.sampler
        };
        let old = set_sampler(doc, t.animation, sampler, input, output, self.interpolation);
        if !t.shared {
            self.dropped.extend(old);
        }
    }

    /// Writes a follower: its own copy of the sampler when channels that do not follow still
    /// use it, else the sampler itself (its old accessors may become unused).
    fn write_follower(&mut self, doc: &mut Document, a: usize, f: &Follower, r: Resampled) {
        let old_output = doc.array("animations")[a]["samplers"][f.sampler].get("output").and_then(Value::as_u64);
        // Keep the output's element type (SCALAR for weights, VEC3, VEC4, a pointer's type).
        let components =
            old_output.and_then(|o| layout(doc, o as usize).ok()).map_or(r.width, |l| l.components).clamp(1, 4);
        let components = if r.width % components == 0 { components } else { 1 };
        let hash = hash_times(&r.times);
        let input = self.times_accessor(doc, r.times, hash);
        let output = add_f32_accessor(doc, r.values, components);
        let ours: Vec<usize> = f.channels.iter().map(|c| c.0).collect();
        let others_use_it =
            doc.array("animations")[a]["channels"].as_array().into_iter().flatten().enumerate().any(|(c, ch)| {
                ch.get("sampler").and_then(Value::as_u64) == Some(f.sampler as u64) && !ours.contains(&c)
            });
        let sampler = if others_use_it {
            let s = duplicate_sampler(doc, a, f.sampler);
            for &c in &ours {
                set_channel_sampler(doc, a, c, s);
            }
            s
        } else {
            f.sampler
        };
        let old = set_sampler(doc, a, sampler, input, output, r.interpolation);
        if !others_use_it {
            self.dropped.extend(old);
        }
    }

    fn finish(mut self) -> Vec<usize> {
        self.dropped.sort_unstable();
        self.dropped.dedup();
        self.dropped
    }
}

/// Sets `asset.extras["ease-gltf"]`, keeping every other extra.
fn stamp_asset(doc: &mut Document, stamp: Value) {
    let asset = doc.json.as_object_mut().unwrap().entry("asset").or_insert_with(|| Value::Object(Default::default()));
    if let Some(asset) = asset.as_object_mut() {
        let extras = asset.entry("extras").or_insert_with(|| Value::Object(Default::default()));
        if let Some(extras) = extras.as_object_mut() {
            extras.insert("ease-gltf".into(), stamp);
        }
    }
}

fn name_of(doc: &Document, key: &str, i: usize) -> Option<String> {
    doc.get(key, i).and_then(|v| v.get("name")).and_then(Value::as_str).map(String::from)
}

fn channel_reports(doc: &Document, t: &TrackPlan, r: &TrackReport, report: &mut Report) {
    for &(c, node) in &t.channels {
        report.channels.push(ChannelReport {
            animation: t.animation,
            animation_name: name_of(doc, "animations", t.animation),
            channel: c,
            node,
            node_name: name_of(doc, "nodes", node),
            interpolation: t.interpolation.as_str().into(),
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
fn largest_leap(b: &Baked) -> (f64, f64) {
    if b.times.len() < 2 {
        return (1.0, b.times.first().map_or(0.0, |&t| t as f64));
    }
    b.warp().largest_leap()
}

/// Above this leap (source time per output step, in steps) the report warns.
const LEAP_WARNING: f64 = 8.0;

fn warp_report(
    doc: &Document,
    t: &TrackPlan,
    b: &Baked,
    followers: &[Resampled],
    opts: &EaseOptions,
    detailed: bool,
    report: &mut Report,
) {
    let node = t.world.or_else(|| t.channels.first().map(|c| c.1)).unwrap_or(0);
    let (leap, at) = largest_leap(b);
    let animation_name = name_of(doc, "animations", t.animation);
    let node_name = name_of(doc, "nodes", node);
    if leap > LEAP_WARNING {
        report.warnings.push(format!(
            "animation {} / {}: τ covers {leap:.1} steps of the input in the output step at {at:.3} s: the trajectory pauses or crawls there inside a subsequence and the eased motion does not, so the channels that follow it hurry through that part; a speed key-frame there (--keys) avoids it",
            animation_name.as_deref().unwrap_or(&t.animation.to_string()),
            node_name.as_deref().unwrap_or(&node.to_string()),
        ));
    }
    let channel_nodes = doc.array("animations")[t.animation]["channels"].as_array().cloned().unwrap_or_default();
    let mut list = Vec::new();
    for (f, r) in t.followers.iter().zip(followers) {
        for (c, target) in &f.channels {
            list.push(FollowerReport {
                channel: *c,
                node: channel_nodes
                    .get(*c)
                    .and_then(|ch| ch.pointer("/target/node"))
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
    let mode = if matches!(opts.coherence, Coherence::Driver { .. }) { "driver" } else { "node" };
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
        times: if opts.report_times { b.times.iter().map(|&t| t as f64).collect() } else { Vec::new() },
        source_times: if opts.report_times { b.source_times.clone() } else { Vec::new() },
        subsequences: if t.world.is_some() && detailed { b.subsequences.clone() } else { Vec::new() },
        followers: list,
    });
}

fn kept_channel_reports(doc: &Document, plan: &Plan, report: &mut Report) {
    for k in &plan.kept {
        report.channels.push(ChannelReport {
            animation: k.animation,
            animation_name: name_of(doc, "animations", k.animation),
            channel: k.channel,
            node: k.node,
            node_name: name_of(doc, "nodes", k.node),
            interpolation: k.interpolation.map_or("?", |i| i.as_str()).into(),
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

/// Positions of a baked track as f64 points (for tests and analysis).
pub fn baked_points(b: &Baked) -> Vec<DVec3> {
    b.values.chunks_exact(3).map(|c| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)).collect()
}
