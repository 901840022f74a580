"""Run.render against `undulate render`: the same files, byte for byte, for the same model and
options (both call undulate_render::render_run)."""

from __future__ import annotations

import json
import warnings

import pytest

import undulate

# A short run with sparse video frames, so that the comparison takes seconds.
SETS = [("simulation.t_end", 300), ("simulation.samples", 601)]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def model():
    m = undulate.Model()
    for k, v in SETS:
        m = m.set(k, v)
    return m


def cli_sets():
    return [a for k, v in SETS for a in ("--set", f"{k}={v}")]


def test_render_equals_the_cli_byte_for_byte(cli, tmp_path):
    py_dir, cli_dir = tmp_path / "py", tmp_path / "cli"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a missing ffmpeg is only a note
        files = model().simulate().render(
            py_dir, window=150, film=6, frame_step=10, fps=12, size="320x200", mp4=False
        )
    r = cli(
        "render", *cli_sets(), "--out", cli_dir, "--window", 150, "--film", 6,
        "--frame-step", 10, "--fps", 12, "--size", "320x200", "--no-mp4",
    )
    assert r.returncode == 0, r.stderr
    assert list(files) == ["dashboard.png", "dashboard.svg", "nullclines.png", "worm.gif", "render.json"]
    for name, path in files.items():
        assert path == str(py_dir / name)
        assert (py_dir / name).read_bytes() == (cli_dir / name).read_bytes(), name
    for name in ("dashboard.png", "nullclines.png"):
        assert (py_dir / name).read_bytes()[:8] == PNG_MAGIC
    assert (py_dir / "worm.gif").read_bytes()[:6] == b"GIF89a"
    record = json.loads((py_dir / "render.json").read_text())
    assert record["outputs"] == list(files)[:-1]
    assert record["mp4"] == "skipped (--no-mp4)"
    assert record["video_frames"] == 31 and record["fps"] == 12
    assert record["overrides"] == ["simulation.t_end=300", "simulation.samples=601"]


def test_render_without_video(tmp_path):
    files = model().simulate().render(tmp_path / "out", video=False)
    assert list(files) == ["dashboard.png", "dashboard.svg", "nullclines.png", "render.json"]
    assert json.loads((tmp_path / "out" / "render.json").read_text())["mp4"] == "skipped (--no-video)"


def test_a_missing_ffmpeg_is_a_warning(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.warns(UserWarning, match="ffmpeg is not on PATH"):
        files = model().simulate().render(tmp_path / "out", frame_step=20)
    assert "worm.mp4" not in files and "worm.gif" in files


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"frame_step": 0}, "--frame-step 0: must be a positive number of time units"),
        ({"frame_step": 0.1}, "below the model's sampling interval 0.5"),
        ({"window": -1}, "--window -1: must be a positive number"),
        ({"fps": 500}, "--fps 500: must be between 1 and 120"),
        ({"size": (641, 400)}, "641x400: sizes must be even and between 16 and 4096"),
        ({"size": "wide"}, "expected WIDTHxHEIGHT"),
    ],
)
def test_bad_options_raise_the_cli_message(tmp_path, kwargs, message):
    run = model().simulate()
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        run.render(tmp_path / "out", **kwargs)
    assert not (tmp_path / "out" / "render.json").exists()
