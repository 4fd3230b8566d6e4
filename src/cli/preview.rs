//! `ease-gltf preview IN [OUT] -o preview.html`: the original and the eased animation side by
//! side in one self-contained page (the page itself: `analysis::preview`).

use super::common::{load_model, parse_or_exit, AccelFlags, CoherenceFlags, Common};
use clap::Parser;
use ease_gltf::analysis::preview::{preview_html, Bounds, Side, MAX_CHANNELS, MAX_GLB_BYTES};
use ease_gltf::analysis::{analyze_file, AnalyzeOptions};
use ease_gltf::gltf::limits::Limits;
use ease_gltf::gltf::read::{read_limited, FILE_BACKED_MIN};
use ease_gltf::gltf::write::Container;
use ease_gltf::{ease_file, Coherence, EaseOptions, Error};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Write a before/after preview page (HTML) of an easing.
///
/// One self-contained .html file that works from file:// with no network: three.js (MIT,
/// bundled) plays the original (IN) and the eased animation (OUT, or IN eased here with
/// --accel/--accels, --warp/--driver/--space and the shared flags) side by side in sync, with
/// their meshes, skins and materials; a scrubber, play/pause and frame stepping at the input's rate (or --fps); for the node chosen in the
/// menu, onion-skin ghosts at every frame, its path with the key poses marked, and under each
/// view the speed graph and the spacing chart with the measured Δ per subsequence (the
/// analysis `analyze` prints). The files are embedded as GLB, bounded by --max-bytes (refused
/// above) and --max-channels (a subset, which the page states).
#[derive(Parser, Debug)]
#[command(name = "ease-gltf preview", version, long_about, max_term_width = 100)]
struct Cli {
    /// The original .glb or .gltf file.
    input: PathBuf,

    /// The eased file; when absent, IN is eased with the flags given (nothing is written but
    /// the page).
    eased: Option<PathBuf>,

    /// Output .html file.
    #[arg(short, long)]
    output: PathBuf,

    #[command(flatten)]
    ease: AccelFlags,

    #[command(flatten)]
    coherence: CoherenceFlags,

    /// Refuse files whose GLBs together exceed this many bytes (the page embeds them).
    #[arg(long, value_name = "BYTES", default_value_t = MAX_GLB_BYTES)]
    max_bytes: usize,

    /// Offer at most this many animated nodes per file in the menu (the first ones; the page
    /// says when it shows a subset).
    #[arg(long, value_name = "N", default_value_t = MAX_CHANNELS)]
    max_channels: usize,

    #[command(flatten)]
    common: Common,
}

/// The file as GLB bytes: a .glb as it is, a .gltf (with its buffers and images) packed into
/// one GLB in `dir`; refused when the file alone holds more than `max` bytes (checked before
/// it is read).
fn glb_bytes(path: &Path, dir: &Path, max: usize, limits: &Limits) -> Result<Vec<u8>, Error> {
    let too_large = |n: u64| Error::file(path, format!("too large to preview: {n} bytes, more than --max-bytes {max}"));
    let len = std::fs::metadata(path).map_err(|e| Error::file(path, ease_gltf::gltf::read::io_reason(&e)))?.len();
    if len > max as u64 {
        return Err(too_large(len));
    }
    let bytes = ease_gltf::gltf::read::read_regular(path)
        .map_err(|e| Error::file(path, ease_gltf::gltf::read::io_reason(&e)))?;
    if bytes.starts_with(b"glTF") {
        return Ok(bytes);
    }
    let mut doc = read_limited(path, FILE_BACKED_MIN, limits).map_err(|m| Error::file(path, m))?;
    let packed = dir.join("input.glb");
    ease_gltf::gltf::write::write(&mut doc, &[], &packed, Container::Glb).map_err(|m| Error::file(path, m))?;
    let len = std::fs::metadata(&packed).map_err(|e| Error::file(path, ease_gltf::gltf::read::io_reason(&e)))?.len();
    if len > max as u64 {
        return Err(too_large(len));
    }
    std::fs::read(&packed).map_err(|e| Error::file(path, ease_gltf::gltf::read::io_reason(&e)))
}

/// The analysis options for `path` that select only the nodes the menu offers (the first
/// `max` animated nodes, in animation and channel order: analyzing every channel of a 10,000-node
/// file costs ~5 ms each), and the number of animated translation channels there are.
fn offered(path: &Path, opts: &AnalyzeOptions, max: usize) -> Result<(AnalyzeOptions, usize), Error> {
    let doc = read_limited(path, FILE_BACKED_MIN, &opts.limits).map_err(|m| Error::file(path, m))?;
    let plan = ease_gltf::plan::plan(&doc, &opts.selection, &Coherence::None, path)?;
    let mut channels: Vec<(usize, usize, usize)> =
        plan.tracks.iter().flat_map(|t| t.channels.iter().map(|&(c, n)| (t.animation, c, n))).collect();
    channels.sort_unstable();
    let total = channels.len();
    if total <= max {
        return Ok((opts.clone(), total));
    }
    let mut nodes: Vec<usize> = Vec::new();
    for (_, _, n) in channels {
        if nodes.len() == max {
            break;
        }
        if !nodes.contains(&n) {
            nodes.push(n);
        }
    }
    let mut sel = opts.selection.clone();
    sel.nodes = Some(nodes.iter().map(usize::to_string).collect());
    Ok((AnalyzeOptions { selection: sel, ..opts.clone() }, total))
}

fn ease_options(cli: &Cli, opts: &AnalyzeOptions) -> Result<EaseOptions, Error> {
    Ok(EaseOptions {
        accel: cli.ease.accel,
        accels: cli.ease.accels.clone(),
        keys: opts.keys.clone(),
        // the input's own rate unless --fps is given, as the single-file command
        fps: (!opts.fps_from_input).then_some(opts.fps),
        selection: opts.selection.clone(),
        coherence: cli.coherence.coherence()?,
        model: opts.model.clone(),
        detail: Some(false),
        limits: opts.limits.clone(),
        ..EaseOptions::default()
    })
}

fn run(cli: &Cli) -> Result<(), Error> {
    if cli.output.extension().and_then(|e| e.to_str()) != Some("html") {
        return Err(Error::Usage(format!("{}: the preview is written as .html", cli.output.display())));
    }
    let opts = AnalyzeOptions { model: load_model(&cli.common.model, cli.common.spacing)?, ..cli.common.options()? };
    let dir = tempfile::tempdir().map_err(|e| Error::file(&cli.output, format!("no temporary folder: {e}")))?;
    let (eased_path, label) = match &cli.eased {
        Some(p) => (p.clone(), "eased"),
        None => {
            let p = dir.path().join("eased.glb");
            ease_file(&cli.input, &p, &ease_options(cli, &opts)?)?;
            (p, IN_MEMORY)
        }
    };
    let bounds = Bounds { glb_bytes: cli.max_bytes, channels: cli.max_channels };
    write_page(&cli.input, &eased_path, label, &cli.output, &opts, bounds, dir.path())
}

/// Writes the page of `input` against `eased` (a file written already) to `html`, the eased side
/// labelled `label` ("eased (in memory)": named after IN); `dir` takes a packed .gltf. Shared
/// with `batch --previews`.
pub fn write_page(
    input: &Path,
    eased: &Path,
    label: &str,
    html: &Path,
    opts: &AnalyzeOptions,
    bounds: Bounds,
    dir: &Path,
) -> Result<(), Error> {
    let analyze = |p: &Path| -> Result<_, Error> {
        let (o, total) = offered(p, opts, bounds.channels)?;
        Ok((analyze_file(p, &o)?, total))
    };
    let (first, total1) = analyze(input)?;
    let (mut second, total2) = analyze(eased)?;
    if label == IN_MEMORY {
        second.file = format!("{} eased", first.file);
    }
    let (glb1, glb2) = (
        glb_bytes(input, dir, bounds.glb_bytes, &opts.limits)?,
        glb_bytes(eased, dir, bounds.glb_bytes, &opts.limits)?,
    );
    let sides = [
        Side { label: "original", glb: &glb1, analysis: &first, channels: total1 },
        Side { label, glb: &glb2, analysis: &second, channels: total2 },
    ];
    // frames are stepped at the rate the original was analyzed at (its own, or --fps)
    let page = preview_html(&sides, first.fps, bounds).map_err(|m| Error::file(input, m))?;
    ease_gltf::gltf::write::write_file(html, page.as_bytes())
        .map_err(|e| Error::file(html, ease_gltf::gltf::read::io_reason(&e)))
}

/// The eased side's label when IN was eased here.
const IN_MEMORY: &str = "eased (in memory)";

pub fn main(args: Vec<std::ffi::OsString>) -> ExitCode {
    let cli: Cli = match parse_or_exit(args) {
        Ok(c) => c,
        Err(code) => return code,
    };
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
