"""undulate from Python: the minimal reaction-diffusion CPG model of C. elegans undulation.

The package is a thin layer over the same Rust library functions that the ``undulate`` command
line calls, so every number, column and error message is the command line's:

>>> import undulate
>>> m = undulate.Model().set("coupling.gap", 0.07)
>>> run = m.simulate()                      # a Run: run.t, run.states, run.v("V3"), ...
>>> run.analyze()["all_locked"]             # the dict of `undulate analyze --json`
True
>>> df = undulate.sweep("spec.toml")        # the rows of `undulate sweep` as a DataFrame

Models are immutable values: ``set`` returns a new model. Solves and sweeps release the GIL.
Errors raise :class:`ModelError` (a ``ValueError``), :class:`SweepError` or :class:`SolveError`
with the command line's one-line message. ``undulate.dask.sweep`` runs a sweep on a Dask
cluster. See docs/python.md.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Tuple, Union

import numpy as np

from . import _undulate
from ._undulate import ModelError, SolveError, SweepError, __version__

__all__ = [
    "chaos",
    "Model",
    "Run",
    "Body",
    "ModelError",
    "SweepError",
    "SolveError",
    "sweep",
    "dynamics",
    "lyapunov",
    "circuit",
    "__version__",
]

PathLike = Union[str, "os.PathLike[str]"]
SpecLike = Union[PathLike, Mapping[str, Any]]


class Model:
    """An immutable, validated model of the network and how to run it.

    ``Model()`` is the embedded default (the paper's 12-pair network); ``Model.load(path)`` reads
    a model file and ``Model.from_toml(text)`` parses model-file text. ``m.set(key, value, ...)``
    returns a new model, validated exactly as ``--set key=value`` is on the command line (the
    same error message, raised as :class:`ModelError`). ``m[key]`` reads any key of
    ``undulate model show``; ``m.keys()`` lists them.
    """

    __slots__ = ("_m",)

    def __init__(self) -> None:
        object.__setattr__(self, "_m", _undulate._Model())

    @classmethod
    def _wrap(cls, native: "_undulate._Model") -> "Model":
        obj = cls.__new__(cls)
        object.__setattr__(obj, "_m", native)
        return obj

    @classmethod
    def load(cls, path: PathLike) -> "Model":
        """Reads a model file (TOML), as ``undulate simulate MODEL.toml`` does."""
        return cls._wrap(_undulate._Model.load(os.fspath(path)))

    @classmethod
    def from_toml(cls, text: str, origin: str = "<string>") -> "Model":
        """Parses model-file text; ``origin`` names it in errors and in provenance."""
        return cls._wrap(_undulate._Model.from_toml(text, origin))

    def set(self, *args: Any) -> "Model":
        """A new model with keys overridden: ``set(key, value, key2, value2, ...)`` or
        ``set({key: value, ...})``.

        Values are bool, int, float, str, lists or dicts; a string is read as the command line
        reads the text after ``--set key=`` (so ``set("solver.method", "dopri5")`` works).
        Raises :class:`ModelError` with the command line's message for an unknown key or a bad
        value; the model it was called on is unchanged.
        """
        if len(args) == 1 and isinstance(args[0], Mapping):
            pairs = list(args[0].items())
        elif len(args) % 2 == 0 and args:
            pairs = [(args[i], args[i + 1]) for i in range(0, len(args), 2)]
        else:
            raise TypeError("set(key, value, ...) takes key/value pairs or one dict")
        for k, _ in pairs:
            if not isinstance(k, str):
                raise TypeError(f"model keys are dotted strings like 'coupling.gap', not {k!r}")
        return Model._wrap(self._m._set(pairs))

    def __getitem__(self, key: str) -> Any:
        """The value of a dotted key, e.g. ``m["coupling.gap"]``."""
        return self._m[key]

    def __contains__(self, key: object) -> bool:
        try:
            self._m[key]  # type: ignore[index]
            return True
        except (KeyError, TypeError):
            return False

    def keys(self) -> List[str]:
        """Every key of the resolved model (those of ``undulate model show``), in file order."""
        return self._m.keys()

    @classmethod
    def from_neuroml(cls, path: PathLike) -> "Model":
        """Reads a NeuroML network written by :meth:`to_neuroml` (``NAME.net.nml``, with the
        ``LEMS_NAME.xml`` beside it), or uncoupled ``fitzHughNagumo1969Cell`` cells, as
        ``undulate model import`` does: simulating it gives the exported model's trajectory bit
        for bit. Raises :class:`ModelError` naming the file, line and element it cannot map."""
        return cls._wrap(_undulate._from_neuroml(os.fspath(path)))

    def to_neuroml(
        self, dir: PathLike, name: Optional[str] = None, step: Optional[float] = None
    ) -> List[str]:
        """Writes the network as NeuroML2/LEMS, as ``undulate export neuroml --out DIR`` does:
        ``DIR/NAME.net.nml``, ``DIR/undulate_types.xml`` and ``DIR/LEMS_NAME.xml`` (docs/neuroml.md);
        returns their paths. ``name`` defaults to the model file's name (``paper`` for the
        default model), ``step`` (the engines' fixed step) to the output grid spacing. Raises
        :class:`ModelError` naming the key for what NeuroML cannot hold (the elastic body,
        Morris-Lecar neurons)."""
        return [os.fspath(p) for p in _undulate._to_neuroml(self._m, os.fspath(dir), name, step)]

    def to_toml(self) -> str:
        """The resolved model as TOML, every key, floats that read back exactly."""
        return self._m.to_toml()

    def to_commented_toml(self) -> str:
        """The resolved model as commented TOML, as ``undulate model show`` prints it."""
        return self._m.to_commented_toml()

    @property
    def source(self) -> str:
        """Where the model came from: a path, ``<default model>`` or ``from_toml``'s origin."""
        return self._m.source

    @property
    def overrides(self) -> List[str]:
        """The overrides applied so far, as ``--set`` arguments."""
        return self._m.overrides

    @property
    def fingerprint(self) -> str:
        """The fingerprint of the resolved model recorded in every output."""
        return self._m.fingerprint

    def simulate(
        self,
        progress: Union[None, bool, Callable[[str, float, float], Any]] = None,
        allow_large: bool = False,
    ) -> "Run":
        """Solves the model (the GIL is released) and returns the :class:`Run`: the network
        alone for a kinematic body, the closed loop of network, elastic body, environment and
        proprioception for ``body.mechanics = "elastic"`` (then ``run.body`` holds the body).

        ``progress`` is a callable ``f(phase, done, total)`` (``phase`` is ``"solve"``, ``done``
        and ``total`` in model time units from ``simulation.t_start``), called at the start, at
        most ten times a second during the solve (holding the GIL only for the call) and once at
        the end with ``done == total``; returning ``False`` stops the solve with
        :class:`SolveError`, and an exception it raises stops the solve and propagates.
        ``progress=True`` draws a bar on stderr. Ctrl-C stops the solve (KeyboardInterrupt)
        within a tenth of a second either way.

        Raises :class:`ModelError` when the run needs more memory than the machine has
        available (as ``undulate simulate`` refuses it; ``allow_large=True`` is its
        ``--allow-large``) or the model cannot be built into a network, :class:`SolveError`
        naming the time and the first non-finite state, or the step budget, when the solve
        fails.
        """
        if progress is True:
            progress = _Bar()
        elif progress is False:
            progress = None
        elif progress is not None and not callable(progress):
            raise TypeError(f"progress is a callable f(phase, done, total) or True, not {progress!r}")
        return Run(self._m._simulate(progress, allow_large))

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("models are immutable: use m.set(key, value), which returns a new one")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Model) and self._m == other._m

    def __hash__(self) -> int:
        return hash(self._m)

    def __repr__(self) -> str:
        return repr(self._m)

    def __reduce__(self):  # pickled (e.g. for Dask workers) as source text, origin and overrides
        return (_rebuild_model, (self._m.text, self._m.source, self._m.overrides))


def _rebuild_model(text: str, source: str, overrides: List[str]) -> Model:
    return Model._wrap(_undulate._Model._from_parts(text, source, overrides))


class Run:
    """A finished solve.

    ``t`` (samples), ``states`` (samples x 2n, columns in trajectory.csv's order after ``t``),
    ``columns``, ``v(name)`` / ``w(name)``, ``to_pandas()``, ``to_xarray()``, ``info`` (the dict
    of run.json), ``analyze()`` (the dict of ``undulate analyze --json``), ``muscles()``,
    ``posture()``, ``render(dir)`` and ``to_wcon(path)``. ``t``, ``v`` and ``w`` are read-only
    views of the solver's memory (no copy); ``states`` is transposed once from it. ``body`` is
    the elastic body's :class:`Body` (``None`` for a kinematic body); the posture, the WCON
    export, the video and ``analyze()``'s locomotion are then those of the body that crawled.
    """

    __slots__ = ("_r", "_states", "_info")

    def __init__(self, native: "_undulate._Run") -> None:
        self._r = native
        self._states: Optional[np.ndarray] = None
        self._info: Optional[Dict[str, Any]] = None

    @property
    def model(self) -> Model:
        """The model that was solved."""
        return Model._wrap(self._r.model)

    @property
    def t(self) -> np.ndarray:
        """Sample times (1-D float64, read-only, no copy)."""
        return self._r.t

    @property
    def body(self) -> Optional["Body"]:
        """The elastic body's state on the run's grid (``body.csv`` of ``undulate simulate``),
        or ``None`` for a kinematic body (``body.mechanics = "kinematic"``)."""
        b = self._r.body
        return None if b is None else Body(b)

    @property
    def names(self) -> List[str]:
        """Neuron names in network order (``V0, D0, V1, D1, ...`` for the chain)."""
        return self._r.names

    @property
    def columns(self) -> List[str]:
        """Names of the columns of ``states``: ``V0_v, V0_w, D0_v, D0_w, ...``."""
        return self._r.columns

    @property
    def states(self) -> np.ndarray:
        """All states, samples x 2n float64, columns as ``columns`` (read-only)."""
        if self._states is None:
            s = self._r._states()
            s.flags.writeable = False
            self._states = s
        return self._states

    def v(self, name: str) -> np.ndarray:
        """Membrane potential of neuron ``name`` (read-only view, no copy)."""
        return self._r.v(name)

    def w(self, name: str) -> np.ndarray:
        """Gate variable of neuron ``name`` (read-only view, no copy)."""
        return self._r.w(name)

    def to_pandas(self):
        """The states as a pandas DataFrame indexed by ``t``, columns as ``columns``."""
        import pandas as pd

        index = pd.Index(self.t, name="t")
        return pd.DataFrame(self.states, index=index, columns=self.columns, copy=False)

    def to_xarray(self):
        """The states as an xarray Dataset: variables ``v`` and ``w`` over dims ``time`` and
        ``neuron`` (needs xarray)."""
        try:
            import xarray as xr
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Run.to_xarray() needs xarray: pip install xarray") from e
        names = self.names
        v = np.stack([self.v(n) for n in names], axis=1)
        w = np.stack([self.w(n) for n in names], axis=1)
        return xr.Dataset(
            {"v": (("time", "neuron"), v), "w": (("time", "neuron"), w)},
            coords={"time": np.asarray(self.t), "neuron": names},
            attrs={"model_source": self.model.source, "model_fingerprint": self.model.fingerprint},
        )

    @property
    def info(self) -> Dict[str, Any]:
        """The dict of run.json (provenance, resolved model, network size, solver and its
        cost); ``outputs`` is empty since nothing was written."""
        if self._info is None:
            self._info = json.loads(self._r._info())
        return json.loads(json.dumps(self._info))

    def analyze(
        self,
        t_min: Optional[float] = None,
        lyapunov_time: float = 1000.0,
        exponents: int = 1,
        seconds_per_unit: Optional[float] = None,
        frame_step: float = 0.5,
    ) -> Dict[str, Any]:
        """The dict of ``undulate analyze --json`` for this run (the options are the command's
        flags); undefined metrics are ``None``. The GIL is released."""
        text, notes = self._r._analyze(t_min, lyapunov_time, exponents, seconds_per_unit, frame_step)
        for note in notes:
            import warnings

            warnings.warn(note, stacklevel=2)
        return json.loads(text)

    def muscles(self) -> np.ndarray:
        """The muscle drive of each dorsal/ventral pair: samples x pairs, head first."""
        return self._r.muscles()

    def frame_indices(
        self, step: float = 0.5, t_min: Optional[float] = None, t_max: Optional[float] = None
    ) -> np.ndarray:
        """Sample indices of the frames every ``step`` time units; ``step`` is checked as
        ``--frame-step`` is (positive and at least the sampling interval, else ValueError)."""
        return np.asarray(self._r.frame_indices(step, t_min, t_max), dtype=np.intp)

    def posture(
        self, step: float = 0.5, t_min: Optional[float] = None, t_max: Optional[float] = None
    ) -> np.ndarray:
        """The body's 49-point skeleton, head first, at the frames of ``frame_indices``:
        frames x 49 x 2 (x, y in body lengths)."""
        return self._r.posture(step, t_min, t_max)

    def to_wcon(
        self,
        path: PathLike,
        seconds_per_unit: float = 0.05,
        mm_per_length: float = 1.0,
        frame_step: float = 1.0,
        t_from: Optional[float] = None,
        t_to: Optional[float] = None,
    ) -> int:
        """Writes the moving worm as WCON (the file of ``undulate export wcon`` with the same
        options: ``--seconds-per-unit``, ``--mm-per-length``, ``--frame-step``, ``--from``,
        ``--to``), atomically; returns the number of frames."""
        return self._r.to_wcon(os.fspath(path), seconds_per_unit, mm_per_length, frame_step, t_from, t_to)

    def render(
        self,
        dir: PathLike,
        window: float = 200.0,
        film: int = 8,
        frame_step: float = 2.0,
        fps: int = 25,
        size: Union[Tuple[int, int], str] = (640, 400),
        video: bool = True,
        mp4: bool = True,
        ffmpeg: Optional[PathLike] = None,
    ) -> Dict[str, str]:
        """Draws the run into the folder ``dir`` (created if missing) exactly as ``undulate
        render`` does with the same options, byte for byte: ``dashboard.png``, ``dashboard.svg``,
        ``nullclines.png``, ``worm.gif`` (and ``worm.mp4`` when ffmpeg is found) and
        ``render.json`` last. The GIL is released.

        The options are the command's flags: ``window`` (``--window``, the dashboard's last time
        units), ``film`` (``--film``, postures in the film strip), ``frame_step``
        (``--frame-step``), ``fps`` (``--fps``), ``size`` (``--size``, ``(width, height)`` or
        ``"640x400"``), ``video=False`` (``--no-video``), ``mp4=False`` (``--no-mp4``), and
        ``ffmpeg``, the encoder to use instead of the one on ``PATH``. A missing ffmpeg is a
        warning, as the command's note. Returns ``{file name: path}`` in the order written.
        Raises ``ValueError`` with the command's message for a bad option.
        """
        if isinstance(size, str):
            parts = size.lower().split("x")
            if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
                raise ValueError(f"expected WIDTHxHEIGHT, got {size!r}")
            size = (int(parts[0]), int(parts[1]))
        folder = os.fspath(dir)
        files, notes = self._r._render(
            folder,
            window=float(window),
            film=int(film),
            frame_step=float(frame_step),
            fps=int(fps),
            size=(int(size[0]), int(size[1])),
            video=bool(video),
            mp4=bool(mp4),
            ffmpeg=None if ffmpeg is None else os.fspath(ffmpeg),
        )
        for note in notes:
            import warnings

            warnings.warn(note, stacklevel=2)
        return {name: os.path.join(folder, name) for name in files}

    def __repr__(self) -> str:
        return f"<undulate.Run of {self.model!r}: {len(self.names)} neurons, {len(self.t)} samples>"


class Body:
    """The elastic body of a closed-loop run, on the run's grid: the columns of ``body.csv``
    that ``undulate simulate`` writes, the same bits.

    ``t`` (samples), ``activations`` (samples x pairs, head first: ``a0..``), ``x`` and ``y``
    (the head's position in ``body.length`` units: ``X``, ``Y``), ``theta`` (the segment angles
    in the lab in radians, samples x segments, head first: ``theta0..``), ``pairs``,
    ``segments``, ``columns`` and ``to_pandas()``. Arrays are read-only.
    """

    __slots__ = ("_b", "_cache")

    def __init__(self, native: "_undulate._Body") -> None:
        self._b = native
        self._cache: Dict[str, np.ndarray] = {}

    def _get(self, name: str) -> np.ndarray:
        a = self._cache.get(name)
        if a is None:
            a = getattr(self._b, name)()
            a.flags.writeable = False
            self._cache[name] = a
        return a

    @property
    def t(self) -> np.ndarray:
        """Sample times, the run's (1-D float64, read-only, no copy)."""
        return self._b.t

    @property
    def pairs(self) -> int:
        """Muscle pairs."""
        return self._b.pairs

    @property
    def segments(self) -> int:
        """Rod segments."""
        return self._b.segments

    @property
    def activations(self) -> np.ndarray:
        """The muscle activations, samples x pairs, head first (``body.csv``'s ``a0..``)."""
        return self._get("activations")

    @property
    def x(self) -> np.ndarray:
        """The head's ``X`` in ``body.length`` units, per sample."""
        return self._get("x")

    @property
    def y(self) -> np.ndarray:
        """The head's ``Y`` in ``body.length`` units, per sample."""
        return self._get("y")

    @property
    def theta(self) -> np.ndarray:
        """The segment angles in the lab (radians), samples x segments, head first
        (``theta0..``)."""
        return self._get("theta")

    @property
    def columns(self) -> List[str]:
        """``body.csv``'s columns after ``t``: ``a0.., X, Y, theta0..``."""
        return self._b.columns

    def to_pandas(self):
        """``body.csv`` as a pandas DataFrame indexed by ``t`` (as ``Run.to_pandas``), columns
        ``a0.., X, Y, theta0..``: the file's values, bit for bit."""
        import pandas as pd

        index = pd.Index(self.t, name="t")
        return pd.DataFrame(self._get("_table"), index=index, columns=self.columns, copy=False)

    def __repr__(self) -> str:
        return f"<undulate.Body: {self.pairs} pairs, {self.segments} segments, {len(self.t)} samples>"


class _Bar:
    """``progress=True``: a bar on stderr in the command line's style, cleared when done."""

    def __init__(self, label: str = "simulate") -> None:
        self.label = label

    def __call__(self, phase: str, done: float, total: float) -> None:
        units = {"solve": "time units"}.get(phase, phase)
        frac = 0.0 if total <= 0 else min(max(done / total, 0.0), 1.0)
        filled = int(frac * 40)
        bar = "=" * filled + (">" if filled < 40 else "") + " " * max(39 - filled, 0)
        line = f"{self.label:>12} [{bar}] {int(max(done, 0))}/{int(-(-total // 1))} {units}"
        stream = sys.stderr
        if frac >= 1.0:
            stream.write("\r" + " " * len(line) + "\r")
        else:
            stream.write("\r" + line)
        stream.flush()


def _spec_source(spec: SpecLike) -> Tuple[str, str, Optional[str]]:
    """(text, origin, folder for a relative `model`) of a spec path, TOML text or dict."""
    if isinstance(spec, Mapping):
        return _undulate._toml_of_dict(dict(spec)), "<dict>", None
    if isinstance(spec, os.PathLike) or (isinstance(spec, str) and "\n" not in spec and "=" not in spec):
        path = os.fspath(spec)
        return _undulate._read_spec(path), path, os.path.dirname(path) or None
    if isinstance(spec, str):
        return spec, "<string>", None
    raise TypeError(f"a sweep spec is a path, TOML text or a dict, not {type(spec).__name__}")


def _read_table(path: str):
    import pandas as pd

    if path.lower().endswith(".csv"):
        return pd.read_csv(path)
    return pd.read_parquet(path)


def sweep(
    spec: SpecLike,
    out: Optional[PathLike] = None,
    progress: bool = True,
    threads: Optional[int] = None,
):
    """Runs a sweep (a spec file path, TOML text or a dict with the spec's shape) in Rust on all
    cores and returns its rows as a pandas DataFrame: exactly the rows and columns of ``undulate
    sweep`` for the same spec.

    With ``out`` the results file is kept (Parquet, or CSV for ``.csv``), and a sweep interrupted
    with Ctrl-C (KeyboardInterrupt, within a second) resumes from its finished batches when
    called again, as the command line does. ``threads`` bounds the workers (default: all cores).
    Raises :class:`SweepError` with the command line's message.
    """
    text, origin, folder = _spec_source(spec)
    keep = out is not None
    tmp = None
    if keep:
        path = os.fspath(out)  # type: ignore[arg-type]
    else:
        tmp = tempfile.mkdtemp(prefix="undulate-sweep-")
        path = os.path.join(tmp, "results.parquet")
    try:
        _undulate._sweep(
            text,
            origin,
            path,
            dir=folder,
            progress=progress,
            threads=threads,
            csv=path.lower().endswith(".csv"),
        )
        return _read_table(path)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def dynamics(
    model: Optional[Model] = None,
    class_name: str = "body",
    neuron_model: Optional[str] = None,
    tol: float = 1e-6,
) -> Dict[str, Any]:
    """Single-neuron dynamics of a neuron class (equilibria, Hopf point, oscillation boundary),
    the dict of ``undulate dynamics --json`` (without its explanatory ``note``).
    ``neuron_model`` is ``"fhn"`` or ``"keener"`` (default: the class's own)."""
    m = model if model is not None else Model()
    return json.loads(m._m._dynamics(class_name, neuron_model, tol))


def lyapunov(
    series: Any,
    dt: float,
    emb_dim: Optional[int] = None,
    lag: Optional[int] = None,
    min_tsep: Optional[int] = None,
    trajectory_len: int = 20,
) -> Dict[str, Any]:
    """The largest Lyapunov exponent of a series sampled every ``dt`` (Rosenstein's method, as
    ``nolds.lyap_r``): the dict of ``undulate lyapunov --json`` without the file fields."""
    x = np.asarray(series, dtype=np.float64).ravel()
    return json.loads(_undulate._lyapunov(x.tolist(), dt, emb_dim, lag, min_tsep, trajectory_len))


def chaos(series: Any, dt: float, surrogates: int = 19, seed: int = 29) -> Dict[str, Any]:
    """Every marker of chaos of a series sampled every ``dt``: the dict of ``undulate chaos
    --json`` without the file fields (``lyapunov_max``, ``lyapunov_spectrum``,
    ``kaplan_yorke_dimension``, ``correlation_dimension``, ``surrogates``, ``zero_one``,
    ``recurrence``, ``verdict``, ``reason``; docs/chaos.md)."""
    x = np.asarray(series, dtype=np.float64).ravel()
    return json.loads(_undulate._chaos(x.tolist(), dt, surrogates, seed))


from . import circuit  # noqa: E402  (uses Model)
