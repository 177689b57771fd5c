"""Animation export: frame count and size read back with imageio-ffmpeg (mp4) and Pillow (gif)."""

from __future__ import annotations

import numpy as np
import pytest

from quadswarm.errors import ConfigError
from quadswarm.io.exports import export
from quadswarm.io.exports.animation import frame_times


def test_mp4_frames_and_size(result_002, tmp_path):
    iio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "run.mp4"
    # 2 s run, 1.5 s of video at 12 fps: time-compressed, 18 frames of 320x240
    res = export(result_002, "mp4", out, fps=12, seconds=1.5, size="320x240", progress=False)
    assert res.paths == [out]
    n, secs = iio_ffmpeg.count_frames_and_secs(str(out))
    # ffmpeg reports the duration to within one frame (1/12 s)
    assert n == 18 and secs == pytest.approx(1.5, abs=1 / 12)
    gen = iio_ffmpeg.read_frames(str(out))
    meta = next(gen)
    assert meta["size"] == (320, 240) and meta["fps"] == pytest.approx(12)
    first = np.frombuffer(next(gen), np.uint8).reshape(240, 320, 3)
    assert first.std() > 5                     # not a blank frame: axes and agents were drawn
    gen.close()
    assert [p.name for p in tmp_path.iterdir()] == ["run.mp4"]   # the temporary was renamed


def test_gif_frames_and_size(minco_result, tmp_path):
    Image = pytest.importorskip("PIL.Image")
    out = tmp_path / "run"                     # the suffix is added
    res = export(minco_result, "gif", out, fps=10, seconds=20.0, size=(200, 150), progress=False)
    assert res.paths == [tmp_path / "run.gif"]
    with Image.open(tmp_path / "run.gif") as im:
        # the 7 s run is shorter than 20 s: real time, 70 frames
        assert im.n_frames == 70 and im.size == (200, 150)
        assert im.info["duration"] == 100       # ms per frame at 10 fps


def test_frame_times_cover_the_run():
    t = np.arange(0.0, 20.0 + 1e-9, 0.01)
    k = frame_times(t, fps=30, seconds=10)
    assert k.size == 300 and k[0] == 0 and k[-1] == t.size - 1 and np.all(np.diff(k) > 0)


def test_odd_size_refused_for_mp4(result_002, tmp_path):
    with pytest.raises(ConfigError, match="--size"):
        export(result_002, "mp4", tmp_path / "x.mp4", size="321x240", progress=False)
    with pytest.raises(ConfigError, match="--size"):
        export(result_002, "gif", tmp_path / "x.gif", size="big", progress=False)
    assert not any(tmp_path.iterdir())
