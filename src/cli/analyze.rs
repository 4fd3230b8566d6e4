//! `ease-gltf analyze FILE`: what the speed model sees in each node translation.

use super::common::{load_model, parse_or_exit, Common};
use clap::Parser;
use ease_gltf::analysis::{analyze_file, AnalyzeOptions};
use ease_gltf::Error;
use std::path::PathBuf;
use std::process::ExitCode;

/// Analyze the spacing of every animated node translation.
///
/// Per channel: the speed key-frames used (with `--keys auto`, the default: found in the motion
/// where the keys are one frame apart, as in a baked animation; the input keys otherwise; or the
/// ones an easing run recorded in the file), and per subsequence its start and end, frames, length,
/// the measured Δ (Eq. 1-2), the best-fitting model Δ (least squares of the model curve to the
/// normalized speeds, inside the positive-speed range), the model error (mean absolute
/// difference of normalized speeds) and the category (ease-in Δ < -0.10, ease-out Δ > 0.11,
/// even). Schema of `--json`: the README, "analyze".
#[derive(Parser, Debug)]
#[command(name = "ease-gltf analyze", version, long_about, max_term_width = 100)]
struct Cli {
    /// Input .glb or .gltf file.
    input: PathBuf,

    #[command(flatten)]
    common: Common,

    /// Print the analysis as JSON on stdout (instead of the table).
    #[arg(long)]
    json: bool,
}

pub fn main(args: Vec<std::ffi::OsString>) -> ExitCode {
    let cli: Cli = match parse_or_exit(args) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let run = || -> Result<_, Error> {
        let opts =
            AnalyzeOptions { model: load_model(&cli.common.model, cli.common.spacing)?, ..cli.common.options()? };
        analyze_file(&cli.input, &opts)
    };
    match run() {
        Ok(a) => {
            if cli.json {
                println!("{}", serde_json::to_string_pretty(&a).expect("analysis serializes"));
            } else {
                print!("{}", a.to_text());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
