//! A clone of the repository must be all a user needs: no source, test, script, add-on file or
//! document may name a place outside it (the development machines happen to have a `../shared`
//! folder beside the repository; users do not).

mod common;

use common::repo;
use std::path::{Path, PathBuf};

/// Text that names a place outside the repository.
const OUTSIDE: &[&str] = &["../shared", "shared/corpus", "shared/model", "/work/"];

/// The folders and files a user gets and runs (the corpus's SOURCES.md names upstream paths).
const CHECKED: &[&str] = &["src", "tests", "scripts", "addon", "docs", "benches", "examples", ".ci", "README.md"];

fn text_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name();
        let skip = ["node_modules", "__pycache__", "corpus"].iter().any(|s| name == *s);
        if p.is_dir() && !skip {
            text_files(&p, out);
        } else if p.is_file() && std::fs::read_to_string(&p).is_ok() {
            out.push(p);
        }
    }
}

#[test]
fn nothing_names_a_path_outside_the_repository() {
    let root = repo();
    let mut files = Vec::new();
    for c in CHECKED {
        let p = root.join(c);
        if p.is_file() {
            files.push(p);
        } else {
            text_files(&p, &mut files);
        }
    }
    assert!(files.len() > 50, "only {} files found under {}", files.len(), root.display());
    let this = root.join("tests/self_contained.rs");
    let mut found = Vec::new();
    for f in files.iter().filter(|f| **f != this) {
        let text = std::fs::read_to_string(f).unwrap();
        for (i, line) in text.lines().enumerate() {
            if let Some(bad) = OUTSIDE.iter().find(|o| line.contains(**o)) {
                found.push(format!("{}:{}: names {bad}", f.strip_prefix(&root).unwrap().display(), i + 1));
            }
        }
    }
    assert!(found.is_empty(), "paths outside the repository:\n{}", found.join("\n"));
}

#[test]
fn the_corpus_and_the_model_specification_are_in_the_repository() {
    let corpus = repo().join("tests/corpus");
    let files: Vec<_> = std::fs::read_dir(&corpus)
        .unwrap()
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "glb" || x == "gltf"))
        .collect();
    assert_eq!(files.len(), 28, "the corpus's 28 glTF files");
    let sources = std::fs::read_to_string(corpus.join("SOURCES.md")).unwrap();
    for f in &files {
        let name = f.file_name().into_string().unwrap();
        assert!(sources.contains(&format!("**{name}**")), "{name} has no origin and license in SOURCES.md");
    }
    let model = std::fs::read_to_string(repo().join("docs/MODEL.md")).unwrap();
    for must in ["Eq. 1", "Eq. 2", "Eq. 3", "Eq. 4", "-0.682386, 0.693564", "11.23", "0.203725"] {
        assert!(model.contains(must), "docs/MODEL.md does not state {must}");
    }
}
