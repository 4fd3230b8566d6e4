//! The pipeline of one file: read → plan → retime → write.
//!
//! - [`crate::plan`] first: which channels to retime (grouped by the sampler they share), which
//!   follow them, which are kept and why (`analyze` plans the same way).
//! - `tracks`: per planned track its key-frames and Δs (decided once, for planning and baking
//!   alike), then baked now (when other channels follow it, or the output embeds its buffers)
//!   or planned now as data and baked while the output is written, straight into the file;
//!   `grids` (output grids shared by tracks), `times` (equal input times read once), `writer`
//!   (new accessors and samplers), `report` (the report's rows).
//! - `rate`: the output frame rate (`--fps`, else recorded, else the input's own, else 24).
//! - [`ease_with`] (here): the order of the stages, the checks before anything is written, the
//!   report's frame.

mod grids;
mod hash;
pub(crate) mod rate;
mod report;
mod times;
mod tracks;
mod writer;

use crate::gltf::write::{planned_paths, Container, DeferredSink, WriteError};
use crate::gltf::{self, Document};
use crate::{EaseOptions, Error, Report, Result};

use crate::analysis::keys::KeyFrames;
use crate::plan;
use rate::RateFrom;
use report::{channel_reports, kept_channel_reports, warn_if_baked};
use serde_json::Value;
use std::path::Path;
use times::InputTimes;
use tracks::{bake_deferred, retime_tracks, Retimed};

/// Above this many retimed tracks the report keeps per-channel summaries only (unless asked).
pub(crate) const DETAIL_LIMIT: usize = 256;

pub(crate) fn ease_with(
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
    let input_times = InputTimes::default();
    let (fps, fps_from) = rate::output_rate(&doc, &plan, opts.fps, &input_times).map_err(|m| Error::file(input, m))?;
    let world = matches!(opts.coherence, crate::Coherence::Driver { world: true, .. });
    rate::check_frames(&doc, &plan, fps, opts.on, &opts.limits, world).map_err(|m| Error::file(input, m))?;
    let mut report = new_report(input, output, opts, (fps, fps_from));
    report.warnings.extend(plan.warnings.iter().cloned());
    // Tracks are baked straight into the output file unless it embeds its buffers as text.
    let defer = container != (Container::Gltf { embed: true });
    let Retimed { dropped, deferred, baking, key_frames } =
        retime_tracks(&mut doc, &plan, (opts, fps), input_times, input, &mut report, defer)?;
    record_run(&mut doc, opts.stamp.as_ref(), &key_frames);
    let fill = |sink: &DeferredSink| bake_deferred(deferred, sink, &baking, (input, output));
    let (stats, _, baked_later) =
        gltf::write::write_with(&mut doc, &dropped, output, container, fill).map_err(|e| match e {
            WriteError::Output(m) => Error::file(output, m),
            WriteError::Input(m) => Error::file(input, m),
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

fn new_report(input: &Path, output: &Path, opts: &EaseOptions, (fps, fps_from): (f64, RateFrom)) -> Report {
    Report {
        tool: "ease-gltf",
        version: env!("CARGO_PKG_VERSION"),
        input: input.display().to_string(),
        output: output.display().to_string(),
        fps,
        fps_from: fps_from.as_str(),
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

/// Writes `asset.extras["ease-gltf"]` (keeping every other extra): the members of `stamp` (a
/// batch's up-to-date stamp) and the key-frames the run used (analysis::keys::KeyFrames), with
/// those the input recorded for the channels this run did not ease. Nothing when there is
/// neither stamp nor key-frames.
fn record_run(doc: &mut Document, stamp: Option<&Value>, key_frames: &KeyFrames) {
    if stamp.is_none() && key_frames.is_empty() {
        return;
    }
    let mut key_frames = key_frames.clone();
    key_frames.keep_recorded(KeyFrames::recorded_in(doc));
    let mut record = match stamp {
        Some(Value::Object(m)) => m.clone(),
        _ => serde_json::Map::new(),
    };
    if !key_frames.is_empty() {
        record.insert("key_frames".into(), key_frames.to_json());
    }
    let asset = doc.json.as_object_mut().unwrap().entry("asset").or_insert_with(|| Value::Object(Default::default()));
    if let Some(asset) = asset.as_object_mut() {
        let extras = asset.entry("extras").or_insert_with(|| Value::Object(Default::default()));
        if let Some(extras) = extras.as_object_mut() {
            extras.insert("ease-gltf".into(), Value::Object(record));
        }
    }
}
