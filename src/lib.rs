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

use geometry::Path as Trajectory;
use glam::DVec3;
use gltf::accessor::add_f32_accessor;
use gltf::animation::{duplicate_sampler, set_channel_sampler, set_sampler, Interpolation};
use gltf::write::{planned_paths, Container};
use gltf::Document;
use plan::{Plan, Selection, TrackPlan};
use report::ChannelReport;
use retime::{bake, Baked};
use serde_json::Value;
use std::collections::HashMap;
use std::path::Path;

/// Options of one easing run. Defaults: Δ 0, every input keyframe a speed key-frame, 24 fps,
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
    /// The coefficient table.
    pub model: SpeedModel,
    /// `.gltf` output: embed buffers and images as data URIs.
    pub embed: bool,
    /// Allow writing over the input.
    pub in_place: bool,
    /// Per-node timing that overrides `keys`/`accel` (the spacing chart's F and A).
    pub timings: Vec<NodeTiming>,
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
            keys: KeySpec::Input,
            fps: 24.0,
            on: 1,
            selection: Selection::default(),
            model: SpeedModel::default(),
            embed: false,
            in_place: false,
            timings: Vec::new(),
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
        Ok(())
    }
}

/// Eases `input` into `output` (.glb or .gltf by extension). The input is never modified
/// (unless `in_place` and `output` is the input); nothing is written when an error occurs.
pub fn ease_file(input: &Path, output: &Path, opts: &EaseOptions) -> Result<Report> {
    opts.validate()?;
    let container = Container::for_path(output, opts.embed)
        .ok_or_else(|| Error::Usage(format!("{}: output must end in .glb or .gltf", output.display())))?;
    let mut doc = gltf::read::read(input).map_err(|m| Error::file(input, m))?;
    refuse_overwriting_input(&doc, input, output, container, opts.in_place)?;
    let plan = plan::plan(&doc, &opts.selection, input)?;
    let mut report = new_report(input, output, opts);
    let baked = retime_all(&plan, opts, input, &mut report, &Names::of(&doc))?;
    let dropped = apply(&mut doc, &plan, &baked, opts.on);
    fill_channel_reports(&doc, &plan, &baked, &mut report);
    if let Some(stamp) = &opts.stamp {
        stamp_asset(&mut doc, stamp.clone());
    }
    let (stats, _) = gltf::write::write(&mut doc, &dropped, output, container).map_err(|m| Error::file(output, m))?;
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
            KeySpec::Times(t) => Value::from(t.clone()),
        },
        channels: Vec::new(),
        untouched_channels: 0,
        accessors_removed: 0,
        warnings: Vec::new(),
    }
}

/// The trajectory a track traces.
pub fn trajectory(track: &gltf::animation::Track) -> Trajectory {
    match track.interpolation {
        Interpolation::CubicSpline => {
            Trajectory::cubic(track.times.clone(), &track.in_tangents, &track.values, &track.out_tangents)
        }
        _ => Trajectory::linear(track.times.clone(), &track.values),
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
        t.channels.iter().any(|&(_, node)| matches(&timing.node, node, &names.nodes))
            && timing.animation.as_ref().is_none_or(|a| matches(a, t.animation, &names.animations))
    })
}

fn retime_all(
    plan: &Plan,
    opts: &EaseOptions,
    file: &Path,
    report: &mut Report,
    doc_names: &Names,
) -> Result<Vec<Baked>> {
    let mut out = Vec::with_capacity(plan.tracks.len());
    for t in &plan.tracks {
        let path = trajectory(&t.track);
        if let Some(timing) = timing_for(doc_names, t, &opts.timings) {
            let baked = bake(&path, &timing.keys, &timing.accels, opts.fps, opts.on, &opts.model);
            out.push(baked);
            continue;
        }
        let keys = opts.keys.key_times(&path, opts.fps);
        let accels = match &opts.accels {
            Some(list) if list.len() != keys.len() - 1 => {
                return Err(Error::Usage(format!(
                    "{}: --accels has {} values but animation {} sampler {} has {} subsequences",
                    file.display(),
                    list.len(),
                    t.animation,
                    t.sampler,
                    keys.len() - 1
                )))
            }
            Some(list) => list.clone(),
            None => vec![opts.accel; keys.len() - 1],
        };
        let baked = bake(&path, &KeyTiming::same(keys), &accels, opts.fps, opts.on, &opts.model);
        warn_if_baked(&baked, t, report);
        out.push(baked);
    }
    Ok(out)
}

fn warn_if_baked(baked: &Baked, t: &TrackPlan, report: &mut Report) {
    let short = baked.subsequences.iter().filter(|s| s.samples <= 2).count();
    if short == 0 {
        return;
    }
    report.warnings.push(format!(
        "animation {} sampler {}: {short} of {} subsequences have no frame between their key-frames (keys one frame apart, as in a baked animation): easing cannot act there; choose speed key-frames with --keys T1,T2,...",
        t.animation,
        t.sampler,
        baked.subsequences.len()
    ));
}

/// Writes the baked tracks into the document; returns the accessors no longer used by them.
fn apply(doc: &mut Document, plan: &Plan, baked: &[Baked], on: u32) -> Vec<usize> {
    let interp = if on == 1 { Interpolation::Linear } else { Interpolation::Step };
    let mut time_accessors: HashMap<Vec<u32>, usize> = HashMap::new();
    let mut dropped = Vec::new();
    for (t, b) in plan.tracks.iter().zip(baked) {
        let key: Vec<u32> = b.times.iter().map(|x| x.to_bits()).collect();
        let input = *time_accessors.entry(key).or_insert_with(|| add_f32_accessor(doc, &b.times, 1));
        let output = add_f32_accessor(doc, &b.values, 3);
        let sampler = if t.shared {
            let s = duplicate_sampler(doc, t.animation, t.sampler);
            for &(c, _) in &t.channels {
                set_channel_sampler(doc, t.animation, c, s);
            }
            s
        } else {
            t.sampler
        };
        let old = set_sampler(doc, t.animation, sampler, input, output, interp);
        if !t.shared {
            dropped.extend(old);
        }
    }
    dropped.sort_unstable();
    dropped.dedup();
    dropped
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

fn fill_channel_reports(doc: &Document, plan: &Plan, baked: &[Baked], report: &mut Report) {
    for (t, b) in plan.tracks.iter().zip(baked) {
        for &(c, node) in &t.channels {
            report.channels.push(ChannelReport {
                animation: t.animation,
                animation_name: name_of(doc, "animations", t.animation),
                channel: c,
                node,
                node_name: name_of(doc, "nodes", node),
                interpolation: t.track.interpolation.as_str().into(),
                status: "retimed",
                reason: None,
                times: b.times.iter().map(|&t| t as f64).collect(),
                subsequences: b.subsequences.clone(),
            });
        }
    }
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
