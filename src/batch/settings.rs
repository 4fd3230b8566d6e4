//! Options as layers: the command line is the bottom layer, every matching config rule is laid
//! over it in file order. A field left `None` is inherited from the layer below.

use crate::{Error, KeySpec, SpeedModel};
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One layer of options (the command line's flags, or one config rule's options).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Settings {
    pub accel: Option<f64>,
    pub accels: Option<Vec<f64>>,
    pub keys: Option<KeySpec>,
    pub fps: Option<f64>,
    pub on: Option<u32>,
    pub animation: Option<String>,
    /// Coefficient table file (`None`: the built-in table).
    pub model: Option<PathBuf>,
    pub embed: Option<bool>,
    /// `--warp none`: nothing follows an eased translation.
    pub warp_none: Option<bool>,
    /// `--driver NODE`.
    pub driver: Option<String>,
    /// `--space world`.
    pub world: Option<bool>,
    /// Files (rule without `nodes`): not processed at all. Nodes: left as they are.
    pub skip: Option<bool>,
    /// `--path`: which path drives each node.
    pub path: Option<crate::plan::PathChoice>,
}

impl Settings {
    /// `self` with every field that `over` sets replaced by `over`'s.
    pub fn overlay(&self, over: &Settings) -> Settings {
        fn pick<T: Clone>(a: &Option<T>, b: &Option<T>) -> Option<T> {
            b.clone().or_else(|| a.clone())
        }
        Settings {
            accel: pick(&self.accel, &over.accel),
            accels: pick(&self.accels, &over.accels),
            keys: pick(&self.keys, &over.keys),
            fps: pick(&self.fps, &over.fps),
            on: pick(&self.on, &over.on),
            animation: pick(&self.animation, &over.animation),
            model: pick(&self.model, &over.model),
            embed: pick(&self.embed, &over.embed),
            warp_none: pick(&self.warp_none, &over.warp_none),
            driver: pick(&self.driver, &over.driver),
            world: pick(&self.world, &over.world),
            skip: pick(&self.skip, &over.skip),
            path: pick(&self.path, &over.path),
        }
    }

    /// The options of one easing pass with these settings (defaults where unset).
    pub fn pass(&self) -> Pass {
        let d = crate::EaseOptions::default();
        Pass {
            accel: self.accel.unwrap_or(d.accel),
            accels: self.accels.clone(),
            keys: self.keys.clone().unwrap_or(d.keys),
            fps: self.fps.or(d.fps),
            on: self.on.unwrap_or(d.on),
            animation: self.animation.clone(),
            model: self.model.clone(),
            path: self.path.unwrap_or_default(),
            coherence: crate::Coherence::from_flags(
                self.warp_none.unwrap_or(false),
                self.driver.as_deref(),
                self.world.unwrap_or(false),
            ),
        }
    }
}

/// What one `ease_file` call is given, apart from the node selection and the container.
#[derive(Clone, Debug, PartialEq)]
pub struct Pass {
    pub accel: f64,
    pub accels: Option<Vec<f64>>,
    pub keys: KeySpec,
    /// `None`: the input's rate (see [`crate::EaseOptions::fps`]).
    pub fps: Option<f64>,
    pub on: u32,
    pub animation: Option<String>,
    pub model: Option<PathBuf>,
    /// Which path drives each node.
    pub path: crate::plan::PathChoice,
    /// What follows the eased translations (or why the flags that say it do not go together).
    pub coherence: Result<crate::Coherence, String>,
}

/// The canonical form of a pass, hashed into the output's stamp.
#[derive(Serialize)]
pub(crate) struct CanonicalPass<'a> {
    pub nodes: Option<&'a [String]>,
    pub animation: Option<&'a str>,
    pub accel: f64,
    pub accels: Option<&'a [f64]>,
    pub keys: serde_json::Value,
    pub fps: Option<f64>,
    pub on: u32,
    /// sha256 of the coefficient table file, or "built-in".
    pub model: String,
    /// How Δ becomes spacing (the model's default: a batch has no `--spacing`).
    pub spacing: &'static str,
    /// `node`, `none` or `driver:NODE:local|world`.
    pub coherence: String,
    /// `--path` when not `auto` (absent from the stamps of default runs, which stay as they were).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<&'static str>,
}

/// Coefficient tables, loaded once per file path.
#[derive(Clone, Debug, Default)]
pub struct Models {
    tables: HashMap<PathBuf, (SpeedModel, String)>,
}

impl Models {
    /// Loads (once) the table at `path`; usage error when unreadable or malformed.
    pub fn load(&mut self, path: &Path) -> Result<(), Error> {
        if self.tables.contains_key(path) {
            return Ok(());
        }
        let (model, bytes) = SpeedModel::read(path).map_err(Error::Usage)?;
        self.tables.insert(path.to_path_buf(), (model, super::stamp::sha256_hex(&bytes)));
        Ok(())
    }

    /// The table for `path` (`None`: built in) and its identity for the stamp.
    pub fn get(&self, path: Option<&Path>) -> (SpeedModel, String) {
        match path.and_then(|p| self.tables.get(p)) {
            Some((m, h)) => (m.clone(), h.clone()),
            None => (SpeedModel::default(), "built-in".into()),
        }
    }
}

impl Pass {
    /// Checks the options as `ease_file` would (usage errors), before any file is touched.
    pub fn validate(&self, models: &Models) -> Result<(), Error> {
        self.coherence.as_ref().map_err(|e| Error::Usage(e.clone()))?;
        self.ease_options(None, false, models).validate()
    }

    /// The library's options for this pass.
    pub fn ease_options(&self, nodes: Option<Vec<String>>, embed: bool, models: &Models) -> crate::EaseOptions {
        crate::EaseOptions {
            accel: self.accel,
            accels: self.accels.clone(),
            keys: self.keys.clone(),
            fps: self.fps,
            on: self.on,
            selection: crate::plan::Selection { nodes, animation: self.animation.clone(), path: self.path },
            model: models.get(self.model.as_deref()).0,
            embed,
            in_place: false,
            coherence: self.coherence.clone().unwrap_or_default(),
            ..crate::EaseOptions::default()
        }
    }

    pub(crate) fn canonical<'a>(&'a self, nodes: Option<&'a [String]>, models: &Models) -> CanonicalPass<'a> {
        CanonicalPass {
            nodes,
            animation: self.animation.as_deref(),
            accel: self.accel,
            accels: self.accels.as_deref(),
            keys: self.keys.to_json(),
            fps: self.fps,
            on: self.on,
            model: models.get(self.model.as_deref()).1,
            spacing: crate::SpeedModel::default().spacing.as_str(),
            coherence: self.coherence.as_ref().map_or_else(|e| e.clone(), |c| c.describe()),
            path: (self.path != crate::plan::PathChoice::Auto).then(|| self.path.as_str()),
        }
    }
}
