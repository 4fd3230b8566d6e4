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
mod tracks;

pub use error::{Error, Result};
pub use model::SpeedModel;
pub use report::Report;
pub use retime::{KeySpec, KeyTiming};

use geometry::Path as Trajectory;
use glam::DVec3;
use gltf::animation::Interpolation;
use gltf::write::{planned_paths, Container, DeferredSink};
use gltf::Document;
pub use plan::Coherence;
use plan::Selection;
use retime::Baked;
use serde_json::Value;
use std::path::Path;
use tracks::{bake_deferred, channel_reports, kept_channel_reports, retime, warn_if_baked, Retimed};

/// Above this many retimed tracks the report keeps per-channel summaries only (unless asked).
pub(crate) const DETAIL_LIMIT: usize = 256;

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
    /// being loaded (default 1 MiB, [`gltf::read::FILE_BACKED_MIN`]): large assets then cost about
    /// the memory of the output.
    pub file_backed_min: usize,
    /// Written to the output's `asset.extras["ease-gltf"]` when set (batch runs record the
    /// input's hash and the options there, to skip outputs that are up to date).
    pub stamp: Option<Value>,
    /// Which files the input's URIs may name and what it may ask for ([`gltf::limits::Limits`]).
    pub limits: gltf::limits::Limits,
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
            limits: gltf::limits::Limits::default(),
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
    ease_with(input, output, opts, || gltf::read::read_limited(input, opts.file_backed_min, &opts.limits))
}

/// [`ease_file`] for an input whose bytes were read already (`bytes`: the whole file at
/// `input`; its external files are read from beside it). A batch reads each input to hash it
/// first: this eases what was hashed, and reads it once (a large GLB excepted, whose buffer is
/// read from its file as [`ease_file`] reads it: [`gltf::read::read_from`]).
pub fn ease_read(input: &Path, bytes: Vec<u8>, output: &Path, opts: &EaseOptions) -> Result<Report> {
    ease_with(input, output, opts, || gltf::read::read_from(input, bytes, opts.file_backed_min, &opts.limits))
}

fn ease_with(
    input: &Path,
    output: &Path,
    opts: &EaseOptions,
    read: impl FnOnce() -> std::result::Result<Document, String>,
) -> Result<Report> {
    opts.validate()?;
    let container = Container::for_path(output, opts.embed)
        .ok_or_else(|| Error::Usage(format!("{}: output must end in .glb or .gltf", output.display())))?;
    let mut doc = read().map_err(|m| Error::file(input, m))?;
    gltf::limits::check_frames(&doc, opts.fps, opts.on, &opts.limits).map_err(|m| Error::file(input, m))?;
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
        let mut reports = Vec::with_capacity(done.len());
        let mut bounds = Vec::with_capacity(done.len());
        for (i, r, b) in done {
            reports.push((i, r));
            bounds.push((i, b.min, b.max));
        }
        *bakes.lock().unwrap() = reports;
        Ok(bounds)
    };
    let written = gltf::write::write_with(&mut doc, &dropped, output, container, Box::new(fill));
    if let Some(e) = input_error.into_inner().unwrap() {
        return Err(e);
    }
    let (stats, _) = written.map_err(|m| Error::file(output, m))?;
    for (i, r) in bakes.into_inner().unwrap() {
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

/// Positions of a baked track as f64 points (for tests and analysis).
pub fn baked_points(b: &Baked) -> Vec<DVec3> {
    b.values.chunks_exact(3).map(|c| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)).collect()
}
