//! The tool over every file of `tests/corpus` (real animated assets): a valid input gives an
//! output with zero validator errors; an invalid input either processes without adding errors
//! or fails with one clear line; nothing panics. Writes the table to target/corpus-table.md.

mod common;
use common::*;
use std::fmt::Write;

#[test]
fn every_corpus_file_processes_validly_or_fails_cleanly() {
    let corpus = corpus_dir();
    let mut inputs: Vec<_> = std::fs::read_dir(&corpus)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("glb" | "gltf")))
        .collect();
    inputs.sort();
    assert!(inputs.len() >= 20, "corpus has {} files", inputs.len());
    let dir = tempfile::tempdir().unwrap();
    let mut outputs = Vec::new();
    let mut rows = Vec::new();
    for input in &inputs {
        let name = input.file_name().unwrap().to_string_lossy().into_owned();
        let out = dir.path().join(&name);
        let o = run(&[
            input.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--accel".as_ref(),
            "0.2".as_ref(),
            "--json".as_ref(),
            "-q".as_ref(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(!err.contains("panicked"), "{name}: panic: {err}");
        match o.status.code() {
            Some(0) => {
                let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
                let retimed =
                    report["channels"].as_array().unwrap().iter().filter(|c| c["status"] == "retimed").count();
                for c in report["channels"].as_array().unwrap().iter().filter(|c| c["status"] == "retimed") {
                    let t: Vec<f64> = c["times"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
                    assert!(t.windows(2).all(|w| w[1] > w[0]), "{name}: times increase");
                    for s in c["subsequences"].as_array().unwrap() {
                        assert!(t.contains(&s["start"].as_f64().unwrap()) && t.contains(&s["end"].as_f64().unwrap()));
                    }
                }
                outputs.push(out);
                rows.push((name, input.clone(), Some(retimed), String::new()));
            }
            Some(1) => {
                assert_eq!(err.lines().count(), 1, "{name}: one line: {err}");
                assert!(err.contains(&name), "{name}: the message names the file: {err}");
                assert!(!out.exists(), "{name}: no output on failure");
                rows.push((name, input.clone(), None, err.trim().to_string()));
            }
            other => panic!("{name}: exit code {other:?}: {err}"),
        }
    }
    let before = validate(&inputs);
    let after = validate(&outputs);
    let mut table =
        String::from("| file | result | retimed channels | validator errors before | after |\n|---|---|---|---|---|\n");
    let mut ai = after.iter();
    for ((name, _, retimed, err), b) in rows.iter().zip(&before) {
        match retimed {
            Some(n) => {
                let a = ai.next().unwrap();
                if b.errors == 0 {
                    assert_eq!(a.errors, 0, "{name}: valid input, output has errors: {:?}", a.messages);
                } else {
                    assert!(
                        a.errors <= b.errors,
                        "{name}: errors went from {} to {}: {:?}",
                        b.errors,
                        a.errors,
                        a.messages
                    );
                }
                let _ = writeln!(table, "| {name} | ok | {n} | {} | {} |", b.errors, a.errors);
            }
            None => {
                let _ = writeln!(table, "| {name} | refused: {err} | - | {} | - |", b.errors);
            }
        }
    }
    let path = repo().join("target/corpus-table.md");
    std::fs::write(&path, &table).unwrap();
    eprintln!("{table}");
}
