//! `ease-gltf chart FILE`: the spacing chart (per node, its subsequences with frames F and
//! acceleration A) as JSON on stdout, to edit and apply with `ease-gltf FILE --chart CHART -o OUT`.

use super::common::{load_model, parse_or_exit, Common};
use clap::Parser;
use ease_gltf::analysis::chart::{chart_of, Names};
use ease_gltf::analysis::{analyze_document, AnalyzeOptions};
use ease_gltf::Error;
use std::path::PathBuf;
use std::process::ExitCode;

/// Write the spacing chart of a file as JSON (stdout).
///
/// Per animated node translation: its subsequences, each with its key-frame times in the input
/// (`start`, `end`), its number of frames F (`frames`) and its acceleration A (`accel`, the
/// best-fitting model Δ), plus informative fields. Edit F and A, split a subsequence by writing
/// it as two that meet at a new key-frame time, then apply it with
/// `ease-gltf FILE --chart CHART -o OUT`: a changed F changes that subsequence's duration and
/// moves every later key-frame. Schema: the README, "The spacing chart".
#[derive(Parser, Debug)]
#[command(name = "ease-gltf chart", version, long_about, max_term_width = 100)]
struct Cli {
    /// Input .glb or .gltf file.
    input: PathBuf,

    #[command(flatten)]
    common: Common,
}

pub fn main(args: Vec<std::ffi::OsString>) -> ExitCode {
    let cli: Cli = match parse_or_exit(args) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let run = || -> Result<_, Error> {
        let opts =
            AnalyzeOptions { model: load_model(&cli.common.model, cli.common.spacing)?, ..cli.common.options()? };
        let doc = ease_gltf::gltf::read::read_limited(&cli.input, ease_gltf::gltf::read::FILE_BACKED_MIN, &opts.limits)
            .map_err(|m| Error::file(&cli.input, m))?;
        let analysis = analyze_document(&doc, &cli.input, &opts)?;
        Ok(chart_of(&analysis, &Names::of(&doc)))
    };
    match run() {
        Ok(chart) => {
            println!("{}", serde_json::to_string_pretty(&chart).expect("chart serializes"));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
