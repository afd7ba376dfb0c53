"""Lossless, typed serialisation of bus messages (msgpack; no pickle).

Floats travel as IEEE float64 and numpy arrays as raw bytes + dtype + shape,
so a value decoded on the other side of a network is bit-identical to the one
sent: the same scenario and seed give the same log over every transport.

Only registered dataclasses can be decoded (``register_type``): a message
names its type and schema version, and an unknown type or a version mismatch
is a :class:`CodecError`, never arbitrary code execution.
"""

from __future__ import annotations

import dataclasses
import enum
import operator
import threading
from pathlib import PurePath
from typing import Any

import msgpack
import numpy as np

from cosim.errors import CosimError

_EXT_NDARRAY = 1
_EXT_DATACLASS = 2
_EXT_TUPLE = 3
_EXT_NPSCALAR = 4

_REGISTRY: dict[str, type] = {}
#: types registered by name, imported when a message first carries one (a node loads only the parts it runs)
_LAZY: dict[str, tuple[str, str]] = {}


class CodecError(CosimError):
    """A message could not be encoded or decoded (unknown type, version mismatch, corrupt bytes)."""


def type_key(cls: type) -> str:
    """The name a dataclass travels under: module + qualified name."""
    return f"{cls.__module__}.{cls.__qualname__}"


def schema_version(cls: type) -> int:
    """A message type's schema version (class attribute ``SCHEMA_VERSION``, default 1)."""
    return int(getattr(cls, "SCHEMA_VERSION", 1))


def register_type(cls: type) -> type:
    """Allow a dataclass to be sent over the bus (usable as a decorator)."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass; only dataclasses can be registered")
    _REGISTRY[type_key(cls)] = cls
    return cls


def register_lazy(module: str, qualname: str) -> None:
    """Allow ``module.qualname`` over the bus without importing its module now: it is imported (and
    registered) when a message first carries that type. Only names registered here are ever imported."""
    _LAZY[f"{module}.{qualname}"] = (module, qualname)


def _registered(key: str) -> type | None:
    cls = _REGISTRY.get(key)
    if cls is None and key in _LAZY:
        import importlib

        module, qualname = _LAZY[key]
        obj: Any = importlib.import_module(module)
        for part in qualname.split("."):
            obj = getattr(obj, part)
        cls = register_type(obj)
    return cls


def registered_types() -> dict[str, type]:
    for key in list(_LAZY):
        _registered(key)
    return dict(_REGISTRY)


class _ClassInfo:
    """Per registered dataclass: its wire marker and field names (cached: the hot path is one dict lookup)."""

    __slots__ = ("cls", "key", "names", "init", "marker", "signature", "values")

    def __init__(self, cls: type) -> None:
        import hashlib

        fields = dataclasses.fields(cls)
        self.cls = cls
        self.key = type_key(cls)
        self.names = tuple(f.name for f in fields)
        # obj -> tuple of its field values in one C call (attrgetter of one name returns the bare value)
        getter = operator.attrgetter(*self.names) if self.names else (lambda obj: ())
        self.values = getter if len(self.names) != 1 else (lambda obj, g=getter: (g(obj),))
        self.init = tuple(f.init for f in fields)
        # the field names travel as a short hash: both sides must agree on the layout, not only the version
        self.signature = hashlib.sha1(",".join(self.names).encode()).hexdigest()[:8]
        self.marker = msgpack.ExtType(_EXT_DATACLASS,
                                      f"{self.key};{schema_version(cls)};{self.signature}".encode())


_INFO: dict[type, _ClassInfo] = {}
_MARKERS: dict[bytes, "_Marker"] = {}


class _Marker:
    """Decoded head of a dataclass list: which class, after checking version and layout."""

    __slots__ = ("info",)

    def __init__(self, info: _ClassInfo) -> None:
        self.info = info


_TUPLE = msgpack.ExtType(_EXT_TUPLE, b"")
_TUPLE_MARK = object()


def _info(cls: type) -> _ClassInfo:
    info = _INFO.get(cls)
    if info is None:
        key = type_key(cls)
        if _registered(key) is not cls:
            raise CodecError(f"type {key} is not registered for the bus (cosim.bus.codec.register_type)")
        info = _INFO[cls] = _ClassInfo(cls)
    return info


def _pack_array(a: np.ndarray) -> msgpack.ExtType:
    if a.dtype.hasobject:
        raise CodecError(f"cannot send an object array (dtype {a.dtype}); use a numeric dtype")
    # tobytes() is C order whatever the layout; ascontiguousarray would turn a 0-d array 1-d
    head = f"{a.dtype.str};{','.join(map(str, a.shape))};".encode()
    return head + a.tobytes(order="C")


def _default(obj: Any) -> Any:
    t = type(obj)
    if t is np.ndarray:
        return msgpack.ExtType(_EXT_NDARRAY, _pack_array(obj))
    info = _INFO.get(t)  # a dataclass already seen: the common case, one dict look-up
    if info is not None:
        return [info.marker, *info.values(obj)]
    if t is tuple:
        return [_TUPLE, *obj]
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        info = _info(t)
        return [info.marker, *info.values(obj)]
    if isinstance(obj, np.ndarray):
        return msgpack.ExtType(_EXT_NDARRAY, _pack_array(np.asarray(obj)))
    if isinstance(obj, np.generic):
        return msgpack.ExtType(_EXT_NPSCALAR, _pack_array(np.asarray(obj)))
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, bool):
        return bool(obj)
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return float(obj)
    if isinstance(obj, str):
        return str(obj)
    if isinstance(obj, PurePath):
        return str(obj)
    if isinstance(obj, tuple):
        return [_TUPLE, *obj]
    if isinstance(obj, dict):
        return dict(obj)
    if isinstance(obj, list):
        return list(obj)
    raise CodecError(f"cannot send a value of type {type(obj).__name__} over the bus")


_ARRAY_HEADS: dict[bytes, tuple[np.dtype, tuple[int, ...]]] = {}


def _array_head(head: bytes) -> tuple[np.dtype, tuple[int, ...]]:
    """dtype and shape of an array header b"<f8;3,3" (cached: a run sends few distinct ones)."""
    parsed = _ARRAY_HEADS.get(head)
    if parsed is None:
        dtype, shape = head.split(b";")
        parsed = (np.dtype(dtype.decode()), tuple(int(x) for x in shape.split(b",")) if shape else ())
        if len(_ARRAY_HEADS) < 4096:
            _ARRAY_HEADS[head] = parsed
    return parsed


def _unpack_array(data: bytes) -> np.ndarray:
    end = data.index(b";", data.index(b";") + 1)  # the payload is not split off: no copy of the bytes
    dtype, dims = _array_head(data[:end])
    return np.frombuffer(data, dtype=dtype, offset=end + 1).reshape(dims).copy()


def _marker(data: bytes) -> _Marker:
    m = _MARKERS.get(data)
    if m is not None:
        return m
    try:
        key, version, signature = data.decode().split(";")
    except ValueError:
        raise CodecError("corrupt message (bad type marker)") from None
    cls = _registered(key)
    if cls is None:
        raise CodecError(f"received unknown message type {key}: the sender runs other code "
                         "(update both sides to the same gnc-cosim version)")
    if int(version) != schema_version(cls):
        raise CodecError(f"message type {key}: received schema version {version}, this side has "
                         f"{schema_version(cls)} (update both sides to the same gnc-cosim version)")
    info = _info(cls)
    if signature != info.signature:
        raise CodecError(f"message type {key}: the sender's fields differ from this side's "
                         "(update both sides to the same gnc-cosim version)")
    m = _MARKERS[data] = _Marker(info)
    return m


def _ext_hook(code: int, data: bytes) -> Any:
    if code == _EXT_NDARRAY:
        return _unpack_array(data)
    if code == _EXT_DATACLASS:
        return _marker(data)
    if code == _EXT_TUPLE:
        return _TUPLE_MARK
    if code == _EXT_NPSCALAR:
        return _unpack_array(data)[()]
    raise CodecError(f"unknown msgpack extension {code}")


def _list_hook(items: list) -> Any:
    if not items:
        return items
    head = items[0]
    if head is _TUPLE_MARK:
        return tuple(items[1:])
    if type(head) is _Marker:
        info = head.info
        if len(items) - 1 != len(info.names):
            raise CodecError(f"message type {info.key}: {len(items) - 1} fields for {len(info.names)}")
        if all(info.init):
            return info.cls(*items[1:])
        obj = info.cls(**{n: v for n, v, i in zip(info.names, items[1:], info.init) if i})
        for n, v, i in zip(info.names, items[1:], info.init):
            if not i:
                object.__setattr__(obj, n, v)
        return obj
    return items


def _unpackb(data: bytes) -> Any:
    return msgpack.unpackb(data, ext_hook=_ext_hook, list_hook=_list_hook, raw=False, strict_map_key=False)


_PACKERS = threading.local()


def _packer() -> msgpack.Packer:
    """This thread's packer (building one per message costs more than packing a small one)."""
    packer = getattr(_PACKERS, "packer", None)
    if packer is None:
        packer = _PACKERS.packer = msgpack.Packer(default=_default, use_bin_type=True, strict_types=True)
    return packer


def encode(value: Any) -> bytes:
    """Value (registered dataclasses, arrays, scalars, lists, dicts, tuples) -> bytes."""
    packer = _packer()
    try:
        return packer.pack(value)
    except CodecError:
        raise
    except (TypeError, ValueError, OverflowError) as e:
        raise CodecError(f"cannot encode message: {e}") from e


def decode(data: bytes) -> Any:
    """Bytes from :func:`encode` -> the value, with the same types."""
    try:
        return _unpackb(data)
    except CodecError:
        raise
    except (msgpack.ExtraData, msgpack.FormatError, msgpack.StackError, ValueError, TypeError) as e:
        raise CodecError(f"corrupt message ({e})") from e


def roundtrip(value: Any) -> Any:
    """Encode then decode (a deep copy through the wire format)."""
    return decode(encode(value))
