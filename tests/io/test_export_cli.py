"""`quadswarm export` / `quadswarm view` through the CLI: one-line errors with exit code 2, atomic outputs."""

from __future__ import annotations

import subprocess
import sys

import pytest

from quadswarm.cli import main
from quadswarm.io.exports._files import atomic_dir, atomic_file


def run(argv, capsys):
    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err.strip().splitlines()


@pytest.mark.parametrize("argv, option", [
    (["--format", "kml", "--out", "x"], "--format"),
    (["--format", "rerun", "--out", "x.rrd", "--run", "7"], "--run"),
    (["--format", "crazyflie", "--out", "cf", "--agents", "0,9"], "--agents"),
    (["--format", "crazyflie", "--out", "cf", "--tolerance", "0"], "--tolerance"),
    (["--format", "crazyflie", "--out", "cf", "--source", "magic"], "--source"),
    (["--format", "gif", "--out", "a.gif", "--fps", "0"], "--fps"),
    (["--format", "mcap", "--out", "bag", "--ros-distro", "rolling"], "--ros-distro"),
])
def test_bad_options_are_one_line_errors(argv, option, result_002, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(["export", result_002, *argv], capsys)
    assert code == 2 and len(err) == 1 and err[0].startswith(f"error: {option}:"), err
    assert not any(tmp_path.iterdir())                       # nothing written


def test_missing_or_foreign_result(tmp_path, capsys):
    code, _, err = run(["export", tmp_path / "nope.nc", "--format", "rerun", "--out", tmp_path / "x.rrd"], capsys)
    assert code == 2 and err == [f"error: RESULT: file not found: {tmp_path / 'nope.nc'}"]
    junk = tmp_path / "junk.nc"
    junk.write_text("not netcdf")
    code, _, err = run(["export", junk, "--format", "rerun", "--out", tmp_path / "x.rrd"], capsys)
    assert code == 2 and len(err) == 1 and err[0].startswith("error: RESULT:")


@pytest.mark.parametrize("fmt, module", [("mcap", "rosbags.rosbag2"), ("rerun", "rerun"), ("mp4", "imageio_ffmpeg"),
                                         ("gif", "PIL")])
def test_missing_extra_says_what_to_install(fmt, module, result_002, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, module, None)          # makes `import module` raise ImportError
    code, _, err = run(["export", result_002, "--format", fmt, "--out", tmp_path / "out"], capsys)
    assert code == 2 and len(err) == 1 and "pip install 'quadswarm[export]'" in err[0], err


def test_export_prints_what_it_wrote(result_002, tmp_path, capsys):
    code, out, _ = run(["export", result_002, "--format", "rerun", "--out", tmp_path / "run.rrd", "--run", "1"],
                       capsys)
    assert code == 0 and out.splitlines()[0] == f"wrote {tmp_path / 'run.rrd'}"


def test_view_without_display(result_002, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    code, _, err = run(["view", result_002], capsys)
    assert code == 2 and len(err) == 1 and "no display" in err[0]


def test_view_opens_the_viewer(result_002, capsys, monkeypatch, tmp_path):
    import tempfile
    calls = []
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))   # the recording goes to tmp_path, not /tmp
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(subprocess, "Popen", lambda args, **kw: calls.append(args))   # no window in tests
    code, out, _ = run(["view", result_002, "--run", "1"], capsys)
    assert code == 0 and len(calls) == 1
    viewer, path = calls[0]
    assert "rerun" in viewer and path.endswith(".rrd") and path in out
    import pathlib
    assert pathlib.Path(path).stat().st_size > 0 and pathlib.Path(path).is_relative_to(tmp_path)


def test_atomic_outputs_leave_nothing_on_failure(tmp_path):
    def broken(tmp):
        tmp.write_text("half")
        raise RuntimeError("interrupted")

    with pytest.raises(RuntimeError):
        atomic_file(tmp_path / "a.gif", broken)
    with pytest.raises(RuntimeError):
        atomic_dir(tmp_path / "bag", lambda tmp: (tmp.mkdir(), broken(tmp / "x")), replaceable=lambda p: True)
    assert not any(tmp_path.iterdir())
    atomic_file(tmp_path / "a.gif", lambda tmp: tmp.write_text("ok"))
    with pytest.raises(RuntimeError):                        # a failed rewrite keeps the old file
        atomic_file(tmp_path / "a.gif", broken)
    assert (tmp_path / "a.gif").read_text() == "ok" and len(list(tmp_path.iterdir())) == 1
