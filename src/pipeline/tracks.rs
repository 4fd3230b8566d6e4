//! The tracks of a document, retimed: each planned track is read, given its key-frames and
//! baked now (when other channels follow it, or the output embeds its buffers), or only planned
//! now and baked later straight into the output file ([`bake_deferred`]). The writer puts the
//! results into the document; `report` turns them into report rows.

use super::grids::{Grids, PlannedGrid};
use super::hash::hash_f32s;
use super::report::{channel_reports, warn_if_baked, warp_report, TrackReport};
use super::times::InputTimes;
use super::writer::TrackWriter;

use super::DETAIL_LIMIT;
use crate::analysis::auto_keys_at;
use crate::analysis::keys::{self, KeyFrames};
use crate::geometry::measure::{arclen_path, Measure, ValueKeys};
use crate::gltf::accessor::{bounds_json, F32Data};
use crate::gltf::animation::trajectory;
use crate::gltf::animation::{read_keys, read_track, target_of, track_source, Interpolation, TrackSource};
use crate::gltf::document::get_usize;
use crate::gltf::names::Names;
use crate::gltf::sampling::Kind;
use crate::gltf::scene::World;
use crate::gltf::write::{DeferredBounds, DeferredSink};
use crate::gltf::Document;
use crate::plan::{Driving, Follower, Plan, TrackPlan};
use crate::retime::grid::Grid;
use crate::retime::resample::{resample, Resampled};
use crate::retime::warp::Warp;
use crate::retime::{bake_at, bake_with, measure_steps, Baked, Extras, KeyTiming};
use crate::{EaseOptions, Error, KeySpec, NodeTiming, Report, Result, SpeedModel, Trajectory};
use glam::DVec3;
use rayon::prelude::*;
use std::borrow::Borrow;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

pub(crate) fn timing_for<'a>(names: &Names, t: &TrackPlan, timings: &'a [NodeTiming]) -> Option<&'a NodeTiming> {
    timings.iter().find(|timing| {
        t.channels.iter().map(|&(_, node)| node).chain(t.world).any(|node| names.nodes.is(&timing.node, node))
            && timing.animation.as_ref().is_none_or(|a| names.animations.is(a, t.animation))
    })
}

/// Tracks baked now are retimed in parallel per batch, then written into the document: bounds
/// the memory held by their baked samples on large files (tracks baked later hold only their
/// plans, and are planned all at once).
pub(crate) const TRACKS_PER_BATCH: usize = 64;

/// Tracks run on the thread pool only from this much work in all, in keys (input keys or
/// output frames, [`work_keys`], to plan and bake now; output samples to bake later): below
/// it, starting the pool's threads and handing them work costs more than the second core
/// saves. Measured on two cores, whole runs of `scripts/bench`'s assets of 2,400 keys per
/// track: 4 tracks 3.4 ms on this thread vs 4.0 ms on the pool, 16 tracks even, 42 tracks 8.8
/// vs 8.2 ms.
pub(crate) const POOL_FROM_KEYS: usize = 1 << 15;

/// Maps `items` in order, on the thread pool when `pool`, else on this thread; collected as
/// `C` (a `Result` stops at an error either way).
fn map_on<T: Sync, R: Send, C>(pool: bool, items: &[T], f: impl Fn(&T) -> R + Sync + Send) -> C
where
    C: FromIterator<R> + FromParallelIterator<R>,
{
    match pool {
        true => items.par_iter().map(f).collect(),
        false => items.iter().map(f).collect(),
    }
}

/// The work of the planned tracks and of their followers, in keys: per sampler its input keys
/// or, when more, its output frames at `fps` (the span of its time accessor's `min` and `max`:
/// a sparsely keyed channel is baked at every frame); a world path counts as many as the pool
/// needs (its parents' keys are sampled four times per frame).
fn work_keys(doc: &Document, plan: &Plan, fps: f64) -> usize {
    let keys = |a: usize, s: usize| -> Option<usize> {
        let sampler = doc.array("animations").get(a)?.get("samplers")?.get(s)?;
        let input = doc.array("accessors").get(get_usize(sampler, "input")?)?;
        let bound = |k: &str| input.get(k)?.get(0)?.as_f64();
        let frames = match (bound("min"), bound("max")) {
            (Some(lo), Some(hi)) if hi > lo => ((hi - lo) * fps) as usize, // saturates
            _ => 0,
        };
        Some(get_usize(input, "count")?.max(frames))
    };
    let track = |t: &TrackPlan| match t.world {
        Some(_) => POOL_FROM_KEYS,
        None => std::iter::once(t.sampler)
            .chain(t.followers.iter().map(|f| f.sampler))
            .map(|s| keys(t.animation, s).unwrap_or(0))
            .sum(),
    };
    plan.tracks.iter().map(track).fold(0, usize::saturating_add)
}

/// What [`retime`] leaves to do.
pub(crate) struct Retimed {
    /// Accessors no longer used by the retimed samplers.
    pub dropped: Vec<usize>,
    /// Tracks whose samples are baked while the output is written (by their plan index).
    pub deferred: Vec<(usize, DeferredTrack)>,
    /// How they are baked.
    pub baking: Baking,
    /// The output key-frames of every retimed track, to record in the output.
    pub key_frames: KeyFrames,
}

/// The node whose recorded key-frames a track takes: the driver's (world path), or the first
/// node its sampler moves.
fn track_node(t: &TrackPlan) -> usize {
    t.world.or_else(|| t.channels.first().map(|&(_, n)| n)).unwrap_or(0)
}

/// Records a track's output key-frames for every node it moves (or the world path's node).
fn record(key_frames: &mut KeyFrames, t: &TrackPlan, keys: &[f64]) {
    for node in t.channels.iter().map(|&(_, n)| n).chain(t.world) {
        key_frames.add(t.animation, node, keys);
    }
}

/// What decides a track's key-frames and Δs: the parts of the run's options that do, and the
/// document's names (for the spacing chart's timings).
pub(crate) struct Timing<'a> {
    keys: &'a KeySpec,
    accel: f64,
    accels: Option<&'a [f64]>,
    timings: &'a [NodeTiming],
    names: Names,
    /// Key-frames an earlier run recorded in the input, by (animation, node).
    recorded: HashMap<(usize, usize), Vec<f64>>,
    /// For detected key-frames: frames are counted in it, and the model is the template.
    fps: f64,
    model: &'a SpeedModel,
}

impl<'a> Timing<'a> {
    fn of(opts: &'a EaseOptions, fps: f64, doc: &Document) -> Self {
        Timing {
            keys: &opts.keys,
            accel: opts.accel,
            accels: opts.accels.as_deref(),
            timings: &opts.timings,
            names: Names::of(doc),
            recorded: KeyFrames::recorded_in(doc),
            fps,
            model: &opts.model,
        }
    }
}

/// How tracks are baked: the output's rate and drawings, the model, what the report measures.
pub(crate) struct Baking {
    fps: f64,
    on: u32,
    model: SpeedModel,
    /// Per-subsequence rows (and the input's Δ for them).
    detailed: bool,
    report_times: bool,
}

impl Baking {
    fn of(opts: &EaseOptions, fps: f64, detailed: bool) -> Self {
        Baking { fps, on: opts.on, model: opts.model.clone(), detailed, report_times: opts.report_times }
    }
}

/// What planning decided for a track: baked now, or planned now and baked into the output file.
// Most tracks are `Later` (the default run defers every track nothing follows): boxing it would
// only add an allocation per track.
#[allow(clippy::large_enum_variant)]
enum Todo {
    Now,
    Later(DeferredTrack),
}

/// Retimes every planned track (in parallel) at the output rate `fps` and writes the results
/// into the document and the report. With `defer`, tracks that nothing follows get their
/// samplers and accessors now but are baked later, straight into the output file
/// ([`bake_deferred`]); their input times are read through `input_times`.
pub(crate) fn retime_tracks(
    doc: &mut Document,
    plan: &Plan,
    (opts, fps): (&EaseOptions, f64),
    input_times: InputTimes,
    file: &Path,
    report: &mut Report,
    defer: bool,
) -> Result<Retimed> {
    let timing = Timing::of(opts, fps, doc);
    let detailed = opts.detail.unwrap_or(plan.tracks.len() <= DETAIL_LIMIT);
    let baking = Baking::of(opts, fps, detailed);
    let mut writer = TrackWriter::new(opts.on, fps);
    let mut deferred = Vec::new();
    let mut key_frames = KeyFrames::default();
    let pool = work_keys(doc, plan, fps) >= POOL_FROM_KEYS;
    // Tracks baked later are only planned here (small results): all of them in one pass. Their
    // errors are raised in track order, with those of the tracks baked now.
    let todo: Vec<Result<Todo>> = match defer {
        true => {
            let shared = Shared { grids: Grids::new(fps, opts.on), times: input_times };
            map_on(pool, &plan.tracks, |t| plan_deferred(doc, t, &timing, file, &shared))
        }
        false => plan.tracks.iter().map(|_| Ok(Todo::Now)).collect(),
    };
    let now: Vec<bool> = todo.iter().map(|d| matches!(d, Ok(Todo::Now))).collect();
    let mut todo = todo.into_iter();
    for (b, batch) in plan.tracks.chunks(TRACKS_PER_BATCH).enumerate() {
        let base = b * TRACKS_PER_BATCH;
        // the others are baked now, in parallel per batch (their results are large)
        let baked_now: Vec<&TrackPlan> = batch.iter().zip(&now[base..]).filter(|(_, &n)| n).map(|(t, _)| t).collect();
        let mut done = match baked_now.is_empty() {
            true => Vec::new(), // nothing to bake now: no trip to the pool
            false => map_on(pool, &baked_now, |t| retime_track(doc, t, &timing, &baking, file)),
        }
        .into_iter();
        for (k, t) in batch.iter().enumerate() {
            let d = match todo.next().expect("a decision per track")? {
                Todo::Later(d) => {
                    writer.write_deferred(doc, t, base + k, &d);
                    record(&mut key_frames, t, &d.keys.output);
                    deferred.push((base + k, d));
                    continue;
                }
                Todo::Now => done.next().expect("a bake per track baked now")?,
            };
            let Done { baked: b, followers, values, times_hash, keys, own, unit } = d;
            record(&mut key_frames, t, &keys);
            let mut r = TrackReport::of(&b, detailed, opts.report_times);
            r.unit = unit;
            warn_if_baked(&r, t, report);
            channel_reports(doc, t, &r, report);
            if !t.followers.is_empty() {
                warp_report(doc, t, &b, &followers, &opts.coherence, (detailed, opts.report_times), report);
            }
            if let Some(own) = own {
                writer.write_follower(doc, t.animation, &own_follower(doc, t), own);
            } else if t.world.is_none() {
                writer.write(doc, t, b.times, times_hash, values);
            }
            for (f, r) in t.followers.iter().zip(followers) {
                writer.write_follower(doc, t.animation, f, r);
            }
        }
    }
    report.detailed = detailed;
    Ok(Retimed { dropped: writer.finish(), deferred, baking, key_frames })
}

/// A track to be baked into the output file: where its data is, its key-frames, and its grid
/// (output times and Δs, known before the bake: they make the accessors).
pub(crate) struct DeferredTrack {
    source: TrackSource,
    /// The input key times, when kept from planning (else read again for the bake).
    times: Option<Arc<Vec<f64>>>,
    keys: KeyTiming,
    pub(super) grid: Arc<PlannedGrid>,
}

/// What the tracks planned for a deferred bake share: output grids and input times.
pub(crate) struct Shared {
    grids: Grids,
    times: InputTimes,
}

/// Plans a track to be baked into the output file: its key-frames and output grid. Baked now
/// instead when other channels follow it (they need its time warp), it is a world path (it
/// needs its parents' motion), or its accessors are sparse.
fn plan_deferred(doc: &Document, t: &TrackPlan, timing: &Timing, file: &Path, shared: &Shared) -> Result<Todo> {
    if !t.followers.is_empty() || t.world.is_some() || t.path != Driving::Translation {
        return Ok(Todo::Now);
    }
    match track_source(doc, t.animation, t.sampler).map_err(|m| Error::file(file, m))? {
        Some(source) => Ok(Todo::Later(plan_source(doc, t, source, timing, file, shared)?)),
        None => Ok(Todo::Now),
    }
}

/// [`plan_deferred`] for a track whose data is at `source`.
fn plan_source(
    doc: &Document,
    t: &TrackPlan,
    source: TrackSource,
    timing: &Timing,
    file: &Path,
    shared: &Shared,
) -> Result<DeferredTrack> {
    let (times, kept) = shared.times.get(&source, &doc.buffers).map_err(|m| Error::file(file, m))?;
    let path = || -> Result<Trajectory> {
        let track = source.read_with_times(&doc.buffers, times.to_vec()).map_err(|m| Error::file(file, m))?;
        Ok(trajectory(track))
    };
    let (keys, accels) = track_timing(t, timing, file, &times, path)?;
    let grid = shared.grids.get(&keys.output, &accels);
    Ok(DeferredTrack { source, times: kept.then_some(times), keys, grid })
}

/// Bakes the deferred tracks (in parallel) into their views of the output; returns the bounds
/// of each view's accessor and each track's report (by plan index). Each track is dropped once
/// baked, and with the last track baked on a grid, the grid.
pub(crate) fn bake_deferred(
    deferred: Vec<(usize, DeferredTrack)>,
    sink: &DeferredSink,
    baking: &Baking,
    (input, output): (&Path, &Path),
) -> Result<(DeferredBounds, Vec<(usize, TrackReport)>)> {
    let Baking { fps, ref model, detailed, report_times, .. } = *baking;
    let extras = Extras { tau: false, before: detailed };
    let samples = deferred.iter().map(|(_, d)| d.grid.times.len()).fold(0, usize::saturating_add);
    let bake = |(i, d): (usize, DeferredTrack)| {
        let times = match &d.times {
            Some(t) => t.to_vec(),
            None => d.source.times(sink.buffers).map_err(|m| Error::file(input, m))?,
        };
        let track = d.source.read_with_times(sink.buffers, times).map_err(|m| Error::file(input, m))?;
        let path = trajectory(track);
        let mut baked = bake_at(&path, &d.keys, d.grid.grid(model), fps, model, extras);
        drop(d);
        let data = F32Data::new(std::mem::take(&mut baked.values), 3);
        sink.write_f32(i, &data.values).map_err(|m| Error::file(output, m))?;
        let r = TrackReport::of(&baked, detailed, report_times);
        // the bounds as JSON here, on the worker, not in the sequential document edit
        Ok(((i, bounds_json(&data.min), bounds_json(&data.max)), (i, r)))
    };
    let done: Vec<_> = match samples >= POOL_FROM_KEYS {
        true => deferred.into_par_iter().map(bake).collect::<Result<_>>()?,
        false => deferred.into_iter().map(bake).collect::<Result<_>>()?,
    };
    Ok(done.into_iter().unzip())
}

/// A baked track and its followers resampled through its τ.
pub(crate) struct Done {
    baked: Baked,
    followers: Vec<Resampled>,
    /// The baked positions with their bounds (moved out of `baked`), and a hash of the times:
    /// prepared on the worker so that the sequential writer only edits the document.
    values: F32Data,
    times_hash: u64,
    /// The output key-frame times.
    keys: Vec<f64>,
    /// A rotation, scale or weights track: its own channel as written (resampled through the
    /// τ of its measure's table; `values` is then empty).
    own: Option<Resampled>,
    /// The unit of its lengths, when not the scene's.
    unit: Option<&'static str>,
}

/// Reads, eases and bakes one track, and resamples its followers through the bake's τ.
fn retime_track(doc: &Document, t: &TrackPlan, timing: &Timing, baking: &Baking, file: &Path) -> Result<Done> {
    if t.path != Driving::Translation {
        return retime_measured(doc, t, timing, baking, file);
    }
    let (mut baked, keys) = bake_track(doc, t, timing, baking, file)?;
    let values = F32Data::new(std::mem::take(&mut baked.values), 3);
    let times_hash = hash_f32s(&baked.times);
    if t.followers.is_empty() {
        return Ok(Done { baked, followers: Vec::new(), values, times_hash, keys, own: None, unit: None });
    }
    let warp = baked.warp();
    let followers = resample_followers(doc, t, &warp, baking, file)?;
    Ok(Done { baked, followers, values, times_hash, keys, own: None, unit: None })
}

/// The followers of `t`, resampled through `warp`.
fn resample_followers(
    doc: &Document,
    t: &TrackPlan,
    warp: &Warp,
    baking: &Baking,
    file: &Path,
) -> Result<Vec<Resampled>> {
    t.followers
        .iter()
        .map(|f| {
            let keys = read_keys(doc, t.animation, f.sampler).map_err(|m| Error::file(file, m))?;
            Ok(resample(&keys, f.kind, warp, baking.on > 1))
        })
        .collect()
}

/// A rotation, scale or weights track written as a follower of its own τ.
fn own_follower(doc: &Document, t: &TrackPlan) -> Follower {
    Follower {
        sampler: t.sampler,
        channels: t.channels.iter().map(|&(c, _)| (c, target_of(doc, t.animation, c))).collect(),
        kind: kind_of(t.path),
        interpolation: t.interpolation,
    }
}

fn kind_of(path: Driving) -> Kind {
    match path {
        Driving::Rotation => Kind::Rotation,
        _ => Kind::Vector,
    }
}

/// Eases a rotation, scale or weights track along its own path ([`crate::geometry::measure`]):
/// the arc length over time is a 1-D table (radians for a rotation), baked as a translation
/// would be; the channel is then written at τ of every output time (so every value lies on the
/// original path, the key values at the key-frames), and Δ is measured again from the steps
/// between the values as written (the angles between the f32 rotations).
fn retime_measured(doc: &Document, t: &TrackPlan, timing: &Timing, baking: &Baking, file: &Path) -> Result<Done> {
    let drives = |m: String| {
        let p = t.path.as_str();
        Error::file(file, format!("{m} (the node's {p} drives its easing: --path translation leaves it as it is)"))
    };
    let keys = read_keys(doc, t.animation, t.sampler).map_err(drives)?;
    if t.path == Driving::Rotation && keys.width != 4 {
        let what = format!("animation {} sampler {}", t.animation, t.sampler);
        return Err(Error::file(file, format!("{what}: a rotation needs 4 numbers per key, not {}", keys.width)));
    }
    let cubic = keys.interpolation == Interpolation::CubicSpline;
    let vk = ValueKeys { times: &keys.times, values: &keys.values, width: keys.width, cubic };
    let measure = match t.path {
        Driving::Rotation => Measure::Rotation,
        Driving::Scale => Measure::for_scale(&vk.key_values()),
        _ => Measure::Euclidean,
    };
    let path = arclen_path(measure, vk, WORLD_SAMPLES_PER_FRAME * baking.fps);
    let (kt, accels) = track_timing(t, timing, file, &keys.times, || Ok(&path))?;
    let grid = Grid::for_keys(&kt.output, accels, baking.fps, baking.on, &baking.model);
    let extras = Extras { tau: true, before: baking.detailed };
    let mut baked = bake_at(&path, &kt, &grid, baking.fps, &baking.model, extras);
    baked.values = Vec::new();
    let warp = baked.warp();
    let own = resample(&keys, kind_of(t.path), &warp, baking.on > 1);
    if own.times.len() == baked.times.len() {
        let w = own.width;
        let value = |k: usize| own.values[k * w..(k + 1) * w].iter().map(|&x| x as f64).collect::<Vec<f64>>();
        let steps: Vec<f64> = (1..own.times.len()).map(|k| measure.step(&value(k - 1), &value(k))).collect();
        measure_steps(&mut baked, &grid, &steps, &baking.model);
    }
    let followers = resample_followers(doc, t, &warp, baking, file)?;
    let times_hash = hash_f32s(&baked.times);
    let values = F32Data::new(Vec::new(), 3);
    Ok(Done { baked, followers, values, times_hash, keys: kt.output, own: Some(own), unit: Some(measure.unit()) })
}

/// Output samples per second of a world-space trajectory's polyline, per output frame per
/// second (between keys a parent's rotation swings a child along an arc).
pub(crate) const WORLD_SAMPLES_PER_FRAME: f64 = 4.0;

/// Reads, eases and bakes one track (with detailed reports, also measures the input).
fn bake_track(
    doc: &Document,
    t: &TrackPlan,
    timing: &Timing,
    baking: &Baking,
    file: &Path,
) -> Result<(Baked, Vec<f64>)> {
    let (path, world_keys) = match t.world {
        Some(node) => {
            let world = World::new(doc, t.animation).map_err(|m| Error::file(file, m))?;
            let path = world
                .world_path(node, WORLD_SAMPLES_PER_FRAME * baking.fps)
                .ok_or_else(|| Error::file(file, format!("animation {}: nothing moves node {node}", t.animation)))?;
            (path, Some(world.key_times(node)))
        }
        None => {
            let track = read_track(doc, t.animation, t.sampler).map_err(|m| Error::file(file, m))?;
            (trajectory(track), None)
        }
    };
    // τ is needed where other channels follow this one; the input's Δ for detailed reports
    let extras = Extras { tau: !t.followers.is_empty(), before: baking.detailed };
    // A world path's key times are those of the channels that move the node (its ancestors'
    // too), not its polyline's samples (several per frame): the key-frames are chosen among
    // them, and found in the motion sampled there.
    let (keys, accels) = match &world_keys {
        Some(times) => {
            let at_keys = || {
                let points: Vec<DVec3> = times.iter().map(|&t| path.point_at_time(t)).collect();
                Ok(Trajectory::linear(times.clone(), &points))
            };
            track_timing(t, timing, file, times, at_keys)?
        }
        None => track_timing(t, timing, file, path.times(), || Ok(&path))?,
    };
    let baked = bake_with(&path, &keys, &accels, baking.fps, baking.on, &baking.model, extras);
    Ok((baked, keys.output))
}

/// A track's key-frames and the Δ of each subsequence, decided once for planning and baking
/// alike: the spacing chart's timing for its node, else the key-frames of `--keys`
/// ([`keys::from_times`] on its key `times`, else found in the motion of `path`, which is read
/// only then) with `--accels` / `--accel`. Key-frames recorded in the input by an earlier run
/// are its key-frames for `--keys auto` (an eased file eased again keeps its key poses).
fn track_timing<P: Borrow<Trajectory>>(
    t: &TrackPlan,
    timing: &Timing,
    file: &Path,
    times: &[f64],
    path: impl FnOnce() -> Result<P>,
) -> Result<(KeyTiming, Vec<f64>)> {
    if let Some(chart) = timing_for(&timing.names, t, timing.timings) {
        return Ok((chart.keys.clone(), chart.accels.clone()));
    }
    let recorded = timing.recorded.get(&(t.animation, track_node(t))).map(Vec::as_slice);
    let keys = match keys::from_times(timing.keys, times, recorded, timing.fps) {
        Some((_, keys)) => keys,
        None => auto_keys_at(path()?.borrow(), times, timing.model),
    };
    let accels = accels_for(timing, t, file, keys.len())?;
    Ok((KeyTiming::same(keys), accels))
}

/// The Δ of each of the subsequences between `keys` key-frames (`--accels`, else `--accel`).
fn accels_for(timing: &Timing, t: &TrackPlan, file: &Path, keys: usize) -> Result<Vec<f64>> {
    match timing.accels {
        Some(list) if list.len() != keys - 1 => Err(Error::Usage(format!(
            "{}: --accels has {} values but animation {} sampler {} has {} subsequences",
            file.display(),
            list.len(),
            t.animation,
            t.sampler,
            keys - 1
        ))),
        Some(list) => Ok(list.to_vec()),
        None => Ok(vec![timing.accel; keys - 1]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(sampler: usize) -> TrackPlan {
        TrackPlan {
            animation: 0,
            sampler,
            channels: vec![(sampler, sampler)],
            path: Driving::Translation,
            shared: false,
            interpolation: Interpolation::Linear,
            followers: Vec::new(),
            world: None,
        }
    }

    #[test]
    fn work_counts_input_keys_or_output_frames_whichever_is_more() {
        // sampler 0: 3 keys over 10 s (240 frames at 24 fps); sampler 1: 500 keys over 1 s;
        // sampler 2: no bounds (its keys only)
        let text = r#"{"asset":{"version":"2.0"},
            "accessors":[{"count":3,"min":[0.0],"max":[10.0]},{"count":500,"min":[1.0],"max":[2.0]},{"count":7}],
            "animations":[{"samplers":[{"input":0,"output":0},{"input":1,"output":1},{"input":2,"output":2}],"channels":[]}]}"#;
        let doc = crate::gltf::read::parse(text.as_bytes(), Path::new(".")).unwrap();
        let plan = |tracks| Plan { tracks, kept: Vec::new(), untouched: 0, warnings: Vec::new() };
        assert_eq!(work_keys(&doc, &plan(vec![track(0)]), 24.0), 240);
        assert_eq!(work_keys(&doc, &plan(vec![track(1)]), 24.0), 500);
        assert_eq!(work_keys(&doc, &plan(vec![track(0), track(1), track(2)]), 24.0), 747);
        let world = TrackPlan { world: Some(0), ..track(2) };
        assert_eq!(work_keys(&doc, &plan(vec![world]), 24.0), POOL_FROM_KEYS);
    }
}
