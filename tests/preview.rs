//! `ease-gltf preview` in a real browser: Debian's Chromium, driven by playwright-core
//! (tests/preview/check.mjs), opens the page offline and reads the scene back. The positions it
//! reads are compared with the files as the independent `gltf` crate reads them. Screenshots
//! are kept in target/preview-artifacts/.

mod common;

use common::{bin, ease, eval, fixture, read_translation, repo};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const FPS: f64 = 24.0;

/// The browser: $EASE_GLTF_CHROMIUM, else Debian's chromium, installed here when missing
/// (apt-get; the test fails loudly when it cannot).
fn chromium() -> PathBuf {
    static BROWSER: OnceLock<PathBuf> = OnceLock::new();
    BROWSER
        .get_or_init(|| {
            if let Some(p) = std::env::var_os("EASE_GLTF_CHROMIUM") {
                return PathBuf::from(p);
            }
            let system = PathBuf::from("/usr/bin/chromium");
            if !system.exists() {
                let apt = |args: &[&str]| Command::new("apt-get").args(args).status().is_ok_and(|s| s.success());
                let ok = apt(&["update", "-qq"]) && apt(&["install", "-y", "-qq", "chromium"]);
                assert!(
                    ok && system.exists(),
                    "chromium is missing and `apt-get update && apt-get install -y chromium` failed"
                );
            }
            system
        })
        .clone()
}

fn artifacts() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).parent().unwrap().join("preview-artifacts");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes the preview page of `input` eased with `args`.
fn page(input: &Path, eased: Option<&Path>, html: &Path, args: &[&str]) {
    let mut cmd = Command::new(bin());
    cmd.arg("preview").arg(input);
    if let Some(e) = eased {
        cmd.arg(e);
    }
    let out = cmd.arg("-o").arg(html).args(args).output().unwrap();
    assert!(out.status.success(), "preview failed: {}", String::from_utf8_lossy(&out.stderr));
}

/// Opens the page in Chromium (first choosing `select`, "ANIM:NODE", in the menus); scrubs to
/// `frames`, steps, plays; returns what it saw.
fn browse(html: &Path, shot: &Path, frames: &[usize], select: &str) -> Value {
    let script = repo().join("tests/preview/check.mjs");
    assert!(
        repo().join("tests/preview/node_modules/playwright-core").is_dir(),
        "playwright-core is not installed: run `npm ci --prefix tests/preview` (scripts/test does)"
    );
    let out = Command::new("node")
        .arg(&script)
        .arg(html)
        .arg(shot)
        .args(frames.iter().map(|k| k.to_string()))
        .env("EASE_GLTF_CHROMIUM", chromium())
        .env("EASE_GLTF_PREVIEW_SELECT", select)
        .output()
        .expect("node must be installed");
    assert!(out.status.success(), "check.mjs failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("check.mjs prints JSON")
}

fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().expect("a position");
    [0, 1, 2].map(|i| a[i].as_f64().unwrap())
}

/// The node's translation in each file at frame `k`, as the `gltf` crate reads it.
struct Truth {
    tracks: Vec<(Vec<f32>, Vec<[f32; 3]>, gltf::animation::Interpolation)>,
}

impl Truth {
    fn new(files: [&Path; 2], anim: usize, node: usize) -> Self {
        Truth { tracks: files.iter().map(|f| read_translation(f, anim, node)).collect() }
    }

    /// Asserts that a reading (one frame) shows both files' node where they put it.
    fn check(&self, r: &Value, k: usize, what: &str) {
        assert_eq!(r["frame"].as_u64(), Some(k as u64), "{what}: frame");
        assert_eq!(r["scrub"].as_u64(), Some(k as u64), "{what}: the scrubber");
        for side in 0..2 {
            let t = r["times"][side].as_f64().unwrap();
            let (times, values, interp) = &self.tracks[side];
            let last = *times.last().unwrap() as f64;
            assert!((t - (k as f64 / FPS).min(last)).abs() < 1e-6, "{what}: side {side} at {t} s, not frame {k}");
            let want = eval(times, values, *interp, k as f64 / FPS);
            let got = vec3(&r["local"][side]);
            let d = common::dist(got, want);
            assert!(d < 1e-4, "{what}: side {side} frame {k}: the scene has {got:?}, the file {want:?} ({d:e})");
        }
    }
}

/// The checks every page passes; returns the browser's readings.
fn check_page(html: &Path, shot: &Path, files: [&Path; 2], mid: usize, select: &str) -> Value {
    let v = browse(html, shot, &[0, 1000, mid], select);
    let info = &v["info"];
    assert_eq!(info["ready"], true, "the page did not load: {info}");
    assert_eq!(v["errors"], serde_json::json!([]), "console errors");
    // the embedded textures are decoded through blob: URLs of the page's own bytes; nothing else
    for r in v["requests"].as_array().unwrap() {
        assert!(r.as_str().unwrap().starts_with("blob:"), "a request left the page: {r}");
    }
    let last = info["frames"].as_u64().unwrap() as usize - 1;
    let truth = Truth::new(files, info["anim"].as_u64().unwrap() as usize, info["node"].as_u64().unwrap() as usize);
    let readings = v["readings"].as_array().unwrap();
    truth.check(&readings[0], 0, "scrubbed to 0");
    truth.check(&readings[1], last, "scrubbed past the end");
    truth.check(&readings[2], mid, "scrubbed");
    let steps = v["steps"].as_array().unwrap();
    truth.check(&steps[0], mid + 1, "next frame");
    truth.check(&steps[1], mid, "previous frame");
    truth.check(&steps[2], mid + 1, "arrow key");
    // both play: the clock advanced, both nodes moved, the pause held a frame
    let (before, after) = (&v["play"]["before"], &v["play"]["after"]);
    assert_eq!(v["play"]["playing"], false);
    let k = after["frame"].as_u64().unwrap() as usize;
    assert!(k >= 3, "playing did not advance: {after}");
    truth.check(after, k, "paused after playing");
    for side in 0..2 {
        let moved = common::dist(vec3(&before["local"][side]), vec3(&after["local"][side]));
        assert!(moved > 1e-6, "side {side} did not move while playing");
    }
    let png = std::fs::read(shot).unwrap();
    assert!(png.starts_with(b"\x89PNG") && png.len() > 20_000, "screenshot {}", shot.display());
    v
}

#[test]
fn the_bouncing_ball_plays_where_the_files_say() {
    let dir = tempfile::tempdir().unwrap();
    let ball = fixture("bouncing_ball.glb");
    let eased = dir.path().join("eased.glb");
    ease(&ball, &eased, &["--accel", "0.3", "--fps", "24"]);
    // eased in memory by the page's command, and the same easing written by the single-file command
    let in_memory = dir.path().join("ball.html");
    page(&ball, None, &in_memory, &["--accel", "0.3"]);
    let v = check_page(&in_memory, &artifacts().join("bouncing_ball.png"), [&ball, &eased], 30, "");
    let given = dir.path().join("given.html");
    page(&ball, Some(&eased), &given, &[]);
    let w = check_page(&given, &dir.path().join("given.png"), [&ball, &eased], 30, "");
    assert_eq!(v["readings"], w["readings"], "easing in memory and reading the eased file differ");
}

#[test]
fn a_character_plays_where_the_files_say() {
    let dir = tempfile::tempdir().unwrap();
    let man = repo().join("tests/corpus/CesiumMan.glb");
    let eased = dir.path().join("eased.glb");
    ease(&man, &eased, &["--accel", "-0.3", "--fps", "24"]);
    let html = dir.path().join("man.html");
    page(&man, None, &html, &["--accel", "-0.3"]);
    check_page(&html, &artifacts().join("CesiumMan.png"), [&man, &eased], 20, "");
}

#[test]
fn the_menus_choose_the_animation_and_the_node() {
    let dir = tempfile::tempdir().unwrap();
    let two = fixture("two_animations.glb");
    let eased = dir.path().join("eased.glb");
    ease(&two, &eased, &["--accel", "0.25", "--fps", "24"]);
    let html = dir.path().join("two.html");
    page(&two, None, &html, &["--accel", "0.25"]);
    // animation 1 ("Jump"), its second animated node ("B", node 1)
    let v = check_page(&html, &dir.path().join("two.png"), [&two, &eased], 9, "1:1");
    assert_eq!((v["info"]["anim"].as_u64(), v["info"]["node"].as_u64()), (Some(1), Some(1)));
    assert_eq!(v["info"]["frames"].as_u64(), Some(37), "Jump lasts 1.5 s: 37 frames at 24 fps");
}

#[test]
fn a_page_too_large_is_refused_and_a_subset_is_stated() {
    let dir = tempfile::tempdir().unwrap();
    let html = dir.path().join("p.html");
    let out = Command::new(bin())
        .args(["preview".as_ref(), fixture("bouncing_ball.glb").as_os_str(), "-o".as_ref(), html.as_os_str()])
        .args(["--max-bytes", "1000"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error: ") && err.contains("too large to preview") && err.lines().count() == 1, "{err}");
    assert!(!html.exists(), "nothing is written");
    // two animated nodes, one offered: the page says so
    let two = fixture("hierarchy.glb");
    page(&two, None, &html, &["--max-channels", "1"]);
    let text = std::fs::read_to_string(&html).unwrap();
    assert!(text.contains("showing 1 of 2 animated translation channels"));
    // not .html: a usage error
    let out = Command::new(bin()).args(["preview".as_ref(), two.as_os_str(), "-o".as_ref(), "p.svg".as_ref()]).output();
    assert_eq!(out.unwrap().status.code(), Some(2));
}
