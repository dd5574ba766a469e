"""A reader of netCDF classic files: CDF-1 (classic), CDF-2 (64-bit offset) and CDF-5
(64-bit data), the formats of "The NetCDF Classic Format Specification".

Enough for Exodus II (exodus.py): the header's dimensions, global and variable
attributes and variables, and each variable's values read on demand. netCDF-4 files are
HDF5 and are read with h5py instead; bundling the netCDF4 module would bring its C
libraries along for what this file does in pure Python.

The layout, all big-endian:

    header  = magic numrecs dim_list gatt_list var_list
    magic   = 'C' 'D' 'F' version          (1, 2 or 5)
    numrecs = count of records             (0xFFFF..FF while streaming: from the file size)
    list    = tag count items | 0 0        (tags: dimension 10, variable 11, attribute 12)
    dim     = name length                  (length 0: the record dimension)
    attr    = name type count values       (padded to 4 bytes)
    var     = name ndims dimids vatt_list type vsize begin

Names are a count and the bytes, padded to 4. Counts, lengths, dimension ids and numrecs
are 32-bit in CDF-1 and CDF-2 and 64-bit in CDF-5; `begin` is 32-bit in CDF-1 only.
A variable whose first dimension is the record dimension is stored one slab per record,
records interleaving all such variables: record r of a variable starts at
begin + r * (sum of the record variables' vsize); with a single record variable its
slabs are not padded to 4 bytes.
"""

from __future__ import annotations

import dataclasses
import mmap
from pathlib import Path

import numpy as np

from ..volume import ReaderError

MAGIC = b"CDF"
VERSIONS = (1, 2, 5)  # the byte after MAGIC: CDF-1 (classic), CDF-2 (64-bit offset), CDF-5 (64-bit data)
_DIMENSION, _VARIABLE, _ATTRIBUTE = 10, 11, 12
# numrecs of a file still being written ("streaming"), per version: the count follows from the size.
_STREAMING = dict(zip(VERSIONS, (0xFFFFFFFF, 0xFFFFFFFF, 0xFFFFFFFFFFFFFFFF)))

# nc_type -> numpy big-endian dtype (1-6 classic, 7-11 CDF-5 only).
_TYPES = {1: ">i1", 2: "S1", 3: ">i2", 4: ">i4", 5: ">f4", 6: ">f8", 7: ">u1", 8: ">u2", 9: ">u4", 10: ">i8", 11: ">u8"}


@dataclasses.dataclass
class Variable:
    """A variable of the header: where its values lie and how they read (`NetCDFClassic.read`)."""

    name: str
    dimensions: tuple[str, ...]
    shape: tuple[int, ...]
    attributes: dict
    dtype: np.dtype
    begin: int
    is_record: bool


class NetCDFClassic:
    """An open classic netCDF file: `dimensions`, `attributes`, `variables`, `read(name)`."""

    def __init__(self, path):
        self.path = Path(path)
        try:
            with open(self.path, "rb") as f:
                self._data = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except (OSError, ValueError) as exc:  # ValueError: mmap of an empty file
            raise ReaderError(f"{self.path}: cannot read it as netCDF ({exc})") from exc
        self._at = 0
        try:
            self._parse_header()
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        self._data.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- header --------------------------------------------------------------------------

    def _bytes(self, n: int) -> bytes:
        if self._at + n > len(self._data):
            raise ReaderError(f"{self.path}: netCDF header cut short at byte {len(self._data)} (truncated file?)")
        chunk = self._data[self._at : self._at + n]
        self._at += n
        return chunk

    def _int(self, size: int = 4) -> int:
        return int.from_bytes(self._bytes(size), "big")

    def _count(self) -> int:
        return self._int(self._count_size)

    def _name(self) -> str:
        n = self._count()
        text = self._bytes(n).decode("utf-8", "replace")
        self._bytes(-n % 4)
        return text

    def _values(self, nc_type: int, count: int):
        if nc_type not in _TYPES:
            raise ReaderError(f"{self.path}: unknown netCDF data type {nc_type} in the header")
        dtype = np.dtype(_TYPES[nc_type])
        raw = self._bytes(count * dtype.itemsize)
        self._bytes(-len(raw) % 4)
        if nc_type == 2:
            return raw.split(b"\0")[0].decode("utf-8", "replace")
        return np.frombuffer(raw, dtype=dtype).astype(dtype.newbyteorder("="))

    def _list(self, expected_tag: int, item):
        tag, count = self._int(), self._count()
        if tag == 0 and count == 0:
            return []
        if tag != expected_tag:
            raise ReaderError(f"{self.path}: corrupt netCDF header (tag {tag} where {expected_tag} was expected)")
        return [item() for _ in range(count)]

    def _attribute(self):
        name = self._name()
        nc_type = self._int()
        return name, self._values(nc_type, self._count())

    def _parse_header(self) -> None:
        magic = self._data[:4]
        if len(magic) < 4 or magic[:3] != MAGIC or magic[3] not in _STREAMING:
            raise ReaderError(f"{self.path}: not a netCDF classic file (it starts with {bytes(magic)!r})")
        self.version = magic[3]
        self._at = 4
        self._count_size = 8 if self.version == 5 else 4
        numrecs = self._count()
        dims = self._list(_DIMENSION, lambda: (self._name(), self._count()))
        self.dimensions = dict(dims)
        record_dims = [name for name, length in dims if length == 0]
        self.attributes = dict(self._list(_ATTRIBUTE, self._attribute))
        names = [name for name, _ in dims]
        variables = self._list(_VARIABLE, lambda: self._variable(names, record_dims))
        self.variables = {v.name: v for v in variables}
        record_vars = [v for v in variables if v.is_record]
        self._record_size = sum(self._vsize(v, len(record_vars)) for v in record_vars)
        if numrecs == _STREAMING[self.version]:
            numrecs = 0
            if record_vars and self._record_size:
                first = min(v.begin for v in record_vars)
                numrecs = max(0, (len(self._data) - first) // self._record_size)
        self.numrecs = numrecs
        for name in record_dims:
            self.dimensions[name] = numrecs
        for v in record_vars:
            v.shape = (numrecs,) + v.shape[1:]

    def _variable(self, dim_names, record_dims) -> Variable:
        name = self._name()
        dimids = [self._count() for _ in range(self._count())]
        if any(d >= len(dim_names) for d in dimids):
            raise ReaderError(f"{self.path}: variable {name!r} refers to a dimension the header does not define")
        attributes = dict(self._list(_ATTRIBUTE, self._attribute))
        nc_type = self._int()
        if nc_type not in _TYPES:
            raise ReaderError(f"{self.path}: variable {name!r} has unknown netCDF data type {nc_type}")
        self._count()  # vsize: recomputed from the shape (it saturates for huge variables)
        begin = self._int(4 if self.version == 1 else 8)
        dimensions = tuple(dim_names[d] for d in dimids)
        is_record = bool(dimensions) and dimensions[0] in record_dims
        shape = tuple(0 if d in record_dims else self.dimensions[d] for d in dimensions)
        return Variable(name, dimensions, shape, attributes, np.dtype(_TYPES[nc_type]), begin, is_record)

    @staticmethod
    def _vsize(v: Variable, n_record_vars: int) -> int:
        """Bytes of one record's slab of `v` (the spec pads it to 4 unless it is the only one)."""
        size = int(np.prod(v.shape[1:], dtype=np.int64)) * v.dtype.itemsize
        return size if n_record_vars == 1 else size + (-size % 4)

    # --- data ----------------------------------------------------------------------------

    def read(self, name: str) -> np.ndarray:
        """All values of variable `name` in native byte order (char arrays as bytes 'S1')."""
        if name not in self.variables:
            raise ReaderError(f"{self.path}: no netCDF variable {name!r}")
        v = self.variables[name]
        if not v.is_record:
            count = int(np.prod(v.shape, dtype=np.int64))
            return self._array(v, v.begin, count).reshape(v.shape)
        slab = int(np.prod(v.shape[1:], dtype=np.int64))
        records = [self._array(v, v.begin + r * self._record_size, slab) for r in range(v.shape[0])]
        return np.stack(records).reshape(v.shape) if records else np.empty(v.shape, dtype=v.dtype)

    def _array(self, v: Variable, begin: int, count: int) -> np.ndarray:
        end = begin + count * v.dtype.itemsize
        if begin < 0 or end > len(self._data):
            raise ReaderError(
                f"{self.path}: variable {v.name!r} lies at bytes {begin}..{end}, past the end of the "
                f"{len(self._data)}-byte file (truncated file?)"
            )
        values = np.frombuffer(self._data, dtype=v.dtype, count=count, offset=begin)
        return values.astype(v.dtype.newbyteorder("=")) if v.dtype.kind != "S" else values.copy()
