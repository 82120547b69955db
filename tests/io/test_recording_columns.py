"""load_recording with lists of columns: a recording of several inputs and outputs,
read from CSV, .npz and .mat alike, with the NaN policy per row and the errors
naming the list entry."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.io import savemat

from hystcomp import ParameterError
from hystcomp.io import Recording, load_recording


@pytest.fixture
def table():
    rng = np.random.default_rng(0)
    return rng.normal(size=(50, 6)), np.arange(50) * 1e-3


def _csv(path, data, t, header="t,u1,u2,u3,y1,y2"):
    rows = "\n".join(
        ",".join(repr(float(v)) for v in [ti, *r[:5]]) for ti, r in zip(t, data, strict=True)
    )
    path.write_text(header + "\n" + rows + "\n")
    return path


def test_csv_lists_of_columns_give_2d_signals(tmp_path, table):
    data, t = table
    rec = load_recording(_csv(tmp_path / "r.csv", data, t), u=["u1", "u2", "u3"], y=["y1", 5])
    assert rec.u.shape == (50, 3) and rec.y.shape == (50, 2) and len(rec) == 50
    assert np.array_equal(rec.u, data[:, :3]) and np.array_equal(rec.y, data[:, 3:5])
    assert rec.dt == pytest.approx(1e-3)
    one = load_recording(tmp_path / "r.csv", u="u2", y="y1")  # one column: 1-D as before
    assert one.u.shape == (50,) and np.array_equal(one.u, data[:, 1])


def test_npz_and_mat_variables(tmp_path, table):
    data, _ = table
    np.savez(tmp_path / "r.npz", a=data[:, 0], b=data[:, 1], c=data[:, 2], dt=1e-3)
    rec = load_recording(tmp_path / "r.npz", u=["a", "b"], y=["c"])
    assert rec.u.shape == (50, 2) and rec.y.shape == (50, 1) and rec.dt == 1e-3
    savemat(tmp_path / "r.mat", {"data": data})
    rec = load_recording(tmp_path / "r.mat", u=[0, 1, 2], y=[3, 4, 5])
    assert np.array_equal(rec.y, data[:, 3:])


def test_nan_rows_drop_across_the_columns(tmp_path, table):
    data, t = table
    data = data.copy()
    data[7, 2] = np.nan
    path = _csv(tmp_path / "r.csv", data, t)
    with pytest.raises(ParameterError, match="data row 7"):
        load_recording(path, u=["u1", "u2", "u3"], y=["y1"])
    rec = load_recording(path, u=["u1", "u2", "u3"], y=["y1"], nan="drop")
    assert len(rec) == 49 and rec.metadata["dropped_rows"] == [7]


def test_bad_lists_name_the_entry(tmp_path, table):
    data, t = table
    path = _csv(tmp_path / "r.csv", data, t)
    with pytest.raises(ParameterError, match=r"u\[1\]: no column named 'nope'"):
        load_recording(path, u=["u1", "nope"], y=["y1"])
    with pytest.raises(ParameterError, match="u: expected a column or a non-empty list"):
        load_recording(path, u=[], y=["y1"])
    with pytest.raises(ParameterError, match=r"y: expected 4 samples"):
        Recording(np.zeros((4, 2)), np.zeros((3, 2)))
    with pytest.raises(ParameterError, match="u: expected finite samples"):
        Recording(np.full((4, 2), np.nan), np.zeros((4, 2)))
