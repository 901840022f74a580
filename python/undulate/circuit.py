"""The analog (Keener op-amp) implementation of a model, as ``undulate circuit`` builds it."""

from __future__ import annotations

import json
from typing import Any, Dict, Optional

__all__ = ["netlist", "experiment"]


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
