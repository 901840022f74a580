"""Model.to_neuroml and Model.from_neuroml against `undulate export neuroml` (docs/neuroml.md)."""

from __future__ import annotations

import os

import numpy as np
import pytest

import undulate


def test_export_import_simulate_is_bit_for_bit(tmp_path):
    m = undulate.Model().set("simulation.t_end", 300.0, "simulation.samples", 3001)
    paths = m.to_neuroml(tmp_path)
    assert [os.path.basename(p) for p in paths] == ["undulate_types.xml", "paper.net.nml", "LEMS_paper.xml"]
    back = undulate.Model.from_neuroml(tmp_path / "paper.net.nml")
    assert back["network.topology"] == "custom"
    a, b = m.simulate(), back.simulate()
    assert a.columns == b.columns
    assert np.array_equal(a.states.view(np.uint64), b.states.view(np.uint64))


def test_the_files_are_the_command_lines(tmp_path, cli):
    m = undulate.Model().set("coupling.gap", 0.07)
    m.to_neuroml(tmp_path / "py", name="paper", step=0.05)
    done = cli("export", "neuroml", "--set", "coupling.gap=0.07", "--step", "0.05", "--out", tmp_path / "cli")
    assert done.returncode == 0, done.stderr
    for name in ["undulate_types.xml", "paper.net.nml", "LEMS_paper.xml"]:
        py = (tmp_path / "py" / name).read_text()
        cli = (tmp_path / "cli" / name).read_text()
        assert py == cli, name


def test_refusals_are_model_errors_naming_the_key(tmp_path):
    with pytest.raises(undulate.ModelError, match=r'^body\.mechanics = "elastic": cannot be exported to NeuroML'):
        undulate.Model().set("body.mechanics", "elastic").to_neuroml(tmp_path)
    assert not any(tmp_path.iterdir())
    bad = tmp_path / "x.net.nml"
    bad.write_text('<neuroml><izhikevich2007Cell id="i"/><network id="n"/></neuroml>')
    with pytest.raises(undulate.ModelError, match=r'x\.net\.nml:1: <izhikevich2007Cell id="i">'):
        undulate.Model.from_neuroml(bad)
