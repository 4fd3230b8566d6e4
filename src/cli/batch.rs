//! `ease-gltf batch IN... -o OUT_DIR`: ease a library of files in parallel (flags → batch →
//! progress bar, JSON Lines report, summary, exit code).

use super::common::{AccelFlags, CoherenceFlags, LimitFlags, PathArg};
use clap::Parser;
use ease_gltf::batch::child::ChildRun;
use ease_gltf::batch::{discover, Batch, Config, FileOutcome, Job, Models, NodePatterns, Settings, Shard};
use ease_gltf::{Error, KeySpec};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Ease every .glb/.gltf of an asset library, in parallel, into a mirrored tree.
///
/// Inputs are folders (searched recursively), quoted globs ('lib/**/*.glb') or files; each file
/// is written to OUT_DIR at its path below its folder (a file given by itself: at its name).
/// The options are the single-file command's; --config adds rules that set them per path and
/// node name (rules override the flags). A file that fails is reported and the batch goes on.
/// An output that is up to date (same input bytes, options and version, as stamped in its
/// asset.extras) is skipped unless --force. Ctrl-C starts no new file, lets running ones finish
/// (writes are atomic) and prints the summary.
///
/// Exit codes: 0 every file done or up to date, 1 some file failed, 2 usage error, 130
/// interrupted.
#[derive(Parser, Debug)]
#[command(name = "ease-gltf batch", version, about, long_about, max_term_width = 100)]
struct Cli {
    /// Folders, globs (quote them) or .glb/.gltf files.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,

    /// Output folder; the input tree is mirrored below it.
    #[arg(short, long, value_name = "OUT_DIR")]
    output: PathBuf,

    #[command(flatten)]
    ease: AccelFlags,

    /// Speed key-frames: `input`, times in seconds (comma-separated), or @FILE holding the times
    /// (separated by commas, spaces or new lines).
    #[arg(long)]
    keys: Option<String>,

    /// Output frame rate (default: each input's own when it is sampled at one rate, else 24;
    /// as for the single-file command).
    #[arg(long)]
    fps: Option<f64>,

    /// 1: every frame (LINEAR); 2 or 3: on twos/threes (STEP). Default 1.
    #[arg(long)]
    on: Option<u32>,

    /// Only nodes matching these names or globs (comma-separated; digits match an index too);
    /// other nodes are left as they are.
    #[arg(long, value_delimiter = ',')]
    nodes: Option<Vec<String>>,

    /// Only this animation (name or index).
    #[arg(long)]
    animation: Option<String>,

    /// Which path of a node is eased: `auto`, `translation`, `rotation`, `scale` or `weights`
    /// (see `ease-gltf --help`; config rules: `drive = "rotation"`).
    #[arg(long, value_enum)]
    path: Option<PathArg>,

    #[command(flatten)]
    coherence: CoherenceFlags,

    /// Coefficient table (JSON, as for the single-file command).
    #[arg(long)]
    model: Option<PathBuf>,

    /// .gltf outputs: buffers and images as data URIs.
    #[arg(long)]
    embed: bool,

    /// Rules (TOML) from path and node-name patterns to options; see the README, "Config rules".
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,

    /// Write a JSON Lines report: one line per file (status, error, counts, Δ statistics,
    /// sizes, time).
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,

    /// Write one self-contained HTML page of the run (no network): every file with its status,
    /// error and Δ statistics, in a table to sort and filter.
    #[arg(long, value_name = "FILE")]
    report_html: Option<PathBuf>,

    /// With --report-html: write a preview page (as `ease-gltf preview OUT_FILE's input and
    /// OUT_FILE`) of every eased or up-to-date file below DIR (at its path, .html added), linked
    /// from the report.
    #[arg(long, value_name = "DIR", requires = "report_html")]
    previews: Option<PathBuf>,

    #[command(flatten)]
    limits: LimitFlags,

    /// Files eased at once (default: all cores).
    #[arg(short, long)]
    jobs: Option<usize>,

    /// Ease every file, even outputs that are up to date.
    #[arg(long)]
    force: bool,

    /// Take only shard I of N (0 <= I < N), a deterministic split by path, to spread a library
    /// over processes or machines (their --report files concatenate).
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,

    /// List the files (input → output) this run would take, and exit.
    #[arg(long)]
    dry_run: bool,

    /// No progress bar and no summary; failures are still printed.
    #[arg(short, long)]
    quiet: bool,

    /// Give each file at most this many seconds (wall time): each file is then eased in a
    /// process of its own, killed past the limit, and a file that takes longer, or whose
    /// process aborts (out of memory, a crash), is a failed entry ("took longer than
    /// --file-timeout 30 s") while the batch goes on; a killed file leaves its previous output,
    /// no part of a new one. Costs one process start per file (see docs/CLI.md).
    #[arg(long, value_name = "SECONDS")]
    file_timeout: Option<f64>,

    /// (internal) The one job a --file-timeout child eases.
    #[arg(long, hide = true, requires_all = ["child_output", "child_root", "child_rel"])]
    child_input: Option<PathBuf>,
    #[arg(long, hide = true)]
    child_output: Option<PathBuf>,
    #[arg(long, hide = true)]
    child_root: Option<PathBuf>,
    #[arg(long, hide = true)]
    child_rel: Option<String>,
}

fn keys(text: &str) -> Result<KeySpec, Error> {
    let text = match text.strip_prefix('@') {
        Some(file) => std::fs::read_to_string(file)
            .map_err(|e| Error::Usage(format!("--keys @{file}: cannot read: {e}")))?
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .collect::<Vec<_>>()
            .join(","),
        None => text.to_string(),
    };
    KeySpec::parse(&text).map_err(Error::Usage)
}

fn batch(cli: &Cli) -> Result<Batch, Error> {
    let mut models = Models::default();
    if let Some(m) = &cli.model {
        models.load(m)?;
    }
    let base = Settings {
        accel: Some(cli.ease.accel),
        accels: cli.ease.accels.clone(),
        keys: cli.keys.as_deref().map(keys).transpose()?,
        fps: cli.fps,
        on: cli.on,
        animation: cli.animation.clone(),
        model: cli.model.clone(),
        embed: cli.embed.then_some(true),
        warp_none: Some(cli.coherence.warp_none()),
        driver: cli.coherence.driver.clone(),
        world: Some(cli.coherence.world()),
        skip: None,
        path: cli.path.map(PathArg::choice),
    };
    let nodes =
        cli.nodes.as_deref().map(NodePatterns::new).transpose().map_err(|e| Error::Usage(format!("--nodes: {e}")))?;
    let config = match &cli.config {
        Some(p) => Config::load(p, &mut models)?,
        None => Config::default(),
    };
    let mut b = Batch::new(base, nodes, config, models, cli.force);
    b.limits = cli.limits.limits();
    b.validate().map_err(|e| match (&cli.config, e) {
        (Some(p), Error::Usage(m)) if m.starts_with("config rule") => Error::Usage(format!("{}: {m}", p.display())),
        (_, e) => e,
    })?;
    Ok(b)
}

/// Stop requests: Ctrl-C / SIGTERM (and, for tests, EASE_GLTF_BATCH_STOP_AFTER=N files).
static STOP: AtomicBool = AtomicBool::new(false);

fn progress_bar(total: usize, quiet: bool) -> ProgressBar {
    let target = if quiet { ProgressDrawTarget::hidden() } else { ProgressDrawTarget::stderr() };
    let pb = ProgressBar::with_draw_target(Some(total as u64), target);
    let style = ProgressStyle::with_template(
        "{spinner} {elapsed_precise} [{bar:30}] {pos}/{len} files  {rate}  ETA {eta}  {msg}",
    )
    .expect("template")
    .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
        let _ = write!(w, "{:.1} files/s", s.per_sec());
    })
    .progress_chars("=> ");
    pb.set_style(style);
    pb.enable_steady_tick(Duration::from_millis(200));
    pb
}

fn report_line(o: &FileOutcome) -> String {
    serde_json::to_string(o).expect("outcome serializes")
}

fn summary(outcomes: &[FileOutcome], total: usize, elapsed: f64, jobs: usize, stopped: bool) -> String {
    let count = |s: &str| outcomes.iter().filter(|o| o.status == s).count();
    let (eased, skipped, excluded, failed) = (count("eased"), count("skipped"), count("excluded"), count("failed"));
    let rate = outcomes.len() as f64 / elapsed.max(1e-9);
    let mut s = format!(
        "ease-gltf batch: {} of {total} files: {eased} eased, {skipped} up to date, {failed} failed",
        outcomes.len()
    );
    if excluded > 0 {
        s += &format!(", {excluded} excluded by the config");
    }
    s += &format!(" in {elapsed:.1} s ({rate:.1} files/s, jobs: {jobs})\n");
    if stopped {
        s += &format!(
            "interrupted: {} files not started; run the same command again to finish\n",
            total - outcomes.len()
        );
    }
    if failed > 0 {
        s += &format!("failed ({failed}):\n");
        let mut f: Vec<_> = outcomes.iter().filter(|o| o.status == "failed").collect();
        f.sort_by(|a, b| a.input.cmp(&b.input));
        for o in f {
            s += &format!("  {}\n", o.error.as_deref().unwrap_or(&o.input));
        }
    }
    s
}

/// The preview page of one outcome (an output there is, eased now or up to date), or why not.
fn preview(cli: &Cli, dir: &Path, rel: &str, o: &FileOutcome) -> Result<PathBuf, String> {
    let html = super::batch_report::preview_path(dir, rel);
    if let Some(d) = html.parent() {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    let opts = ease_gltf::analysis::AnalyzeOptions {
        keys: KeySpec::Auto,
        fps: cli.fps.unwrap_or(24.0),
        fps_from_input: cli.fps.is_none(),
        selection: Default::default(),
        model: Default::default(),
        limits: cli.limits.limits(),
    };
    let tmp = tempfile::tempdir().map_err(|e| format!("no temporary folder: {e}"))?;
    let bounds = ease_gltf::analysis::preview::Bounds::default();
    super::preview::write_page(Path::new(&o.input), Path::new(&o.output), "eased", &html, &opts, bounds, tmp.path())
        .map_err(|e| e.to_string())?;
    Ok(html)
}

/// `--report-html` (and `--previews`): the page of this run's outcomes. The previews are made
/// `threads` at a time (each holds its two files in memory).
fn write_report_html(
    cli: &Cli,
    html: &Path,
    jobs: &[Job],
    outcomes: &[FileOutcome],
    summary: &str,
    threads: usize,
) -> Result<(), Error> {
    use rayon::prelude::*;
    let rel: std::collections::HashMap<String, &str> =
        jobs.iter().map(|j| (j.input.display().to_string(), j.rel.as_str())).collect();
    let page_dir = html.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut sorted: Vec<&FileOutcome> = outcomes.iter().collect();
    sorted.sort_by(|a, b| a.input.cmp(&b.input));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Usage(format!("cannot start {threads} threads: {e}")))?;
    let rows: Vec<super::batch_report::Row> = pool.install(|| {
        sorted
            .into_par_iter()
            .map(|o| {
                let made = match (&cli.previews, rel.get(&o.input)) {
                    (Some(dir), Some(rel)) if o.status == "eased" || o.status == "skipped" => {
                        Some(preview(cli, dir, rel, o))
                    }
                    _ => None,
                };
                let (preview, preview_error) = match made {
                    Some(Ok(p)) => (Some(super::batch_report::relative(page_dir, &p)), None),
                    Some(Err(e)) => (None, Some(format!("no preview: {e}"))),
                    None => (None, None),
                };
                let file = rel.get(&o.input).copied().unwrap_or(o.input.as_str());
                super::batch_report::Row { outcome: o, file, preview, preview_error }
            })
            .collect()
    });
    let roots: Vec<&Path> = jobs.iter().map(|j| j.root.as_path()).collect();
    let page = super::batch_report::report_html(&rows, summary.trim_end(), &roots);
    std::fs::create_dir_all(page_dir)
        .map_err(|e| Error::Usage(format!("{}: cannot write the report: {e}", html.display())))?;
    ease_gltf::gltf::write::write_file(html, page.as_bytes())
        .map_err(|e| Error::Usage(format!("{}: cannot write the report: {e}", html.display())))
}

/// Runs the batch command on the process arguments (`ease-gltf batch ...`).
pub fn main(args: Vec<std::ffi::OsString>) -> ExitCode {
    let cli: Cli = match super::common::parse_or_exit(args.clone()) {
        Ok(c) => c,
        Err(code) => return code,
    };
    match run(&cli, &args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

/// Eases the one job a `--file-timeout` parent gave and prints its outcome as one JSON line.
fn run_child(batch: &Batch, cli: &Cli, input: &Path) -> ExitCode {
    let job = Job {
        input: input.to_path_buf(),
        rel: cli.child_rel.clone().unwrap_or_default(),
        output: cli.child_output.clone().unwrap_or_default(),
        root: cli.child_root.clone().unwrap_or_default(),
        unreadable: None,
    };
    println!("{}", report_line(&batch.process(&job)));
    ExitCode::SUCCESS
}

/// The `--file-timeout` children: the binary with this batch's arguments (`args`, the process's).
fn child_run(cli: &Cli, args: &[std::ffi::OsString]) -> Result<Option<ChildRun>, Error> {
    let Some(s) = cli.file_timeout else { return Ok(None) };
    let timeout = Duration::try_from_secs_f64(s)
        .ok()
        .filter(|d| !d.is_zero())
        .ok_or_else(|| Error::Usage(format!("--file-timeout {s}: must be a positive number of seconds")))?;
    let exe =
        std::env::current_exe().map_err(|e| Error::Usage(format!("--file-timeout: cannot find the binary: {e}")))?;
    Ok(Some(ChildRun { exe, args: args.iter().skip(1).cloned().collect(), timeout }))
}

fn run(cli: &Cli, args: &[std::ffi::OsString]) -> Result<ExitCode, Error> {
    let mut batch = batch(cli)?;
    if let Some(input) = &cli.child_input {
        return Ok(run_child(&batch, cli, input));
    }
    batch.child = child_run(cli, args)?;
    let mut jobs = discover(&cli.inputs, &cli.output)?;
    let found = jobs.len();
    if let Some(shard) = cli.shard {
        jobs.retain(|j| shard.contains(&j.rel));
    }
    if cli.dry_run {
        for j in &jobs {
            println!("{}\t{}", j.input.display(), j.output.display());
        }
        return Ok(ExitCode::SUCCESS);
    }
    let threads = cli.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if threads == 0 {
        return Err(Error::Usage("--jobs must be at least 1".into()));
    }
    let mut report = match &cli.report {
        Some(p) => {
            if let Some(d) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                let _ = std::fs::create_dir_all(d);
            }
            Some(
                std::fs::File::create(p)
                    .map_err(|e| Error::Usage(format!("{}: cannot write the report: {e}", p.display())))?,
            )
        }
        None => None,
    };
    // only this run (this shard) writes these outputs
    let outputs: Vec<&Path> = jobs.iter().map(|j| j.output.as_path()).collect();
    let repaired = super::common::repair_outputs(&outputs);
    let leftovers = repaired.removed;
    let pb = progress_bar(jobs.len(), cli.quiet);
    if !cli.quiet {
        // (busy outputs fail as their files are eased, if the other run is still committing them)
        for note in repaired.restored.iter().filter_map(|m| super::common::repair_note("ease-gltf batch", m, true, 0)) {
            pb.suspend(|| eprintln!("{note}"));
        }
        let shard = cli.shard.map(|s| format!(" (shard {s} of {found} files)")).unwrap_or_default();
        let note = if leftovers > 0 {
            format!("; removed {leftovers} temporary files of an interrupted run")
        } else {
            String::new()
        };
        pb.suspend(|| eprintln!("ease-gltf batch: {} files{shard}, jobs: {threads}{note}", jobs.len()));
    }
    let pb_handler = pb.clone();
    let _ = ctrlc::set_handler(move || {
        if STOP.swap(true, Ordering::SeqCst) {
            eprintln!("\nease-gltf batch: stopped at once");
            std::process::exit(130);
        }
        pb_handler.suspend(|| {
            eprintln!(
                "\nease-gltf batch: stopping: no new file is started, running ones finish (Ctrl-C again: quit at once)"
            )
        });
    });
    let stop_after: Option<usize> = std::env::var("EASE_GLTF_BATCH_STOP_AFTER").ok().and_then(|v| v.parse().ok());
    let done = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    let sink = Mutex::new(report.as_mut());
    let t0 = Instant::now();
    let pb_ref = Arc::new(pb.clone());
    let outcomes = batch.run(&jobs, threads, &STOP, |o| {
        if let Some(f) = sink.lock().unwrap().as_mut() {
            let _ = writeln!(f, "{}", report_line(o)).and_then(|_| f.flush());
        }
        if o.status == "failed" {
            let n = failed.fetch_add(1, Ordering::SeqCst) + 1;
            pb_ref.set_message(format!("{n} failed"));
            pb_ref.suspend(|| eprintln!("error: {}", o.error.as_deref().unwrap_or(&o.input)));
        }
        pb_ref.inc(1);
        let n = done.fetch_add(1, Ordering::SeqCst) + 1;
        if stop_after.is_some_and(|k| n >= k) {
            STOP.store(true, Ordering::SeqCst);
        }
    });
    pb.finish_and_clear();
    let stopped = STOP.load(Ordering::SeqCst) && outcomes.len() < jobs.len();
    let any_failed = outcomes.iter().any(|o| o.status == "failed");
    let text = summary(&outcomes, jobs.len(), t0.elapsed().as_secs_f64(), threads, stopped);
    if !cli.quiet {
        eprint!("{text}");
    } else if stopped {
        // an interruption is said even with --quiet (failures were printed as they happened)
        eprint!(
            "{}",
            text.lines().filter(|l| l.starts_with("interrupted")).map(|l| format!("{l}\n")).collect::<String>()
        );
    }
    if let Some(html) = &cli.report_html {
        write_report_html(cli, html, &jobs, &outcomes, &text, threads)?;
    }
    Ok(if stopped {
        ExitCode::from(130)
    } else if any_failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
