//! The library a fit reads: trajectories from glTF translation channels and from CSV files, cut
//! at their key-frames into subsequences (sample times and arc lengths).
//!
//! - glTF (`.glb`, `.gltf`): every selected translation channel as `analyze` samples it (its
//!   keys when they are one frame apart, else every frame of `--fps` plus its keys), cut at the
//!   key-frames `--keys` gives (`auto`: those an easing run recorded in the file, else the DCC
//!   key poses or the detector's on baked channels, else the input keys). Subsequences that do
//!   not move or have fewer than 3 samples are skipped and counted.
//! - CSV ([`super::csv`]): samples with key-frame marks and optional category labels.
//!
//! Inputs are listed as `batch` lists them: a folder is searched recursively (hidden entries
//! skipped), a glob (`'lib/**/*.glb'`) matches below its literal start, a file is itself. Files
//! are read in sorted order, so the same arguments give the same library.

use super::csv::read_csv;
use crate::analysis::{analyze_file, AnalyzeOptions};
use crate::model::Category;
use crate::Error;
use globset::GlobBuilder;
use std::path::{Path, PathBuf};

/// One subsequence: N ≥ 3 samples between two key-frames, both included.
#[derive(Clone, Debug, PartialEq)]
pub struct Subsequence {
    pub times: Vec<f64>,
    /// Arc length at each sample (non-decreasing).
    pub arclen: Vec<f64>,
    /// The category an annotator gave it (CSV `label`), if any.
    pub label: Option<Category>,
    /// Index of the file it came from in [`Library::files`].
    pub origin: usize,
}

/// Everything read.
#[derive(Clone, Debug, Default)]
pub struct Library {
    pub files: Vec<PathBuf>,
    pub subsequences: Vec<Subsequence>,
    /// glTF subsequences left out: still, or fewer than 3 samples.
    pub skipped: usize,
}

fn kind(p: &Path) -> Option<&'static str> {
    let ext = p.extension()?.to_str()?.to_ascii_lowercase();
    match ext.as_str() {
        "glb" | "gltf" => Some("gltf"),
        "csv" => Some("csv"),
        _ => None,
    }
}

fn hidden(name: &std::ffi::OsStr) -> bool {
    name.to_str().is_some_and(|n| n.starts_with('.') && n != "." && n != "..")
}

fn walk(root: &Path) -> Result<Vec<PathBuf>, Error> {
    let mut out = Vec::new();
    let it = walkdir::WalkDir::new(root)
        .follow_links(true)
        .sort_by_file_name()
        .into_iter()
        .filter_entry(|e| e.depth() == 0 || !hidden(e.file_name()));
    for entry in it {
        let entry = entry.map_err(|e| Error::Usage(format!("{}: cannot list: {e}", root.display())))?;
        if entry.file_type().is_file() && kind(entry.path()).is_some() {
            out.push(entry.into_path());
        }
    }
    Ok(out)
}

/// The data files named by `args` (folders, globs, files), each once, in order.
pub fn discover(args: &[PathBuf]) -> Result<Vec<PathBuf>, Error> {
    let mut files = Vec::new();
    for arg in args {
        let text = arg.to_string_lossy().into_owned();
        if arg.is_dir() {
            files.extend(walk(arg)?);
        } else if arg.is_file() {
            if kind(arg).is_none() {
                return Err(Error::Usage(format!("{}: not a .glb, .gltf or .csv file", arg.display())));
            }
            files.push(arg.clone());
        } else if text.contains(['*', '?', '[', '{']) {
            let parts: Vec<&str> = text.split('/').collect();
            let lit = parts.iter().take_while(|p| !p.contains(['*', '?', '[', '{'])).count().min(parts.len() - 1);
            let base = match parts[..lit].join("/") {
                b if b.is_empty() && text.starts_with('/') => PathBuf::from("/"),
                b if b.is_empty() => PathBuf::from("."),
                b => PathBuf::from(b),
            };
            let glob = GlobBuilder::new(&parts[lit..].join("/"))
                .literal_separator(true)
                .backslash_escape(true)
                .build()
                .map_err(|e| Error::Usage(format!("{text}: not a valid pattern: {e}")))?
                .compile_matcher();
            let hits: Vec<PathBuf> = if base.is_dir() { walk(&base)? } else { Vec::new() }
                .into_iter()
                .filter(|p| glob.is_match(p.strip_prefix(&base).unwrap_or(p)))
                .collect();
            if hits.is_empty() {
                return Err(Error::Usage(format!("{text}: no .glb, .gltf or .csv file matches")));
            }
            files.extend(hits);
        } else {
            return Err(Error::Usage(format!("{}: no such file or folder", arg.display())));
        }
    }
    let mut seen = std::collections::HashSet::new();
    files.retain(|f| seen.insert(f.canonicalize().unwrap_or_else(|_| f.clone())));
    Ok(files)
}

/// The subsequences of the glTF file at `path` (its translation channels, as `analyze` cuts
/// them), and how many were skipped.
pub fn read_gltf(path: &Path, opts: &AnalyzeOptions, origin: usize) -> Result<(Vec<Subsequence>, usize), Error> {
    // the model is one of positions: translation channels only, whatever else the node drives by
    let mut opts = opts.clone();
    opts.selection.path = crate::plan::PathChoice::Translation;
    let analysis = analyze_file(path, &opts)?;
    let mut out = Vec::new();
    let mut skipped = 0;
    for c in &analysis.channels {
        for w in c.key_index.windows(2) {
            let (a, b) = (w[0], w[1]);
            let arclen = c.samples.arclen[a..=b].to_vec();
            if b < a + 2 || arclen[arclen.len() - 1] <= arclen[0] {
                skipped += 1;
                continue;
            }
            out.push(Subsequence { times: c.samples.times[a..=b].to_vec(), arclen, label: None, origin });
        }
    }
    Ok((out, skipped))
}

/// Reads every file of `args` into one library.
pub fn read_library(args: &[PathBuf], opts: &AnalyzeOptions) -> Result<Library, Error> {
    let mut lib = Library { files: discover(args)?, ..Library::default() };
    for (origin, file) in lib.files.iter().enumerate() {
        if kind(file) == Some("csv") {
            lib.subsequences.extend(read_csv(file, origin)?);
        } else {
            let (subs, skipped) = read_gltf(file, opts, origin)?;
            lib.subsequences.extend(subs);
            lib.skipped += skipped;
        }
    }
    Ok(lib)
}
