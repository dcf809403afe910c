"""Measured-signal readers: .csv, .npy, HDF5 and .mat, with stated fs/rpm handling."""

import h5py
import numpy as np
import pytest
from scipy.io import savemat

from epicycle.dsp.io import read_signal, resolve


@pytest.fixture
def sig(rng):
    return rng.standard_normal(500)


def test_npy(tmp_path, sig):
    np.save(tmp_path / "x.npy", sig)
    m = read_signal(tmp_path / "x.npy")
    np.testing.assert_array_equal(m.signal, sig)
    assert m.fs is None and m.rpm is None


def test_csv_with_header_and_channel(tmp_path, sig):
    lines = ["time,acc_de,acc_fe"] + [f"{i},{float(v)!r},{float(2 * v)!r}" for i, v in enumerate(sig)]
    (tmp_path / "x.csv").write_text("\n".join(lines))
    m = read_signal(tmp_path / "x.csv", channel="acc_fe")
    np.testing.assert_allclose(m.signal, 2 * sig)
    with pytest.raises(ValueError, match="several channels"):
        read_signal(tmp_path / "x.csv")
    with pytest.raises(ValueError, match="'nope' not found"):
        read_signal(tmp_path / "x.csv", channel="nope")


def test_hdf5_reads_fs_from_attributes(tmp_path, sig):
    with h5py.File(tmp_path / "x.h5", "w") as fh:
        g = fh.create_group("signals")
        g.attrs["fs"] = 10000.0
        g.create_dataset("carrier_speed", data=sig)
    m = read_signal(tmp_path / "x.h5", channel="signals/carrier_speed")
    assert m.fs == 10000.0
    np.testing.assert_array_equal(m.signal, sig)


def test_mat_cwru_style(tmp_path, sig):
    savemat(tmp_path / "x.mat", {"X001_DE_time": sig[:, None], "X001_FE_time": sig[:, None],
                                 "X001RPM": np.array([[1797]])})
    m = read_signal(tmp_path / "x.mat")
    assert m.channel == "X001_DE_time" and m.rpm == 1797.0


def test_resolve_rules():
    assert resolve(None, 5.0, "fs", "f") == 5.0
    assert resolve(5.0, None, "fs", "f") == 5.0
    with pytest.raises(ValueError, match="contradicts"):
        resolve(4.0, 5.0, "fs", "f")
    with pytest.raises(ValueError, match="give --fs"):
        resolve(None, None, "fs", "f")


def test_unsupported_and_missing_files(tmp_path):
    (tmp_path / "x.wav").write_bytes(b"RIFF")
    with pytest.raises(ValueError, match="unsupported"):
        read_signal(tmp_path / "x.wav")
    with pytest.raises(ValueError, match="does not exist"):
        read_signal(tmp_path / "nope.npy")
