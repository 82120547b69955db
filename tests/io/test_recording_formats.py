"""Recordings beyond text: the byte limit and ``max_bytes``, Parquet files
(pyarrow) and MATLAB v7.3 files (HDF5, through h5py), each read back against
the arrays written, with the same column and variable selection as CSV and
.mat files, and every refusal naming what to do."""

from __future__ import annotations

import builtins

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hystcomp
from hystcomp import ParameterError
from hystcomp.io import _recording

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")
h5py = pytest.importorskip("h5py")


# ------------------------------------------------------------------ max_bytes
def test_max_bytes_lifts_the_default_limit_and_the_refusal_names_it(tmp_path, monkeypatch):
    path = tmp_path / "r.csv"
    path.write_text("u,y\n" + "1,2\n" * 100)
    size = path.stat().st_size
    with pytest.raises(
        ParameterError, match=rf"r\.csv is {size} bytes; .* at most 100 bytes.*max_bytes="
    ):
        hystcomp.load_recording(path, max_bytes=100)
    assert len(hystcomp.load_recording(path, max_bytes=size)) == 100
    # the default follows MAX_RECORDING_BYTES (256 MiB)
    big = tmp_path / "big.csv"
    with open(big, "wb") as f:  # sparse: nothing is written, nothing may be read
        f.truncate(_recording.MAX_RECORDING_BYTES + 1)
    with pytest.raises(
        ParameterError, match=r"at most 268435456 bytes \(256 MiB\); pass max_bytes="
    ):
        hystcomp.load_recording(big)
    # lifted above the file's size, the default limit does not apply
    monkeypatch.setattr(_recording, "MAX_RECORDING_BYTES", size - 1)
    with pytest.raises(ParameterError, match="max_bytes="):
        hystcomp.load_recording(path)
    assert len(hystcomp.load_recording(path, max_bytes=size)) == 100


@pytest.mark.parametrize("bad", [0, -1, 1.5, "1000", True])
def test_max_bytes_must_be_a_positive_integer(tmp_path, bad):
    path = tmp_path / "r.csv"
    path.write_text("u,y\n1,2\n3,4\n")
    with pytest.raises(ParameterError, match="max_bytes: expected an integer"):
        hystcomp.load_recording(path, max_bytes=bad)


def test_max_bytes_bounds_what_a_compressed_file_holds(tmp_path):
    n = 10_000
    npz = tmp_path / "r.npz"
    np.savez_compressed(npz, u=np.zeros(n), y=np.zeros(n))
    with pytest.raises(ParameterError, match=r"r\.npz is \d+ bytes uncompressed.*max_bytes="):
        hystcomp.load_recording(npz, max_bytes=50_000)
    pqf = tmp_path / "r.parquet"
    pq.write_table(pa.table({"u": np.zeros(n), "y": np.zeros(n), "z": np.zeros(n)}), pqf)
    assert pqf.stat().st_size < 50_000  # zeros compress well
    with pytest.raises(ParameterError, match=rf"is {2 * 8 * n} bytes of float64 samples"):
        hystcomp.load_recording(pqf, max_bytes=50_000)  # two columns read, not three
    assert len(hystcomp.load_recording(pqf, max_bytes=2 * 8 * n)) == n
    mat = tmp_path / "r.mat"
    _write_v73(mat, {"u": np.zeros((n, 1)), "y": np.zeros((n, 1))}, compression="gzip")
    with pytest.raises(ParameterError, match=rf"is {2 * 8 * n} bytes of arrays"):
        hystcomp.load_recording(mat, max_bytes=50_000)


# ------------------------------------------------------------------ Parquet
def _parquet(path, columns: dict):
    pq.write_table(pa.table(columns), path)
    return path


def test_parquet_columns_by_name_index_and_default(tmp_path):
    rng = np.random.default_rng(0)
    n = 300
    t = np.arange(n) * 1e-3
    u, y, z = rng.standard_normal((3, n))
    path = _parquet(tmp_path / "r.parquet", {"time": t, "u": u, "z": z, "y": y})
    rec = hystcomp.load_recording(path)
    assert rec.u.tobytes() == u.tobytes() and rec.y.tobytes() == y.tobytes()
    np.testing.assert_array_equal(rec.t, t)
    assert rec.dt == pytest.approx(1e-3) and rec.metadata["format"] == "parquet"
    assert rec.metadata["header"] == ["time", "u", "z", "y"]
    assert rec.metadata["columns"] == {"u": "u", "y": "y", "t": "time"}
    by_index = hystcomp.load_recording(path, u=2, y=-1, t=0, dt=0.5)  # dt= wins over t
    np.testing.assert_array_equal(by_index.u, z)
    np.testing.assert_array_equal(by_index.y, y)
    np.testing.assert_array_equal(by_index.t, t)
    assert by_index.dt == 0.5
    # the suffix .pq, or format= for any name
    other = tmp_path / "r.data"
    other.write_bytes(path.read_bytes())
    np.testing.assert_array_equal(hystcomp.load_recording(other, format="parquet").u, u)
    pqs = tmp_path / "r.pq"
    pqs.write_bytes(path.read_bytes())
    np.testing.assert_array_equal(hystcomp.load_recording(pqs, y="z").y, z)


def test_parquet_reads_what_the_same_table_as_csv_reads(tmp_path):
    rng = np.random.default_rng(1)
    cols = {"u": rng.standard_normal(200), "y": rng.integers(-50, 50, 200), "w": rng.random(200)}
    a = hystcomp.load_recording(_parquet(tmp_path / "r.parquet", cols), u="w", y=1)
    df = __import__("pandas").DataFrame(cols)
    df.to_csv(tmp_path / "r.csv", index=False, float_format="%.17g")
    b = hystcomp.load_recording(tmp_path / "r.csv", u="w", y=1)
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.y, b.y)
    assert a.y.dtype == np.float64


def test_parquet_nulls_and_nan_options(tmp_path):
    path = _parquet(
        tmp_path / "r.parquet", {"u": pa.array([1.0, None, 3.0, 4.0]), "y": [1, 2, 3, None]}
    )
    with pytest.raises(ParameterError, match=r"nan: 2 row\(s\) .*data row 1; pass nan='drop'"):
        hystcomp.load_recording(path)
    rec = hystcomp.load_recording(path, nan="drop")
    np.testing.assert_array_equal(rec.u, [1.0, 3.0])
    assert rec.metadata["dropped_rows"] == [1, 3]


def test_parquet_refusals_name_the_column(tmp_path):
    path = _parquet(
        tmp_path / "r.parquet",
        {"u": [1.0, 2.0, 3.0], "y": [2.0, 3.0, 4.0], "note": ["a", "b", "c"], "ok": [True] * 3},
    )
    with pytest.raises(
        ParameterError, match=r"y: no column named 'out'; the header has \['u', 'y', 'note', 'ok'\]"
    ):
        hystcomp.load_recording(path, y="out")
    with pytest.raises(ParameterError, match=r"u: column 7 does not exist; the file has 4 columns"):
        hystcomp.load_recording(path, u=7)
    with pytest.raises(ParameterError, match=r"y: column 'note' holds string, not numbers"):
        hystcomp.load_recording(path, y="note")
    with pytest.raises(ParameterError, match=r"t: column 'ok' holds bool, not numbers"):
        hystcomp.load_recording(path, t=3)
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(b"PAR1 not really")
    with pytest.raises(ParameterError, match=r"cannot read .*bad\.parquet as a Parquet file"):
        hystcomp.load_recording(bad)


def test_parquet_without_pyarrow_says_what_to_install(tmp_path, monkeypatch):
    path = _parquet(tmp_path / "r.parquet", {"u": [1.0, 2.0], "y": [3.0, 4.0]})
    _without(monkeypatch, "pyarrow")
    with pytest.raises(
        ParameterError,
        match=r'Parquet file, which needs pyarrow: pip install "hystcomp\[parquet\]"',
    ):
        hystcomp.load_recording(path)


def _without(monkeypatch, package: str) -> None:
    """Imports of ``package`` (and its submodules) fail, as when it is not installed."""
    real = builtins.__import__

    def fake(name, *args, **kwargs):
        if name == package or name.startswith(package + "."):
            raise ImportError(f"No module named {name!r}")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake)


# ------------------------------------------------------------------ MATLAB v7.3
_CLASSES = {np.float64: "double", np.float32: "single", np.int32: "int32", np.uint8: "uint8"}


def _write_v73(path, variables: dict, **dataset_options) -> None:
    """A file laid out as MATLAB's save(..., '-v7.3') writes one: a 512-byte text
    header, then HDF5 with each m x n array stored as an n x m dataset (MATLAB's
    column-major order) tagged with its MATLAB class. Strings are char arrays
    (uint16 codes), as MATLAB writes them."""
    with h5py.File(path, "w", userblock_size=512) as f:
        for name, value in variables.items():
            if isinstance(value, str):
                codes = np.array([[ord(c) for c in value]], dtype=np.uint16).T
                ds = f.create_dataset(name, data=codes)
                ds.attrs["MATLAB_class"] = np.bytes_("char")
                continue
            a = np.atleast_2d(np.asarray(value))
            ds = f.create_dataset(name, data=a.T, **dataset_options)
            ds.attrs["MATLAB_class"] = np.bytes_(_CLASSES[a.dtype.type])
        f.create_group("#refs#")
    header = (
        b"MATLAB 7.3 MAT-file, Platform: GLNXA64, "
        b"Created on: Thu Dec 24 00:00:00 2026 HDF5 schema 1.00 ."
    )
    with open(path, "r+b") as fh:
        fh.write(header.ljust(116, b" ") + bytes(8) + b"\x00\x02IM")


def test_v73_vectors_are_read_as_the_v7_path_reads_them(tmp_path):
    """The same variables saved by scipy (v5, read by scipy.io.loadmat) and laid
    out as v7.3 (read by h5py) give the same recording: column and row vectors,
    a scalar sample time, integer classes."""
    from scipy.io import savemat

    rng = np.random.default_rng(2)
    n = 257
    variables = {
        "vin": rng.standard_normal((n, 1)),  # a column vector
        "xout": rng.standard_normal((1, n)),  # a row vector
        "counts": rng.integers(0, 1000, (n, 1)).astype(np.int32),
        "Ts": np.array([[2e-4]]),
    }
    v5, v73 = tmp_path / "v5.mat", tmp_path / "v73.mat"
    savemat(v5, variables)
    _write_v73(v73, variables)
    assert v73.read_bytes()[:19] == b"MATLAB 7.3 MAT-file"
    for y in ("xout", "counts"):
        a = hystcomp.load_recording(v5, u="vin", y=y)
        b = hystcomp.load_recording(v73, u="vin", y=y)
        assert a.u.tobytes() == b.u.tobytes() == variables["vin"].ravel().tobytes()
        np.testing.assert_array_equal(b.y, variables[y].ravel())
        assert a.y.tobytes() == b.y.tobytes()
        assert a.dt == b.dt == 2e-4
        assert a.metadata["variables"] == b.metadata["variables"]


def test_v73_matrix_columns_are_matlab_columns(tmp_path):
    n = 50
    data = np.column_stack([np.arange(n) * 1e-3, np.sin(np.arange(n)), np.cos(np.arange(n))])
    path = tmp_path / "m.mat"
    _write_v73(path, {"data": data, "label": "stage 3"})
    rec = hystcomp.load_recording(path, u=1, y=2, t=0)
    np.testing.assert_array_equal(rec.u, data[:, 1])
    np.testing.assert_array_equal(rec.y, data[:, 2])
    assert rec.dt == pytest.approx(1e-3)
    with pytest.raises(ParameterError, match=r"u: variable 'label' is not numeric"):
        hystcomp.load_recording(path, u="label", y=2)
    with pytest.raises(
        ParameterError, match=r"y: no variable 'y' in the file; it holds \['data', 'label'\]"
    ):
        hystcomp.load_recording(path, u=1)
    with pytest.raises(ParameterError, match=r"y: column 3 does not exist; the file has 3 columns"):
        hystcomp.load_recording(path, u=1, y=3)


@given(
    n=st.integers(2, 40),
    columns=st.integers(2, 4),
    as_rows=st.booleans(),
    kind=st.sampled_from([np.float64, np.float32, np.int32]),
)
def test_v73_round_trips_what_was_written(tmp_path_factory, n, columns, as_rows, kind):
    rng = np.random.default_rng(n * 7 + columns)
    data = (rng.standard_normal((n, columns)) * 100).astype(kind)
    u, y = data[:, 0], data[:, 1]
    variables = {"u": u[None, :] if as_rows else u[:, None], "y": y[:, None], "data": data}
    path = tmp_path_factory.mktemp("mat") / "r.mat"
    _write_v73(path, variables)
    rec = hystcomp.load_recording(path)
    np.testing.assert_array_equal(rec.u, u.astype(float))
    np.testing.assert_array_equal(rec.y, y.astype(float))
    col = hystcomp.load_recording(path, u=columns - 1, y=0, matrix="data")
    np.testing.assert_array_equal(col.u, data[:, -1].astype(float))


def test_v73_without_h5py_says_what_to_install(tmp_path, monkeypatch):
    path = tmp_path / "r.mat"
    _write_v73(path, {"u": np.zeros((5, 1)), "y": np.zeros((5, 1))})
    _without(monkeypatch, "h5py")
    with pytest.raises(
        ParameterError,
        match=r"MATLAB v7\.3 file \(HDF5\), which scipy cannot read: "
        r'install h5py \(pip install "hystcomp\[mat\]"\)',
    ):
        hystcomp.load_recording(path)


def test_v73_variables_that_are_not_numbers_say_so(tmp_path):
    """A struct (an HDF5 group), an empty array and a char array are variables
    of the file, refused by name as the v7 path refuses them."""
    path = tmp_path / "r.mat"
    _write_v73(path, {"u": np.arange(4.0)[:, None], "y": np.ones((4, 1)), "note": "run 1"})
    with h5py.File(path, "r+") as f:
        f.create_group("settings").attrs["MATLAB_class"] = np.bytes_("struct")
        empty = f.create_dataset("none", data=np.array([0, 0], dtype=np.uint64))
        empty.attrs["MATLAB_class"] = np.bytes_("double")
        empty.attrs["MATLAB_empty"] = np.uint8(1)
    rec = hystcomp.load_recording(path)
    assert rec.metadata["variables"] == ["none", "note", "settings", "u", "y"]
    for name in ("settings", "note"):
        with pytest.raises(ParameterError, match=rf"y: variable '{name}' is not numeric"):
            hystcomp.load_recording(path, y=name)
    with pytest.raises(ParameterError, match=r"y: variable 'none' has shape \(0, 0\)"):
        hystcomp.load_recording(path, y="none")
