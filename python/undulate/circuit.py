"""The analog (Keener op-amp) implementation of a model, as ``undulate circuit`` builds it."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Optional, Tuple

import numpy as np

__all__ = ["netlist", "experiment", "compare", "read_scope"]


def netlist(model: Optional["Model"] = None) -> str:  # noqa: F821
    """The model's circuit as a SPICE netlist (the text of ``undulate circuit netlist``)."""
    from . import Model

    m = model if model is not None else Model()
    return m._m._circuit_netlist()


def experiment(which: str, model: Optional["Model"] = None) -> Dict[str, Any]:  # noqa: F821
    """A circuit experiment, ``"single"``, ``"pair"`` or ``"head"``, simulated on the model's
    ``[circuit]`` components: the result of ``undulate circuit experiment WHICH --json``."""
    from . import Model

    m = model if model is not None else Model()
    return json.loads(m._m._circuit_experiment(which))


def compare(
    ch1: "os.PathLike[str] | str",
    ch2: "Optional[os.PathLike[str] | str]" = None,
    model: Optional["Model"] = None,  # noqa: F821
    r_c: float = 10e6,
    figure: "Optional[os.PathLike[str] | str]" = None,
) -> Dict[str, Any]:
    """The circuit of the model's ``[circuit]`` simulated beside an oscilloscope recording (the
    Tektronix CSV exports of CH1 and optionally CH2, coupled through ``r_c`` ohms): the result of
    ``undulate circuit compare CH1 [CH2] --json``. ``figure`` also draws the comparison (PNG)."""
    from . import Model

    m = model if model is not None else Model()
    return json.loads(
        m._m._circuit_compare(
            os.fspath(ch1),
            None if ch2 is None else os.fspath(ch2),
            r_c,
            None if figure is None else os.fspath(figure),
        )
    )


def read_scope(path: "os.PathLike[str] | str") -> Tuple[np.ndarray, np.ndarray]:
    """An oscilloscope CSV export as ``(t, v)`` arrays (seconds, volts), clipped samples dropped."""
    from . import _undulate

    t, v = _undulate._read_scope(os.fspath(path))
    return np.asarray(t), np.asarray(v)
