"""Result files (quadswarm.io.results): the time series are written losslessly with the shuffle and zlib
filters, read back with h5py (the real HDF5 library) and with read_result."""
import h5py
import numpy as np
import xarray as xr

from quadswarm.io.results import read_result, write_result


def _dataset():
    rng = np.random.default_rng(3)
    pos = rng.normal(size=(50, 4, 3, 3)).cumsum(axis=0)
    pos[7, 1, 2] = np.nan                         # a run that ended: NaN after its horizon
    pos[9, 0, 0] = np.inf
    return xr.Dataset({"position": (("time", "run", "agent", "axis"), pos),
                       "status": (("run",), np.array([0, 1, 0, 2]))})


def test_time_series_are_shuffled_deflated_and_read_back_bit_for_bit(tmp_path):
    ds = _dataset()
    write_result(ds, tmp_path / "r.nc")
    with h5py.File(tmp_path / "r.nc", "r") as f:
        var = f["position"]
        assert var.shuffle and var.compression == "gzip" and var.compression_opts == 1
        assert f["status"].compression is None          # a per-run label: not compressed
    back = read_result(tmp_path / "r.nc")
    assert np.array_equal(back.position.values, ds.position.values, equal_nan=True)
    assert back.status.values.tolist() == [0, 1, 0, 2]


def test_uncompressed_files_have_no_filters(tmp_path):
    write_result(_dataset(), tmp_path / "u.nc", compress=False)
    with h5py.File(tmp_path / "u.nc", "r") as f:
        assert not f["position"].shuffle and f["position"].compression is None


def test_an_atomically_written_file_has_the_permissions_of_an_ordinary_one(tmp_path):
    import os
    import stat

    from quadswarm.io.results import atomic_write
    old = os.umask(0o022)
    try:
        p = atomic_write(tmp_path / "a.json", lambda q: q.write_text("{}"))
        ordinary = tmp_path / "b.json"
        ordinary.write_text("{}")
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == stat.S_IMODE(ordinary.stat().st_mode) == 0o644
