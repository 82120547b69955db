"""Binary recordings: MATLAB .mat (scipy for v4 to v7, h5py for v7.3, which is
HDF5), numpy .npz, and Parquet (pyarrow). Each reader refuses a file whose
arrays hold more than the caller's byte limit before it reads them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._errors import ParameterError

_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"

_MATLAB_NUMERIC = {
    "double",
    "single",
    "int8",
    "int16",
    "int32",
    "int64",
    "uint8",
    "uint16",
    "uint32",
    "uint64",
    "logical",
}
"""MATLAB classes read as numbers (``MATLAB_class`` of a v7.3 dataset); any other
(char, cell, struct, function handle) is a variable that is not numeric."""

_SAVE_AS_V7 = "save it from MATLAB with save(..., '-v7') or export the columns to CSV"


def too_large(path, size: str, limit: int) -> ParameterError:
    """The refusal of a recording over the byte limit, naming the option that
    lifts it."""
    mib = f" ({limit / 2**20:.4g} MiB)" if limit >= 2**20 else ""
    return ParameterError(
        f"path: {path} is {size}; a recording may have at most {limit} bytes{mib}; "
        f"pass max_bytes= (a larger number of bytes) to read it"
    )


def is_hdf5(path: Path) -> bool:
    """Whether the file is HDF5 (MATLAB v7.3 writes one): its signature sits at
    byte 0 or, after MATLAB's 512-byte text header, at byte 512."""
    with open(path, "rb") as fh:
        head = fh.read(520)
    return head[:8] == _HDF5_SIGNATURE or head[512:520] == _HDF5_SIGNATURE


def load_variables(path: Path, format: str, limit: int) -> dict:
    """The numeric variables of a .mat or .npz file by name, as numpy arrays in
    MATLAB's shape (rows x columns)."""
    if format == "mat":
        if is_hdf5(path):
            return _load_matlab_hdf5(path, limit)
        from scipy.io import loadmat  # deferred: only for .mat files (slow import)

        try:
            d = loadmat(str(path))
        except Exception as exc:  # scipy raises ValueError, TypeError, MatReadError...
            raise ParameterError(
                f"path: cannot read {path} as a MATLAB .mat file ({exc})"
            ) from None
        return {k: v for k, v in d.items() if not k.startswith("__")}
    try:
        with np.load(path, allow_pickle=False) as z:
            size = sum(i.file_size for i in z.zip.infolist())
            if size > limit:
                raise too_large(path, f"{size} bytes uncompressed", limit)
            return {k: z[k] for k in z.files}
    except ParameterError:
        raise
    except Exception as exc:
        raise ParameterError(f"path: cannot read {path} as a numpy .npz file ({exc})") from None


def _load_matlab_hdf5(path: Path, limit: int) -> dict:
    """The variables of a MATLAB v7.3 file. MATLAB writes an m x n array as an
    HDF5 dataset of shape (n, m) (column-major order), so each is transposed
    back; a dataset without a ``MATLAB_class`` (an HDF5 file from elsewhere) is
    read as stored. Variables that are not numeric (char, cell, struct) are kept
    as a placeholder, so that selecting one says so."""
    try:
        import h5py  # deferred: optional (the hystcomp[mat] extra), for v7.3 files only
    except ImportError:
        raise ParameterError(
            f"path: {path} is a MATLAB v7.3 file (HDF5), which scipy cannot read: "
            f'install h5py (pip install "hystcomp[mat]") to read it, or {_SAVE_AS_V7}'
        ) from None
    try:
        with h5py.File(path, "r") as f:
            arrays, others = {}, {}
            for name, obj in f.items():
                if name.startswith("#"):  # MATLAB's own references and subsystem
                    continue
                cls = obj.attrs.get("MATLAB_class") if isinstance(obj, h5py.Dataset) else None
                cls = cls.decode() if isinstance(cls, bytes) else cls
                numeric = isinstance(obj, h5py.Dataset) and obj.dtype.kind in "biuf"
                if numeric and (cls is None or cls in _MATLAB_NUMERIC):
                    if obj.attrs.get("MATLAB_empty", 0):
                        others[name] = np.zeros((0, 0))
                    else:
                        arrays[name] = obj
                else:
                    others[name] = np.empty((1, 1), dtype=object)
            size = sum(ds.size * ds.dtype.itemsize for ds in arrays.values())
            if size > limit:
                raise too_large(path, f"{size} bytes of arrays", limit)
            out = {}
            for name, ds in arrays.items():
                a = ds[()]
                out[name] = np.asarray(a).T if "MATLAB_class" in ds.attrs else np.asarray(a)
            return {**others, **out}
    except ParameterError:
        raise
    except Exception as exc:  # h5py raises OSError, KeyError, TypeError...
        raise ParameterError(
            f"path: {path} is a MATLAB v7.3 file (HDF5) that h5py cannot read ({exc}); "
            f"{_SAVE_AS_V7}"
        ) from None


def read_parquet(path: Path, select, limit: int):
    """``(columns, header)`` of a Parquet recording: the columns ``select(header,
    ncol)`` names (a dict from parameter to index), read as float64 (a null is
    NaN) into a dict from index to array, and the column names."""
    try:
        import pyarrow as pa  # deferred: optional (hystcomp[parquet]), slow to import
        import pyarrow.compute as pc  # deferred: as pyarrow
        import pyarrow.parquet as pq  # deferred: as pyarrow
    except ImportError:
        raise ParameterError(
            f'path: {path} is a Parquet file, which needs pyarrow: pip install "hystcomp[parquet]"'
        ) from None
    try:
        pf = pq.ParquetFile(path)
    except Exception as exc:  # pyarrow raises ArrowInvalid, OSError...
        raise ParameterError(f"path: cannot read {path} as a Parquet file ({exc})") from None
    schema = pf.schema_arrow
    header = list(schema.names)
    wanted = select(header, len(header))
    for name, j in wanted.items():
        kind = schema.field(j).type
        if not (pa.types.is_integer(kind) or pa.types.is_floating(kind)):
            raise ParameterError(
                f"{name}: column {header[j]!r} holds {kind}, not numbers; expected "
                "integer or floating-point samples (time as seconds)"
            )
    indices = sorted(set(wanted.values()))
    size = pf.metadata.num_rows * 8 * len(indices)
    if size > limit:
        raise too_large(path, f"{size} bytes of float64 samples in the columns read", limit)
    try:
        table = pf.read(columns=[header[j] for j in indices])
        cols = {
            j: pc.cast(table.column(header[j]), pa.float64(), safe=False).to_numpy()
            for j in indices
        }
    except Exception as exc:  # a corrupt page, a name given twice
        raise ParameterError(f"path: cannot read {path} as a Parquet file ({exc})") from None
    return {j: np.array(a, dtype=float) for j, a in cols.items()}, header
