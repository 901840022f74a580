"""Shared fixtures: the `undulate` command line to compare against, and small sweep specs."""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def _cli() -> str:
    exe = os.environ.get("UNDULATE_BIN") or shutil.which("undulate")
    if exe is None:
        candidate = REPO / "target" / "release" / "undulate"
        if candidate.exists():
            exe = str(candidate)
    if exe is None:
        pytest.fail(
            "the undulate command line is needed to compare against: "
            "cargo build --release -p undulate, or set UNDULATE_BIN"
        )
    return exe


@pytest.fixture(scope="session")
def cli():
    """Runs the undulate CLI; returns the CompletedProcess (check=False)."""
    exe = _cli()

    def run(*args, cwd=None):
        return subprocess.run(
            [exe, *map(str, args)], capture_output=True, text=True, cwd=cwd, check=False
        )

    return run


# A small grid: 3 x 2 runs in batches of 2 on a short run, so that the Parquet is joined from
# several batches.
SMALL_SPEC = """\
set = ["simulation.t_end=300", "simulation.samples=601"]
batch = 2
[parameters]
"coupling.gap" = [0.05, 0.07, 0.09]
"coupling.head_inhibition" = [-0.15, -0.25]
"""

# Enough runs (1404, about 2.5 s on two idle cores) that a Dask worker can be killed while the
# sweep is under way.
DASK_SPEC = """\
batch = 64
[parameters]
"coupling.gap" = { from = 0.03, to = 0.1, step = 0.0002 }
"coupling.head_inhibition" = [-0.1, -0.15, -0.2, -0.25]
"""


@pytest.fixture(scope="session")
def small_spec(tmp_path_factory):
    p = tmp_path_factory.mktemp("spec") / "small.toml"
    p.write_text(SMALL_SPEC)
    return p


@pytest.fixture(scope="session")
def cli_small_parquet(cli, small_spec, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "small.parquet"
    r = cli("sweep", small_spec, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="session")
def dask_spec(tmp_path_factory):
    p = tmp_path_factory.mktemp("spec") / "dask.toml"
    p.write_text(DASK_SPEC)
    return p


@pytest.fixture(scope="session")
def cli_dask_parquet(cli, dask_spec, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "dask.parquet"
    r = cli("sweep", dask_spec, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    return out
