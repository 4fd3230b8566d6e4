//! `ease-gltf model [--model FILE] [--json]`: the speed model a run would use, as the library
//! computes it, so that front ends (the Blender add-on) read its range and thresholds instead
//! of copying them.

use super::common::{load_model, parse_or_exit, SpacingFlag};
use clap::Parser;
use ease_gltf::{Error, SpeedModel};
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

/// Show the speed model in use: its Δ ranges, category thresholds and coefficient table.
///
/// `positive_range` is the Δ interval on which the model's speed stays positive, computed from
/// the coefficients (bisection to 1e-9); `accepted_range` is that interval rounded inward to 3
/// decimals, exactly what `--accel` and `--accels` accept. Categories: Δ below
/// `ease_in_below` is ease-in, above `ease_out_above` ease-out, else even. Schema: docs/CLI.md.
#[derive(Parser, Debug)]
#[command(name = "ease-gltf model", version, long_about, max_term_width = 100)]
struct Cli {
    /// Coefficient table (JSON, as for the single-file command); default: the built-in one.
    #[arg(long)]
    model: Option<PathBuf>,

    /// Print the model as JSON on stdout (else a short text).
    #[arg(long)]
    json: bool,

    #[command(flatten)]
    spacing: SpacingFlag,
}

/// What `--json` prints.
#[derive(Serialize)]
struct ModelReport<'a> {
    tool: &'static str,
    version: &'static str,
    /// "built-in" or "file".
    origin: &'static str,
    /// The `--model` path as given, or null.
    file: Option<String>,
    name: &'a str,
    /// How Δ becomes spacing: "calibrated" (the default) or "literal".
    spacing: &'static str,
    positive_range: [f64; 2],
    accepted_range: [f64; 2],
    thresholds: Thresholds,
    /// `coefficients[c][i]`: the coefficient of Δ^i in d_{c+1}.
    coefficients: &'a [Vec<f64>; 4],
}

#[derive(Serialize)]
struct Thresholds {
    ease_in_below: f64,
    ease_out_above: f64,
}

impl<'a> ModelReport<'a> {
    fn new(model: &'a SpeedModel, file: &Option<PathBuf>) -> Self {
        let (lo, hi) = model.positive_range;
        let (alo, ahi) = model.printed_range();
        ModelReport {
            tool: "ease-gltf",
            version: env!("CARGO_PKG_VERSION"),
            origin: if file.is_some() { "file" } else { "built-in" },
            file: file.as_ref().map(|p| p.display().to_string()),
            name: &model.name,
            spacing: model.spacing.as_str(),
            positive_range: [lo, hi],
            accepted_range: [alo, ahi],
            thresholds: Thresholds {
                ease_in_below: model.thresholds.ease_in_below,
                ease_out_above: model.thresholds.ease_out_above,
            },
            coefficients: &model.coefficients,
        }
    }

    fn text(&self) -> String {
        let [lo, hi] = self.positive_range;
        let [alo, ahi] = self.accepted_range;
        let from = self.file.as_deref().unwrap_or("built in");
        let mut out = format!(
            "model: {} ({from})\npositive-speed range of Δ: [{lo}, {hi}]\n--accel accepts: [{alo}, {ahi}]\n\
             categories: ease-in below {}, ease-out above {}, else even\n",
            self.name, self.thresholds.ease_in_below, self.thresholds.ease_out_above
        );
        for (c, row) in self.coefficients.iter().enumerate() {
            let terms: Vec<String> = row.iter().map(|a| a.to_string()).collect();
            out += &format!("d{}(Δ) coefficients of Δ^0..: {}\n", c + 1, terms.join(", "));
        }
        out
    }
}

pub fn main(args: Vec<std::ffi::OsString>) -> ExitCode {
    let cli: Cli = match parse_or_exit(args) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let model: Result<SpeedModel, Error> = load_model(&cli.model, cli.spacing);
    match model {
        Ok(model) => {
            let report = ModelReport::new(&model, &cli.model);
            if cli.json {
                println!("{}", serde_json::to_string_pretty(&report).expect("model report serializes"));
            } else {
                print!("{}", report.text());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
