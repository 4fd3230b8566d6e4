//! Batch retiming of asset libraries: many files, in parallel, resumable.
//!
//! - [`discover`]: directories, globs and files → jobs (input, path below its root, output);
//! - [`config`]: rules from path and node-name patterns to options ([`settings`] layers);
//! - [`stamp`]: the up-to-date check (input sha256 + options hash + tool version, written to the
//!   output's `asset.extras["ease-gltf"]`);
//! - [`shard`]: `--shard I/N`, a deterministic split by path;
//! - [`Batch::run`]: a pool of `--jobs` threads over the files, biggest first; every file goes
//!   through [`crate::ease_file`] (atomic writes), a failure is recorded and the batch goes on,
//!   and a stop request lets running files finish and starts no new one.
//!
//! When rules give different options to different nodes of one file, the file is eased in one
//! pass per group of nodes (the intermediate results in a temporary folder, the last pass
//! writing the output).

pub mod child;
pub mod config;
pub mod discover;
pub mod outline;
pub mod settings;
pub mod shard;
pub mod stamp;

pub use config::{Config, NodePatterns};
pub use discover::{discover, Job};
pub use settings::{Models, Pass, Settings};
pub use shard::Shard;
pub use stamp::Stamp;

use crate::gltf::read::io_reason;
use crate::{ease_file, ease_read, Error, Report};
use outline::Outline;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Instant;

/// What a batch does to each file.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    /// The command line's options (the bottom layer).
    pub base: Settings,
    /// `--nodes`: nodes not matching are left as they are.
    pub nodes: Option<NodePatterns>,
    pub config: Config,
    pub models: Models,
    /// Ease even outputs that are up to date.
    pub force: bool,
    /// Bounds on what each file may ask for (`--max-frames` ...); its URIs may name files
    /// below the library's root.
    pub limits: crate::gltf::limits::Limits,
    /// `--file-timeout`: each file eased in a child process ([`child`]).
    pub child: Option<child::ChildRun>,
    /// Images being written beside .gltf outputs (two files may share one).
    locks: PathLocks,
}

/// The multi-pass folders' prefix, followed by the process id (removed after a killed child).
pub const PASS_DIR_PREFIX: &str = "ease-gltf-batch-";

/// The result for one file: one line of the JSON Lines report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FileOutcome {
    pub input: String,
    pub output: String,
    /// "eased", "skipped" (up to date), "excluded" (a config rule says `skip`), "failed".
    #[serde(deserialize_with = "status_of")]
    pub status: Static,
    /// The error (failed), or why nothing was done (skipped, excluded).
    pub error: Option<String>,
    pub reason: Option<String>,
    /// Exit code the single-file command would give (1 file error, 2 usage error); 0 otherwise.
    pub exit_code: i32,
    /// `ease_file` calls (one per group of nodes with the same options).
    pub passes: usize,
    /// Distinct nodes whose translation was retimed.
    pub nodes: usize,
    /// Retimed channels and their subsequences.
    pub channels: usize,
    pub subsequences: usize,
    /// Δ over the retimed subsequences: requested, measured before and after (written data).
    pub delta: Option<DeltaStats>,
    pub warnings: Vec<String>,
    /// Bytes of the input (with its external files) and of the output (with its files).
    pub input_bytes: u64,
    pub output_bytes: u64,
    /// Wall time for this file (s).
    pub seconds: f64,
    pub input_sha256: Option<String>,
    pub options_sha256: Option<String>,
    #[serde(deserialize_with = "version_of")]
    pub version: Static,
}

/// A `&'static str` (named, so that serde's derive does not borrow it from the input).
pub type Static = &'static str;

impl FileOutcome {
    /// The outcome a child process printed ([`child`]); `None` if it is not one.
    pub fn from_json(v: &Value) -> Option<FileOutcome> {
        serde_json::from_value(v.clone()).ok()
    }
}

fn status_of<'de, D: serde::Deserializer<'de>>(d: D) -> Result<&'static str, D::Error> {
    let s = String::deserialize(d)?;
    ["eased", "skipped", "excluded", "failed"]
        .into_iter()
        .find(|k| *k == s)
        .ok_or_else(|| serde::de::Error::custom(format!("unknown status {s}")))
}

fn version_of<'de, D: serde::Deserializer<'de>>(d: D) -> Result<&'static str, D::Error> {
    let s = String::deserialize(d)?;
    (s == env!("CARGO_PKG_VERSION"))
        .then_some(env!("CARGO_PKG_VERSION"))
        .ok_or_else(|| serde::de::Error::custom(format!("another version {s}")))
}

/// Minimum, mean and maximum of some values, and their median where the values were kept
/// (requested and measured Δ: a few short or nearly still subsequences can pull a file's mean
/// far from what most of its subsequences have).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct Stats {
    pub n: usize,
    pub min: f64,
    pub mean: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub median: Option<f64>,
    pub max: f64,
}

impl Stats {
    fn of(t: &crate::report::Tally) -> Option<Stats> {
        (t.n > 0).then(|| Stats { n: t.n, min: t.min, mean: t.sum / t.n as f64, median: None, max: t.max })
    }

    /// With the median of `values` (the values tallied; the middle one, or the mean of the two
    /// middle ones).
    fn with_median(mut self, mut values: Vec<f64>) -> Self {
        values.sort_by(f64::total_cmp);
        let n = values.len();
        self.median =
            (n > 0).then(|| if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) });
        self
    }
}

/// Δ statistics of a file's retimed subsequences. Subsequences without a measure (still, or
/// fewer than 3 samples) count in `unmeasured` only.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct DeltaStats {
    pub requested: Option<Stats>,
    pub measured: Option<Stats>,
    pub measured_before: Option<Stats>,
    /// measured − requested.
    pub error: Option<Stats>,
    pub unmeasured: usize,
    /// Subsequences per category ("ease-in", "even", "ease-out", "still").
    pub categories: serde_json::Map<String, Value>,
}

/// Held locks on paths (images beside .gltf outputs that two inputs may share).
#[derive(Debug, Default)]
struct PathLocks {
    held: Mutex<HashSet<PathBuf>>,
    freed: Condvar,
}

impl Clone for PathLocks {
    fn clone(&self) -> Self {
        PathLocks::default()
    }
}

struct PathGuard<'a> {
    locks: &'a PathLocks,
    paths: Vec<PathBuf>,
}

impl PathLocks {
    fn lock(&self, paths: Vec<PathBuf>) -> PathGuard<'_> {
        let mut held = self.held.lock().unwrap();
        while paths.iter().any(|p| held.contains(p)) {
            held = self.freed.wait(held).unwrap();
        }
        held.extend(paths.iter().cloned());
        PathGuard { locks: self, paths }
    }
}

impl Drop for PathGuard<'_> {
    fn drop(&mut self) {
        let mut held = self.locks.held.lock().unwrap();
        for p in &self.paths {
            held.remove(p);
        }
        self.locks.freed.notify_all();
    }
}

/// How one file is eased: one pass per group of nodes with the same options.
#[derive(Clone, Debug, PartialEq)]
pub struct FilePlan {
    /// The file is left out (`skip = true` in a rule without `nodes`).
    pub excluded: bool,
    pub embed: bool,
    /// (options, node selection; `None`: every node).
    pub passes: Vec<(Pass, Option<Vec<String>>)>,
    pub warnings: Vec<String>,
}

/// Nodes targeted by a translation channel, in index order.
fn translated_nodes(outline: &Outline) -> Vec<usize> {
    let mut nodes: Vec<usize> = (outline.targets.iter())
        .filter(|(_, path)| path.as_deref() == Some("translation"))
        .filter_map(|&(node, _)| node.map(|n| n as usize))
        .collect();
    nodes.sort_unstable();
    nodes.dedup();
    nodes
}

/// How to name node `i` to `ease_file` without ambiguity (it looks names up before indices).
fn node_ref(names: &[Option<&str>], i: usize) -> String {
    let numeric_names = names.iter().flatten().any(|n| n.parse::<usize>().is_ok());
    match names.get(i).copied().flatten() {
        Some(n)
            if numeric_names && n.parse::<usize>().is_err() && names.iter().filter(|m| **m == Some(n)).count() == 1 =>
        {
            n.to_string()
        }
        _ => i.to_string(),
    }
}

impl Batch {
    /// A batch with these command-line options and config.
    pub fn new(base: Settings, nodes: Option<NodePatterns>, config: Config, models: Models, force: bool) -> Self {
        Batch {
            base,
            nodes,
            config,
            models,
            force,
            limits: Default::default(),
            child: None,
            locks: PathLocks::default(),
        }
    }

    /// Checks every option set the batch can produce (the command line's, and each rule's laid
    /// over it) before any file is touched.
    pub fn validate(&self) -> Result<(), Error> {
        self.base.pass().validate(&self.models)?;
        for (i, r) in self.config.rules.iter().enumerate() {
            self.base
                .overlay(&r.settings)
                .pass()
                .validate(&self.models)
                .map_err(|e| Error::Usage(format!("config rule {}: {e}", i + 1)))?;
        }
        Ok(())
    }

    /// The plan for the file at `rel` whose glTF JSON has the outline `outline` (`None`:
    /// unreadable; one pass, and `ease_file` says what is wrong).
    pub fn plan(&self, rel: &str, outline: Option<&Outline>) -> FilePlan {
        let file = self.config.file_settings(&self.base, rel);
        let mut plan = FilePlan {
            excluded: file.skip == Some(true),
            embed: file.embed.unwrap_or(false),
            passes: Vec::new(),
            warnings: Vec::new(),
        };
        let per_node = self.nodes.is_some() || self.config.has_node_rules_for(rel);
        let Some(outline) = outline.filter(|_| per_node && !plan.excluded) else {
            plan.passes.push((file.pass(), None));
            return plan;
        };
        let names: Vec<Option<&str>> = outline.node_names.iter().map(Option::as_deref).collect();
        let animated = translated_nodes(outline);
        let mut groups: Vec<(Pass, Vec<String>)> = Vec::new();
        let mut left = 0;
        for &n in &animated {
            let name = names.get(n).copied().flatten();
            let s = self.config.node_settings(&self.base, rel, n, name);
            if s.skip == Some(true) || self.nodes.as_ref().is_some_and(|p| !p.matches(n, name)) {
                left += 1;
                continue;
            }
            let pass = s.pass();
            match groups.iter_mut().find(|(p, _)| *p == pass) {
                Some((_, list)) => list.push(node_ref(&names, n)),
                None => groups.push((pass, vec![node_ref(&names, n)])),
            }
        }
        match groups.len() {
            0 => {
                if !animated.is_empty() {
                    plan.warnings.push("no animated node is selected: the file is written without retiming".into());
                }
                plan.passes.push((file.pass(), Some(Vec::new())));
            }
            1 if left == 0 => plan.passes.push((groups.remove(0).0, None)),
            _ => plan.passes.extend(groups.into_iter().map(|(p, l)| (p, Some(l)))),
        }
        plan
    }

    /// sha256 of the canonical options of a plan for an output of extension `ext`.
    pub fn options_hash(&self, plan: &FilePlan, ext: &str) -> String {
        let passes: Vec<_> = plan.passes.iter().map(|(p, nodes)| p.canonical(nodes.as_deref(), &self.models)).collect();
        let canon = serde_json::json!({ "container": ext.to_ascii_lowercase(), "embed": plan.embed, "passes": passes });
        stamp::sha256_hex(serde_json::to_string(&canon).expect("options serialize").as_bytes())
    }

    /// Eases one file (never panics: a panic inside the library is a failure of that file).
    pub fn process(&self, job: &Job) -> FileOutcome {
        let t0 = Instant::now();
        let mut out = FileOutcome {
            input: job.input.display().to_string(),
            output: job.output.display().to_string(),
            status: "failed",
            error: None,
            reason: None,
            exit_code: 0,
            passes: 0,
            nodes: 0,
            channels: 0,
            subsequences: 0,
            delta: None,
            warnings: Vec::new(),
            input_bytes: 0,
            output_bytes: 0,
            seconds: 0.0,
            input_sha256: None,
            options_sha256: None,
            version: env!("CARGO_PKG_VERSION"),
        };
        if let Some(child) = self.child.as_ref().filter(|_| job.unreadable.is_none()) {
            let failed = |why: String| FileOutcome {
                error: Some(format!("{}: {why}", job.input.display())),
                exit_code: 1,
                seconds: t0.elapsed().as_secs_f64(),
                ..out.clone()
            };
            return child.run(job, failed);
        }
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.process_inner(job, &mut out)));
        match result {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                out.status = "failed";
                out.exit_code = e.exit_code();
                out.error = Some(e.to_string());
            }
            Err(panic) => {
                let msg = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                out.status = "failed";
                out.exit_code = 1;
                out.error = Some(format!("{}: internal error: {msg}", job.input.display()));
            }
        }
        out.seconds = t0.elapsed().as_secs_f64();
        out
    }

    fn process_inner(&self, job: &Job, out: &mut FileOutcome) -> Result<(), Error> {
        if let Some(why) = &job.unreadable {
            return Err(Error::file(&job.input, format!("cannot read: {why}")));
        }
        let bytes = crate::gltf::read::read_regular(&job.input)
            .map_err(|e| Error::file(&job.input, format!("cannot read: {}", io_reason(&e))))?;
        let outline = stamp::outline_of(&bytes);
        let dir = job.input.parent().unwrap_or(Path::new(""));
        let (input_sha, input_bytes) =
            stamp::hash_input(&bytes, outline.as_ref(), dir, std::slice::from_ref(&job.root));
        let mut bytes = Some(bytes);
        out.input_bytes = input_bytes;
        let plan = self.plan(&job.rel, outline.as_ref());
        out.warnings.extend(plan.warnings.iter().cloned());
        if plan.excluded {
            out.status = "excluded";
            out.reason = Some("a config rule says skip".into());
            return Ok(());
        }
        let ext = job.output.extension().and_then(|e| e.to_str()).unwrap_or("").to_string();
        let stamp = Stamp {
            version: env!("CARGO_PKG_VERSION").into(),
            input_sha256: input_sha,
            options_sha256: self.options_hash(&plan, &ext),
        };
        out.input_sha256 = Some(stamp.input_sha256.clone());
        out.options_sha256 = Some(stamp.options_sha256.clone());
        if !self.force && stamp::read_stamp(&job.output).as_ref() == Some(&stamp) {
            out.status = "skipped";
            out.reason = Some("up to date (same input bytes, options and version)".into());
            out.output_bytes = stamp::output_files(&job.output).1;
            return Ok(());
        }
        // images copied beside a .gltf output: one writer at a time per destination
        let _guard = (!ext.eq_ignore_ascii_case("glb") && !plan.embed).then(|| {
            let out_dir = job.output.parent().unwrap_or(Path::new(""));
            let images = outline
                .iter()
                .flat_map(|o| o.image_uris.iter().flatten())
                .filter(|u| !u.starts_with("data:"))
                .map(|u| {
                    let rel = PathBuf::from(crate::gltf::uri::percent_decode(u));
                    let inside = rel.components().all(|c| matches!(c, std::path::Component::Normal(_)));
                    out_dir.join(if inside { rel.as_os_str() } else { rel.file_name().unwrap_or_default() })
                })
                .collect();
            self.locks.lock(images)
        });
        let reports = self.run_passes(job, &plan, &ext, stamp.to_json(), bytes.take())?;
        out.passes = plan.passes.len();
        summarize(&reports, out);
        out.status = "eased";
        out.output_bytes = stamp::output_files(&job.output).1;
        Ok(())
    }

    /// Eases the file in its passes, the first from `bytes` (the input's, as hashed).
    fn run_passes(
        &self,
        job: &Job,
        plan: &FilePlan,
        ext: &str,
        stamp: Value,
        mut bytes: Option<Vec<u8>>,
    ) -> Result<Vec<Report>, Error> {
        let last = plan.passes.len() - 1;
        let temp = if last > 0 {
            Some(
                tempfile::Builder::new()
                    .prefix(&format!("{PASS_DIR_PREFIX}{}-", std::process::id()))
                    .tempdir()
                    .map_err(|e| Error::file(&job.output, format!("cannot make a temporary folder: {e}")))?,
            )
        } else {
            None
        };
        let mut reports = Vec::new();
        let mut input = job.input.clone();
        for (k, (pass, nodes)) in plan.passes.iter().enumerate() {
            let output = match &temp {
                Some(t) if k < last => t.path().join(format!("pass{k}")).join(format!("pass{k}.{ext}")),
                _ => job.output.clone(),
            };
            let mut opts = pass.ease_options(nodes.clone(), plan.embed && k == last, &self.models);
            if k == last {
                opts.stamp = Some(stamp.clone());
            }
            // the library's files may refer to each other (`../textures/wood.png`), not beyond it
            opts.limits = self.limits.clone();
            opts.limits.allow_roots.push(job.root.clone());
            let eased = match bytes.take() {
                Some(b) => ease_read(&input, b, &output, &opts),
                None => ease_file(&input, &output, &opts),
            };
            let mut report = eased.map_err(|e| rename_temp(e, &input, &job.input))?;
            report.channels.retain(|c| c.status == "retimed");
            reports.push(report);
            input = output;
        }
        Ok(reports)
    }

    /// Eases every job on a pool of `threads` threads, biggest input first; `on_done` is called
    /// as each file finishes. Once `stop` is set no new file is started (running ones finish).
    /// Returns the outcomes in completion order.
    pub fn run(
        &self,
        jobs: &[Job],
        threads: usize,
        stop: &AtomicBool,
        on_done: impl Fn(&FileOutcome) + Sync,
    ) -> Vec<FileOutcome> {
        let threads = threads.max(1);
        let mut order: Vec<(u64, usize)> = jobs
            .iter()
            .enumerate()
            .map(|(i, j)| (std::fs::metadata(&j.input).map(|m| m.len()).unwrap_or(0), i))
            .collect();
        order.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        let next = AtomicUsize::new(0);
        let results = Mutex::new(Vec::with_capacity(jobs.len()));
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("ease-batch-{i}"))
            .build()
            .expect("thread pool");
        pool.scope(|s| {
            for _ in 0..threads {
                s.spawn(|_| loop {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&(_, j)) = order.get(i) else { break };
                    let outcome = self.process(&jobs[j]);
                    on_done(&outcome);
                    results.lock().unwrap().push(outcome);
                });
            }
        });
        results.into_inner().unwrap()
    }
}

/// An error from an intermediate pass names the input, not the temporary file.
fn rename_temp(e: Error, used: &Path, input: &Path) -> Error {
    match e {
        _ if used == input => e,
        Error::File { file, message } if file == used => Error::File { file: input.to_path_buf(), message },
        Error::Usage(m) => Error::Usage(m.replace(&used.display().to_string(), &input.display().to_string())),
        other => other,
    }
}

/// Counts and Δ statistics of the passes' reports (from each channel's summary, which every
/// report has, however detailed).
fn summarize(reports: &[Report], out: &mut FileOutcome) {
    // the reports also list the translation channels they kept (and why): not counted here
    let channels: Vec<_> = reports.iter().flat_map(|r| r.channels.iter()).filter(|c| c.status == "retimed").collect();
    let nodes: HashSet<usize> = channels.iter().map(|c| c.node).collect();
    out.nodes = nodes.len();
    out.channels = channels.len();
    out.subsequences = channels.iter().map(|c| c.summary.subsequences).sum();
    for r in reports {
        for w in &r.warnings {
            if !out.warnings.contains(w) {
                out.warnings.push(w.clone());
            }
        }
    }
    if out.subsequences == 0 {
        return;
    }
    let mut delta = crate::report::DeltaTally::default();
    let mut categories = serde_json::Map::new();
    let mut counts = [0usize; 4];
    for c in &channels {
        let s = &c.summary;
        delta.merge(&s.delta);
        for (n, k) in counts.iter_mut().zip([s.ease_in, s.even, s.ease_out, s.still]) {
            *n += k;
        }
    }
    for (name, n) in ["ease-in", "even", "ease-out", "still"].into_iter().zip(counts) {
        if n > 0 {
            categories.insert(name.into(), Value::from(n));
        }
    }
    let all = |f: fn(&crate::report::ChannelSummary) -> &Vec<f64>| {
        channels.iter().flat_map(|c| f(&c.summary).iter().copied()).collect::<Vec<f64>>()
    };
    out.delta = Some(DeltaStats {
        requested: Stats::of(&delta.requested).map(|s| s.with_median(all(|c| &c.requested))),
        measured: Stats::of(&delta.measured).map(|s| s.with_median(all(|c| &c.measured))),
        measured_before: Stats::of(&delta.measured_before),
        error: Stats::of(&delta.error),
        unmeasured: out.subsequences - delta.measured.n,
        categories,
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The median of a skewed file (one far subsequence): what most subsequences have, where
    /// the mean is pulled away.
    #[test]
    fn stats_carry_the_median_of_their_values() {
        let mut t = crate::report::Tally::default();
        let values = [0.2, 0.21, 0.19, 0.2, 0.65];
        values.iter().for_each(|&x| t.add(x));
        let s = Stats::of(&t).unwrap().with_median(values.to_vec());
        assert_eq!(s.median, Some(0.2));
        assert!((s.mean - 0.29).abs() < 1e-12);
        let even = Stats::of(&t).unwrap().with_median(vec![0.4, 0.1, 0.2, 0.3]);
        assert!((even.median.unwrap() - 0.25).abs() < 1e-15, "the mean of the two middle values");
        let json = serde_json::to_value(s).unwrap();
        assert_eq!(json["median"], 0.2);
        let none = Stats::of(&t).unwrap();
        assert!(serde_json::to_value(none).unwrap().get("median").is_none(), "absent when not known");
    }
}
