//! The fuzz driver (issue 17), stable Rust: mutated seeds through the targets of
//! `tests/fuzz/harness.rs`, in process, each case bounded in time and memory; or mutated seeds
//! through the binary as a process (`cli`).
//!
//! ```text
//! cargo run --release --example fuzz -- [TARGET|all] [--seconds S | --runs N] [--seed N]
//!     [--findings DIR] [--case-seconds S] [--case-mib M]
//! cargo run --release --example fuzz -- cli --bin target/release/ease-gltf --files N [--seed N]
//! ```
//!
//! In process, a panic is a crash (its case is saved and the run goes on); a case that runs
//! longer than `--case-seconds` of CPU time, or waits ten times that (a hang), or makes the live heap exceed `--case-mib` (a huge
//! allocation) is saved by the watchdog or the allocator, which then end the process with exit
//! code 3. The counting allocator wraps the system's; the dump writes with `libc` calls only
//! (no allocation inside the allocator). Exit code 0: no crash, hang or huge allocation.
//!
//! As a process (`cli`), a case passes when the exit code is 0, 1 or 2, stderr holds no panic,
//! a failure leaves the output folder empty (no partial output, no temporary file), a success
//! leaves its output, and the input (and the images beside it) are unchanged.

#[path = "../tests/fuzz/harness.rs"]
mod harness;

use harness::{Rng, Scratch, Seed, Target, TARGETS};
use std::alloc::{GlobalAlloc, Layout, System};
use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicPtr, AtomicU64, AtomicUsize, Ordering::Relaxed};
use std::time::{Duration, Instant};

/// Live heap bytes, the bound on them, and the case being run (for the dump).
static LIVE: AtomicUsize = AtomicUsize::new(0);
static CAP: AtomicUsize = AtomicUsize::new(usize::MAX);
static CASE_PTR: AtomicPtr<u8> = AtomicPtr::new(std::ptr::null_mut());
static CASE_LEN: AtomicUsize = AtomicUsize::new(0);
/// Milliseconds since `EPOCH` when the current case started (0: none running).
static CASE_START: AtomicU64 = AtomicU64::new(0);
/// The process's CPU time (ms) when the current case started.
static CASE_CPU_START: AtomicU64 = AtomicU64::new(0);

/// CPU milliseconds this process has used (all threads; the watchdog's own are negligible).
fn cpu_ms() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid pointer to a timespec; CLOCK_PROCESS_CPUTIME_ID is always supported on Linux
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    ts.tv_sec as u64 * 1000 + ts.tv_nsec as u64 / 1_000_000
}
static DUMP_OOM: AtomicPtr<libc::c_char> = AtomicPtr::new(std::ptr::null_mut());
static DUMP_HANG: AtomicPtr<libc::c_char> = AtomicPtr::new(std::ptr::null_mut());

struct Capped;

unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        grow(l.size());
        System.alloc(l)
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        grow(l.size());
        System.alloc_zeroed(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size(), Relaxed);
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        if new > l.size() {
            grow(new - l.size());
        } else {
            LIVE.fetch_sub(l.size() - new, Relaxed);
        }
        System.realloc(p, l, new)
    }
}

#[global_allocator]
static ALLOC: Capped = Capped;

fn grow(n: usize) {
    let live = LIVE.fetch_add(n, Relaxed).saturating_add(n);
    if live > CAP.load(Relaxed) {
        dump_and_exit(&DUMP_OOM, b"fuzz: a case made the live heap exceed --case-mib (saved as oom-case)\n");
    }
}

/// Saves the running case to the file at `path` and ends the process; allocates nothing.
fn dump_and_exit(path: &AtomicPtr<libc::c_char>, msg: &[u8]) -> ! {
    unsafe {
        let p = path.load(Relaxed);
        if !p.is_null() {
            let fd = libc::open(p, libc::O_CREAT | libc::O_WRONLY | libc::O_TRUNC, 0o644);
            if fd >= 0 {
                let (ptr, len) = (CASE_PTR.load(Relaxed), CASE_LEN.load(Relaxed));
                if !ptr.is_null() {
                    libc::write(fd, ptr as *const libc::c_void, len);
                }
                libc::close(fd);
            }
        }
        libc::write(2, msg.as_ptr() as *const libc::c_void, msg.len());
        libc::_exit(3);
    }
}

struct Args {
    targets: Vec<Target>,
    cli: bool,
    seconds: Option<f64>,
    runs: Option<u64>,
    seed: u64,
    findings: PathBuf,
    case_seconds: u64,
    case_mib: usize,
    bin: PathBuf,
    files: u64,
}

fn parse_args() -> Args {
    let mut a = Args {
        targets: TARGETS.to_vec(),
        cli: false,
        seconds: None,
        runs: None,
        seed: 1,
        findings: harness::repo().join("target/fuzz-findings"),
        case_seconds: 10,
        case_mib: 1024,
        bin: harness::repo().join("target/release/ease-gltf"),
        files: 1000,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut val = || it.next().unwrap_or_else(|| usage(&format!("{arg} needs a value")));
        match arg.as_str() {
            "all" => a.targets = TARGETS.to_vec(),
            "cli" => a.cli = true,
            "--seconds" => a.seconds = Some(val().parse().unwrap_or_else(|_| usage("--seconds"))),
            "--runs" => a.runs = Some(val().parse().unwrap_or_else(|_| usage("--runs"))),
            "--seed" => a.seed = val().parse().unwrap_or_else(|_| usage("--seed")),
            "--findings" => a.findings = PathBuf::from(val()),
            "--case-seconds" => a.case_seconds = val().parse().unwrap_or_else(|_| usage("--case-seconds")),
            "--case-mib" => a.case_mib = val().parse().unwrap_or_else(|_| usage("--case-mib")),
            "--bin" => a.bin = PathBuf::from(val()),
            "--files" => a.files = val().parse().unwrap_or_else(|_| usage("--files")),
            t => match Target::parse(t) {
                Some(t) => a.targets = vec![t],
                None => usage(&format!("unknown argument '{t}'")),
            },
        }
    }
    a
}

fn usage(msg: &str) -> ! {
    eprintln!("fuzz: {msg}\nusage: fuzz [glb|json|accessor|uri|pipeline|all] [--seconds S|--runs N] [--seed N] [--findings DIR] [--case-seconds S] [--case-mib M]\n       fuzz cli [--bin PATH] [--files N] [--seed N] [--findings DIR]");
    std::process::exit(2);
}

fn main() {
    let args = parse_args();
    std::fs::create_dir_all(&args.findings).expect("findings folder");
    let seeds = harness::load_seeds(&harness::seed_dirs());
    assert!(!seeds.is_empty(), "no seeds");
    if args.cli {
        std::process::exit(run_cli(&args, &seeds));
    }
    // One rayon thread: a case's time is its own, and the machine is shared.
    let _ = rayon::ThreadPoolBuilder::new().num_threads(1).build_global();
    std::panic::set_hook(Box::new(|_| {})); // a crash is reported once, below
    let leak = |name: &str| CString::new(args.findings.join(name).to_string_lossy().into_owned()).unwrap().into_raw();
    DUMP_OOM.store(leak("oom-case"), Relaxed);
    DUMP_HANG.store(leak("hang-case"), Relaxed);
    let epoch = Instant::now();
    let case_ms = args.case_seconds * 1000;
    // A hang is a case that uses more than --case-seconds of CPU, or that waits (blocked on a
    // read, say) ten times that long: CPU time, because on a busy machine a niced run's wall
    // time says more about the other processes than about the case (a 0.13 s case once took
    // over 10 s of wall time at a load average of 13 on 2 cores).
    std::thread::spawn(move || loop {
        std::thread::sleep(Duration::from_millis(100));
        let start = CASE_START.load(Relaxed);
        let cpu = cpu_ms().saturating_sub(CASE_CPU_START.load(Relaxed));
        if start != 0 && (cpu > case_ms || (epoch.elapsed().as_millis() as u64).saturating_sub(start) > 10 * case_ms) {
            dump_and_exit(&DUMP_HANG, b"fuzz: a case ran longer than --case-seconds (saved as hang-case)\n");
        }
    });
    let mut rng = Rng(args.seed);
    let mut scratch = Scratch::new();
    let mut execs = vec![0u64; args.targets.len()];
    let mut crashes = 0u64;
    let deadline = args.seconds.map(|s| epoch + Duration::from_secs_f64(s));
    let mut last_status = Instant::now();
    let total = |e: &[u64]| e.iter().sum::<u64>();
    loop {
        if deadline.is_some_and(|d| Instant::now() >= d) || args.runs.is_some_and(|n| total(&execs) >= n) {
            break;
        }
        let ti = (total(&execs) % args.targets.len() as u64) as usize;
        let target = args.targets[ti];
        let seed: &Seed = rng.pick(&seeds);
        let case = if target == Target::Uri && rng.chance(80) {
            harness::mutate_uri(&mut rng).into_bytes()
        } else {
            harness::mutate(&mut rng, seed, target)
        };
        let case_rng = rng.next();
        CASE_PTR.store(case.as_ptr() as *mut u8, Relaxed);
        CASE_LEN.store(case.len(), Relaxed);
        // the bound counts the case's own allocations: what is live before it is free
        CAP.store(LIVE.load(Relaxed).saturating_add(args.case_mib << 20), Relaxed);
        CASE_CPU_START.store(cpu_ms(), Relaxed);
        CASE_START.store((epoch.elapsed().as_millis() as u64).max(1), Relaxed);
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            harness::run_case(target, &case, &seed.dir, &mut scratch, &mut Rng(case_rng))
        }));
        CASE_START.store(0, Relaxed);
        CAP.store(usize::MAX, Relaxed);
        CASE_PTR.store(std::ptr::null_mut(), Relaxed);
        execs[ti] += 1;
        if let Err(e) = result {
            crashes += 1;
            let msg = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            let file = args.findings.join(format!("crash-{}-{}-{}", target.name(), args.seed, total(&execs)));
            std::fs::write(&file, &case).unwrap();
            eprintln!("fuzz: crash in {} (seed {}): {msg}\n  saved as {}", target.name(), seed.name, file.display());
        }
        if last_status.elapsed() > Duration::from_secs(30) {
            last_status = Instant::now();
            eprintln!("fuzz: {:.0} s, {} executions, {crashes} crashes", epoch.elapsed().as_secs_f64(), total(&execs));
        }
    }
    for (t, n) in args.targets.iter().zip(&execs) {
        println!("{:<9} {n} executions", t.name());
    }
    println!(
        "total     {} executions in {:.1} s, {crashes} crashes, 0 hangs, 0 huge allocations (seed {})",
        total(&execs),
        epoch.elapsed().as_secs_f64(),
        args.seed
    );
    std::process::exit(if crashes > 0 { 1 } else { 0 });
}

/// Option sets of the process run.
const CLI_OPTIONS: &[&[&str]] = &[
    &[],
    &["--accel", "0.3"],
    &["--accel", "-0.5", "--keys", "input"],
    &["--keys", "0,0.5,1"],
    &["--fps", "30", "--on", "2"],
    &["--warp", "none"],
    &["--driver", "0"],
    &["--driver", "0", "--space", "world"],
    &["--spacing", "literal", "--json"],
    &["--embed"],
];

/// The mutated seeds through the binary as a process; returns the exit code of the run.
fn run_cli(args: &Args, seeds: &[Seed]) -> i32 {
    let mut rng = Rng(args.seed);
    let work = tempfile::tempdir().unwrap();
    let (mut codes, mut failures, mut hangs) = ([0u64; 3], 0u64, 0u64);
    let start = Instant::now();
    for i in 0..args.files {
        let seed = rng.pick(seeds);
        let target = *rng.pick(&[Target::Pipeline, Target::Pipeline, Target::Accessor, Target::Json, Target::Glb]);
        let bytes = harness::mutate(&mut rng, seed, target);
        let case = work.path().join(format!("case{}", i % 8));
        let _ = std::fs::remove_dir_all(&case);
        std::fs::create_dir_all(case.join("out")).unwrap();
        let ext = if bytes.starts_with(b"glTF") { "glb" } else { "gltf" };
        let input = case.join(format!("in.{ext}"));
        std::fs::write(&input, &bytes).unwrap();
        for (u, p) in &seed.sidecars {
            let to = case.join(ease_gltf::gltf::uri::percent_decode(u));
            if to.starts_with(&case) && to.parent().is_some_and(|d| std::fs::create_dir_all(d).is_ok()) {
                let _ = std::fs::copy(p, to);
            }
        }
        let before = snapshot(&case);
        let out = case.join("out").join(if rng.chance(30) { "o.gltf" } else { "o.glb" });
        let opts = *rng.pick(CLI_OPTIONS);
        let (code, stderr) = run_one(&args.bin, &input, &out, opts);
        let mut wrong = Vec::new();
        match code {
            None => {
                hangs += 1;
                wrong.push("no exit within 60 s (killed)".to_string());
            }
            Some(c @ 0..=2) => codes[c as usize] += 1,
            Some(c) => wrong.push(format!("exit code {c}")),
        }
        if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
            wrong.push("panic text on stderr".into());
        }
        let left = std::fs::read_dir(case.join("out")).map(|d| d.count()).unwrap_or(0);
        if code.is_some_and(|c| c != 0) && left != 0 {
            wrong.push(format!("{left} file(s) left in the output folder after a failure"));
        }
        if code == Some(0) && !out.exists() {
            wrong.push("exit 0 without an output".into());
        }
        if code.is_some_and(|c| c != 0) && !stderr.starts_with("error: ") {
            wrong.push("stderr does not start with 'error: '".into());
        }
        if snapshot(&case) != before {
            wrong.push("the input or a file beside it changed".into());
        }
        if !wrong.is_empty() {
            failures += 1;
            let file = args.findings.join(format!("cli-{}-{i}.{ext}", args.seed));
            std::fs::write(&file, &bytes).unwrap();
            eprintln!(
                "fuzz cli: case {i} (seed {}, options {opts:?}): {}\n  stderr: {}\n  saved as {}",
                seed.name,
                wrong.join("; "),
                stderr.lines().next().unwrap_or(""),
                file.display()
            );
        }
    }
    println!(
        "cli: {} files in {:.0} s: exit 0: {}, exit 1: {}, exit 2: {}; {failures} failed checks, {hangs} hangs (seed {})",
        args.files,
        start.elapsed().as_secs_f64(),
        codes[0],
        codes[1],
        codes[2],
        args.seed
    );
    i32::from(failures > 0)
}

/// Every file under `dir` but `out/`, with its bytes.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut v: Vec<(PathBuf, Vec<u8>)> = walk(dir)
        .into_iter()
        .filter(|p| !p.starts_with(dir.join("out")))
        .map(|p| {
            let b = std::fs::read(&p).unwrap_or_default();
            (p, b)
        })
        .collect();
    v.sort();
    v
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// Runs the binary on one case with a 60 s bound; (exit code, None if killed; stderr).
fn run_one(bin: &Path, input: &Path, out: &Path, opts: &[&str]) -> (Option<i32>, String) {
    use std::process::{Command, Stdio};
    let err_file = input.with_file_name("stderr.txt.tmp");
    let mut child = Command::new(bin)
        .arg(input)
        .arg("-o")
        .arg(out)
        .arg("-q")
        .args(opts)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err_file).unwrap())
        .spawn()
        .expect("run the binary");
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let stderr = std::fs::read_to_string(&err_file).unwrap_or_default();
    let _ = std::fs::remove_file(&err_file);
    (status.and_then(|s| s.code()).or(status.map(|_| -1)), stderr)
}
