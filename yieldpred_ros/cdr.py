"""Plain CDR (XCDR1, little endian) for arrays of flat structs, with numpy, in bulk.

rclpy builds and reads a Python object per message element, property by property: for 200
vehicles that was most of the perception and intention callbacks' time (measured with
``tools/bench_nodes.py``). With fixed-size elements the wire layout is a numpy structured
dtype, so a whole array is read or written at once; subscriptions take ``raw=True`` bytes and
publishers accept bytes. This module knows the encoding only; ``conversions`` knows the
messages. The encoding is what rmw_fastrtps writes (XCDR1): a 4-byte encapsulation header,
then every primitive aligned to its size (at most 8) counted from the end of that header; a
string is a uint32 length that includes the terminating NUL, the bytes and the NUL; a sequence
is a uint32 count and its elements; nested structs add nothing of their own.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

import numpy as np

#: encapsulation header of little-endian plain CDR (what rmw_fastrtps publishes)
CDR_LE_HEADER = b"\x00\x01\x00\x00"

#: a struct's fields in wire order: (name, numpy type code), nested structs flattened
Fields = tuple[tuple[str, str], ...]

_HEADER = len(CDR_LE_HEADER)

#: ROS primitive type -> numpy type code (little endian on the wire)
_BASE_CODES: dict[str, str] = {
    "bool": "?",
    "byte": "u1",
    "char": "u1",
    "int8": "i1",
    "uint8": "u1",
    "int16": "<i2",
    "uint16": "<u2",
    "int32": "<i4",
    "uint32": "<u4",
    "int64": "<i8",
    "uint64": "<u8",
    "float32": "<f4",
    "float64": "<f8",
}


def fields_of(store: Any, typename: str) -> Fields:
    """The flat wire layout of message type ``typename`` from a rosbags typestore's definition:
    nested messages flattened as ``outer.inner``, fixed arrays as ``name[i]``. A message with a
    string or a sequence has no fixed layout (ValueError naming the field)."""
    from rosbags.interfaces import Nodetype

    def walk(name: str, node: Any) -> list[tuple[str, str]]:
        kind, desc = node
        if kind == Nodetype.BASE:
            code = _BASE_CODES.get(desc[0])
            if code is None:
                raise ValueError(f"{typename}: field {name} is a {desc[0]}, which has no fixed size")
            return [(name, code)]
        if kind == Nodetype.NAME:
            return [f for sub, child in store.get_msgdef(desc).fields for f in walk(f"{name}.{sub}", child)]
        if kind == Nodetype.ARRAY:
            inner, count = desc
            return [f for i in range(count) for f in walk(f"{name}[{i}]", inner)]
        raise ValueError(f"{typename}: field {name} is a sequence, which has no fixed size")

    out = [f for name, node in store.get_msgdef(typename).fields for f in walk(name, node)]
    return tuple((name.removeprefix("."), code) for name, code in out)


def _align(offset: int, size: int) -> int:
    a = min(size, 8)
    return (offset + a - 1) // a * a


@lru_cache(maxsize=64)
def struct_dtype(fields: Fields, phase: int) -> np.dtype:
    """Layout of one element that starts ``phase`` bytes past an 8-byte boundary of the origin."""
    names, formats, offsets = [], [], []
    pos = phase
    for name, code in fields:
        size = np.dtype(code).itemsize
        pos = _align(pos, size)
        names.append(name)
        formats.append(code)
        offsets.append(pos - phase)
        pos += size
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": pos - phase})


def _runs(fields: Fields, offset: int, count: int) -> list[tuple[np.dtype, int, int]]:
    """(dtype, origin offset, element count) runs covering ``count`` elements from ``offset``:
    an element's layout depends only on where it starts modulo 8."""
    runs = []
    while count > 0:
        dt = struct_dtype(fields, offset % 8)
        same_next = (offset + dt.itemsize) % 8 == offset % 8
        n = count if same_next else 1
        runs.append((dt, offset, n))
        offset += n * dt.itemsize
        count -= n
    return runs


def is_plain_le(data: bytes) -> bool:
    """Whether a serialised message is little-endian plain CDR (what ``Reader`` reads)."""
    return data[:2] == CDR_LE_HEADER[:2]


class Reader:
    """Reads one CDR message front to back; every short or odd buffer raises ValueError."""

    def __init__(self, data: bytes) -> None:
        if len(data) < _HEADER or not is_plain_le(data):
            raise ValueError(f"not little-endian plain CDR (header {bytes(data[:4])!r})")
        self._buf = memoryview(data)[_HEADER:]
        self._pos = 0

    def _take(self, fmt: str, size: int) -> tuple[int | float, ...]:
        self._pos = _align(self._pos, size)
        try:
            out: tuple[int | float, ...] = struct.unpack_from(fmt, self._buf, self._pos)
        except struct.error as exc:
            raise ValueError(f"CDR message truncated at byte {self._pos}") from exc
        self._pos += struct.calcsize(fmt)
        return out

    def uint32(self) -> int:
        return int(self._take("<I", 4)[0])

    def uint8(self) -> int:
        return int(self._take("<B", 1)[0])

    def bool(self) -> bool:
        return bool(self._take("<?", 1)[0])

    def skip(self, count: int, size: int) -> None:
        """Step over ``count`` primitives of ``size`` bytes (aligned to it when there are any)."""
        if count <= 0:
            return
        self._pos = _align(self._pos, size)
        if self._pos + count * size > len(self._buf):
            raise ValueError(f"CDR sequence of {count} elements does not fit the message")
        self._pos += count * size

    def int32(self) -> int:
        return int(self._take("<i", 4)[0])

    def align(self, size: int) -> int:
        """Step to the next multiple of ``size``; the new position (past the encapsulation)."""
        self._pos = _align(self._pos, size)
        return self._pos

    def peek_uint32(self, offset: int) -> int:
        """The uint32 ``offset`` bytes ahead (an aligned offset), without moving."""
        try:
            return int(struct.unpack_from("<I", self._buf, self._pos + offset)[0])
        except struct.error as exc:
            raise ValueError(f"CDR message truncated at byte {self._pos + offset}") from exc

    def unpack(self, layout: struct.Struct) -> tuple[Any, ...]:
        """One ``layout`` from here (the caller aligned the start); moves past it."""
        try:
            out: tuple[Any, ...] = layout.unpack_from(self._buf, self._pos)
        except struct.error as exc:
            raise ValueError(f"CDR message truncated at byte {self._pos}") from exc
        self._pos += layout.size
        return out

    def string(self) -> str:
        n = self.uint32()
        end = self._pos + n
        if n == 0 or end > len(self._buf):
            raise ValueError(f"CDR string of {n} bytes does not fit the message")
        text = bytes(self._buf[self._pos : end - 1]).decode("utf-8")
        self._pos = end
        return text

    def struct_array(self, fields: Fields) -> dict[str, np.ndarray]:
        """A sequence of flat structs as one column per field (copies, native byte order)."""
        count = self.uint32()
        if count * sum(np.dtype(code).itemsize for _, code in fields) > len(self._buf) - self._pos:
            raise ValueError(f"CDR sequence of {count} elements does not fit the message")
        parts = []
        for dt, offset, n in _runs(fields, self._pos, count):
            if offset + n * dt.itemsize > len(self._buf):
                raise ValueError(f"CDR sequence of {count} elements does not fit the message")
            parts.append(np.frombuffer(self._buf, dt, n, offset))
            self._pos = offset + n * dt.itemsize
        return {
            name: (np.concatenate([p[name] for p in parts]) if parts else np.zeros(0, code)).astype(
                np.dtype(code).newbyteorder("=")
            )
            for name, code in fields
        }

    def uint32_array(self) -> np.ndarray:
        count = self.uint32()
        if self._pos + 4 * count > len(self._buf):
            raise ValueError(f"CDR sequence of {count} uint32 does not fit the message")
        out = np.frombuffer(self._buf, "<u4", count, self._pos).astype(np.uint32)
        self._pos += 4 * count
        return out


class Writer:
    """Builds one CDR message front to back (padding is zeros). ``position``: where the body
    starts relative to the alignment origin, for a part of a message (no header then)."""

    def __init__(self, position: int | None = None) -> None:
        self._parts: list[bytes] = [CDR_LE_HEADER] if position is None else []
        self._pos = 0 if position is None else position

    def _put(self, data: bytes, align: int) -> None:
        pad = _align(self._pos, align) - self._pos
        if pad:
            self._parts.append(bytes(pad))
        self._parts.append(data)
        self._pos += pad + len(data)

    @property
    def position(self) -> int:
        """Bytes written since the encapsulation header (what alignment counts from)."""
        return self._pos

    def uint32(self, value: int) -> None:
        self._put(struct.pack("<I", value), 4)

    def int32(self, value: int) -> None:
        self._put(struct.pack("<i", value), 4)

    def string(self, text: str) -> None:
        data = text.encode("utf-8")
        pad = -self._pos % 4
        self._parts.append(bytes(pad) + struct.pack("<I", len(data) + 1) + data + b"\x00")
        self._pos += pad + len(data) + 5

    def pack(self, fmt: str, align: int, *values: object) -> None:
        """``struct.pack(fmt, *values)`` (little-endian ``fmt``, no padding inside), aligned."""
        self._put(struct.pack(fmt, *values), align)

    def pack_raw(self, data: bytes, align: int) -> None:
        """Bytes laid out for a start aligned to ``align`` (e.g. an array of float64 rows)."""
        self._put(data, align)

    def raw(self, data: bytes) -> None:
        """Bytes already laid out, padding included, for the current position."""
        self._parts.append(data)
        self._pos += len(data)

    def struct_array(self, fields: Fields, columns: Mapping[str, np.ndarray], count: int) -> None:
        """A sequence of ``count`` flat structs from one array (or scalar) per field."""
        self.uint32(count)
        done = 0
        for dt, _offset, n in _runs(fields, self._pos, count):
            block = np.zeros(n, dt)
            for name, _code in fields:
                value = columns[name]
                block[name] = value[done : done + n] if np.ndim(value) else value
            self._parts.append(block.tobytes())
            self._pos += n * dt.itemsize
            done += n

    def uint32_array(self, values: Sequence[int] | np.ndarray) -> None:
        arr = np.asarray(values, dtype="<u4")
        self.uint32(int(arr.shape[0]))
        self._put(arr.tobytes(), 4)

    def getvalue(self) -> bytes:
        return b"".join(self._parts)


# --- whole messages of any type, from flat values ------------------------------------------

#: numpy type code -> struct format character
_STRUCT_CHARS: dict[str, str] = {
    "?": "?", "u1": "B", "i1": "b", "<i2": "h", "<u2": "H", "<i4": "i", "<u4": "I",
    "<i8": "q", "<u8": "Q", "<f4": "f", "<f8": "d",
}  # fmt: skip


class _Run:
    """Consecutive primitives: one ``struct`` per start phase, padding included."""

    def __init__(self, fields: Fields) -> None:
        self.names = tuple(name for name, _ in fields)
        self._codes = tuple(code for _, code in fields)
        self._by_phase: dict[int, tuple[struct.Struct, int]] = {}

    def packer(self, phase: int) -> tuple[struct.Struct, int]:
        """(struct with the padding for a start ``phase`` bytes past an 8-byte boundary, size)."""
        got = self._by_phase.get(phase)
        if got is None:
            fmt, pos = "<", phase
            for code in self._codes:
                size = np.dtype(code).itemsize
                start = _align(pos, size)
                fmt += "x" * (start - pos) + _STRUCT_CHARS[code]
                pos = start + size
            st = struct.Struct(fmt)
            got = self._by_phase[phase] = (st, st.size)
        return got


class MessagePlan:
    """Writes whole messages of one type from flat values, the wire layout taken from a rosbags
    typestore's definition (what ``fields_of`` does for fixed-size elements, here for any type).

    Values are keyed by the flattened field name (``header.stamp.sec``, ``pose.position.x``); a
    missing one is written as its default (0, false, "", an empty sequence), so a caller names
    only what it sets. A sequence of fixed-size messages takes a mapping of numpy columns (its
    element's field names, missing ones 0), a sequence of primitives a numpy array, a sequence of
    other messages a list of such value mappings. Fields after the last one given are written as
    default bytes cached per start phase: a Marker with only its pose, scale and colour set costs
    a few struct packs. The typestore does not carry a ``.msg`` file's default values (a
    Quaternion's ``w 1``): ``defaults`` gives them, by the same flat names."""

    def __init__(self, store: Any, typename: str, defaults: Mapping[str, Any] | None = None) -> None:
        from rosbags.interfaces import Nodetype

        self.typename = typename
        ops: list[tuple[str, Any, Any]] = []
        run: list[tuple[str, str]] = []

        def close_run() -> None:
            if run:
                ops.append(("run", _Run(tuple(run)), None))
                run.clear()

        def walk(name: str, node: Any) -> None:
            kind, desc = node
            if kind == Nodetype.BASE and desc[0] == "string":
                close_run()
                ops.append(("string", name, None))
            elif kind == Nodetype.BASE:
                code = _BASE_CODES.get(desc[0])
                if code is None:
                    raise ValueError(f"{typename}: field {name} has the unsupported type {desc[0]}")
                run.append((name, code))
            elif kind == Nodetype.NAME:
                for sub, child in store.get_msgdef(desc).fields:
                    walk(f"{name}.{sub}" if name else sub, child)
            elif kind == Nodetype.ARRAY:
                inner, count = desc
                for i in range(count):
                    walk(f"{name}[{i}]", inner)
            else:  # a sequence
                close_run()
                inner = desc[0]
                if inner[0] == Nodetype.BASE and inner[1][0] != "string":
                    ops.append(("primitives", name, _BASE_CODES[inner[1][0]]))
                elif inner[0] == Nodetype.NAME:
                    try:
                        ops.append(("structs", name, fields_of(store, inner[1])))
                    except ValueError:  # strings or sequences inside: message by message
                        ops.append(("messages", name, MessagePlan(store, inner[1])))
                else:
                    raise ValueError(f"{typename}: field {name} is a sequence of strings (unsupported)")

        for name, node in store.get_msgdef(typename).fields:
            walk(name, node)
        close_run()
        self._ops = ops
        #: flattened value name -> index of the op that writes it
        self._op_of: dict[str, int] = {}
        for i, (kind, what, _) in enumerate(ops):
            for name in what.names if kind == "run" else (what,):
                self._op_of[name] = i
        unknown = sorted(set(defaults or {}) - set(self._op_of))
        if unknown:
            raise KeyError(f"{typename} has no field {unknown[0]}")
        self._fill = dict(defaults or {})
        self._end_of_keys: dict[tuple[str, ...], int] = {}
        self._defaults: dict[tuple[int, int], bytes] = {}

    def names(self) -> list[str]:
        """Every value name this plan takes, in wire order."""
        return list(self._op_of)

    def encode(self, w: Writer, values: Mapping[str, Any]) -> None:
        """Append one message with ``values`` to ``w`` (unknown names raise KeyError)."""
        if self._fill:
            values = {**self._fill, **values}
        keys = tuple(values)
        end = self._end_of_keys.get(keys)
        if end is None:
            end = 1 + max((self._op_of[k] for k in keys), default=-1)
            self._end_of_keys[keys] = end
        self._write(w, values, 0, end)
        if end < len(self._ops):
            phase = w.position % 8
            tail = self._defaults.get((end, phase))
            if tail is None:
                part = Writer(position=phase)
                self._write(part, self._fill, end, len(self._ops))
                tail = self._defaults[(end, phase)] = b"".join(part._parts)
            w.raw(tail)

    def _write(self, w: Writer, values: Mapping[str, Any], start: int, end: int) -> None:
        get = values.get
        for kind, what, extra in self._ops[start:end]:
            if kind == "run":
                st, _size = what.packer(w.position % 8)
                w.raw(st.pack(*[get(n, 0) for n in what.names]))
            elif kind == "string":
                w.string(get(what, ""))
            elif kind == "primitives":
                arr = np.asarray(get(what, ()), dtype=extra)
                w.uint32(int(arr.shape[0]))
                if arr.shape[0]:
                    w.pack_raw(arr.tobytes(), arr.dtype.itemsize)
            elif kind == "structs":
                cols = get(what) or {}
                count = len(next(iter(cols.values()))) if cols else 0
                w.struct_array(extra, {n: cols.get(n, 0) for n, _ in extra}, count)
            else:
                items = get(what, ())
                w.uint32(len(items))
                for item in items:
                    extra.encode(w, item)
