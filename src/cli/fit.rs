//! `ease-gltf fit DATA... -o model.json`: a speed model fitted to a library by the paper's method.

use super::common::{parse_or_exit, Common};
use clap::Parser;
use ease_gltf::fit::{self, data::read_library, normalize::Normalized, FitOptions};
use ease_gltf::Error;
use std::path::PathBuf;
use std::process::ExitCode;

/// Fit a speed model to a library of motion, as the paper fitted its table.
///
/// Reads trajectories (glTF translation channels, cut at the key-frames `--keys` gives as
/// `analyze` does; CSV files with columns t,x,y[,z],key[,label]: 1 in `key` on key-frame rows,
/// `label` ease-in / even / ease-out on the key-frame row that starts a subsequence), from files,
/// folders (searched recursively) and globs as `batch` takes them. Per subsequence of 3 or more
/// samples: Eq. 1-2 (normalized speed δ over normalized time t̂, Δ their least-squares slope).
/// Then the paper's search: a least-squares polynomial in t̂ of degree 1-3 per subsequence, each
/// of its coefficients a polynomial in Δ of degree 0-4, all 775 combinations scored by
/// `--folds`-fold cross-validation (seeded) on the mean absolute error of δ; the chosen one (the
/// fewest coefficients within one standard error of the lowest error) refitted on all the data.
/// With labels, the category thresholds are fitted too (cross-validated SD and agreement).
///
/// `-o` writes the model in the form `--model` reads (the single-file command, a `batch`
/// config's `model`, `analyze`, `chart`, `plot`, `model`), with a `fit` section: CV error and
/// its SDs, the SE of every coefficient, the search by number of coefficients (the paper's
/// figure 10), the thresholds, the learning curve and the regression of computed over actual
/// speed. The report (stdout) has the same as tables. Schema: docs/CLI.md, "fit".
#[derive(Parser, Debug)]
#[command(name = "ease-gltf fit", version, long_about, max_term_width = 100)]
struct Cli {
    /// Data: .glb, .gltf or .csv files, folders, or quoted globs ('lib/**/*.csv').
    #[arg(required = true)]
    data: Vec<PathBuf>,

    /// Where to write the fitted model (JSON).
    #[arg(short, long)]
    output: PathBuf,

    /// Cross-validation folds.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(2..=100))]
    folds: u32,

    /// Seed of the fold assignment: the same data and seed give the same model.
    #[arg(long, default_value_t = 1)]
    seed: u64,

    /// Also write search.svg (the paper's figure 10), learning.svg and regression.svg here.
    #[arg(long)]
    figures: Option<PathBuf>,

    /// No report on stdout.
    #[arg(short, long)]
    quiet: bool,

    #[command(flatten)]
    common: Common,
}

fn write(path: &std::path::Path, text: &str) -> Result<(), Error> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .map_err(|e| Error::file(path, format!("cannot write: {}", ease_gltf::gltf::read::io_reason(&e))))?;
    std::io::Write::write_all(&mut tmp, text.as_bytes())
        .and_then(|_| tmp.as_file().sync_all())
        .map_err(|e| Error::file(path, format!("cannot write: {}", ease_gltf::gltf::read::io_reason(&e))))?;
    tmp.persist(path)
        .map_err(|e| Error::file(path, format!("cannot write: {}", ease_gltf::gltf::read::io_reason(&e.error))))?;
    Ok(())
}

fn run(cli: &Cli) -> Result<String, Error> {
    let opts = cli.common.options()?;
    let opts = ease_gltf::analysis::AnalyzeOptions {
        model: super::common::load_model(&cli.common.model, cli.common.spacing)?,
        ..opts
    };
    if let Some(dir) = &cli.figures {
        if !dir.is_dir() {
            return Err(Error::Usage(format!("--figures {}: not a folder", dir.display())));
        }
    }
    let lib = read_library(&cli.data, &opts)?;
    // the data are never written over
    if let Ok(out) = cli.output.canonicalize() {
        if lib.files.iter().any(|f| f.canonicalize().ok().as_ref() == Some(&out)) {
            return Err(Error::Usage(format!("-o {}: that is one of the data files", cli.output.display())));
        }
    }
    let data: Vec<Normalized> = lib.subsequences.iter().filter_map(Normalized::of).collect();
    let skipped = lib.skipped + lib.subsequences.len() - data.len();
    let where_ = || {
        let names: Vec<String> = cli.data.iter().map(|p| p.display().to_string()).collect();
        PathBuf::from(names.join(" "))
    };
    let fit_opts = FitOptions { folds: cli.folds as usize, seed: cli.seed };
    let result = fit::fit_normalized(&data, &fit_opts).map_err(|m| Error::file(&where_(), m))?;
    let sources: Vec<String> = lib.files.iter().map(|p| p.display().to_string()).collect();
    let (file, model) = fit::report::model_file(&result, &sources, skipped).map_err(|m| Error::file(&where_(), m))?;
    let mut outputs = vec![(cli.output.clone(), serde_json::to_string_pretty(&file).expect("model serializes") + "\n")];
    if let Some(dir) = &cli.figures {
        outputs.push((dir.join("search.svg"), fit::figure::search_svg(&result.scores, result.chosen)));
        outputs.push((dir.join("learning.svg"), fit::figure::learning_svg(&result.learning)));
        outputs.push((dir.join("regression.svg"), fit::figure::regression_svg(&result.regression)));
    }
    for (path, text) in &outputs {
        write(path, text)?;
    }
    Ok(fit::report::text(&result, &model, lib.files.len(), skipped))
}

pub fn main(args: Vec<std::ffi::OsString>) -> ExitCode {
    let cli: Cli = match parse_or_exit(args) {
        Ok(c) => c,
        Err(code) => return code,
    };
    match run(&cli) {
        Ok(text) => {
            if !cli.quiet {
                print!("{text}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
