"""A reader of MATLAB level-5 ``.mat`` files for the few arrays the Victoria Park reader needs.

``scipy.io.loadmat`` is not hardened for untrusted input: corrupt files crash the interpreter
(SIGSEGV, SIGBUS) or make it allocate gigabytes (fuzz/findings/02-04). This reader checks
every tag against the bytes that are there before it reads or allocates anything, so a bad
file is a one-line ``ValueError`` ``"{path}: expected a MATLAB .mat file (level 5), ..."``.

What it reads (the MAT-File Format, "Level 5 MAT-File Format"): the 128-byte header (text,
subsystem offset, version 0x0100, endian indicator ``IM``/``MI``), then data elements, each an
8-byte tag (type, byte count) or a 4-byte "small" tag, padded to 8 bytes; ``miCOMPRESSED``
elements hold one zlib-compressed element. Of the ``miMATRIX`` variables, only those asked for
are decoded, and only real numeric arrays (any integer or float storage type, returned as
float64 in MATLAB's column-major shape) and cells of them; anything else asked for is
refused. Other variables are skipped unread.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

_HEADER = 128
_MI_MATRIX = 14
_MI_COMPRESSED = 15
# Storage types of numeric data: MAT type code -> numpy type (without byte order).
_STORAGE = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 9: "f8", 12: "i8", 13: "u8"}
_CELL_CLASS = 1
_NUMERIC_CLASSES = range(6, 16)  # double, single, int8 .. uint64
_MAX_DEPTH = 4  # cells of cells of ...: Victoria Park needs 2 levels
# zlib cannot expand more than about 1032:1; a larger claimed size is a corrupt tag.
_MAX_RATIO = 1100
_MAX_DECOMPRESSED = 1 << 31


class MatError(ValueError):
    """A structural defect of a MAT file (the caller adds the path)."""


class _Buffer:
    """Bounds-checked reads of tags and sub-elements from one byte string."""

    def __init__(self, data: bytes | memoryview, order: str) -> None:
        self.data = memoryview(data)
        self.order = order

    def tag(self, pos: int, end: int) -> tuple[int, int, int, int]:
        """(type, byte count, start of payload, end of payload) of the element at ``pos``."""
        if end - pos < 8:
            raise MatError(f"a data element at byte {pos} is cut off ({end - pos} bytes left, a tag needs 8)")
        first, second = struct.unpack_from(self.order + "II", self.data, pos)
        small = first >> 16
        if small:  # small data element: byte count in the upper half, data in the tag
            if small > 4:
                raise MatError(f"a small data element at byte {pos} claims {small} bytes (at most 4)")
            return first & 0xFFFF, small, pos + 4, pos + 4 + small
        if second > end - pos - 8:
            raise MatError(f"a data element at byte {pos} claims {second} bytes, {end - pos - 8} are left")
        return first, second, pos + 8, pos + 8 + second


def _sub(buf: _Buffer, pos: int, end: int) -> tuple[int, memoryview, int]:
    """(type, payload, start of the next element) of the sub-element at ``pos``."""
    mdtype, _, a, b = buf.tag(pos, end)
    nxt = pos + 8 if b <= pos + 8 else b + (-(b - a)) % 8
    return mdtype, buf.data[a:b], min(nxt, end)


def _matrix(buf: _Buffer, pos: int, end: int, depth: int, want: bool):
    """Decode the miMATRIX payload in ``[pos, end)``: (name, value or None when not wanted)."""
    if pos == end:  # an empty element (written for empty cells)
        return "", np.zeros((0, 0))
    mdtype, flags, pos = _sub(buf, pos, end)
    if mdtype != 6 or len(flags) != 8:
        raise MatError("a matrix without its array-flags sub-element")
    flags0 = struct.unpack_from(buf.order + "I", flags, 0)[0]
    cls, is_complex = flags0 & 0xFF, bool(flags0 & 0x800)
    mdtype, dims_raw, pos = _sub(buf, pos, end)
    if mdtype != 5 or len(dims_raw) % 4 or len(dims_raw) < 8:
        raise MatError("a matrix without a dimensions sub-element of at least 2 int32")
    dims = tuple(int(d) for d in np.frombuffer(dims_raw, dtype=buf.order + "i4"))
    if min(dims) < 0:
        raise MatError(f"a matrix with negative dimensions {dims}")
    mdtype, name_raw, pos = _sub(buf, pos, end)
    if mdtype != 1:
        raise MatError("a matrix without its name sub-element")
    name = bytes(name_raw).decode("latin1")
    if not want:
        return name, None
    count = 1
    for d in dims:
        count *= d
    if cls == _CELL_CLASS:
        if depth >= _MAX_DEPTH:
            raise MatError(f"cells nested deeper than {_MAX_DEPTH}")
        if count * 8 > end - pos:
            raise MatError(f"a cell {dims} with {count} entries in {end - pos} bytes")
        cells = np.empty(count, dtype=object)
        for i in range(count):
            mdtype, _, a, b = buf.tag(pos, end)
            if mdtype != _MI_MATRIX:
                raise MatError(f"cell entry {i + 1} of {name!r} is not a matrix (type {mdtype})")
            cells[i] = _matrix(buf, a, b, depth + 1, True)[1]
            pos = min(b + (-(b - a)) % 8, end)
        return name, cells.reshape(dims, order="F")
    if cls not in _NUMERIC_CLASSES:
        raise MatError(f"variable {name!r} is of MATLAB class {cls}, not a numeric array or cell")
    if is_complex:
        raise MatError(f"variable {name!r} is complex, not real")
    mdtype, real, pos = _sub(buf, pos, end)
    if mdtype not in _STORAGE:
        raise MatError(f"variable {name!r} has data of type {mdtype}, not a numeric type")
    dtype = np.dtype(buf.order + _STORAGE[mdtype])
    if len(real) != count * dtype.itemsize:
        raise MatError(f"variable {name!r} of shape {dims} holds {len(real)} bytes of {dtype.name}, expected {count * dtype.itemsize}")
    values = np.frombuffer(real, dtype=dtype).astype(np.float64)
    return name, values.reshape(dims, order="F")


def _inflate(buf: _Buffer, a: int, b: int) -> bytes:
    z = zlib.decompressobj()
    compressed = buf.data[a:b]
    try:
        head = z.decompress(compressed, 8)
        if len(head) < 8:
            raise MatError(f"a compressed element at byte {a - 8} does not hold a tag")
        _, n = struct.unpack(buf.order + "II", head)
        total = 8 + n
        if total > min(_MAX_RATIO * len(compressed) + 64, _MAX_DECOMPRESSED):
            raise MatError(f"a compressed element of {len(compressed)} bytes claims {total} bytes unpacked")
        body = z.decompress(z.unconsumed_tail, total - 8)
    except zlib.error as exc:
        raise MatError(f"a compressed element at byte {a - 8} is not valid zlib data ({exc})") from None
    if len(body) != total - 8:
        raise MatError(f"a compressed element at byte {a - 8} unpacks to {8 + len(body)} bytes, its tag claims {total}")
    return head + body


def read_mat(path: Path, names: set[str]) -> dict:
    """The variables ``names`` of a level-5 MAT file that has them (others are skipped).

    Returns a dict like ``scipy.io.loadmat``'s: numeric arrays as float64 in their MATLAB
    shape, cells as object arrays. Raises ``ValueError`` ``"{path}: expected ..."`` for
    anything that is not a well-formed level-5 file.
    """
    path = Path(path)
    data = path.read_bytes()
    try:
        return _read(data, names)
    except MatError as exc:
        raise ValueError(f"{path}: expected a MATLAB .mat file (level 5), got {exc}") from None


def _read(data: bytes, names: set[str]) -> dict:
    if len(data) < _HEADER:
        raise MatError(f"{len(data)} bytes, less than the 128-byte header")
    indicator = data[126:128]
    if indicator == b"IM":
        order = "<"
    elif indicator == b"MI":
        order = ">"
    else:
        if data.startswith(b"MATLAB 7.3"):
            raise MatError("a version 7.3 (HDF5) file; save it with -v7")
        raise MatError(f"endian indicator {bytes(indicator)!r} at byte 126 instead of 'IM' or 'MI'")
    version = struct.unpack_from(order + "H", data, 124)[0]
    if version != 0x0100:
        raise MatError(f"version 0x{version:04x} instead of 0x0100")
    buf = _Buffer(data, order)
    out: dict = {}
    pos = _HEADER
    end = len(data)
    while pos < end:
        if end - pos < 8 and not any(data[pos:end]):
            break  # zero padding at the end
        mdtype, _, a, b = buf.tag(pos, end)
        if mdtype == _MI_COMPRESSED:
            inner = _Buffer(_inflate(buf, a, b), order)
            t, _, ia, ib = inner.tag(0, len(inner.data))
            if t != _MI_MATRIX:
                raise MatError(f"a compressed element at byte {pos} holds type {t}, not a matrix")
            name, _ = _matrix(inner, ia, ib, 0, False)
            if name in names:
                out[name] = _matrix(inner, ia, ib, 0, True)[1]
            pos = b  # compressed elements are not padded
        elif mdtype == _MI_MATRIX:
            name, _ = _matrix(buf, a, b, 0, False)
            if name in names:
                out[name] = _matrix(buf, a, b, 0, True)[1]
            pos = min(b + (-(b - a)) % 8, end)
        else:
            raise MatError(f"a top-level element of type {mdtype} at byte {pos}, not a matrix")
    return out
