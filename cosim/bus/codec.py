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


def registered_types() -> dict[str, type]:
    return dict(_REGISTRY)


def _pack_array(a: np.ndarray) -> bytes:
    if a.dtype.hasobject:
        raise CodecError(f"cannot send an object array (dtype {a.dtype}); use a numeric dtype")
    # tobytes() is C order whatever the layout; ascontiguousarray would turn a 0-d array 1-d
    return msgpack.packb([a.dtype.str, list(a.shape), a.tobytes(order="C")], use_bin_type=True)


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return msgpack.ExtType(_EXT_NDARRAY, _pack_array(obj))
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        cls = type(obj)
        key = type_key(cls)
        if key not in _REGISTRY:
            raise CodecError(f"type {key} is not registered for the bus (cosim.bus.codec.register_type)")
        fields = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
        body = msgpack.packb([key, schema_version(cls), fields], default=_default, use_bin_type=True,
                             strict_types=True)
        return msgpack.ExtType(_EXT_DATACLASS, body)
    if isinstance(obj, tuple):
        return msgpack.ExtType(_EXT_TUPLE, msgpack.packb(list(obj), default=_default, use_bin_type=True,
                                                         strict_types=True))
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
    if isinstance(obj, dict):
        return dict(obj)
    if isinstance(obj, list):
        return list(obj)
    raise CodecError(f"cannot send a value of type {type(obj).__name__} over the bus")


def _unpack_array(data: bytes) -> np.ndarray:
    dtype, shape, raw = msgpack.unpackb(data, raw=False)
    return np.frombuffer(raw, dtype=np.dtype(dtype)).reshape(shape).copy()


def _ext_hook(code: int, data: bytes) -> Any:
    if code == _EXT_NDARRAY:
        return _unpack_array(data)
    if code == _EXT_NPSCALAR:
        return _unpack_array(data)[()]
    if code == _EXT_TUPLE:
        return tuple(_unpackb(data))
    if code == _EXT_DATACLASS:
        key, version, fields = _unpackb(data)
        cls = _REGISTRY.get(key)
        if cls is None:
            raise CodecError(f"received unknown message type {key}: the sender runs other code "
                             "(update both sides to the same gnc-cosim version)")
        if version != schema_version(cls):
            raise CodecError(f"message type {key}: received schema version {version}, this side has "
                             f"{schema_version(cls)} (update both sides to the same gnc-cosim version)")
        init = {f.name for f in dataclasses.fields(cls) if f.init}
        obj = cls(**{k: v for k, v in fields.items() if k in init})
        for k, v in fields.items():
            if k not in init:
                object.__setattr__(obj, k, v)
        return obj
    raise CodecError(f"unknown msgpack extension {code}")


def _unpackb(data: bytes) -> Any:
    return msgpack.unpackb(data, ext_hook=_ext_hook, raw=False, strict_map_key=False)


def encode(value: Any) -> bytes:
    """Value (registered dataclasses, arrays, scalars, lists, dicts, tuples) -> bytes."""
    try:
        return msgpack.packb(value, default=_default, use_bin_type=True, strict_types=True)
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
