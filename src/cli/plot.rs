//! `ease-gltf plot FILE [OTHER] --node NAME -o plot.svg`: the speed, the spacing chart and the
//! path of one node's translation; given two files, before and after side by side.

use super::common::{load_model, parse_or_exit, Common};
use clap::Parser;
use ease_gltf::analysis::plot::plot_svg;
use ease_gltf::analysis::{analyze_file, AnalyzeOptions, ChannelAnalysis, FileAnalysis};
use ease_gltf::Error;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Plot one node's translation as SVG.
///
/// Per subsequence: the normalized speed over normalized time with the model's curve at the
/// fitted Δ (the paper's figures 6 and 9); the spacing chart (a tick per frame between
/// key-frames, as animators draw them); the path with a dot per sample coloured by time
/// (figure 3). Given two files (e.g. before and after easing), one column each.
#[derive(Parser, Debug)]
#[command(name = "ease-gltf plot", version, long_about, max_term_width = 100)]
struct Cli {
    /// Input .glb or .gltf file.
    input: PathBuf,

    /// A second file to show beside the first (e.g. the eased output).
    other: Option<PathBuf>,

    /// The node (name or index); required when more than one node is animated.
    #[arg(long)]
    node: Option<String>,

    /// Output .svg file.
    #[arg(short, long)]
    output: PathBuf,

    #[command(flatten)]
    common: Common,
}

fn pick<'a>(a: &'a FileAnalysis, node: &Option<String>) -> Result<&'a ChannelAnalysis, Error> {
    let matches = |c: &ChannelAnalysis, n: &str| c.node_name.as_deref() == Some(n) || n.parse::<usize>() == Ok(c.node);
    let list = || {
        let v: Vec<String> = a
            .channels
            .iter()
            .map(|c| c.node_name.clone().map_or(c.node.to_string(), |n| format!("'{n}'")))
            .take(12)
            .collect();
        if v.is_empty() {
            "none".into()
        } else {
            v.join(", ")
        }
    };
    match node {
        Some(n) => a.channels.iter().find(|c| matches(c, n)).ok_or_else(|| {
            // the file's property, as for --nodes (exit 1)
            Error::file(
                Path::new(&a.file),
                format!("--node: no animated translation of node '{n}' (animated nodes: {})", list()),
            )
        }),
        None if a.channels.len() == 1 => Ok(&a.channels[0]),
        None => Err(Error::Usage(format!("{}: choose a node with --node (animated nodes: {})", a.file, list()))),
    }
}

pub fn main(args: Vec<std::ffi::OsString>) -> ExitCode {
    let cli: Cli = match parse_or_exit(args) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let run = || -> Result<(), Error> {
        if cli.output.extension().and_then(|e| e.to_str()) != Some("svg") {
            return Err(Error::Usage(format!("{}: the plot is written as .svg", cli.output.display())));
        }
        let opts =
            AnalyzeOptions { model: load_model(&cli.common.model, cli.common.spacing)?, ..cli.common.options()? };
        let first = analyze_file(&cli.input, &opts)?;
        let second = cli.other.as_ref().map(|p| analyze_file(p, &opts)).transpose()?;
        let c1 = pick(&first, &cli.node)?;
        let node = cli.node.clone().or_else(|| Some(c1.node.to_string()));
        let mut columns = vec![(first.file.as_str(), c1)];
        if let Some(s) = &second {
            columns.push((s.file.as_str(), pick(s, &node)?));
        }
        let svg = plot_svg(&columns, &opts.model);
        ease_gltf::gltf::write::write_file(&cli.output, svg.as_bytes())
            .map_err(|e| Error::file(&cli.output, ease_gltf::gltf::read::io_reason(&e)))
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
