//! `ease-gltf preview` in a real browser: Debian's Chromium, driven by playwright-core
//! (tests/preview/check.mjs), opens the page offline and reads the scene back. The positions it
//! reads are compared with the files as the independent `gltf` crate reads them, and where the
//! page draws the node (a picking render: that node alone, flat magenta) with where the file
//! puts it, projected through the page's camera. Screenshots and picking renders are kept in
//! target/preview-artifacts/.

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
    assert_eq!(v["problem"]["visible"], false, "nothing left out, no line: {}", v["problem"]);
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

/// The world matrix of `node`'s parent in `file`, from the nodes' static transforms (column-major),
/// asserting that no ancestor is animated in `anim` (so the file's translation alone places it).
fn parent_world(file: &Path, anim: usize, node: usize) -> [f64; 16] {
    let doc = gltf::Gltf::open(file).unwrap();
    let parent_of = |n: usize| doc.nodes().find(|p| p.children().any(|c| c.index() == n));
    let animated: Vec<usize> =
        doc.animations().nth(anim).unwrap().channels().map(|c| c.target().node().index()).collect();
    let mut m = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    let mut up = parent_of(node);
    while let Some(p) = up {
        assert!(!animated.contains(&p.index()), "node {node}: its ancestor {} is animated", p.index());
        let a = p.transform().matrix();
        let pm: Vec<f64> = a.iter().flatten().map(|&x| x as f64).collect();
        m = mul(&pm, &m);
        up = parent_of(p.index());
    }
    m
}

/// Column-major 4 × 4 product a · b.
fn mul(a: &[f64], b: &[f64]) -> [f64; 16] {
    let mut m = [0.0; 16];
    for c in 0..4 {
        for r in 0..4 {
            m[c * 4 + r] = (0..4).map(|k| a[k * 4 + r] * b[c * 4 + k]).sum();
        }
    }
    m
}

/// Column-major m · (p, 1).
fn apply(m: &[f64], p: [f64; 3]) -> [f64; 4] {
    let mut v = [0.0; 4];
    for (r, out) in v.iter_mut().enumerate() {
        *out = m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r];
    }
    v
}

/// The centroid (pixel centres at i + 0.5) of the magenta pixels of a picking render, weighted
/// by coverage (the edges are antialiased on black), and how many pixels it covers.
fn drawn_centroid(png: &Path) -> ([f64; 2], f64) {
    let bytes = std::fs::read(png).unwrap();
    let img = resvg::tiny_skia::Pixmap::decode_png(&bytes).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
    let (w, mut sum, mut sx, mut sy) = (img.width() as usize, 0.0, 0.0, 0.0);
    for (i, p) in img.pixels().iter().enumerate() {
        assert!(p.green() < 8, "{}: a pixel that is not magenta on black: {p:?}", png.display());
        let a = p.red() as f64 / 255.0;
        sum += a;
        sx += a * ((i % w) as f64 + 0.5);
        sy += a * ((i / w) as f64 + 0.5);
    }
    assert!(sum > 20.0, "{}: the node is not drawn ({sum} pixels)", png.display());
    ([sx / sum, sy / sum], sum)
}

/// At the frame the picking renders were made, each side's node is drawn where its file puts it:
/// the file's translation (`gltf` crate) through the page's own camera matrices, against the
/// centroid of the node's pixels, within a pixel. Returns the distances (px) and how far apart
/// the two files put the node there (px).
fn assert_drawn_where_files_say(v: &Value, files: [&Path; 2]) -> ([f64; 2], f64) {
    let (anim, node) = (v["info"]["anim"].as_u64().unwrap() as usize, v["info"]["node"].as_u64().unwrap() as usize);
    let k = v["pick"]["frame"].as_u64().unwrap() as usize;
    let mut wanted = [[0.0; 2]; 2];
    let d = [0, 1].map(|side| {
        let pick = &v["pick"]["sides"][side];
        let nums =
            |key: &str| -> Vec<f64> { pick[key].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
        let (times, values, interp) = read_translation(files[side], anim, node);
        let local = eval(&times, &values, interp, k as f64 / FPS);
        let world = apply(&parent_world(files[side], anim, node), local);
        let clip = apply(&mul(&nums("projection"), &nums("view")), [world[0], world[1], world[2]]);
        let (w, h) = (pick["width"].as_f64().unwrap(), pick["height"].as_f64().unwrap());
        let want = [(clip[0] / clip[3] + 1.0) / 2.0 * w, (1.0 - clip[1] / clip[3]) / 2.0 * h];
        wanted[side] = want;
        let png = PathBuf::from(pick["file"].as_str().unwrap());
        let (got, pixels) = drawn_centroid(&png);
        let d = (got[0] - want[0]).hypot(got[1] - want[1]);
        assert!(
            d <= 1.0,
            "side {side} frame {k}: drawn at {got:?} ({pixels:.0} px), the file says {want:?}: {d:.2} px apart"
        );
        d
    });
    (d, (wanted[0][0] - wanted[1][0]).hypot(wanted[0][1] - wanted[1][1]))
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
    let (d, apart) = assert_drawn_where_files_say(&v, [&ball, &eased]);
    eprintln!(
        "bouncing ball, frame 30: drawn {:.3} / {:.3} px from the files' positions, {apart:.1} px apart",
        d[0], d[1]
    );
    assert!(apart > 3.0, "at frame 30 the easing moves the ball {apart} px: the check would not tell them apart");
    assert_eq!(v["ghosts"][1]["mesh"].as_u64(), v["info"]["frames"].as_u64(), "a mesh ghost at every frame");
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
    let v = check_page(&html, &artifacts().join("CesiumMan.png"), [&man, &eased], 20, "");
    // onion skins of the character: its skeleton at every frame, its skin at the key poses
    for side in 0..2 {
        let g = &v["ghosts"][side];
        assert_eq!(g["skeleton"].as_u64(), v["info"]["frames"].as_u64(), "side {side}: skeleton ghosts {g}");
        assert!(g["skin"].as_u64().unwrap() >= 3, "side {side}: skinned-mesh ghosts at the key poses {g}");
    }
}

#[test]
fn a_skinned_fox_gets_onion_skins() {
    let dir = tempfile::tempdir().unwrap();
    let fox = repo().join("tests/corpus/Fox.glb");
    let eased = dir.path().join("eased.glb");
    ease(&fox, &eased, &["--accel", "-0.3", "--fps", "24"]);
    let html = dir.path().join("fox.html");
    page(&fox, None, &html, &["--accel", "-0.3"]);
    // its hips (node 4, the one translated) in "Survey"
    let v = check_page(&html, &artifacts().join("Fox.png"), [&fox, &eased], 20, "0:4");
    for side in 0..2 {
        let g = &v["ghosts"][side];
        assert_eq!(g["skeleton"].as_u64(), v["info"]["frames"].as_u64(), "side {side}: skeleton ghosts {g}");
        assert!(g["skin"].as_u64().unwrap() >= 3, "side {side}: skinned-mesh ghosts at the key poses {g}");
    }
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
    let v = check_page(&html, &artifacts().join("two_animations.png"), [&two, &eased], 9, "1:1");
    let (d, apart) = assert_drawn_where_files_say(&v, [&two, &eased]);
    eprintln!(
        "two_animations Jump/B, frame 9: drawn {:.3} / {:.3} px from the files' positions, {apart:.1} px apart",
        d[0], d[1]
    );
    assert!(apart > 3.0, "at frame 9 the easing moves B {apart} px: the check would not tell them apart");
    assert_eq!((v["info"]["anim"].as_u64(), v["info"]["node"].as_u64()), (Some(1), Some(1)));
    assert_eq!(v["info"]["frames"].as_u64(), Some(37), "Jump lasts 1.5 s: 37 frames at 24 fps");
}

/// Nodes that share a one-primitive mesh are each found and drawn where their file puts them
/// (three.js r147 gives them one shared association, which named only the last: the page found
/// no node 0 in fixtures/sparse.gltf and drew nothing).
#[test]
fn nodes_sharing_a_mesh_are_each_drawn_where_the_files_say() {
    let dir = tempfile::tempdir().unwrap();
    let sparse = fixture("sparse.gltf");
    let eased = dir.path().join("eased.glb");
    ease(&sparse, &eased, &["--accel", "0.3", "--fps", "24"]);
    let html = dir.path().join("sparse.html");
    page(&sparse, Some(&eased), &html, &[]);
    // node 0 through every check; node 1 (its keys end at 1.5 s, before the clip) where drawn
    for node in [0, 1] {
        let shot = artifacts().join(format!("sparse{node}.png"));
        let select = format!("0:{node}");
        let v = match node {
            0 => check_page(&html, &shot, [&sparse, &eased], 20, &select),
            _ => browse(&html, &shot, &[0, 20], &select),
        };
        assert_eq!((v["info"]["node"].as_u64(), &v["errors"]), (Some(node as u64), &serde_json::json!([])));
        let (d, apart) = assert_drawn_where_files_say(&v, [&sparse, &eased]);
        eprintln!(
            "sparse.gltf node {node}: drawn {:.3} / {:.3} px from the files' positions, {apart:.1} px apart",
            d[0], d[1]
        );
    }
}

/// Writes the GLB `src` to `dst` without its animation channels that have no target node.
fn without_nodeless_channels(src: &Path, dst: &Path) {
    let bytes = std::fs::read(src).unwrap();
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let mut json: Value = serde_json::from_slice(&bytes[20..20 + len]).unwrap();
    for a in json["animations"].as_array_mut().unwrap() {
        a["channels"].as_array_mut().unwrap().retain(|c| c["target"].get("node").is_some());
    }
    let mut text = serde_json::to_vec(&json).unwrap();
    text.resize(text.len().div_ceil(4) * 4, b' ');
    let rest = &bytes[20 + len..]; // the BIN chunk, as it was
    let mut out = b"glTF".to_vec();
    for n in [2, 20 + text.len() + rest.len(), text.len()] {
        out.extend_from_slice(&(n as u32).to_le_bytes());
    }
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(rest);
    std::fs::write(dst, out).unwrap();
}

/// Channels three.js r147 cannot play are left out of the views, and the page says so in one
/// visible line (before, it loaded nothing and said nothing, the error in the console only):
/// channels without a target node (KHR_animation_pointer: r147's GLTFLoader throws), samplers
/// without keys (magnum's invalid test file: r147's KeyframeTrack throws). The rest plays where
/// the files say (preserve.glb: its translation beside its pointer channel).
#[test]
fn what_three_r147_cannot_play_is_left_out_and_stated() {
    let dir = tempfile::tempdir().unwrap();
    let pointer = "without a target node (KHR_animation_pointer)";
    let corpus = |name: &str| repo().join("tests/corpus").join(name);
    for (file, why, n) in [
        (corpus("validator-KHR_animation_pointer-valid.gltf"), pointer, 2),
        (corpus("magnum-animation.gltf"), "without keys", 3),
        (fixture("preserve.glb"), pointer, 1),
    ] {
        let name = file.file_name().unwrap().to_str().unwrap().to_string();
        let html = dir.path().join(format!("{name}.html"));
        let shot = artifacts().join(format!("{name}.png"));
        let v = if name == "preserve.glb" {
            let eased = dir.path().join("preserve_eased.glb");
            ease(&file, &eased, &["--accel", "0.3", "--fps", "24", "--path", "translation"]);
            page(&file, Some(&eased), &html, &[]);
            let v = browse(&html, &shot, &[0, 1000, 10], "0:3");
            // the `gltf` crate refuses a channel without a node too: it reads copies without
            // the pointer channel (a material's colour: no node moves with it)
            let truth = [&file, &eased].map(|f| {
                let copy = dir.path().join(format!("truth_{}", f.file_name().unwrap().to_str().unwrap()));
                without_nodeless_channels(f, &copy);
                copy
            });
            let (d, _) = assert_drawn_where_files_say(&v, [&truth[0], &truth[1]]);
            eprintln!("preserve.glb: drawn {:.3} / {:.3} px from the files' positions", d[0], d[1]);
            v
        } else {
            page(&file, None, &html, &[]);
            browse(&html, &shot, &[0], "")
        };
        assert_eq!(v["info"]["ready"], true, "{name}: the page did not load: {}", v["info"]);
        assert_eq!(v["errors"], serde_json::json!([]), "{name}: console errors");
        let left_out = serde_json::json!({ why: n });
        assert_eq!(v["info"]["leftOut"], serde_json::json!([left_out, left_out]), "{name}");
        let line = &v["problem"];
        assert_eq!(line["visible"], true, "{name}: {line}");
        let text = line["text"].as_str().unwrap();
        assert!(
            text.starts_with("three.js r147 (the viewer) cannot play these animation channels")
                && text.contains(&format!("original: {n} channel{} {why}", if n == 1 { "" } else { "s" }))
                && !text.contains('\n'),
            "{name}: {text}"
        );
    }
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

#[test]
fn a_batch_report_page_lists_every_file_and_links_its_preview() {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("lib");
    std::fs::create_dir_all(lib.join("sub")).unwrap();
    for (from, to) in [
        ("bouncing_ball.glb", "bouncing_ball.glb"),
        ("two_animations.glb", "two_animations.glb"),
        ("hierarchy.glb", "sub/with space.glb"),
        ("bad/truncated.glb", "sub/truncated.glb"),
    ] {
        std::fs::copy(fixture(from), lib.join(to)).unwrap();
    }
    let (out, report, previews) = (dir.path().join("out"), dir.path().join("r/report.html"), dir.path().join("r/p"));
    let run = Command::new(bin())
        .arg("batch")
        .arg(&lib)
        .arg("-o")
        .arg(&out)
        .args(["--accel", "0.3", "-q", "--report-html"])
        .arg(&report)
        .arg("--previews")
        .arg(&previews)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1), "one file fails: {}", String::from_utf8_lossy(&run.stderr));
    let shot = artifacts().join("batch_report.png");
    let script = repo().join("tests/preview/report.mjs");
    let seen = Command::new("node").arg(&script).arg(&report).arg(&shot).env("EASE_GLTF_CHROMIUM", chromium()).output();
    let seen = seen.expect("node must be installed");
    assert!(seen.status.success(), "report.mjs failed: {}", String::from_utf8_lossy(&seen.stderr));
    let v: Value = serde_json::from_slice(&seen.stdout).unwrap();
    assert_eq!(v["errors"], serde_json::json!([]), "console errors");
    assert_eq!(v["requests"], serde_json::json!([]), "requests left the page");
    let rows = v["rows"].as_array().unwrap();
    // paths below the library root, in the table and in the texts; none of this machine's
    let files: Vec<&str> = rows.iter().map(|r| r["file"].as_str().unwrap()).collect();
    assert_eq!(files, ["bouncing_ball.glb", "sub/truncated.glb", "sub/with space.glb", "two_animations.glb"]);
    let page = std::fs::read_to_string(&report).unwrap();
    let tmp = dir.path().to_str().unwrap();
    assert!(!page.contains(tmp), "no absolute path in the page");
    assert!(v["summary"].as_str().unwrap().contains("\n  sub/truncated.glb: "), "{}", v["summary"]);
    // the time per eased file: its median and its largest, named
    let times = v["times"][0].as_str().unwrap();
    assert!(times.starts_with("time per eased file: median ") && times.ends_with(".glb)"), "{times}");
    // Δ columns show the median, which the page's data has for each eased file
    let data = page.split("id=\"data\">").nth(1).unwrap().split("</script>").next().unwrap();
    let data: Value = serde_json::from_str(data).unwrap();
    for r in data["rows"].as_array().unwrap().iter().filter(|r| r["status"] == "eased") {
        let m = r["delta"]["measured"]["median"].as_f64().unwrap();
        assert!((m - 0.3).abs() < 1e-6, "{r}");
        assert!(r["seconds"].as_f64().unwrap() > 0.0);
    }
    let name = |r: &Value| r["file"].as_str().unwrap().rsplit('/').next().unwrap().to_string();
    let names: Vec<String> = rows.iter().map(name).collect();
    assert_eq!(
        names,
        ["bouncing_ball.glb", "truncated.glb", "with space.glb", "two_animations.glb"],
        "one row per file"
    );
    for r in rows {
        if name(r) == "truncated.glb" {
            assert_eq!(r["status"], "failed");
            assert!(r["error"].as_str().unwrap().contains("truncated GLB"), "{r}");
            assert_eq!(r["link"], Value::Null, "no preview of a failed file");
        } else {
            assert_eq!(r["status"], "eased", "{r}");
            assert_eq!((r["error"].as_str(), r["requested"].as_str()), (Some(""), Some("+0.300 / +0.300 / +0.300")));
            assert_eq!(r["measured"], "+0.300 / +0.300 / +0.300", "{r}");
            assert_eq!(r["exists"], true, "the preview link resolves to a file: {r}");
            assert!(r["seconds"].as_str().unwrap().parse::<f64>().unwrap() > 0.0, "{r}");
        }
    }
    assert_eq!(v["failed"].as_array().unwrap().len(), 1, "the status filter");
    assert_eq!(v["filtered"].as_array().unwrap().iter().map(name).collect::<Vec<_>>(), ["two_animations.glb"]);
    let mut desc = names.clone();
    desc.reverse();
    assert_eq!(
        v["descending"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f.as_str().unwrap().rsplit('/').next().unwrap().to_string())
            .collect::<Vec<_>>(),
        desc
    );
    assert_eq!(v["previewReady"], true, "the first preview link opens a working page");
    let png = std::fs::read(&shot).unwrap();
    assert!(png.starts_with(b"\x89PNG"), "screenshot {}", shot.display());
}
