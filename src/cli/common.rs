//! Flags shared by subcommands: the analysis ones (analyze, chart, plot, preview), and the
//! easing flags of the single-file command that batch and preview take too (each documented
//! once, here).

use clap::{Args, Parser};
use ease_gltf::analysis::AnalyzeOptions;
use ease_gltf::gltf::limits::{self, Limits};
use ease_gltf::gltf::write::Busy;
use ease_gltf::model::Spacing;
use ease_gltf::options::check_fps;
use ease_gltf::plan::{PathChoice, Selection};
use ease_gltf::{Coherence, Error, KeySpec, SpeedModel};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Args, Debug, Clone)]
pub struct Common {
    /// Speed key-frames: `auto` (those an easing run recorded in the file, else found in channels whose keys
    /// are one frame apart, else every input key), `input` (every input key), or times in
    /// seconds, comma-separated.
    #[arg(long, default_value = "auto")]
    pub keys: String,

    /// Frame rate: non-baked channels are sampled at every frame; frames are counted in it.
    /// [default: the input's, by the easing's rule (the rate an easing recorded in the analyzed
    /// channels' samplers, else the one their keys sit on the frames of: a whole or NTSC rate of
    /// 10 or more per second), else 24]
    #[arg(long)]
    pub fps: Option<f64>,

    /// Only these nodes (names or indices, comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub nodes: Option<Vec<String>>,

    /// Only this animation (name or index).
    #[arg(long)]
    pub animation: Option<String>,

    /// Which path of a node is analyzed: see `ease-gltf --help` (`--path`).
    #[arg(long, value_enum, default_value_t = PathArg::Auto)]
    pub path: PathArg,

    /// Coefficient table (JSON, as for the single-file command).
    #[arg(long)]
    pub model: Option<PathBuf>,

    #[command(flatten)]
    pub spacing: SpacingFlag,

    #[command(flatten)]
    pub limits: LimitFlags,
}

impl Common {
    /// The analysis options these flags give (the built-in model; see [`load_model`]).
    pub fn options(&self) -> Result<AnalyzeOptions, Error> {
        if let Some(fps) = self.fps {
            check_fps(fps).map_err(|e| Error::Usage(format!("--fps {e}")))?;
        }
        Ok(AnalyzeOptions {
            keys: KeySpec::parse(&self.keys).map_err(Error::Usage)?,
            fps: self.fps.unwrap_or(ease_gltf::options::DEFAULT_FPS),
            fps_from_input: self.fps.is_none(),
            selection: Selection {
                nodes: self.nodes.clone(),
                animation: self.animation.clone(),
                path: self.path.choice(),
            },
            model: SpeedModel::default(),
            limits: self.limits.limits(),
        })
    }
}

/// Δ for every subsequence or one per subsequence: the single-file command's, batch's and
/// preview's.
#[derive(Args, Debug, Clone)]
pub struct AccelFlags {
    /// Δ, the average normalized acceleration of every subsequence: 0 even, > 0 speeding up
    /// (the paper's ease-out; Blender's and Penner's "Ease In"), < 0 slowing down (the paper's
    /// ease-in; Blender's "Ease Out"). Must lie where the model's speed stays positive,
    /// [-0.682, 0.693]. The Δ measured in the result is the Δ asked for (see --spacing); the
    /// report shows both.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub accel: f64,

    /// One Δ per subsequence, in time order, comma-separated (e.g. 0.3,-0.2); its count must match
    /// the subsequences of every retimed channel. Overrides --accel.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub accels: Option<Vec<f64>>,
}

/// What follows the eased path (--warp, --driver, --space): the single-file command's, batch's
/// and preview's.
#[derive(Args, Debug, Clone)]
pub struct CoherenceFlags {
    /// What follows an eased translation: `node` (its node's rotation, scale and morph weights
    /// are resampled through the time warp τ, so they stay in step with the position) or `none`
    /// (the translation alone).
    #[arg(long, value_enum, default_value_t = WarpArg::Node)]
    pub warp: WarpArg,

    /// Retime the whole animation from one node's trajectory (a character's root or hips,
    /// name or index): its translation is eased and every channel of the animation (all
    /// nodes, all paths, morph weights, KHR_animation_pointer) follows its τ. STEP channels
    /// stay STEP, their keys moved through τ.
    #[arg(long, value_name = "NODE")]
    pub driver: Option<String>,

    /// Where the driver's trajectory is measured: `local` (its translation channel) or
    /// `world` (its world position, with every ancestor's animation composed: for hands,
    /// feet, a head). Needs --driver.
    #[arg(long, value_enum, default_value_t = SpaceArg::Local)]
    pub space: SpaceArg,
}

impl CoherenceFlags {
    /// `--warp none`.
    pub fn warp_none(&self) -> bool {
        self.warp == WarpArg::None
    }

    /// `--space world`.
    pub fn world(&self) -> bool {
        self.space == SpaceArg::World
    }

    /// The coherence these flags ask for (a usage error for contradictory ones).
    pub fn coherence(&self) -> Result<Coherence, Error> {
        Coherence::from_flags(self.warp_none(), self.driver.as_deref(), self.world()).map_err(Error::Usage)
    }
}

/// The bounds on what one file may ask for, shared by the single-file command and batch.
#[derive(Args, Debug, Clone, Copy)]
pub struct LimitFlags {
    /// Refuse a translation channel with more output frames than this (its span × fps / on).
    #[arg(long, value_name = "N", default_value_t = limits::MAX_FRAMES)]
    pub max_frames: u64,

    /// Refuse an accessor without a bufferView (all zeros) that decodes to more bytes than this.
    #[arg(long, value_name = "BYTES", default_value_t = limits::MAX_ACCESSOR_BYTES)]
    pub max_accessor_bytes: u64,

    /// Refuse a node hierarchy deeper than this many levels below a root (a cyclic one is
    /// always refused).
    #[arg(long, value_name = "N", default_value_t = limits::MAX_DEPTH)]
    pub max_depth: u64,

    /// Refuse a buffer whose byteLength is more than this many bytes (before it is read).
    #[arg(long, value_name = "BYTES", default_value_t = limits::MAX_BUFFER_BYTES)]
    pub max_buffer_bytes: u64,

    /// Refuse an external image file of more than this many bytes (before it is read).
    #[arg(long, value_name = "BYTES", default_value_t = limits::MAX_IMAGE_BYTES)]
    pub max_image_bytes: u64,
}

impl LimitFlags {
    /// The limits these flags set (no folders allowed beyond the asset's).
    pub fn limits(&self) -> Limits {
        Limits {
            allow_roots: Vec::new(),
            max_frames: self.max_frames,
            max_accessor_bytes: self.max_accessor_bytes,
            max_depth: self.max_depth,
            max_buffer_bytes: self.max_buffer_bytes,
            max_image_bytes: self.max_image_bytes,
        }
    }
}

/// `--spacing`, shared by the single-file command and the analysis subcommands.
#[derive(Args, Debug, Clone, Copy)]
pub struct SpacingFlag {
    /// How Δ becomes spacing: `literal` (Eq. 3-4 of the paper evaluated at every sample; the
    /// coefficients were learned on 5-7 drawings per subsequence, so on finer grids the Δ
    /// measured in the result falls short, e.g. 0.2 → 0.18 at 24 fps, and beyond |Δ| ≈ 0.35
    /// the speed wobbles) or `calibrated` (the paper's cubic where it was learned, its
    /// parameter solved per subsequence so that the Δ measured in the result is the Δ asked
    /// for, at any frame rate and duration, with a strictly monotone speed for |Δ| ≥ 0.2).
    /// Both take the same Δ range and work with --model; `analyze`, `chart` and `plot` fit and
    /// draw the model in the spacing given.
    #[arg(long, value_enum, default_value_t = SpacingArg::Calibrated)]
    pub spacing: SpacingArg,
}

/// The values of `--spacing`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SpacingArg {
    Calibrated,
    Literal,
}

impl SpacingFlag {
    /// `model` with this spacing.
    pub fn apply(self, mut model: SpeedModel) -> SpeedModel {
        model.spacing = match self.spacing {
            SpacingArg::Calibrated => Spacing::Calibrated,
            SpacingArg::Literal => Spacing::Literal,
        };
        model
    }
}

/// The coefficient table of `--model` (or the built-in one) with the `--spacing` given.
pub fn load_model(path: &Option<PathBuf>, spacing: SpacingFlag) -> Result<SpeedModel, Error> {
    load_table(path).map(|m| spacing.apply(m))
}

fn load_table(path: &Option<PathBuf>) -> Result<SpeedModel, Error> {
    match path {
        None => Ok(SpeedModel::default()),
        Some(p) => Ok(SpeedModel::read(p).map_err(Error::Usage)?.0),
    }
}

/// Parses a subcommand's arguments: the program and the subcommand's name (the first two
/// arguments) become the binary name clap shows in usage lines ("ease-gltf batch"); see
/// [`parse_args`].
pub fn parse_or_exit<T: Parser>(args: Vec<std::ffi::OsString>) -> Result<T, ExitCode> {
    let mut args = args.into_iter();
    let program = std::path::PathBuf::from(args.next().unwrap_or_else(|| "ease-gltf".into()));
    let name = program.file_name().map_or("ease-gltf".into(), |n| n.to_string_lossy().into_owned());
    let sub = args.next().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    parse_args(std::iter::once(format!("{name} {sub}").into()).chain(args).collect())
}

/// Parses the arguments; on error (or --help) prints clap's message and gives the exit code
/// (2 for a usage error, 0 for --help / --version).
pub fn parse_args<T: Parser>(args: Vec<std::ffi::OsString>) -> Result<T, ExitCode> {
    T::try_parse_from(args).map_err(|e| {
        let code = if e.use_stderr() { 2 } else { 0 };
        let _ = e.print();
        ExitCode::from(code)
    })
}

/// `--path`: which path of a node drives its easing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PathArg {
    Auto,
    Translation,
    Rotation,
    Scale,
    Weights,
}

impl PathArg {
    pub fn choice(self) -> PathChoice {
        match self {
            PathArg::Auto => PathChoice::Auto,
            PathArg::Translation => PathChoice::Translation,
            PathArg::Rotation => PathChoice::Rotation,
            PathArg::Scale => PathChoice::Scale,
            PathArg::Weights => PathChoice::Weights,
        }
    }
}

/// `--warp`: what follows an eased translation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WarpArg {
    Node,
    None,
}

/// `--space`: where a driver's trajectory is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SpaceArg {
    Local,
    World,
}

/// What a run found beside its outputs before writing them, and repaired: the output sets a
/// killed run was committing, rolled back to their previous state or, past the commit point,
/// rid of the backups it left (`ease_gltf::gltf::write::recover`), then the temporary files dead
/// runs left there (`remove_leftovers`): one rule for the single-file command and `batch`.
pub struct Repaired {
    /// The main file (.gltf) of each set rolled back.
    pub restored: Vec<PathBuf>,
    /// Hidden files removed (temporary files, backups).
    pub removed: usize,
    /// The outputs another run is committing right now (left alone), with that run.
    pub busy: Vec<(PathBuf, Busy)>,
}

/// Repairs what killed runs left at `outputs` (see [`Repaired`]); run before writing them.
pub fn repair_outputs(outputs: &[&Path]) -> Repaired {
    use ease_gltf::gltf::write::{recover, remove_leftovers};
    let mut repaired = Repaired { restored: Vec::new(), removed: 0, busy: Vec::new() };
    for out in outputs {
        match recover(out) {
            Ok(done) => {
                if done.rolled_back {
                    repaired.restored.push(out.to_path_buf());
                }
                repaired.removed += done.removed;
            }
            Err(busy) => repaired.busy.push((out.to_path_buf(), busy)),
        }
    }
    repaired.removed += remove_leftovers(outputs);
    repaired
}

/// The one stderr line for what [`repair_outputs`] did at `output` (`who`: the command): its
/// set rolled back, `removed` hidden files removed; `None` when neither.
pub fn repair_note(who: &str, output: &Path, rolled_back: bool, removed: usize) -> Option<String> {
    let mut done = Vec::new();
    if rolled_back {
        done.push("rolled back the output set a killed run was committing to its previous state".to_string());
    }
    if removed > 0 {
        let files = if removed == 1 { "file" } else { "files" };
        done.push(format!("removed {removed} temporary {files} killed runs had left beside it"));
    }
    (!done.is_empty()).then(|| format!("{who}: {}: {}", output.display(), done.join("; ")))
}
