//! The options of an easing run, with their documented defaults, and the checks they must pass
//! before any file is read (usage errors).

use crate::model::SpeedModel;
use crate::plan::{Coherence, Selection};
use crate::retime::KeyTiming;
use crate::Error;
use serde_json::Value;

/// The output frame rate when `--fps` is not given and the input is not sampled uniformly.
pub const DEFAULT_FPS: f64 = 24.0;

/// Frame rates the tool accepts: (0, 1000] frames per second.
pub fn check_fps(fps: f64) -> Result<(), String> {
    match fps.is_finite() && fps > 0.0 && fps <= 1000.0 {
        true => Ok(()),
        false => Err(format!("{fps} must be a frame rate in (0, 1000]")),
    }
}

/// Where the speed key-frames come from.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum KeySpec {
    /// Every input keyframe of the channel is a speed key-frame.
    Input,
    /// Found in the motion where the channel's keys are one frame apart (a baked animation):
    /// [`crate::analysis::auto_keys`]; every input keyframe otherwise (as `Input`).
    #[default]
    Auto,
    /// These times (seconds); the channel's first and last keys are always key-frames too.
    Times(Vec<f64>),
}

impl KeySpec {
    /// Parses `auto`, `input` or a comma-separated list of times in seconds.
    pub fn parse(text: &str) -> Result<Self, String> {
        match text.trim() {
            "input" => return Ok(KeySpec::Input),
            "auto" => return Ok(KeySpec::Auto),
            _ => {}
        }
        let mut times = Vec::new();
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let t: f64 = part.parse().map_err(|_| format!("--keys: '{part}' is not a time in seconds"))?;
            if !t.is_finite() || t < 0.0 {
                return Err(format!("--keys: {part} is not a time (finite, >= 0)"));
            }
            times.push(t);
        }
        if times.is_empty() {
            return Err("--keys: expected 'auto', 'input' or times in seconds like 0,0.5,1.25".into());
        }
        times.sort_by(f64::total_cmp);
        Ok(KeySpec::Times(times))
    }

    /// As the report and the batch stamp state it: `"input"`, `"auto"` or the list of times.
    pub fn to_json(&self) -> Value {
        match self {
            KeySpec::Input => Value::from("input"),
            KeySpec::Auto => Value::from("auto"),
            KeySpec::Times(t) => Value::from(t.clone()),
        }
    }
}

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
    /// Output frame rate; `None`: the input's ([`crate::rate::plan_rate`]: recorded by an
    /// earlier easing, or its retimed channels sampled uniformly at one rate), else
    /// [`DEFAULT_FPS`].
    pub fps: Option<f64>,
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
    /// Which files the input's URIs may name and what it may ask for ([`crate::gltf::limits::Limits`]).
    pub limits: crate::gltf::limits::Limits,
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
            fps: None,
            on: 1,
            selection: Selection::default(),
            coherence: Coherence::default(),
            model: SpeedModel::default(),
            embed: false,
            in_place: false,
            timings: Vec::new(),
            detail: None,
            report_times: false,
            file_backed_min: crate::gltf::read::FILE_BACKED_MIN,
            stamp: None,
            limits: crate::gltf::limits::Limits::default(),
        }
    }
}

impl EaseOptions {
    /// Checks the options (usage errors).
    pub fn validate(&self) -> crate::Result<()> {
        let usage = |m: String| Err(Error::Usage(m));
        self.model.check_accel(self.accel).map_err(|e| Error::Usage(format!("--accel: {e}")))?;
        for a in self.accels.iter().flatten() {
            self.model.check_accel(*a).map_err(|e| Error::Usage(format!("--accels: {e}")))?;
        }
        if let Some(fps) = self.fps {
            check_fps(fps).map_err(|e| Error::Usage(format!("--fps {e}")))?;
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
