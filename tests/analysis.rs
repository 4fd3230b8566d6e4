//! Analysis, automatic key-frames, the spacing chart round trip and plots, end to end.

mod common;
use common::*;
use serde_json::Value;
use std::path::Path;

fn run_ok(args: &[&str]) -> String {
    let a: Vec<&std::ffi::OsStr> = args.iter().map(std::ffi::OsStr::new).collect();
    let o = run(&a);
    assert!(o.status.success(), "ease-gltf {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

fn run_err(args: &[&str]) -> (i32, String) {
    let a: Vec<&std::ffi::OsStr> = args.iter().map(std::ffi::OsStr::new).collect();
    let o = run(&a);
    (o.status.code().unwrap(), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Detection on seeded synthetic trajectories: at noise 0.1 (the paper's scan finds about 80%
/// there) the DP detector finds ≥ 85% of the key-frames with ≥ 85% precision, and more than the
/// scan, with either spacing writing the trajectories and being the template. The full table:
/// scripts/eval-keys.
#[test]
fn detection_beats_the_paper_scan_on_synthetic_trajectories() {
    use ease_gltf::analysis::synth::evaluate;
    use ease_gltf::model::Spacing;
    let mut rows = Vec::new();
    for spacing in [Spacing::Calibrated, Spacing::Literal] {
        let model = ease_gltf::SpeedModel { spacing, ..Default::default() };
        rows.extend(evaluate(&model, &[12.0, 24.0], &[0.1], 30, 7, &Default::default(), &Default::default()));
    }
    eprint!("{}", ease_gltf::analysis::synth::table(&rows));
    for pair in rows.chunks(2) {
        let (dp, scan) = (&pair[0], &pair[1]);
        assert_eq!((dp.method, scan.method), ("dp", "paper-scan"));
        assert!(dp.score.recall() >= 0.85, "{dp:?}");
        assert!(dp.score.precision() >= 0.85, "{dp:?}");
        assert!(dp.score.recall() > scan.score.recall() && dp.score.precision() > scan.score.precision());
        assert!(dp.score.mean_error() < 1.0 / dp.fps, "{dp:?}");
    }
}

#[test]
fn analyze_reports_fixtures() {
    let j: Value = serde_json::from_str(&run_ok(&["analyze", s(&fixture("bouncing_ball.glb")), "--json"])).unwrap();
    let c = &j["channels"][0];
    assert_eq!(c["node_name"], "Ball");
    assert_eq!(c["keys_from"], "input");
    let subs = c["subsequences"].as_array().unwrap();
    assert_eq!(subs.len(), 6);
    for q in subs {
        // LINEAR between keys: constant speed, Δ 0, the model's closest curve nearly flat
        assert!(q["measured_accel"].as_f64().unwrap().abs() < 1e-6);
        assert!(q["model_accel"].as_f64().unwrap().abs() < 0.02);
        assert!(q["model_error"].as_f64().unwrap() < 0.02);
        assert_eq!(q["category"], "even");
        assert_eq!(q["frames"], 12.0);
    }
    // baked: key-frames are detected; the text table names them
    let j: Value = serde_json::from_str(&run_ok(&["analyze", s(&fixture("baked.glb")), "--json"])).unwrap();
    let c = &j["channels"][0];
    assert_eq!((c["baked"].as_bool(), c["keys_from"].as_str()), (Some(true), Some("detected")));
    let keys = c["key_frames"].as_array().unwrap();
    assert!(keys.len() >= 3, "{keys:?}");
    // the reversal at 1.0 s (speed 0, then back) is found within a frame
    assert!(keys.iter().any(|k| (k.as_f64().unwrap() - 1.0).abs() <= 1.0 / 24.0 + 1e-6), "{keys:?}");
    let text = run_ok(&["analyze", s(&fixture("baked.glb"))]);
    assert!(text.contains("(detected)") && text.contains("Δ model"), "{text}");
    // explicit keys
    let j: Value =
        serde_json::from_str(&run_ok(&["analyze", s(&fixture("baked.glb")), "--keys", "0,1,2", "--json"])).unwrap();
    assert_eq!(j["channels"][0]["subsequences"].as_array().unwrap().len(), 2);
    assert_eq!(j["channels"][0]["keys_from"], "listed");
}

#[test]
fn analyze_and_auto_ease_the_corpus_characters() {
    let dir = tempfile::tempdir().unwrap();
    let corpus = corpus_dir();
    let mut outs = Vec::new();
    for name in ["CesiumMan.glb", "Fox.glb", "RiggedFigure.glb", "robot.glb", "greenman.glb", "buntective.glb"] {
        let input = corpus.join(name);
        let j: Value = serde_json::from_str(&run_ok(&["analyze", s(&input), "--json"])).unwrap();
        let channels = j["channels"].as_array().unwrap();
        assert!(!channels.is_empty(), "{name}");
        for c in channels {
            let keys = c["key_frames"].as_array().unwrap();
            assert!(keys.windows(2).all(|k| k[1].as_f64() > k[0].as_f64()), "{name}");
            assert_eq!(c["subsequences"].as_array().unwrap().len(), keys.len() - 1);
        }
        let detected = channels.iter().filter(|c| c["keys_from"] == "detected").count();
        eprintln!("{name}: {} channels, {detected} with detected key-frames", channels.len());
        let out = dir.path().join(name);
        let report = ease(&input, &out, &["--accel", "0.15"]);
        assert_eq!(report["keys"], "auto");
        outs.push(out);
    }
    assert_valid(&outs);
}

/// Files of `tests/corpus` with baked channels (keys one frame apart).
const BAKED_CORPUS: [&str; 13] = [
    "AnimatedMorphCube.gltf",
    "AnimatedMorphSphere.gltf",
    "CesiumMan.glb",
    "CesiumMilkTruck.gltf",
    "Fox.glb",
    "MorphStressTest.gltf",
    "RiggedSimple.gltf",
    "RobotExpressive.glb",
    "animated_camera_and_light.glb",
    "bevy-animations.gltf",
    "buntective.glb",
    "greenman.glb",
    "robot.glb",
];

/// `analyze` of an eased file reads it as the easing run wrote it: for every retimed channel of
/// the baked corpus at Δ ±0.3, the key-frames it takes (recorded) are the run's and its measured
/// Δ is the report's `measured_accel` on every subsequence (both are Eq. 1-2 on the written f32
/// samples, with the same grid weights; they agree to 1e-10 here).
///
/// Where the written Δ is not the Δ asked, that is the written motion, not a misreading: CesiumMan's
/// Skeleton_torso_joint_1 at -0.3 measures -0.546 on 1.250-1.500 s in both, because its input z
/// rises to 0.71101 at 1.458 s and comes back to 0.71 at 1.5 s (a reversal inside the last frame,
/// no key-frame there): the calibrated spacing puts the steps' arc lengths at Δ -0.3 along the
/// path, but the last step's chord (0.00092) is far shorter than its arc.
#[test]
fn analyze_measures_the_eased_corpus_as_its_report_does() {
    let dir = tempfile::tempdir().unwrap();
    let corpus = corpus_dir();
    let (mut compared, mut worst) = (0, 0.0f64);
    for name in BAKED_CORPUS {
        for accel in ["0.3", "-0.3"] {
            let out = dir.path().join(format!("{accel}-{name}")).with_extension("glb");
            let report = ease(&corpus.join(name), &out, &["--accel", accel]);
            let analysis: Value = serde_json::from_str(&run_ok(&["analyze", s(&out), "--json"])).unwrap();
            let analysed = analysis["channels"].as_array().unwrap();
            for c in report["channels"].as_array().unwrap().iter().filter(|c| c["status"] == "retimed") {
                let a = analysed
                    .iter()
                    .find(|a| a["animation"] == c["animation"] && a["node"] == c["node"])
                    .unwrap_or_else(|| panic!("{name} {accel}: channel {} not analysed", c["channel"]));
                assert_eq!(a["keys_from"], "recorded", "{name}");
                let (eased, measured) = (c["subsequences"].as_array().unwrap(), a["subsequences"].as_array().unwrap());
                let mut keys: Vec<&Value> = eased.iter().map(|q| &q["start"]).collect();
                keys.push(&eased[eased.len() - 1]["end"]);
                assert_eq!(keys, a["key_frames"].as_array().unwrap().iter().collect::<Vec<_>>(), "{name} {accel}");
                for (e, m) in eased.iter().zip(measured) {
                    let Some(want) = e["measured_accel"].as_f64() else { continue };
                    let got = m["measured_accel"].as_f64().unwrap_or_else(|| panic!("{name} {accel}: {m}"));
                    assert!((got - want).abs() <= 1e-6, "{name} {accel} node {}: {e} against {m}", c["node"]);
                    worst = worst.max((got - want).abs());
                    compared += 1;
                }
            }
        }
    }
    eprintln!("{compared} subsequences, largest difference {worst:e}");
    assert!(compared > 1000, "{compared}");
}

/// The CesiumMan subsequence once read as a disagreement: both the easing report and `analyze`
/// measure -0.546 there (the input reverses inside its last frame: see above), and the report
/// says so in its `measured_accel`, next to the -0.3 asked.
#[test]
fn cesium_man_reversal_is_measured_alike() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cm.glb");
    let report = ease(&corpus_dir().join("CesiumMan.glb"), &out, &["--accel", "-0.3"]);
    let c = report["channels"].as_array().unwrap().iter().find(|c| c["node_name"] == "Skeleton_torso_joint_1").unwrap();
    let sub = |subs: &Value| subs.as_array().unwrap().iter().find(|q| q["start"] == 1.25).unwrap().clone();
    let eased = sub(&c["subsequences"]);
    assert_eq!(eased["accel"], -0.3);
    let written = eased["measured_accel"].as_f64().unwrap();
    assert!((written + 0.546).abs() < 5e-4, "{eased}");
    let analysis: Value = serde_json::from_str(&run_ok(&["analyze", s(&out), "--json"])).unwrap();
    let a = analysis["channels"].as_array().unwrap().iter().find(|a| a["node"] == c["node"]).unwrap();
    let measured = sub(&a["subsequences"])["measured_accel"].as_f64().unwrap();
    assert!((measured - written).abs() < 1e-9, "{measured} against {written}");
}

fn chart_of(path: &Path) -> Value {
    serde_json::from_str(&run_ok(&["chart", s(path)])).unwrap()
}

/// The round trip: chart → edit (F, A, a split) → apply → chart of the output gives back the
/// applied F (to 1e-4 frame) and A (to 0.005: the fit of model-written motion returns its Δ; the
/// gap is f32 storage and chords of a bent path).
#[test]
fn chart_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let input = fixture("bouncing_ball.glb");
    let mut chart = chart_of(&input);
    assert_eq!(chart["chart"], "ease-gltf spacing chart");
    let subs = chart["nodes"][0]["subsequences"].as_array_mut().unwrap();
    assert_eq!(subs.len(), 6);
    subs[0]["frames"] = 18.0.into();
    subs[0]["accel"] = 0.3.into();
    subs[1]["accel"] = (-0.3).into();
    let mut a = subs[2].clone();
    let mut b = subs[2].clone();
    a["end"] = 1.25.into();
    a["frames"] = 6.into();
    a["accel"] = 0.2.into();
    b["start"] = 1.25.into();
    b["frames"] = 9.into();
    b["accel"] = (-0.2).into();
    subs.splice(2..3, [a, b]);
    let want: Vec<(f64, f64)> =
        subs.iter().map(|q| (q["frames"].as_f64().unwrap(), q["accel"].as_f64().unwrap())).collect();
    let edited = dir.path().join("chart.json");
    std::fs::write(&edited, serde_json::to_string_pretty(&chart).unwrap()).unwrap();
    let out = dir.path().join("out.glb");
    let report = ease(&input, &out, &["--chart", s(&edited)]);
    // 18 + 12 + 6 + 9 + 12 + 12 + 12 frames
    let times = report["channels"][0]["times"].as_array().unwrap();
    assert!((times.last().unwrap().as_f64().unwrap() - 81.0 / 24.0).abs() < 1e-6);
    assert_valid(std::slice::from_ref(&out));
    let back = chart_of(&out);
    let got = back["nodes"][0]["subsequences"].as_array().unwrap();
    assert_eq!(got.len(), want.len());
    for (q, (f, a)) in got.iter().zip(&want) {
        assert!((q["frames"].as_f64().unwrap() - f).abs() < 1e-4, "{q} vs F {f}");
        assert!((q["accel"].as_f64().unwrap() - a).abs() < 0.005, "{q} vs A {a}");
    }
    // the key-frames moved: the second starts at 18 frames
    assert!((got[1]["start"].as_f64().unwrap() - 0.75).abs() < 1e-6);
}

#[test]
fn bad_charts_are_refused_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let input = fixture("bouncing_ball.glb");
    let base = chart_of(&input);
    let out = dir.path().join("out.glb");
    type Edit = Box<dyn Fn(&mut Value)>;
    let cases: Vec<(Edit, &str)> = vec![
        (Box::new(|c| c["nodes"][0]["node"] = "Nobody".into()), "no such node"),
        (Box::new(|c| c["nodes"][0]["subsequences"][1]["frames"] = 1.5.into()), "at least 2"),
        (Box::new(|c| c["nodes"][0]["subsequences"][0]["accel"] = 0.9.into()), "outside [-0.682, 0.693]"),
        (Box::new(|c| c["nodes"][0]["subsequences"][2]["start"] = 0.8.into()), "overlaps"),
        (Box::new(|c| c["nodes"][0]["subsequences"][0]["acel"] = 0.1.into()), "unknown field"),
        (Box::new(|c| c["nodes"][0]["subsequences"].as_array_mut().unwrap().truncate(3)), "spans 0 - 3"),
    ];
    for (i, (edit, msg)) in cases.iter().enumerate() {
        let mut c = base.clone();
        edit(&mut c);
        let p = dir.path().join(format!("bad{i}.json"));
        std::fs::write(&p, c.to_string()).unwrap();
        let (code, err) = run_err(&[s(&input), "--chart", s(&p), "-o", s(&out)]);
        assert_eq!(code, 2, "{msg}: {err}");
        assert!(err.contains(msg) && err.contains("bad"), "expected '{msg}': {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(!out.exists());
    }
}

struct Render {
    pixmap: resvg::tiny_skia::Pixmap,
    tree: resvg::usvg::Tree,
    fonts: bool,
}

fn render(svg: &str) -> Render {
    let mut opt = resvg::usvg::Options::default();
    opt.fontdb_mut().load_system_fonts();
    let fonts = !opt.fontdb.is_empty();
    let tree = resvg::usvg::Tree::from_str(svg, &opt).expect("valid SVG");
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).unwrap();
    resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap.as_mut());
    Render { pixmap, tree, fonts }
}

fn pixel(r: &Render, x: u32, y: u32) -> (u8, u8, u8) {
    let p = r.pixmap.pixel(x, y).unwrap();
    (p.red(), p.green(), p.blue())
}

fn attr(line: &str, name: &str) -> f64 {
    let key = format!(" {name}=\"");
    let i = line.find(&key).unwrap() + key.len();
    line[i..].split('"').next().unwrap().parse().unwrap()
}

fn texts(node: &resvg::usvg::Group, out: &mut Vec<(String, resvg::usvg::Rect)>) {
    for n in node.children() {
        match n {
            resvg::usvg::Node::Group(g) => texts(g, out),
            resvg::usvg::Node::Text(t) => {
                let s: String = t.chunks().iter().map(|c| c.text()).collect();
                out.push((s, t.abs_bounding_box()));
            }
            _ => {}
        }
    }
}

/// The plot shows what it claims: as many red frame ticks per spacing-chart row as the
/// subsequence has in-between frames (counted in the rendered pixels), the axis labels (as text,
/// and drawn), a dot per sample on the path coloured from blue-purple to yellow.
#[test]
fn plot_renders_what_it_claims() {
    let dir = tempfile::tempdir().unwrap();
    let input = fixture("bouncing_ball.glb");
    let eased = dir.path().join("eased.glb");
    ease(&input, &eased, &["--accels", "0.3,-0.3,0.2,-0.2,0.1,0"]);
    let svg_path = dir.path().join("plot.svg");
    // the eased file is baked: name its key-frames (auto would detect its own)
    run_ok(&["plot", s(&input), s(&eased), "--node", "Ball", "--keys", "0,0.5,1,1.5,2,2.5,3", "-o", s(&svg_path)]);
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let r = render(&svg);
    std::fs::write(repo().join("target/plot-test.png"), r.pixmap.encode_png().unwrap()).unwrap();
    // two columns
    assert_eq!(svg.matches("<g class=\"column\"").count(), 2);
    // ticks: 6 subsequences of 12 frames → 11 in-betweens each, per column
    let ticks: Vec<&str> = svg.lines().filter(|l| l.contains("class=\"frame-tick\"")).collect();
    assert_eq!(ticks.len(), 2 * 6 * 11);
    let mut rows: Vec<(f64, f64)> = Vec::new(); // (column offset, y)
    let mut column = -1.0;
    for l in svg.lines() {
        if l.starts_with("<g class=\"column\"") {
            column += 1.0;
        }
        if l.contains("class=\"frame-tick\"") {
            let y = (attr(l, "y1") + attr(l, "y2")) / 2.0;
            if !rows.contains(&(column, y)) {
                rows.push((column, y));
            }
        }
    }
    assert_eq!(rows.len(), 12);
    for &(col, y) in &rows {
        // count the red runs on the pixel row through the tick centres
        let (x0, x1) = ((col * 640.0) as u32, ((col + 1.0) * 640.0) as u32);
        let mut runs = 0;
        let mut inside = false;
        for x in x0..x1 {
            let (rr, g, b) = pixel(&r, x, y as u32);
            let red = rr > 150 && g < 120 && b < 120;
            if red && !inside {
                runs += 1;
            }
            inside = red;
        }
        assert_eq!(runs, 11, "column {col} row at y={y}");
    }
    // speed panels: a dot per speed value, the model curve per subsequence
    assert_eq!(svg.matches("class=\"model-curve\"").count(), 12);
    assert_eq!(svg.matches("class=\"speed-dot\"").count(), 2 * 6 * 12);
    // path: a dot per sample; the first is dark purple, the last yellow
    let dots: Vec<&str> = svg.lines().filter(|l| l.contains("class=\"frame-dot\"")).collect();
    assert_eq!(dots.len(), 2 * 73);
    let (first, last) = (dots[0], dots[72]);
    let (rf, gf, bf) = pixel(&r, attr(first, "cx") as u32, attr(first, "cy") as u32);
    assert!(bf > rf && bf > gf && gf < 60, "first dot ({rf},{gf},{bf})");
    let (rl, gl, bl) = pixel(&r, attr(last, "cx") as u32, attr(last, "cy") as u32);
    assert!(rl > 200 && gl > 180 && bl < 100, "last dot ({rl},{gl},{bl})");
    assert_eq!(svg.matches("class=\"key-dot\"").count(), 7 + 7);
    // axis labels: in the tree, and drawn (dark pixels inside their boxes) when fonts exist
    let mut t = Vec::new();
    texts(r.tree.root(), &mut t);
    for label in [
        "normalized time t̂",
        "speed δ",
        "F 12.0 A +0.30 ease-out",
        "Spacing chart: a tick per frame between key-frames",
    ] {
        let (_, bbox) = t
            .iter()
            .find(|(s, _)| s.split_whitespace().collect::<Vec<_>>().join(" ") == label)
            .unwrap_or_else(|| panic!("no text '{label}'"));
        if r.fonts {
            let mut dark = 0;
            for y in bbox.top() as u32..bbox.bottom().ceil() as u32 {
                for x in bbox.left() as u32..bbox.right().ceil() as u32 {
                    let (a, b, c) = pixel(&r, x, y);
                    if (a as u32 + b as u32 + c as u32) < 300 {
                        dark += 1;
                    }
                }
            }
            assert!(dark > 20, "label '{label}' is not drawn ({dark} dark pixels)");
        }
    }
}

#[test]
fn plot_needs_a_known_node() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.svg");
    let (code, err) = run_err(&["plot", s(&fixture("two_animations.glb")), "-o", s(&out)]);
    assert_eq!(code, 2);
    assert!(err.contains("--node"), "{err}");
    // a node the file does not animate is the file's property (exit 1), as for --nodes
    let ball = fixture("bouncing_ball.glb");
    let (code, err) = run_err(&["plot", s(&ball), "--node", "Nope", "-o", s(&out)]);
    assert_eq!(code, 1);
    assert!(err.starts_with(&format!("error: {}: --node: no animated translation of node 'Nope'", ball.display())));
    assert!(err.contains("'Ball'"), "{err}");
    assert!(!out.exists());
}
