//! The elastic body of a run (`run.body` in Python) and the solve's progress observer
//! (`Model.simulate(progress=...)`).
//!
//! The body's arrays are the columns of `undulate simulate`'s `body.csv` (`t, a0.., X, Y,
//! theta0..`), read from the same [`MechanicalRun`] that the command line writes them from, so
//! that they are the same bits.

use super::{PyRun, SolveError};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyBool;
use std::ops::ControlFlow;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use undulate_body::mechanics::MechanicalRun;
use undulate_core::progress::{Phase, Progress};

/// The elastic body's state on the run's grid: what `body.csv` holds.
#[pyclass(module = "undulate", frozen, name = "_Body")]
pub(crate) struct PyBody {
    run: Py<PyRun>,
}

impl PyBody {
    /// The body of `run`, or `None` for a kinematic run.
    pub(crate) fn of(run: &Bound<'_, PyRun>) -> Option<PyBody> {
        run.get().sim.body.as_ref().map(|_| PyBody {
            run: run.clone().unbind(),
        })
    }

    fn body(run: &PyRun) -> &MechanicalRun {
        run.sim
            .body
            .as_ref()
            .expect("a _Body is only made for a run with an elastic body")
    }

    /// `cols(i)` of every sample as a samples x `width` array.
    fn table<'py>(
        &self,
        py: Python<'py>,
        width: usize,
        row: impl Fn(&MechanicalRun, usize, &mut Vec<f64>),
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let b = PyBody::body(self.run.get());
        let m = b.times().len();
        let mut out = Vec::with_capacity(m * width);
        for i in 0..m {
            row(b, i, &mut out);
        }
        let a = Array2::from_shape_vec((m, width), out)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(a.into_pyarray(py))
    }

    fn column<'py>(
        &self,
        py: Python<'py>,
        f: impl Fn(&MechanicalRun, usize) -> f64,
    ) -> Bound<'py, PyArray1<f64>> {
        let b = PyBody::body(self.run.get());
        Array1::from_iter((0..b.times().len()).map(|i| f(b, i))).into_pyarray(py)
    }
}

#[pymethods]
impl PyBody {
    /// Sample times (read-only view, no copy): the run's.
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let run = self.run.bind(py);
        PyRun::view(run, PyBody::body(run.get()).times())
    }

    /// Muscle pairs.
    #[getter]
    fn pairs(&self) -> usize {
        PyBody::body(self.run.get()).pairs
    }

    /// Rod segments.
    #[getter]
    fn segments(&self) -> usize {
        PyBody::body(self.run.get()).segments
    }

    /// The muscle activations, samples x pairs, head first (`body.csv`'s `a0..`).
    fn activations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pairs = self.pairs();
        self.table(py, pairs, |b, i, out| {
            out.extend_from_slice(b.activations(i))
        })
    }

    /// The head's `X` (body.length units), per sample.
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |b, i| b.head(i)[0])
    }

    /// The head's `Y` (body.length units), per sample.
    fn y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |b, i| b.head(i)[1])
    }

    /// The segment angles in the lab (radians), samples x segments, head first (`theta0..`).
    fn theta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let segments = self.segments();
        self.table(py, segments, |b, i, out| out.extend_from_slice(b.angles(i)))
    }

    /// `body.csv`'s column names after `t`: `a0.., X, Y, theta0..`.
    #[getter]
    fn columns(&self) -> Vec<String> {
        let b = PyBody::body(self.run.get());
        let mut head: Vec<String> = (0..b.pairs).map(|k| format!("a{k}")).collect();
        head.extend(["X".to_string(), "Y".to_string()]);
        head.extend((0..b.segments).map(|j| format!("theta{j}")));
        head
    }

    /// `body.csv` after its `t` column: samples x columns.
    fn _table<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let b = PyBody::body(self.run.get());
        let width = b.pairs + 2 + b.segments;
        self.table(py, width, |b, i, out| {
            out.extend_from_slice(b.activations(i));
            out.extend_from_slice(&b.head(i));
            out.extend_from_slice(b.angles(i));
        })
    }
}

/// How often, at most, a solve calls back into Python (the callable, and the check for Ctrl-C).
const CALL_EVERY: Duration = Duration::from_millis(100);

/// A solve's observer for Python: calls `callable(phase, done, total)` (if any) at the first
/// report and then at most every [`CALL_EVERY`], holding the GIL only for that call, and checks
/// for signals at the same moments. A callable that returns `False`, a callable that raises, or
/// Ctrl-C stops the solve; [`PyProgress::outcome`] turns that into the Python error.
pub(crate) struct PyProgress {
    callable: Option<Py<PyAny>>,
    last: Mutex<Option<Instant>>,
    /// The exception raised by the callable, or KeyboardInterrupt.
    error: Mutex<Option<PyErr>>,
    /// The callable returned `False`.
    refused: AtomicBool,
    /// Python gave up on the solve (Ctrl-C while waiting for it): stop at the next report.
    abandoned: AtomicBool,
}

impl PyProgress {
    pub(crate) fn new(callable: Option<Py<PyAny>>) -> Self {
        PyProgress {
            callable,
            last: Mutex::new(None),
            error: Mutex::new(None),
            refused: AtomicBool::new(false),
            abandoned: AtomicBool::new(false),
        }
    }

    /// Stops the solve at its next report (its caller has stopped waiting for it).
    pub(crate) fn abandon(&self) {
        self.abandoned.store(true, Ordering::Relaxed);
    }

    /// Whether a call is due now (and records it).
    fn due(&self) -> bool {
        let Ok(mut last) = self.last.lock() else {
            return false;
        };
        let now = Instant::now();
        if last.is_some_and(|l| now.duration_since(l) < CALL_EVERY) {
            return false;
        }
        *last = Some(now);
        true
    }

    /// After the solve: the exception that stopped it, if Python stopped it. `what` names the
    /// model in the message of a refusal.
    pub(crate) fn stopped(&self, what: &str, e: &undulate_body::BodyError) -> Option<PyErr> {
        if let Some(err) = self.error.lock().ok().and_then(|mut e| e.take()) {
            return Some(err);
        }
        if self.refused.load(Ordering::Relaxed) {
            let at = match e {
                undulate_body::BodyError::Simulate(undulate_core::SimulateError::Solve(
                    undulate_core::solver::SolveError::Stopped { t },
                )) => format!(" at t = {t}"),
                _ => String::new(),
            };
            return Some(SolveError::new_err(format!(
                "simulating {what}: stopped{at}: the progress callable returned False"
            )));
        }
        None
    }

    /// After a finished solve: the last report, `done == total`, to the callable.
    pub(crate) fn finish(&self, py: Python<'_>, total: f64) -> PyResult<()> {
        if let Some(f) = &self.callable {
            f.call1(py, (Phase::Solve.name(), total, total))?;
        }
        Ok(())
    }
}

impl Progress for PyProgress {
    fn update(&self, phase: Phase, done: f64, total: f64) -> ControlFlow<()> {
        if self.abandoned.load(Ordering::Relaxed) {
            return ControlFlow::Break(());
        }
        if !self.due() {
            return ControlFlow::Continue(());
        }
        Python::attach(|py| {
            let result = py.check_signals().and_then(|()| match &self.callable {
                Some(f) => f.call1(py, (phase.name(), done, total)).map(|r| {
                    r.bind(py).is_instance_of::<PyBool>() && !r.bind(py).is_truthy().unwrap_or(true)
                }),
                None => Ok(false),
            });
            match result {
                Ok(false) => ControlFlow::Continue(()),
                Ok(true) => {
                    self.refused.store(true, Ordering::Relaxed);
                    ControlFlow::Break(())
                }
                Err(e) => {
                    if let Ok(mut slot) = self.error.lock() {
                        *slot = Some(e);
                    }
                    ControlFlow::Break(())
                }
            }
        })
    }
}
