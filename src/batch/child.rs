//! `batch --file-timeout`: each file eased in a child process that can be killed.
//!
//! A thread cannot be stopped from outside, and an abort (out of memory, a crash) ends the whole
//! process: so with a time limit, every file is eased by the binary re-invoked on the batch's
//! own arguments plus hidden `--child-*` flags naming the one job ([`ChildRun::args_for`]). The
//! child eases it exactly as the batch would in process and prints its [`FileOutcome`] as one
//! JSON line on stdout. The parent waits on a thread of its own for at most the limit; past it
//! the child is killed (SIGKILL), and a child that ends without an outcome (a signal, an abort)
//! is a failed entry too. Either way the parent then removes what the child may have left
//! beside the output (a set it was committing, rolled back by its journal:
//! [`crate::gltf::write::recover`]; its hidden temporary files) and its multi-pass folder, so a
//! killed file leaves its previous output set, never part of a new one.

use super::{FileOutcome, Job};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How to ease a file in a child process.
#[derive(Clone, Debug)]
pub struct ChildRun {
    /// The binary and the batch's arguments (from `batch` on).
    pub exe: PathBuf,
    pub args: Vec<OsString>,
    /// `--file-timeout`.
    pub timeout: Duration,
}

/// The hidden flags that name the job a child eases.
pub const CHILD_FLAGS: [&str; 4] = ["--child-input", "--child-output", "--child-root", "--child-rel"];

impl ChildRun {
    /// The child's arguments for `job`.
    fn args_for(&self, job: &Job) -> Vec<OsString> {
        let mut a = self.args.clone();
        let values = [job.input.as_os_str(), job.output.as_os_str(), job.root.as_os_str(), job.rel.as_ref()];
        for (flag, v) in CHILD_FLAGS.iter().zip(values) {
            a.push(flag.into());
            a.push(v.to_os_string());
        }
        a
    }

    /// Eases `job` in a child; `failed` makes the outcome of a child that gave none.
    pub fn run(&self, job: &Job, failed: impl FnOnce(String) -> FileOutcome) -> FileOutcome {
        let mut cmd = std::process::Command::new(&self.exe);
        cmd.args(self.args_for(job))
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped());
        // its own process group: a Ctrl-C at the terminal reaches the batch, which lets running
        // files finish, not the children
        #[cfg(unix)]
        std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
        let child = match cmd.spawn() {
            Ok(c) => c,
            Err(e) => return failed(format!("cannot start a process for it: {e}")),
        };
        let pid = child.id();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(child.wait_with_output());
        });
        let result = match rx.recv_timeout(self.timeout) {
            Ok(r) => r,
            Err(_) => {
                kill(pid);
                let _ = rx.recv(); // reaped
                clean_after(job, pid);
                return failed(format!("took longer than --file-timeout {} s", seconds(self.timeout)));
            }
        };
        let output = match result {
            Ok(o) => o,
            Err(e) => return failed(format!("lost its process: {e}")),
        };
        let text = String::from_utf8_lossy(&output.stdout);
        if let Some(o) = text.lines().last().and_then(|l| serde_json::from_str::<serde_json::Value>(l).ok()) {
            if let Some(outcome) = FileOutcome::from_json(&o) {
                return outcome;
            }
        }
        clean_after(job, pid);
        let stderr = String::from_utf8_lossy(&output.stderr);
        let last = stderr.lines().rfind(|l| !l.trim().is_empty()).map(|l| format!(": {}", l.trim()));
        failed(format!("its process ended abnormally ({}){}", ended(&output.status), last.unwrap_or_default()))
    }
}

/// `--file-timeout` as given (`30`, `0.05`).
fn seconds(d: Duration) -> String {
    format!("{}", d.as_secs_f64())
}

/// Kills the child's process group (the child and anything it started, which would otherwise
/// hold its output pipes open).
fn kill(pid: u32) {
    #[cfg(unix)]
    // SAFETY: signals the group of the child we spawned and have not reaped yet (the waiter
    // thread reaps it), which leads that group
    unsafe {
        libc::kill(-(pid as libc::pid_t), libc::SIGKILL);
    }
    #[cfg(not(unix))]
    let _ = pid;
}

/// How a process ended, for the report.
fn ended(status: &std::process::ExitStatus) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(s) = status.signal() {
            let name = match s {
                libc::SIGABRT => " SIGABRT",
                libc::SIGKILL => " SIGKILL",
                libc::SIGSEGV => " SIGSEGV",
                libc::SIGBUS => " SIGBUS",
                _ => "",
            };
            return format!("signal {s}{name}");
        }
    }
    match status.code() {
        Some(c) => format!("exit code {c}"),
        None => "no exit code".into(),
    }
}

/// Removes what a child `pid` that did not finish may have left for `job`: its temporary files
/// beside the output (rolling back a set it was committing) and its multi-pass folder.
fn clean_after(job: &Job, pid: u32) {
    let _ = crate::gltf::write::recover(&job.output); // (a live other run's journal is left alone)
    let dir = job.output.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let tag = format!(".ease-gltf-{pid}-");
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.contains(&tag) && name.ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let prefix = format!("{}{pid}-", super::PASS_DIR_PREFIX);
    if let Ok(rd) = std::fs::read_dir(std::env::temp_dir()) {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    fn job(dir: &Path) -> Job {
        Job {
            input: dir.join("in.glb"),
            rel: "in.glb".into(),
            output: dir.join("out/in.glb"),
            root: dir.to_path_buf(),
            unreadable: None,
        }
    }

    /// A `ChildRun` of `sh -c SCRIPT` (the child's own arguments follow as $0...).
    fn shell(script: &str, timeout: f64) -> ChildRun {
        ChildRun { exe: "sh".into(), args: vec!["-c".into(), script.into()], timeout: Duration::from_secs_f64(timeout) }
    }

    fn outcome(why: String) -> FileOutcome {
        serde_json::from_value(serde_json::json!({
            "input": "in.glb", "output": "out", "status": "failed", "error": why, "reason": null,
            "exit_code": 1, "passes": 0, "nodes": 0, "channels": 0, "subsequences": 0, "delta": null,
            "warnings": [], "input_bytes": 0, "output_bytes": 0, "seconds": 0.0, "input_sha256": null,
            "options_sha256": null, "version": env!("CARGO_PKG_VERSION")
        }))
        .unwrap()
    }

    #[test]
    fn a_child_past_the_limit_is_killed_and_one_that_aborts_is_a_failed_entry() {
        let d = tempfile::tempdir().unwrap();
        let slow = shell("sleep 30", 0.05).run(&job(d.path()), outcome);
        assert_eq!(slow.error.as_deref(), Some("took longer than --file-timeout 0.05 s"));
        let aborted = shell("echo 'out of memory' >&2; kill -ABRT $$", 30.0).run(&job(d.path()), outcome);
        let e = aborted.error.unwrap();
        assert!(e.starts_with("its process ended abnormally (signal 6 SIGABRT): out of memory"), "{e}");
        let garbled = shell("echo not-json; exit 3", 30.0).run(&job(d.path()), outcome);
        assert!(garbled.error.unwrap().contains("(exit code 3)"));
        // an outcome printed by the child is the entry
        let line = serde_json::to_string(&outcome("x".into())).unwrap().replace("\"failed\"", "\"eased\"");
        let eased = shell(&format!("echo '{line}'"), 30.0).run(&job(d.path()), outcome);
        assert_eq!(eased.status, "eased");
    }
}
