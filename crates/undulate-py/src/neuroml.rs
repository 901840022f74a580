//! `Model.to_neuroml(dir)` and `Model.from_neuroml(path)`: the same library calls as `undulate
//! export neuroml` and `undulate model import` (docs/neuroml.md), with their one-line errors.

use super::{ModelError, PyModel};
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use undulate_neuroml::{ExportOptions, default_name, export, import_path};

fn neuroml_error(e: undulate_neuroml::NeuromlError) -> PyErr {
    ModelError::new_err(e.to_string())
}

/// Writes `dir/NAME.net.nml`, `dir/undulate_types.xml` and `dir/LEMS_NAME.xml`; returns their
/// paths. `name` defaults to the model file's name (`paper` for the default model), `step` to
/// the output grid spacing.
#[pyfunction]
#[pyo3(signature = (model, dir, name = None, step = None))]
pub(crate) fn _to_neuroml(
    model: PyRef<'_, PyModel>,
    dir: PathBuf,
    name: Option<String>,
    step: Option<f64>,
) -> PyResult<Vec<PathBuf>> {
    let from_file = model.source != super::DEFAULT_SOURCE && !model.text.is_empty();
    let source = if model.sets.is_empty() {
        model.source.clone()
    } else {
        format!("{} with --set {}", model.source, model.sets.join(" --set "))
    };
    let options = ExportOptions {
        name: name.unwrap_or_else(|| default_name(from_file.then(|| Path::new(&model.source)))),
        step,
        source,
    };
    let files = export(&model.model, &options).map_err(neuroml_error)?;
    files.write(&dir).map_err(neuroml_error)
}

/// Reads a network written by `to_neuroml` (or uncoupled `fitzHughNagumo1969Cell`s) as a model.
#[pyfunction]
pub(crate) fn _from_neuroml(path: PathBuf) -> PyResult<PyModel> {
    let model = import_path(&path).map_err(neuroml_error)?;
    PyModel::resolve(model.to_toml(), path.display().to_string(), Vec::new())
}
