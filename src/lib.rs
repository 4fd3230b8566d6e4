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
pub mod options;
pub mod plan;
pub mod report;
pub mod retime;
mod tracks;

pub use error::{Error, Result};
pub use model::SpeedModel;
pub use options::{EaseOptions, KeySpec, NodeTiming};
pub use report::Report;
pub use retime::KeyTiming;

use geometry::Path as Trajectory;
use gltf::animation::Interpolation;
use gltf::write::{planned_paths, Container, DeferredSink, WriteError};
use gltf::Document;
pub use plan::Coherence;
use serde_json::Value;
use std::path::Path;
use tracks::{bake_deferred, channel_reports, kept_channel_reports, retime, warn_if_baked, Retimed};

/// Above this many retimed tracks the report keeps per-channel summaries only (unless asked).
pub(crate) const DETAIL_LIMIT: usize = 256;

/// Eases `input` into `output` (.glb or .gltf by extension). The input is never modified
/// (unless `in_place` and `output` is the input); nothing is written when an error occurs.
pub fn ease_file(input: &Path, output: &Path, opts: &EaseOptions) -> Result<Report> {
    ease_with(input, output, opts, || gltf::read::read_with(input, opts.file_backed_min))
}

/// [`ease_file`] for an input whose bytes were read already (`bytes`: the whole file at
/// `input`; its external files are read from beside it). A batch reads each input to hash it
/// first: this eases what was hashed, and reads it once (a large GLB excepted, whose buffer is
/// read from its file as [`ease_file`] reads it: [`gltf::read::read_from`]).
pub fn ease_read(input: &Path, bytes: Vec<u8>, output: &Path, opts: &EaseOptions) -> Result<Report> {
    ease_with(input, output, opts, || gltf::read::read_from(input, bytes, opts.file_backed_min))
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
    let fill = |sink: &DeferredSink| bake_deferred(deferred, sink, opts, detailed, (input, output));
    let (stats, _, baked_later) =
        gltf::write::write_with(&mut doc, &dropped, output, container, fill).map_err(|e| match e {
            WriteError::Output(m) => Error::file(output, m),
            WriteError::Fill(e) => e,
        })?;
    for (i, r) in baked_later {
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
        keys: opts.keys.to_json(),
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
