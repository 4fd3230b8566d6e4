//! Which files a batch eases, and where each one's output goes (the input tree, mirrored).
//!
//! - a directory: every `.glb`/`.gltf` below it (recursively); paths below it are mirrored;
//! - a glob (`'lib/**/*.glb'`, quoted so that the shell leaves it alone): the files it matches;
//!   paths below its literal start (`lib/`) are mirrored;
//! - a file: that file, written as `OUT_DIR/<its name>`.
//!
//! The output folder is never searched for inputs, hidden files and folders (`.name`) are
//! skipped, and two inputs that would be written to the same output are a usage error.

use crate::Error;
use globset::GlobBuilder;
use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};

/// One file of a batch.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Job {
    pub input: PathBuf,
    /// The path below its input root, with `/` separators: where config rules and `--shard` look.
    pub rel: String,
    pub output: PathBuf,
    /// The library root it was found in (the folder argument, a glob's literal start, a file's
    /// own folder): its URIs may name files anywhere below it.
    pub root: PathBuf,
    /// Why the entry could not be read when the library was listed (a dangling symlink, an
    /// unreadable folder): a failed entry of the report, the rest of the batch goes on.
    pub unreadable: Option<String>,
}

fn is_model_file(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"))
}

fn has_glob_chars(s: &str) -> bool {
    s.contains(['*', '?', '[', '{'])
}

fn rel_string(p: &Path) -> String {
    p.components()
        .filter_map(|c| match c {
            Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
            _ => None,
        })
        .collect::<Vec<_>>()
        .join("/")
}

fn hidden(name: &std::ffi::OsStr) -> bool {
    name.to_str().is_some_and(|n| n.starts_with('.') && n != "." && n != "..")
}

/// A file found below a root: a model file, or an entry that could not be read (a dangling
/// symlink named like a model file, an unreadable folder) with the reason.
type Found = (PathBuf, Option<String>);

/// Every model file below `root` (sorted), skipping hidden entries and the folder `skip`. An
/// entry that cannot be read is found with its reason (a failed entry of the batch: the rest
/// goes on).
fn walk(root: &Path, skip: Option<&Path>) -> Result<Vec<Found>, Error> {
    let mut out = Vec::new();
    let it = walkdir::WalkDir::new(root).follow_links(true).sort_by_file_name().into_iter().filter_entry(|e| {
        if e.depth() > 0 && hidden(e.file_name()) {
            return false;
        }
        !(e.file_type().is_dir() && skip.is_some_and(|s| e.path().canonicalize().ok().as_deref() == Some(s)))
    });
    for entry in it {
        match entry {
            Ok(entry) if entry.file_type().is_file() && is_model_file(entry.path()) => {
                out.push((entry.into_path(), None))
            }
            Ok(_) => {}
            Err(e) => {
                let Some(path) = e.path().map(Path::to_path_buf) else {
                    return Err(Error::Usage(format!("{}: cannot list: {e}", root.display())));
                };
                if path == root {
                    return Err(Error::Usage(format!("{}: cannot list: {e}", root.display())));
                }
                let hidden_or_other = path.file_name().is_some_and(hidden) || !(is_model_file(&path) || path.is_dir());
                if !hidden_or_other {
                    out.push((path, Some(list_reason(&e))));
                }
            }
        }
    }
    Ok(out)
}

/// Why an entry could not be listed, in a few words.
fn list_reason(e: &walkdir::Error) -> String {
    if e.loop_ancestor().is_some() {
        return "a symlink loop".into();
    }
    match e.io_error() {
        Some(io) if io.kind() == std::io::ErrorKind::NotFound => "a dangling symlink".into(),
        Some(io) => crate::gltf::read::io_reason(io),
        None => e.to_string(),
    }
}

/// Splits a glob into its literal leading folders and the pattern for the rest.
fn split_glob(pattern: &str) -> (PathBuf, String) {
    let parts: Vec<&str> = pattern.split('/').collect();
    let lit = parts.iter().take_while(|p| !has_glob_chars(p)).count().min(parts.len() - 1);
    let base = parts[..lit].join("/");
    let base = if base.is_empty() && pattern.starts_with('/') {
        PathBuf::from("/")
    } else if base.is_empty() {
        PathBuf::from(".")
    } else {
        PathBuf::from(base)
    };
    (base, parts[lit..].join("/"))
}

/// The jobs for the inputs `args` and the output folder `out_dir`, sorted by output path.
pub fn discover(args: &[PathBuf], out_dir: &Path) -> Result<Vec<Job>, Error> {
    let out_canon = out_dir.canonicalize().ok();
    let mut jobs: Vec<Job> = Vec::new();
    for arg in args {
        let text = arg.to_string_lossy().into_owned();
        let root = if arg.is_dir() {
            arg.clone()
        } else if arg.is_file() {
            arg.parent().map(Path::to_path_buf).unwrap_or_default()
        } else {
            split_glob(&text).0
        };
        let found: Vec<(PathBuf, String, Option<String>)> = if arg.is_dir() {
            if out_canon.is_some() && arg.canonicalize().ok() == out_canon {
                return Err(Error::Usage(format!(
                    "{}: the output folder is this input folder: choose another -o",
                    arg.display()
                )));
            }
            walk(arg, out_canon.as_deref())?
                .into_iter()
                .map(|(p, unreadable)| {
                    let rel = rel_string(p.strip_prefix(arg).unwrap_or(&p));
                    (p, rel, unreadable)
                })
                .collect()
        } else if arg.is_file() {
            if !is_model_file(arg) {
                return Err(Error::Usage(format!("{}: not a .glb or .gltf file", arg.display())));
            }
            let name = arg.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            vec![(arg.clone(), name, None)]
        } else if has_glob_chars(&text) {
            let (base, rest) = split_glob(&text);
            let glob = GlobBuilder::new(&rest)
                .literal_separator(true)
                .backslash_escape(true)
                .build()
                .map_err(|e| Error::Usage(format!("{text}: not a valid pattern: {e}")))?
                .compile_matcher();
            let list: Vec<_> = if base.is_dir() { walk(&base, out_canon.as_deref())? } else { Vec::new() };
            let hits: Vec<_> = list
                .into_iter()
                .filter_map(|(p, unreadable)| {
                    let rel = rel_string(p.strip_prefix(&base).unwrap_or(&p));
                    // an unreadable folder may hold matches: reported whatever its name
                    (glob.is_match(&rel) || unreadable.is_some() && p.is_dir()).then_some((p, rel, unreadable))
                })
                .collect();
            if hits.is_empty() {
                return Err(Error::Usage(format!("{text}: no .glb or .gltf file matches")));
            }
            hits
        } else {
            return Err(Error::Usage(format!("{}: no such file or folder", arg.display())));
        };
        for (input, rel, unreadable) in found {
            let output = out_dir.join(&rel);
            jobs.push(Job { input, rel, output, root: root.clone(), unreadable });
        }
    }
    // the same input through two arguments: once; two inputs onto one output: an error
    let mut seen_inputs = std::collections::HashSet::new();
    jobs.retain(|j| seen_inputs.insert(j.input.canonicalize().unwrap_or_else(|_| j.input.clone())));
    let mut by_output: HashMap<String, &Job> = HashMap::new();
    for j in &jobs {
        // outputs differing only in case would collide on case-insensitive file systems
        if let Some(other) = by_output.insert(j.rel.to_lowercase(), j) {
            return Err(Error::Usage(format!(
                "{} and {} would both be written to {}: give them separate folders",
                other.input.display(),
                j.input.display(),
                j.output.display()
            )));
        }
    }
    jobs.sort_by(|a, b| a.rel.cmp(&b.rel));
    Ok(jobs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn globs_split_at_the_first_wildcard() {
        assert_eq!(split_glob("lib/**/*.glb"), (PathBuf::from("lib"), "**/*.glb".into()));
        assert_eq!(split_glob("*.glb"), (PathBuf::from("."), "*.glb".into()));
        assert_eq!(split_glob("a/b/c*.gltf"), (PathBuf::from("a/b"), "c*.gltf".into()));
        assert_eq!(split_glob("/x/*/y.glb"), (PathBuf::from("/x"), "*/y.glb".into()));
    }
}
