//! `facedyn._facedyn`: the core's `Study` for Python — the same type, the same options (as JSON, so
//! that the core names a bad field itself) and the same report as `facedyn invert --json`. Arrays
//! leave as little-endian f64 bytes with their shape; `facedyn/__init__.py` turns them into NumPy
//! arrays without a copy of each number through Python.

use facedyn_core::inversion::track::InversionOptions;
use facedyn_core::io::{csv::CsvOptions, Format};
use facedyn_core::preprocess::PrepareOptions;
use facedyn_core::study::{CalibrateOptions, NodeChoice};
use facedyn_core::{ModelConfig, MuscleSet};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

pyo3::create_exception!(
    _facedyn,
    FacedynError,
    PyValueError,
    "A refusal of facedyn's core: a malformed file, an impossible option, a diverging inversion. The \
     message says what and where."
);

fn err(e: impl std::fmt::Display) -> PyErr {
    FacedynError::new_err(e.to_string())
}

fn bytes<'py>(py: Python<'py>, values: impl Iterator<Item = f64>) -> Bound<'py, PyBytes> {
    let raw: Vec<u8> = values.flat_map(f64::to_le_bytes).collect();
    PyBytes::new(py, &raw)
}

/// Whether a long run goes on after asking the user's `progress` callback with `args`: Ctrl-C, the
/// callback's exception (kept in `raised`, raised once the run has stopped) or its `False` end the run;
/// any other answer (`None` included) goes on.
fn ask<'py>(
    py: Python<'py>,
    progress: Option<&Bound<'py, PyAny>>,
    args: impl pyo3::call::PyCallArgs<'py>,
    raised: &mut Option<PyErr>,
) -> bool {
    let asked = py.check_signals().and_then(|_| match progress {
        Some(cb) => cb.call1(args).map(|r| r.extract::<bool>().unwrap_or(true)),
        None => Ok(true),
    });
    asked.unwrap_or_else(|e| {
        *raised = Some(e);
        false
    })
}

/// One recording, its preparation and its inversion on one face (the core's `Study`).
#[pyclass(unsendable, module = "facedyn._facedyn")]
pub struct Study {
    inner: facedyn_core::Study,
    /// The preparation's options as given (for the stimulus link's manipulations).
    prepared_with: Option<PrepareOptions>,
    /// The file read, and the inversion's wall time (for the report).
    file: Option<String>,
    seconds: Option<f64>,
}

#[pymethods]
impl Study {
    /// A study on the default face, or on the model config `config_json` (`{"version": 1}` is the
    /// default face), with the muscle set `muscles` (`face`, `paper`, `face-bilateral`) if given.
    #[new]
    #[pyo3(signature = (config_json=None, muscles=None))]
    fn new(config_json: Option<&str>, muscles: Option<&str>) -> PyResult<Self> {
        let mut cfg = match config_json {
            Some(t) => ModelConfig::from_json(t).map_err(|e| err(format!("config: {e}")))?,
            None => ModelConfig::default(),
        };
        if let Some(m) = muscles {
            cfg.set_muscles(MuscleSet::parse(m).map_err(|e| err(format!("muscles: {e}")))?);
        }
        let inner = facedyn_core::Study::new(&cfg).map_err(err)?;
        Ok(Study { inner, prepared_with: None, file: None, seconds: None })
    }

    /// Reads a marker file's `data` (`format`: auto, c3d, trc, ndi, ndi-float, csv; `rate_hz` for a
    /// CSV without times); returns its summary as JSON (names, rate_hz, frames, units, warnings).
    #[pyo3(signature = (data, name, format="auto", rate_hz=None))]
    fn import_bytes(&mut self, data: &[u8], name: &str, format: &str, rate_hz: Option<f64>) -> PyResult<String> {
        let format = Format::parse(format).map_err(err)?;
        let csv = CsvOptions { rate_hz, units: None };
        let (f, t) = self.inner.import(data, format, &csv).map_err(|e| err(format!("{name}: {e}")))?;
        let summary = serde_json::json!({
            "format": format!("{f:?}"), "names": t.names, "rate_hz": t.rate_hz, "frames": t.frames(),
            "units": format!("{:?}", t.units).to_lowercase(), "warnings": t.warnings,
            "not_markers": t.not_markers.iter().map(|n| &n.name).collect::<Vec<_>>(),
        });
        self.file = Some(name.to_string());
        (self.prepared_with, self.seconds) = (None, None);
        Ok(summary.to_string())
    }

    /// Keeps the take's last `fraction` of frames (after a 1-s gap) out of every fit; `None` for none.
    #[pyo3(signature = (fraction=None))]
    fn set_test_split(&mut self, fraction: Option<f64>) -> PyResult<()> {
        let o = fraction.map(facedyn_core::evaluation::SplitOptions::with_fraction);
        self.inner.set_split(o).map_err(|e| err(format!("test_split: {e}")))
    }

    /// Applies a talker's profile (the JSON of `facedyn calibrate --out`), or none.
    #[pyo3(signature = (profile_json=None))]
    fn set_profile_json(&mut self, profile_json: Option<&str>) -> PyResult<()> {
        let p = match profile_json {
            Some(t) => Some(facedyn_core::calibrate::Profile::from_json(t).map_err(|e| err(format!("profile: {e}")))?),
            None => None,
        };
        self.inner.set_profile(p).map_err(|e| err(format!("profile: {e}")))
    }

    /// Prepares the recording with the options `options_json` (`PrepareOptions`' fields; `{}` = the
    /// defaults, what `facedyn invert FILE` does); returns what the preparation chose, as JSON.
    fn prepare(&mut self, options_json: &str) -> PyResult<String> {
        let o = PrepareOptions::from_json(options_json).map_err(err)?;
        let file = self.file.clone().unwrap_or_default();
        let p = self.inner.prepare(&o).map_err(|e| err(format!("{file}: {e}")))?;
        let out = serde_json::to_string(p).map_err(err)?;
        (self.prepared_with, self.seconds) = (Some(o), None);
        Ok(out)
    }

    /// Inverts every frame with the options `options_json` (`InversionOptions`' fields; `{}` = the
    /// CLI's defaults). `progress(done, total)` is called every `every` frames; returning `False`
    /// stops the inversion there (the frames solved are kept). Returns why it stopped early, if it did.
    #[pyo3(signature = (options_json, progress=None, every=10))]
    fn invert(
        &mut self,
        py: Python<'_>,
        options_json: &str,
        progress: Option<Bound<'_, PyAny>>,
        every: usize,
    ) -> PyResult<Option<String>> {
        let opt = InversionOptions::from_json(options_json).map_err(err)?;
        self.inner.start_inversion(&opt).map_err(err)?;
        let total = self.inner.frames();
        let every = every.max(1);
        let mut raised: Option<PyErr> = None;
        let t0 = std::time::Instant::now();
        let stop = self
            .inner
            .run(&mut |rep| {
                let done = rep.frame + 1;
                if done % every != 0 && done != total {
                    return true;
                }
                ask(py, progress.as_ref(), (done, total), &mut raised)
            })
            .map_err(err)?;
        self.seconds = Some(t0.elapsed().as_secs_f64());
        if let Some(e) = raised {
            return Err(e);
        }
        Ok(stop.map(|s| format!("{s:?}")))
    }

    /// Fits a talker's profile (strength gains, then the corrective) to the prepared recording's
    /// training part with the inversion options `options_json` and the calibration's
    /// `calibrate_json` (`CalibrateOptions`' fields: `gain_rounds`, `corrective`); `progress(stage,
    /// fraction)` after each stage, `False` cancels. Returns `{"profile", "rounds", "frames"}` as JSON;
    /// the study keeps the profile applied (on an error or a cancel, the one it had).
    #[pyo3(signature = (options_json, calibrate_json, progress=None))]
    fn calibrate(
        &mut self,
        py: Python<'_>,
        options_json: &str,
        calibrate_json: &str,
        progress: Option<Bound<'_, PyAny>>,
    ) -> PyResult<String> {
        let opt = InversionOptions::from_json(options_json).map_err(err)?;
        let co = CalibrateOptions::from_json(calibrate_json).map_err(err)?;
        let mut raised: Option<PyErr> = None;
        let mut go = |stage: &str, fraction: f64| ask(py, progress.as_ref(), (stage, fraction), &mut raised);
        let fitted = facedyn_core::study::calibrate(std::slice::from_mut(&mut self.inner), &opt, &co, &mut go);
        self.seconds = None;
        if let Some(e) = raised {
            return Err(e);
        }
        serde_json::to_string(&fitted.map_err(err)?).map_err(err)
    }

    /// The profile applied (JSON), if any.
    fn profile_json(&self) -> Option<String> {
        self.inner.profile().map(|p| p.to_json())
    }

    /// The controls' names (the commands' columns).
    fn control_names(&self) -> Vec<String> {
        self.inner.model().control_names().iter().map(|s| s.to_string()).collect()
    }

    /// The solved commands, frames × controls, as bytes, with their shape.
    fn commands<'py>(&self, py: Python<'py>) -> (Bound<'py, PyBytes>, (usize, usize)) {
        let c = self.inner.commands();
        let nc = self.inner.model().nc();
        (bytes(py, c.iter().flatten().copied()), (c.len(), nc))
    }

    /// The jaw per inverted frame: angle (degrees, positive opens), protrusion and lateral shift (mm).
    fn jaw<'py>(&self, py: Python<'py>) -> (Bound<'py, PyBytes>, (usize, usize)) {
        let n = self.inner.commands().len();
        let jaw = &self.inner.jaw()[..n.min(self.inner.jaw().len())];
        let values = jaw.iter().flat_map(|j| [j.angle.to_degrees(), j.protrusion * 1e3, j.lateral * 1e3]);
        (bytes(py, values), (jaw.len(), 3))
    }

    /// The resynthesised skin nodes (`nodes`: markers, all, or a region), mm in the model's frame, at
    /// the recording's rate or `rate_hz`: (names, rate_hz, bytes, (frames, points, 3)).
    #[pyo3(signature = (nodes="markers", rate_hz=None))]
    fn resynthesised<'py>(
        &self,
        py: Python<'py>,
        nodes: &str,
        rate_hz: Option<f64>,
    ) -> PyResult<(Vec<String>, f64, Bound<'py, PyBytes>, (usize, usize, usize))> {
        let choice = NodeChoice::parse(nodes).map_err(err)?;
        let t = self.inner.resynthesised(&choice, rate_hz).map_err(err)?;
        let shape = (t.frames(), t.markers(), 3);
        Ok((t.names.clone(), t.rate_hz, bytes(py, t.data.iter().copied()), shape))
    }

    /// The report of `facedyn invert --json`, as JSON.
    fn report_json(&self) -> PyResult<String> {
        let r = self.inner.report(self.file.clone(), self.seconds).map_err(err)?;
        serde_json::to_string(&r).map_err(err)
    }

    /// What limits the fit (`facedyn diagnose`): the preparation's own noise, the static reach with
    /// the command bound raised, the model's gain per axis, a linear corrective's share; as JSON.
    /// Needs a test split and every frame inverted.
    fn diagnose_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.diagnose().map_err(err)?).map_err(err)
    }

    /// The stimulus link that replays the inversion in the page (the fragment after `#`), or `None`
    /// when the model's muscles are not a set links know.
    fn stimulus_link(&self) -> PyResult<Option<String>> {
        let o = self.prepared_with.clone().unwrap_or_default();
        let file = self.file.as_deref().unwrap_or("");
        let source = std::path::Path::new(file).file_name().and_then(|n| n.to_str()).unwrap_or("");
        self.inner.stimulus_link(&o, source).map_err(err)
    }
}

/// The core's version (the model version stimulus links carry).
#[pyfunction]
fn core_version() -> &'static str {
    facedyn_core::MODEL_VERSION
}

#[pymodule]
fn _facedyn(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Study>()?;
    m.add_function(wrap_pyfunction!(core_version, m)?)?;
    m.add("FacedynError", m.py().get_type::<FacedynError>())?;
    Ok(())
}
