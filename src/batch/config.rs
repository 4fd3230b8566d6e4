//! `--config FILE` (TOML): rules from path and node-name patterns to options.
//!
//! ```toml
//! [[rule]]
//! path = "characters/**"          # glob(s) over the path below its input root
//! accel = 0.2
//!
//! [[rule]]
//! nodes = ["Camera*", "*Cam"]     # glob(s) over node names (digits: also the node index)
//! accel = -0.3
//! fps = 30
//!
//! [[rule]]
//! path = ["raw/**", "*.tmp.glb"]
//! skip = true                     # without `nodes`: the files are left out of the batch
//!
//! [[rule]]
//! path = "mocap/**"
//! driver = "Hips"                 # warp / driver / space: whole files only (no `nodes`)
//! space = "world"
//!
//! [[rule]]
//! nodes = "Door*"
//! drive = "rotation"               # --path: which path drives the node (auto, translation, ...)
//! ```
//!
//! Every rule whose `path` and `nodes` match is laid over the command line's options in file
//! order: a later rule overrides what an earlier one set. Unknown keys are errors.

use super::settings::{Models, Settings};
use crate::gltf::names::NameOrIndex;
use crate::plan::PathChoice;
use crate::{Error, KeySpec};
use globset::{Glob, GlobBuilder, GlobMatcher};
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    #[serde(default)]
    rule: Vec<RuleFile>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum OneOrMany {
    One(String),
    Many(Vec<String>),
}

impl OneOrMany {
    fn into_vec(self) -> Vec<String> {
        match self {
            OneOrMany::One(s) => vec![s],
            OneOrMany::Many(v) => v,
        }
    }
}

#[derive(Deserialize)]
#[serde(untagged)]
enum KeysValue {
    Text(String),
    Times(Vec<f64>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RuleFile {
    path: Option<OneOrMany>,
    nodes: Option<OneOrMany>,
    accel: Option<f64>,
    accels: Option<Vec<f64>>,
    keys: Option<KeysValue>,
    fps: Option<f64>,
    on: Option<u32>,
    animation: Option<NameOrIndex>,
    model: Option<PathBuf>,
    embed: Option<bool>,
    warp: Option<String>,
    driver: Option<NameOrIndex>,
    space: Option<String>,
    skip: Option<bool>,
    /// `--path` (the key `path` is the file glob).
    drive: Option<String>,
}

/// Node-name patterns.
#[derive(Clone, Debug)]
pub struct NodePatterns {
    globs: Vec<(String, GlobMatcher)>,
}

impl NodePatterns {
    /// Compiles glob patterns over node names (`*`, `?`, `[abc]`, `{a,b}`); a pattern of digits
    /// also matches the node with that index.
    pub fn new(patterns: &[String]) -> Result<Self, String> {
        let globs = patterns
            .iter()
            .map(|p| {
                let g = GlobBuilder::new(p).literal_separator(false).backslash_escape(true).build();
                g.map(|g| (p.clone(), g.compile_matcher())).map_err(|e| format!("node pattern '{p}': {e}"))
            })
            .collect::<Result<_, _>>()?;
        Ok(NodePatterns { globs })
    }

    /// Whether node `index` named `name` matches one of the patterns.
    pub fn matches(&self, index: usize, name: Option<&str>) -> bool {
        self.globs.iter().any(|(p, g)| name.is_some_and(|n| g.is_match(n)) || p.parse::<usize>() == Ok(index))
    }
}

/// One rule: where it applies and what it sets.
#[derive(Clone, Debug)]
pub struct Rule {
    paths: Option<Vec<GlobMatcher>>,
    pub nodes: Option<NodePatterns>,
    pub settings: Settings,
}

impl Rule {
    /// Whether the rule applies to the file at `rel` (the path below its input root).
    pub fn matches_path(&self, rel: &str) -> bool {
        self.paths.as_ref().is_none_or(|ps| ps.iter().any(|g| g.is_match(rel)))
    }
}

/// The rules of a config file, in file order.
#[derive(Clone, Debug, Default)]
pub struct Config {
    pub rules: Vec<Rule>,
}

fn path_glob(p: &str) -> Result<GlobMatcher, String> {
    // a pattern without '/' matches the file name at any depth (as in .gitignore)
    let p2 = if p.contains('/') { p.trim_start_matches("./").to_string() } else { format!("**/{p}") };
    GlobBuilder::new(&p2)
        .literal_separator(true)
        .backslash_escape(true)
        .build()
        .map(|g: Glob| g.compile_matcher())
        .map_err(|e| format!("path pattern '{p}': {e}"))
}

impl Config {
    /// Reads and checks a config file; model paths are relative to the file's folder and are
    /// loaded into `models`. Every error is a usage error naming the file.
    pub fn load(path: &Path, models: &mut Models) -> Result<Config, Error> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Usage(format!("{}: cannot read the config: {e}", path.display())))?;
        let base = path.parent().unwrap_or(Path::new(""));
        Config::parse(&text, base, models).map_err(|e| Error::Usage(format!("{}: {e}", path.display())))
    }

    /// Parses config text (see the module documentation).
    pub fn parse(text: &str, base: &Path, models: &mut Models) -> Result<Config, String> {
        let file: ConfigFile = toml::from_str(text).map_err(|e| e.to_string().trim_end().to_string())?;
        let mut rules = Vec::new();
        for (i, r) in file.rule.into_iter().enumerate() {
            let n = i + 1;
            let paths = r
                .path
                .map(|p| p.into_vec().iter().map(|p| path_glob(p)).collect::<Result<Vec<_>, _>>())
                .transpose()
                .map_err(|e| format!("rule {n}: {e}"))?;
            let nodes =
                r.nodes.map(|p| NodePatterns::new(&p.into_vec())).transpose().map_err(|e| format!("rule {n}: {e}"))?;
            for (key, set) in [
                ("embed", r.embed.is_some()),
                ("warp", r.warp.is_some()),
                ("driver", r.driver.is_some()),
                ("space", r.space.is_some()),
            ] {
                if nodes.is_some() && set {
                    return Err(format!(
                        "rule {n}: `{key}` concerns whole files: it cannot be set in a rule with `nodes`"
                    ));
                }
            }
            let warp_none = match r.warp.as_deref() {
                None => None,
                Some("node") => Some(false),
                Some("none") => Some(true),
                Some(w) => return Err(format!("rule {n}: warp = \"{w}\": expected \"node\" or \"none\"")),
            };
            let world = match r.space.as_deref() {
                None => None,
                Some("local") => Some(false),
                Some("world") => Some(true),
                Some(w) => return Err(format!("rule {n}: space = \"{w}\": expected \"local\" or \"world\"")),
            };
            let keys = match r.keys {
                None => None,
                Some(KeysValue::Text(t)) => Some(KeySpec::parse(&t).map_err(|e| format!("rule {n}: {e}"))?),
                Some(KeysValue::Times(t)) => {
                    let text: Vec<String> = t.iter().map(|x| x.to_string()).collect();
                    Some(KeySpec::parse(&text.join(",")).map_err(|e| format!("rule {n}: {e}"))?)
                }
            };
            let path =
                r.drive.map(|d| PathChoice::parse(&d)).transpose().map_err(|e| format!("rule {n}: drive: {e}"))?;
            let model = r.model.map(|m| base.join(m));
            if let Some(m) = &model {
                models.load(m).map_err(|e| format!("rule {n}: {e}"))?;
            }
            let settings = Settings {
                accel: r.accel,
                accels: r.accels,
                keys,
                fps: r.fps,
                on: r.on,
                animation: r.animation.map(NameOrIndex::into_key),
                model,
                embed: r.embed,
                warp_none,
                driver: r.driver.map(NameOrIndex::into_key),
                world,
                skip: r.skip,
                path,
            };
            rules.push(Rule { paths, nodes, settings });
        }
        Ok(Config { rules })
    }

    /// The settings of a whole file: `base` with every matching rule without `nodes` laid over it.
    pub fn file_settings(&self, base: &Settings, rel: &str) -> Settings {
        self.rules
            .iter()
            .filter(|r| r.nodes.is_none() && r.matches_path(rel))
            .fold(base.clone(), |s, r| s.overlay(&r.settings))
    }

    /// The settings of one node: `base` with every rule matching the file and the node laid over it.
    pub fn node_settings(&self, base: &Settings, rel: &str, index: usize, name: Option<&str>) -> Settings {
        self.rules
            .iter()
            .filter(|r| r.matches_path(rel) && r.nodes.as_ref().is_none_or(|n| n.matches(index, name)))
            .fold(base.clone(), |s, r| s.overlay(&r.settings))
    }

    /// Whether any rule with `nodes` applies to the file.
    pub fn has_node_rules_for(&self, rel: &str) -> bool {
        self.rules.iter().any(|r| r.nodes.is_some() && r.matches_path(rel))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Config, String> {
        Config::parse(text, Path::new(""), &mut Models::default())
    }

    #[test]
    fn rules_cascade_in_file_order() {
        let c = parse(
            r#"
            [[rule]]
            accel = 0.1
            fps = 30
            [[rule]]
            path = "characters/**"
            accel = 0.2
            keys = [0, 0.5]
            [[rule]]
            nodes = ["Cam*", "7"]
            accel = -0.3
            "#,
        )
        .unwrap();
        let base = Settings { accel: Some(0.0), fps: Some(24.0), ..Settings::default() };
        let f = c.file_settings(&base, "characters/a/hero.glb");
        assert_eq!((f.accel, f.fps), (Some(0.2), Some(30.0)));
        assert_eq!(f.keys, Some(KeySpec::Times(vec![0.0, 0.5])));
        assert_eq!(c.file_settings(&base, "props/box.glb").accel, Some(0.1));
        assert_eq!(c.node_settings(&base, "props/box.glb", 0, Some("Camera")).accel, Some(-0.3));
        assert_eq!(c.node_settings(&base, "props/box.glb", 7, Some("Lid")).accel, Some(-0.3));
        assert_eq!(c.node_settings(&base, "props/box.glb", 6, Some("Lid")).accel, Some(0.1));
        assert!(c.has_node_rules_for("x.glb"));
    }

    #[test]
    fn path_patterns_without_slash_match_at_any_depth() {
        let c = parse("[[rule]]\npath = \"*.gltf\"\nskip = true\n[[rule]]\npath = \"top/*.glb\"\naccel = 0.3").unwrap();
        let base = Settings::default();
        assert_eq!(c.file_settings(&base, "a/b/c.gltf").skip, Some(true));
        assert_eq!(c.file_settings(&base, "c.glb").skip, None);
        assert_eq!(c.file_settings(&base, "top/c.glb").accel, Some(0.3));
        assert_eq!(c.file_settings(&base, "top/sub/c.glb").accel, None, "* does not cross /");
    }

    #[test]
    fn unknown_keys_and_bad_values_are_errors() {
        let e = parse("[[rule]]\nacel = 0.2").unwrap_err();
        assert!(e.contains("unknown field") && e.contains("acel"), "{e}");
        let e = parse("[defaults]\naccel = 0.2").unwrap_err();
        assert!(e.contains("unknown field") && e.contains("defaults"), "{e}");
        assert!(parse("[[rule]]\nkeys = \"x,y\"").unwrap_err().contains("rule 1"));
        assert!(parse("[[rule]]\nnodes = \"A\"\nembed = true").unwrap_err().contains("embed"));
        assert!(parse("[[rule]]\npath = \"[\"").unwrap_err().contains("path pattern"));
        assert!(parse("[[rule]]\nmodel = \"/nonexistent/m.json\"").unwrap_err().contains("cannot read"));
    }

    #[test]
    fn drive_sets_the_path() {
        let mut models = Models::default();
        let c =
            Config::parse("[[rule]]\nnodes = \"Door*\"\ndrive = \"rotation\"", Path::new("."), &mut models).unwrap();
        let base = Settings::default();
        let s = c.node_settings(&base, "a.glb", 0, Some("Door.001"));
        assert_eq!(s.path, Some(PathChoice::Rotation));
        assert_eq!(c.node_settings(&base, "a.glb", 1, Some("Wall")).path, None);
        let err = Config::parse("[[rule]]\ndrive = \"spin\"", Path::new("."), &mut models).unwrap_err();
        assert!(err.contains("rule 1") && err.contains("spin"), "{err}");
    }
}
