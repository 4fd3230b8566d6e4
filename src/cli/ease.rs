//! `ease-gltf INPUT -o OUTPUT`: ease one file (flags → options → report / exit code).

use super::common::{load_model, AccelFlags, CoherenceFlags, LimitFlags, PathArg, SpacingFlag};
use clap::Parser;
use ease_gltf::gltf::limits::Limits;
use ease_gltf::plan::Selection;
use ease_gltf::{ease_file, EaseOptions, Error, KeySpec};

use std::path::PathBuf;
use std::process::ExitCode;

const OTHER_COMMANDS: &str = "Other commands (each has its own --help):
  ease-gltf batch IN... -o OUT_DIR    ease a whole library (parallel, resumable, sharded)
  ease-gltf analyze FILE              key-frames, measured and model Δ, category per subsequence
  ease-gltf chart FILE > chart.json   the spacing chart (F, A), to edit and apply with --chart
  ease-gltf plot FILE [OTHER] --node NAME -o plot.svg
  ease-gltf preview IN [OUT] -o preview.html   before/after page: plays both, in a browser
  ease-gltf model [--model FILE] --json   the speed model in use: Δ range, thresholds, table";

/// Write hand-animation easing into glTF 2.0 animations.
///
/// Between two speed key-frames, each node's translation is re-spaced along its own path so
/// that its speed follows the cubic model of Nowicki, Cowan & Mann ("Analysis of Speed in
/// Traditional Animation"), set by one number: Δ, the average normalized acceleration
/// (Δ > 0.11 eases out of a key-frame, slow then fast: Blender's "Ease In"; Δ < -0.10 eases
/// into one: Blender's "Ease Out"). The result is baked: one key
/// per frame (plus every key-frame time exactly), LINEAR. Everything else in the file is kept.
///
/// Exit codes: 0 done, 1 a file could not be processed, 2 usage error.
#[derive(Parser, Debug)]
#[command(name = "ease-gltf", version, about, long_about, max_term_width = 100, after_help = OTHER_COMMANDS)]
struct Cli {
    /// Input .glb or .gltf file.
    input: PathBuf,

    /// Output file; .glb or .gltf (with a .bin beside it, or --embed).
    #[arg(short, long)]
    output: PathBuf,

    #[command(flatten)]
    ease: AccelFlags,

    /// Speed key-frames: `auto` (those an earlier easing recorded in the file, else found in the
    /// motion of channels whose keys are one frame apart, as in a baked animation, else every
    /// keyframe), `input` (every keyframe of the
    /// channel) or times in seconds, comma-separated (the channel's first and last keys are
    /// always key-frames).
    #[arg(long, default_value = "auto")]
    keys: String,

    /// Output frame rate: the retimed track gets a key at every frame k/fps of its span; every
    /// sampler written records it (extras["ease-gltf"].fps). [default: the rate an earlier
    /// easing recorded in the retimed channels' samplers, else the input's, when their keys sit
    /// on the frames of one whole or NTSC rate of 10 or more per second (a DCC export: 24, 25,
    /// 30, 60, 29.97...), else 24]
    #[arg(long)]
    fps: Option<f64>,

    /// Animate "on ones" (1, every frame, LINEAR) or "on twos/threes" (2, 3: a drawing every 2
    /// or 3 frames, held until the next, STEP), as hand animation is shown.
    #[arg(long, default_value_t = 1)]
    on: u32,

    /// Only these nodes (names or indices, comma-separated).
    #[arg(long, value_delimiter = ',')]
    nodes: Option<Vec<String>>,

    /// Only this animation (name or index). Every animation is handled on its own.
    #[arg(long)]
    animation: Option<String>,

    /// Which path of a node is eased: `auto` (its translation when the node has a translation
    /// channel, else its rotation, else its scale, else its morph weights), or `translation`,
    /// `rotation`, `scale`, `weights` (only nodes with that channel). The path's arc length is
    /// how far the value moved: the geodesic angle of a rotation (radians; the report's lengths
    /// are in the path's unit), the distance in log-scale of a scale (linear when a key scale
    /// is not positive), the Euclidean distance of the weights. The node's other channels
    /// follow the path's τ as with --warp node; a rotation is written at τ of every output time
    /// (so it stays on its own path, key rotations exact).
    #[arg(long, value_enum, default_value_t = PathArg::Auto)]
    path: PathArg,

    #[command(flatten)]
    coherence: CoherenceFlags,

    /// Coefficient table (JSON, in the form of the built-in one: 4 rows of polynomial
    /// coefficients d1..d4, optional thresholds).
    #[arg(long)]
    model: Option<PathBuf>,

    #[command(flatten)]
    spacing: SpacingFlag,

    /// For .gltf output: embed buffers and images as data URIs instead of files beside it.
    #[arg(long)]
    embed: bool,

    /// Allow the output to be the input file (it is replaced atomically).
    #[arg(long)]
    in_place: bool,

    /// Apply a spacing chart (from `ease-gltf chart`, edited): per node and subsequence its
    /// frames F and acceleration A; overrides --keys/--accel/--accels for the nodes it lists.
    /// The output records its key-frame times, so that its chart gives back these F and A.
    #[arg(long)]
    chart: Option<PathBuf>,

    /// Also let the input's URIs (buffers, images) name files below DIR (repeatable). By default
    /// only files in the input's own folder are read: a URI that is absolute, leaves the folder
    /// (`..`, a symlink) or names a device, FIFO or folder is refused (README, Security).
    #[arg(long, value_name = "DIR")]
    allow_root: Vec<PathBuf>,

    #[command(flatten)]
    limits: LimitFlags,

    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,

    /// Print nothing on stderr but errors. Unless --json prints the report, the per-subsequence
    /// measures that only the report shows are then skipped
    #[arg(short, long)]
    quiet: bool,
}

fn limits(cli: &Cli) -> Result<Limits, Error> {
    for dir in &cli.allow_root {
        if !dir.is_dir() {
            return Err(Error::Usage(format!("--allow-root {}: not a folder", dir.display())));
        }
    }
    Ok(Limits { allow_roots: cli.allow_root.clone(), ..cli.limits.limits() })
}

fn options(cli: &Cli) -> Result<EaseOptions, Error> {
    let limits = limits(cli)?;
    let model = load_model(&cli.model, cli.spacing)?;
    let timings = match &cli.chart {
        None => Vec::new(),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| {
                Error::Usage(format!("{}: cannot read --chart: {}", p.display(), ease_gltf::gltf::read::io_reason(&e)))
            })?;
            let doc = ease_gltf::gltf::read::read_limited(&cli.input, ease_gltf::gltf::read::FILE_BACKED_MIN, &limits)
                .map_err(|m| Error::file(&cli.input, m))?;
            ease_gltf::analysis::chart::timings_from_chart(&text, &p.display().to_string(), &doc, &cli.input, &model)?
        }
    };
    Ok(EaseOptions {
        accel: cli.ease.accel,
        accels: cli.ease.accels.clone(),
        keys: KeySpec::parse(&cli.keys).map_err(Error::Usage)?,
        fps: cli.fps,
        on: cli.on,
        selection: Selection { nodes: cli.nodes.clone(), animation: cli.animation.clone(), path: cli.path.choice() },
        coherence: cli.coherence.coherence()?,
        model,
        embed: cli.embed,
        in_place: cli.in_place,
        timings,
        stamp: None,
        // --json shows every subsequence; -q alone shows nothing, so nothing is measured for it
        detail: if cli.json { Some(true) } else { cli.quiet.then_some(false) },
        report_times: cli.json,
        limits,
        ..EaseOptions::default()
    })
}

/// Before writing: rolls back the output set a killed run was committing and removes the
/// temporary files dead runs left beside the output, as `batch` does (one rule:
/// [`super::common::repair_outputs`]), saying so in one stderr line unless -q. Fails when
/// another run is committing that output right now.
fn repair(cli: &Cli) -> Result<(), Error> {
    let repaired = super::common::repair_outputs(&[cli.output.as_path()]);
    if let Some((output, busy)) = repaired.busy.first() {
        return Err(Error::file(output, busy.to_string()));
    }
    let rolled_back = !repaired.restored.is_empty();
    match super::common::repair_note("ease-gltf", &cli.output, rolled_back, repaired.removed) {
        Some(note) if !cli.quiet => eprintln!("{note}"),
        _ => {}
    }
    Ok(())
}

/// Runs the single-file command on the process arguments.
pub fn main(args: Vec<std::ffi::OsString>) -> ExitCode {
    let cli: Cli = match super::common::parse_args(args) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let result = options(&cli).and_then(|opts| {
        repair(&cli)?;
        ease_file(&cli.input, &cli.output, &opts)
    });
    match result {
        Ok(report) => {
            if !cli.quiet {
                eprint!("{}", report.to_text());
            }
            if cli.json {
                println!("{}", serde_json::to_string_pretty(&report).expect("report serializes"));
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
