//! End-to-end tests of `ease-gltf batch`: tree mirroring, globs, a failure in the middle, the
//! JSON Lines report, up-to-date skipping and --force, interrupted and resumed batches (a
//! stop after N files, a real SIGINT, a SIGKILL), sharding, config rules. Every output is
//! checked by the Khronos validator.

mod common;
use common::*;
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn batch_cmd(args: &[&str]) -> Command {
    let mut c = Command::new(bin());
    c.arg("batch").args(args);
    c
}

fn batch(args: &[&str]) -> Output {
    batch_cmd(args).output().expect("run ease-gltf batch")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn copy(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst.parent().unwrap()).unwrap();
    std::fs::copy(src, dst).unwrap();
}

/// A small library: glb and gltf (with their .bin) in nested folders.
fn library(root: &Path) -> Vec<&'static str> {
    copy(&fixture("bouncing_ball.glb"), &root.join("characters/ball.glb"));
    copy(&fixture("hierarchy.glb"), &root.join("characters/rig/hierarchy.glb"));
    copy(&fixture("cubic.gltf"), &root.join("props/cubic.gltf"));
    copy(&fixture("cubic.bin"), &root.join("props/cubic.bin"));
    copy(&fixture("space name.gltf"), &root.join("props/deep/space name.gltf"));
    copy(&fixture("my buffer.bin"), &root.join("props/deep/my buffer.bin"));
    copy(&fixture("baked.glb"), &root.join("baked.glb"));
    copy(&fixture("two_animations.glb"), &root.join("cameras/two.glb"));
    vec![
        "baked.glb",
        "cameras/two.glb",
        "characters/ball.glb",
        "characters/rig/hierarchy.glb",
        "props/cubic.gltf",
        "props/deep/space name.gltf",
    ]
}

fn report(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("each report line is JSON"))
        .collect()
}

fn by_status<'a>(lines: &'a [Value], status: &str) -> Vec<&'a Value> {
    lines.iter().filter(|l| l["status"] == status).collect()
}

/// Every file below `dir` (relative, `/`-separated).
fn tree(dir: &Path) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(dir).unwrap().to_string_lossy().replace('\\', "/"));
            }
        }
    }
    out
}

fn models_in(dir: &Path) -> Vec<PathBuf> {
    tree(dir).into_iter().filter(|f| f.ends_with(".glb") || f.ends_with(".gltf")).map(|f| dir.join(f)).collect()
}

fn no_temp_files(dir: &Path) {
    let temps: Vec<_> = tree(dir).into_iter().filter(|f| f.ends_with(".tmp") || f.contains("ease-gltf-")).collect();
    assert!(temps.is_empty(), "temporary files left: {temps:?}");
}

/// A library of a .glb and a .gltf set (`props/cubic.gltf` + .bin) below `dir`, eased once:
/// (the library, the outputs' folder).
fn eased_library(dir: &Path) -> (PathBuf, PathBuf) {
    let (lib, out) = (dir.join("lib"), dir.join("out"));
    copy(&fixture("bouncing_ball.glb"), &lib.join("ball.glb"));
    copy(&fixture("cubic.gltf"), &lib.join("props/cubic.gltf"));
    copy(&fixture("cubic.bin"), &lib.join("props/cubic.bin"));
    assert_eq!(batch(&[s(&lib), "-o", s(&out), "-q"]).status.code(), Some(0));
    (lib, out)
}

/// Issue 17: before easing, batch rolls back an output set a kill interrupted mid-commit (one
/// line naming it) and removes dead processes' temporary files beside its outputs (counted in
/// its first line), by the single-file command's rule: a live process's file (the test's) stays.
#[test]
fn a_batch_repairs_what_killed_runs_left_beside_its_outputs() {
    let t = tempfile::tempdir().unwrap();
    let (lib, out) = eased_library(t.path());
    let (props, main) = (out.join("props"), out.join("props/cubic.gltf"));
    let set = || (std::fs::read(&main).unwrap(), std::fs::read(props.join("cubic.bin")).unwrap());
    let previous = set();
    let mut child = Command::new(bin()).arg("--version").stdout(Stdio::null()).spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    // killed after renaming the new cubic.bin into place (backups made, journal written)
    let backup = |n: &str| props.join(format!(".{n}.ease-gltf-{dead}-0.tmp"));
    for n in ["cubic.bin", "cubic.gltf"] {
        std::fs::hard_link(props.join(n), backup(n)).unwrap();
    }
    std::fs::write(props.join("new"), "new").unwrap();
    std::fs::rename(props.join("new"), props.join("cubic.bin")).unwrap();
    let entries: Vec<Value> = ["cubic.bin", "cubic.gltf"]
        .iter()
        .map(|n| serde_json::json!({"dst": props.join(n), "backup": backup(n), "existed": true}))
        .collect();
    std::fs::write(props.join(".cubic.gltf.ease-gltf-journal"), Value::from(entries).to_string()).unwrap();
    let live = format!(".ball.glb.ease-gltf-{}-0.tmp", std::process::id());
    for n in [format!(".ball.glb.ease-gltf-{dead}-1.tmp"), live.clone()] {
        std::fs::write(out.join(n), "x").unwrap();
    }
    let o = batch(&[s(&lib), "-o", s(&out), "-j", "1"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let restored = format!(
        "ease-gltf batch: {}: rolled back the output set a killed run was committing to its previous state",
        main.display()
    );
    assert_eq!(err.lines().next(), Some(restored.as_str()), "{err}");
    let first = err.lines().nth(1).unwrap();
    assert!(first.ends_with("; removed 1 temporary files of an interrupted run"), "{err}");
    assert_eq!(set(), previous, "the previous set, up to date again (so skipped)");
    assert!(err.contains("2 up to date"), "{err}");
    let hidden: Vec<String> = tree(&out).into_iter().filter(|f| f.contains("ease-gltf-")).collect();
    assert_eq!(hidden, [live], "only the live process's file is left");
}

/// Issue 17: an output set whose commit another run still running is in the middle of (its
/// journal names that run: here this test's process) is neither rolled back nor written over:
/// that file fails, naming the output and that run's PID; the other files are eased.
#[test]
fn a_batch_leaves_an_output_set_another_run_is_committing_alone() {
    let t = tempfile::tempdir().unwrap();
    let (lib, out) = eased_library(t.path());
    let (props, main) = (out.join("props"), out.join("props/cubic.gltf"));
    let live = std::process::id();
    let backup = props.join(format!(".cubic.bin.ease-gltf-{live}-0.tmp"));
    std::fs::hard_link(props.join("cubic.bin"), &backup).unwrap();
    let entry = serde_json::json!({"dst": props.join("cubic.bin"), "backup": backup, "existed": true});
    let journal = serde_json::json!({"pid": live, "entries": [entry]});
    std::fs::write(props.join(".cubic.gltf.ease-gltf-journal"), journal.to_string()).unwrap();
    let before = tree(&out);
    let o = batch(&[s(&lib), "-o", s(&out), "-j", "1", "--force"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let line = format!(
        "error: {}: another run (process {live}) is writing this output set; nothing was written",
        main.display()
    );
    assert!(err.lines().any(|l| l == line), "{err}");
    assert!(err.contains("1 eased, 0 up to date, 1 failed"), "{err}");
    assert_eq!(tree(&out), before, "its journal and backup are left");
}

#[test]
fn mirrors_the_tree_and_every_output_is_valid() {
    let t = tempfile::tempdir().unwrap();
    let (lib, out) = (t.path().join("lib"), t.path().join("out"));
    let files = library(&lib);
    let o = batch(&[s(&lib), "-o", s(&out), "--accel", "0.2"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let got = tree(&out);
    for f in &files {
        assert!(got.contains(*f), "{f} missing in {got:?}");
    }
    assert!(got.contains("props/cubic.bin") && got.contains("props/deep/space name.bin"), "{got:?}");
    assert_eq!(models_in(&out).len(), files.len());
    assert_valid(&models_in(&out));
    no_temp_files(&out);
    let err = stderr(&o);
    assert!(err.contains("6 eased, 0 up to date, 0 failed"), "{err}");
    // stderr is not a terminal here: no progress bar drawn
    assert!(!err.contains("files/s  ETA"), "{err}");

    // the output of one file equals the single-file command's, but for the stamp
    let single = t.path().join("single.glb");
    ease(&lib.join("characters/ball.glb"), &single, &["--accel", "0.2"]);
    let a = gltf::Gltf::open(&single).unwrap();
    let b = gltf::Gltf::open(out.join("characters/ball.glb")).unwrap();
    assert_eq!(a.blob, b.blob, "same binary data");
    let stamp = b.document.as_json().asset.extras.as_ref().unwrap().get();
    let stamp: Value = serde_json::from_str(stamp).unwrap();
    assert_eq!(stamp["ease-gltf"]["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(stamp["ease-gltf"]["input_sha256"].as_str().unwrap().len(), 64);
}

#[test]
fn globs_and_files() {
    let t = tempfile::tempdir().unwrap();
    let (lib, out) = (t.path().join("lib"), t.path().join("out"));
    library(&lib);
    let pattern = format!("{}/**/*.gltf", s(&lib));
    let o = batch(&[&pattern, "-o", s(&out), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let models: BTreeSet<String> = tree(&out).into_iter().filter(|f| f.ends_with(".gltf")).collect();
    assert_eq!(models, ["props/cubic.gltf", "props/deep/space name.gltf"].map(String::from).into());
    assert!(!tree(&out).iter().any(|f| f.ends_with(".glb")));
    // * does not cross folders; a file given by itself goes to OUT_DIR/<name>
    let out2 = t.path().join("out2");
    let one = lib.join("characters/rig/hierarchy.glb");
    let o = batch(&[&format!("{}/*/*.glb", s(&lib)), s(&one), "-o", s(&out2), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let got = tree(&out2);
    assert_eq!(got, ["cameras/two.glb", "characters/ball.glb", "hierarchy.glb"].map(String::from).into());
    assert_valid(&models_in(&out2));
    // usage errors: nothing matches, a missing path, two inputs onto one output
    let other = t.path().join("other/hierarchy.glb");
    copy(&fixture("baked.glb"), &other);
    for args in [
        vec![format!("{}/*.zzz", s(&lib))],
        vec![s(&lib.join("nope")).to_string()],
        vec![s(&one).to_string(), s(&other).to_string()],
    ] {
        let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
        a.extend(["-o", s(&out2)]);
        let o = batch(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).starts_with("error: "), "{}", stderr(&o));
    }
}

#[test]
fn a_corrupt_file_in_the_middle_is_reported_and_the_batch_goes_on() {
    let t = tempfile::tempdir().unwrap();
    let (lib, out, rep) = (t.path().join("lib"), t.path().join("out"), t.path().join("r.jsonl"));
    library(&lib);
    copy(&fixture("bad/truncated.glb"), &lib.join("characters/m_broken.glb"));
    copy(&fixture("bad/bad_json.gltf"), &lib.join("props/m_bad.gltf"));
    let o = batch(&[s(&lib), "-o", s(&out), "--report", s(&rep), "--jobs", "1"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("6 eased, 0 up to date, 2 failed"), "{err}");
    let summary = err.split("failed (2):").nth(1).expect("the summary lists the failures");
    assert!(summary.contains("m_broken.glb: truncated GLB"), "{err}");
    assert!(summary.contains("m_bad.gltf: invalid JSON"), "{err}");
    assert!(!out.join("characters/m_broken.glb").exists() && !out.join("props/m_bad.gltf").exists());
    assert_eq!(models_in(&out).len(), 6);
    assert_valid(&models_in(&out));
    let lines = report(&rep);
    assert_eq!(lines.len(), 8);
    let failed = by_status(&lines, "failed");
    assert_eq!(failed.len(), 2);
    for f in failed {
        assert_eq!(f["exit_code"], 1);
        assert!(f["error"].as_str().unwrap().contains("m_b"), "{f}");
    }
}

#[test]
fn the_report_has_one_line_per_file_with_counts_delta_sizes_and_time() {
    let t = tempfile::tempdir().unwrap();
    let (lib, out, rep) = (t.path().join("lib"), t.path().join("out"), t.path().join("r.jsonl"));
    library(&lib);
    let o = batch(&[s(&lib), "-o", s(&out), "--report", s(&rep), "--accel", "0.3", "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let lines = report(&rep);
    assert_eq!(lines.len(), 6);
    for l in &lines {
        for k in [
            "input",
            "output",
            "status",
            "error",
            "passes",
            "nodes",
            "channels",
            "subsequences",
            "delta",
            "warnings",
            "input_bytes",
            "output_bytes",
            "seconds",
            "input_sha256",
            "options_sha256",
            "version",
        ] {
            assert!(l.get(k).is_some(), "{k} missing in {l}");
        }
        assert_eq!(l["status"], "eased");
        let output = PathBuf::from(l["output"].as_str().unwrap());
        assert!(output.starts_with(&out));
        assert!(l["input_bytes"].as_u64().unwrap() > 0 && l["output_bytes"].as_u64().unwrap() > 0);
        assert!(l["seconds"].as_f64().unwrap() >= 0.0);
    }
    let ball = lines.iter().find(|l| l["input"].as_str().unwrap().ends_with("ball.glb")).unwrap();
    assert_eq!(
        (ball["nodes"].as_u64(), ball["channels"].as_u64(), ball["subsequences"].as_u64()),
        (Some(1), Some(1), Some(6))
    );
    // the .glb's size is the file's
    assert_eq!(ball["input_bytes"].as_u64().unwrap(), std::fs::metadata(fixture("bouncing_ball.glb")).unwrap().len());
    assert_eq!(
        ball["output_bytes"].as_u64().unwrap(),
        std::fs::metadata(out.join("characters/ball.glb")).unwrap().len()
    );
    let d = &ball["delta"];
    assert_eq!((d["requested"]["min"].as_f64(), d["requested"]["max"].as_f64()), (Some(0.3), Some(0.3)));
    let measured = d["measured"]["mean"].as_f64().unwrap();
    assert!(measured > 0.15 && measured < 0.35, "measured Δ {measured}");
    assert!(d["error"]["max"].as_f64().unwrap() < 0.1);
    assert_eq!(d["categories"]["ease-out"], 6);
    // a .gltf's sizes count its .bin
    let cubic = lines.iter().find(|l| l["input"].as_str().unwrap().ends_with("cubic.gltf")).unwrap();
    let size = |p: &Path| std::fs::metadata(p).unwrap().len();
    assert_eq!(cubic["input_bytes"].as_u64().unwrap(), size(&fixture("cubic.gltf")) + size(&fixture("cubic.bin")));
    assert_eq!(
        cubic["output_bytes"].as_u64().unwrap(),
        size(&out.join("props/cubic.gltf")) + size(&out.join("props/cubic.bin"))
    );
}

/// A file with more channels than a detailed report lists (256) still gets its counts and Δ
/// statistics (they come from the channels' summaries); only the input's Δ is not measured.
#[test]
fn the_report_counts_and_measures_files_of_many_channels() {
    let t = tempfile::tempdir().unwrap();
    let (lib, out, rep) = (t.path().join("lib"), t.path().join("out"), t.path().join("r.jsonl"));
    std::fs::create_dir_all(&lib).unwrap();
    let made = Command::new("python3")
        .arg(repo().join("scripts/make-bench-file"))
        .args(["--nodes", "300", "--keys", "48"])
        .arg(lib.join("many.glb"))
        .output()
        .expect("python3 runs scripts/make-bench-file");
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let o = batch(&[s(&lib), "-o", s(&out), "--report", s(&rep), "--accel", "0.3", "--keys", "0,1", "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let l = &report(&rep)[0];
    // 48 keys at 24 fps end at 1.958 s: subsequences 0–1 s and 1–1.958 s on each node
    assert_eq!(
        (l["nodes"].as_u64(), l["channels"].as_u64(), l["subsequences"].as_u64()),
        (Some(300), Some(300), Some(600))
    );
    let d = &l["delta"];
    assert_eq!(d["requested"]["n"], 600);
    assert_eq!(d["measured"]["n"], 600);
    let measured = d["measured"]["mean"].as_f64().unwrap();
    assert!(measured > 0.15 && measured < 0.35, "measured Δ {measured}");
    assert_eq!(d["categories"]["ease-out"], 600);
    assert!(d["measured_before"].is_null(), "the input is measured in detailed reports only");
    assert_valid(&[out.join("many.glb")]);
}

#[test]
fn up_to_date_outputs_are_skipped_unless_force_or_changed() {
    let t = tempfile::tempdir().unwrap();
    let (lib, out, rep) = (t.path().join("lib"), t.path().join("out"), t.path().join("r.jsonl"));
    library(&lib);
    let run = |extra: &[&str]| {
        let mut a = vec![s(&lib), "-o", s(&out), "--report", s(&rep), "-q"];
        a.extend(extra);
        let o = batch(&a);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let lines = report(&rep);
        (by_status(&lines, "eased").len(), by_status(&lines, "skipped").len())
    };
    assert_eq!(run(&[]), (6, 0));
    let before = std::fs::metadata(out.join("baked.glb")).unwrap().modified().unwrap();
    assert_eq!(run(&[]), (0, 6), "second run: all up to date");
    assert_eq!(std::fs::metadata(out.join("baked.glb")).unwrap().modified().unwrap(), before, "not rewritten");
    assert_eq!(run(&["--force"]), (6, 0));
    assert_eq!(run(&["--accel", "0.1"]), (6, 0), "other options: eased again");
    assert_eq!(run(&["--accel", "0.1"]), (0, 6));
    // new input bytes (also in a .gltf's .bin), or a missing companion file of the output
    copy(&fixture("bouncing_ball.glb"), &lib.join("baked.glb"));
    let mut bin = std::fs::read(lib.join("props/cubic.bin")).unwrap();
    bin[351] ^= 1; // the low byte of the last output value: still a valid file
    std::fs::write(lib.join("props/cubic.bin"), bin).unwrap();
    std::fs::remove_file(out.join("props/deep/space name.bin")).unwrap();
    assert_eq!(run(&["--accel", "0.1"]), (3, 3));
    assert_valid(&models_in(&out));
}

#[test]
fn an_interrupted_batch_leaves_no_partial_file_and_a_resumed_one_finishes() {
    let t = tempfile::tempdir().unwrap();
    let (lib, out, rep) = (t.path().join("lib"), t.path().join("out"), t.path().join("r.jsonl"));
    for i in 0..10 {
        copy(&fixture("bouncing_ball.glb"), &lib.join(format!("d{}/ball{i}.glb", i % 3)));
    }
    let o = batch_cmd(&[s(&lib), "-o", s(&out), "--report", s(&rep), "--jobs", "1"])
        .env("EASE_GLTF_BATCH_STOP_AFTER", "3")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted: 7 files not started"), "{}", stderr(&o));
    assert_eq!(report(&rep).len(), 3);
    assert_eq!(models_in(&out).len(), 3);
    no_temp_files(&out);
    assert_valid(&models_in(&out));
    let o = batch(&[s(&lib), "-o", s(&out), "--report", s(&rep), "--jobs", "2"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let lines = report(&rep);
    assert_eq!((by_status(&lines, "skipped").len(), by_status(&lines, "eased").len()), (3, 7));
    assert_eq!(models_in(&out).len(), 10);
    no_temp_files(&out);
    assert_valid(&models_in(&out));
}

/// A library big enough that a batch is still running when it is signalled.
fn big_library(root: &Path, n: usize) {
    for i in 0..n {
        let src = if i % 2 == 0 { "baked.glb" } else { "bouncing_ball.glb" };
        copy(&fixture(src), &root.join(format!("set{}/f{i:04}.glb", i % 5)));
    }
}

fn wait_for_lines(rep: &Path, n: usize, child: &mut std::process::Child) {
    let t0 = std::time::Instant::now();
    loop {
        let lines = std::fs::read_to_string(rep).map(|s| s.lines().count()).unwrap_or(0);
        if lines >= n {
            return;
        }
        assert!(child.try_wait().unwrap().is_none(), "the batch ended before it could be signalled");
        assert!(t0.elapsed().as_secs() < 60, "no progress");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

fn signal(pid: u32, sig: &str) {
    assert!(Command::new("kill").args([sig, &pid.to_string()]).status().unwrap().success());
}

#[test]
fn sigint_stops_cleanly_and_sigkill_leaves_only_complete_outputs() {
    let t = tempfile::tempdir().unwrap();
    let (lib, out, rep) = (t.path().join("lib"), t.path().join("out"), t.path().join("r.jsonl"));
    let n = 1500;
    big_library(&lib, n);
    // Ctrl-C (SIGINT): running files finish, no new one starts, summary, exit 130
    let mut child = batch_cmd(&[s(&lib), "-o", s(&out), "--report", s(&rep), "--jobs", "2"])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_lines(&rep, 20, &mut child);
    signal(child.id(), "-INT");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("files not started"), "{}", stderr(&o));
    let done = report(&rep).len();
    assert!(done < n, "stopped early");
    assert_eq!(models_in(&out).len(), done, "one output per finished file");
    no_temp_files(&out);
    // SIGKILL: no chance to clean up; every output present is complete
    let mut child = batch_cmd(&[s(&lib), "-o", s(&out), "--report", s(&rep), "--jobs", "2", "-q"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_lines(&rep, done + 50, &mut child);
    signal(child.id(), "-KILL");
    child.wait().unwrap();
    let outputs = models_in(&out);
    for f in &outputs {
        gltf::Gltf::open(f).unwrap_or_else(|e| panic!("{}: partial output: {e}", f.display()));
    }
    // resume: finishes the rest, removes what the killed run left, every output valid
    let o = batch(&[s(&lib), "-o", s(&out), "--report", s(&rep), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let lines = report(&rep);
    assert_eq!(lines.len(), n);
    assert!(by_status(&lines, "skipped").len() >= outputs.len().saturating_sub(2), "earlier outputs are kept");
    assert_eq!(models_in(&out).len(), n);
    no_temp_files(&out);
    let sample: Vec<PathBuf> = models_in(&out).into_iter().step_by(97).collect();
    assert_valid(&sample);
}

#[test]
fn shards_cover_every_file_exactly_once() {
    let t = tempfile::tempdir().unwrap();
    let lib = t.path().join("lib");
    for i in 0..40 {
        let src = if i % 3 == 0 { "baked.glb" } else { "bouncing_ball.glb" };
        copy(&fixture(src), &lib.join(format!("g{}/h{}/f{i}.glb", i % 4, i % 3)));
    }
    let all: BTreeSet<String> = (0..40).map(|i| format!("g{}/h{}/f{i}.glb", i % 4, i % 3)).collect();
    for n in 1..=4 {
        let out = t.path().join(format!("out{n}"));
        let mut seen = Vec::new();
        let mut reports = String::new();
        for i in 0..n {
            let rep = t.path().join(format!("r{n}_{i}.jsonl"));
            let shard = format!("{i}/{n}");
            let o = batch(&[s(&lib), "-o", s(&out), "--shard", &shard, "--report", s(&rep), "-q"]);
            assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
            let text = std::fs::read_to_string(&rep).unwrap();
            reports += &text;
            for l in report(&rep) {
                let p = PathBuf::from(l["output"].as_str().unwrap());
                seen.push(p.strip_prefix(&out).unwrap().to_string_lossy().into_owned());
            }
            // --dry-run lists the same files
            let o = batch(&[s(&lib), "-o", s(&out), "--shard", &shard, "--dry-run"]);
            assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), report(&rep).len());
        }
        let unique: BTreeSet<String> = seen.iter().cloned().collect();
        assert_eq!(seen.len(), 40, "N={n}: no file twice");
        assert_eq!(unique, all, "N={n}: every file");
        assert_eq!(tree(&out).into_iter().collect::<BTreeSet<_>>(), all);
        // the shards' reports concatenate into one valid JSON Lines file
        assert_eq!(reports.lines().filter(|l| serde_json::from_str::<Value>(l).is_ok()).count(), 40);
    }
    assert_valid(&models_in(&t.path().join("out3")));
    let o = batch(&[s(&lib), "-o", "x", "--shard", "4/4"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn config_rules_set_options_per_path_and_node() {
    let t = tempfile::tempdir().unwrap();
    let (lib, out, rep) = (t.path().join("lib"), t.path().join("out"), t.path().join("r.jsonl"));
    library(&lib);
    let cfg = t.path().join("ease.toml");
    std::fs::write(
        &cfg,
        r#"
# characters ease out, props ease in; the rig's parent at 30 fps with its own Δ
[[rule]]
path = "characters/**"
accel = 0.3

[[rule]]
path = "props/**"
accel = -0.25
fps = 12

[[rule]]
path = "characters/rig/*"
nodes = "Par*"
accel = 0.1
fps = 30

[[rule]]
path = "cameras/**"
skip = true

[[rule]]
path = "baked.glb"
keys = [0.5, 1.0, 1.5]
"#,
    )
    .unwrap();
    let o = batch(&[s(&lib), "-o", s(&out), "--config", s(&cfg), "--report", s(&rep), "-q", "--accel", "0.05"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let lines = report(&rep);
    let line = |name: &str| lines.iter().find(|l| l["input"].as_str().unwrap().ends_with(name)).unwrap().clone();
    let req = |l: &Value| {
        (l["delta"]["requested"]["min"].as_f64().unwrap(), l["delta"]["requested"]["max"].as_f64().unwrap())
    };
    assert_eq!(req(&line("ball.glb")), (0.3, 0.3));
    assert_eq!(req(&line("cubic.gltf")), (-0.25, -0.25));
    let rig = line("hierarchy.glb");
    assert_eq!(rig["passes"], 2, "two node groups: two passes");
    assert_eq!(rig["nodes"], 2);
    assert_eq!(req(&rig), (0.1, 0.3));
    assert_eq!(line("cameras/two.glb")["status"], "excluded");
    assert!(!out.join("cameras/two.glb").exists());
    let baked = line("baked.glb");
    assert_eq!(baked["subsequences"], 4, "keys 0, 0.5, 1, 1.5, 2");
    assert_eq!(req(&baked), (0.05, 0.05), "the command line where no rule sets it");
    // the rig: Parent at 30 fps (3 keys over 2 s: 61 samples), Child at 24 (4 keys: 49 + 0)
    let rig_out = out.join("characters/rig/hierarchy.glb");
    let (parent_t, _, _) = read_translation(&rig_out, 0, 1);
    let (child_t, _, _) = read_translation(&rig_out, 0, 0);
    assert_eq!(parent_t.len(), 61);
    assert_eq!(child_t.len(), 49);
    let (cubic_t, _, _) = read_translation(&out.join("props/cubic.gltf"), 0, 0);
    assert_eq!(cubic_t.len(), 29 + 3, "12 fps over 2.4 s: 29 frames + 3 key-frames off the grid");
    assert_valid(&models_in(&out));

    // unknown keys and bad values are usage errors, before any file is written
    let out2 = t.path().join("out2");
    for (text, what) in [
        ("[[rule]]\nacel = 0.2\n", "unknown field `acel`"),
        ("[[rules]]\naccel = 0.2\n", "unknown field `rules`"),
        ("[[rule]]\naccel = 0.9\n", "config rule 1: --accel"),
        ("[[rule]]\nfps = \"x\"\n", "invalid type"),
    ] {
        std::fs::write(&cfg, text).unwrap();
        let o = batch(&[s(&lib), "-o", s(&out2), "--config", s(&cfg)]);
        assert_eq!(o.status.code(), Some(2), "{text}: {}", stderr(&o));
        assert!(stderr(&o).contains(what), "{text}: {}", stderr(&o));
        assert!(stderr(&o).contains("ease.toml"), "names the file: {}", stderr(&o));
        assert!(!out2.exists());
    }
}

#[test]
fn usage_errors_and_help() {
    let o = batch(&["--help"]);
    assert_eq!(o.status.code(), Some(0));
    let help = String::from_utf8_lossy(&o.stdout);
    for flag in ["--jobs", "--shard", "--config", "--report", "--force", "--quiet", "--accel", "--keys", "--nodes"] {
        assert!(help.contains(flag), "{flag} in --help");
    }
    let o = batch(&[s(&fixture("baked.glb")), "-o", "x", "--accel", "5"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = batch(&[s(&fixture("baked.glb"))]);
    assert_eq!(o.status.code(), Some(2), "-o is required");
}

/// The animation data of a file (every accessor's values, bit for bit).
fn accessor_values(path: &Path) -> Vec<Vec<u64>> {
    let doc = ease_gltf::gltf::read::read(path).unwrap();
    (0..doc.array("accessors").len())
        .map(|i| ease_gltf::gltf::accessor::read_f64(&doc, i).unwrap().0.iter().map(|x| x.to_bits()).collect())
        .collect()
}

#[test]
fn batch_takes_the_single_file_warp_driver_and_space_options() {
    let dir = tempfile::tempdir().unwrap();
    let input = fixture("hierarchy.glb");
    let lib = dir.path().join("lib");
    copy(&input, &lib.join("h.glb"));
    let cases: &[&[&str]] = &[&["--warp", "none"], &["--warp", "node"], &["--driver", "Child", "--space", "world"]];
    let mut seen = Vec::new();
    for (k, flags) in cases.iter().enumerate() {
        let single = dir.path().join(format!("single-{k}.glb"));
        let mut args = vec![s(&input), "-o", s(&single), "--accel", "0.3", "-q"];
        args.extend_from_slice(flags);
        let o = run(&args.iter().map(std::ffi::OsStr::new).collect::<Vec<_>>());
        assert!(o.status.success(), "{flags:?}: {}", String::from_utf8_lossy(&o.stderr));
        let out = dir.path().join(format!("out-{k}"));
        let mut args = vec![s(&lib), "-o", s(&out), "--accel", "0.3", "-q"];
        args.extend_from_slice(flags);
        let o = batch(&args);
        assert!(o.status.success(), "{flags:?}: {}", stderr(&o));
        let data = accessor_values(&out.join("h.glb"));
        assert_eq!(data, accessor_values(&single), "{flags:?}: batch and single-file outputs differ");
        seen.push(data);
        assert_valid(&[out.join("h.glb")]);
    }
    assert_ne!(seen[0], seen[1], "--warp none leaves the Parent's rotation, --warp node resamples it");
    assert_ne!(seen[1], seen[2], "a driver retimes the whole animation");
    // the same through a config rule; and the rule keys are file-level only
    let cfg = dir.path().join("rules.toml");
    std::fs::write(&cfg, "[[rule]]\nwarp = \"none\"\n").unwrap();
    let out = dir.path().join("out-config");
    let o = batch(&[s(&lib), "-o", s(&out), "--accel", "0.3", "-q", "--config", s(&cfg)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(accessor_values(&out.join("h.glb")), seen[0], "warp = \"none\" in a rule is --warp none");
    for (text, want) in [
        ("[[rule]]\nnodes = \"Child\"\ndriver = \"Child\"\n", "`driver` concerns whole files"),
        ("[[rule]]\nwarp = \"sideways\"\n", "expected \"node\" or \"none\""),
    ] {
        std::fs::write(&cfg, text).unwrap();
        let o = batch(&[s(&lib), "-o", s(&dir.path().join("x")), "--config", s(&cfg)]);
        assert_eq!(o.status.code(), Some(2), "{text}");
        assert!(stderr(&o).contains(want), "{text}: {}", stderr(&o));
    }
    let o = batch(&[s(&lib), "-o", s(&dir.path().join("y")), "--space", "world"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("give --driver NODE"), "{}", stderr(&o));
}
