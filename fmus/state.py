"""The serialised FMU state of a pythonfmu FMU: plain data that loading cannot execute.

The bytes are a header line, ``quadcosim-state 1 <identity>``, then JSON.  The
identity names the FMU's class and the digest of its sources, so a state from
another FMU, or another version of this one, is refused.  JSON carries
numbers, strings, lists and string-keyed objects only; numpy arrays, numpy
generators and the model's small state classes are encoded as tagged
objects and rebuilt without running any code of theirs.  Floats round-trip
exactly (JSON holds their shortest repr; NaN and infinities included).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from . import model

MAGIC = b"quadcosim-state 1 "
#: The classes whose instances a state may hold, rebuilt from their attributes.
STATE_CLASSES = {cls.__name__: cls for cls in (model.MeasurementNoise, model.DwellSwitch)}
_ARRAY_TYPES = ("float64", "int64", "bool")


class StateError(ValueError):
    """Bytes that are not a state of this FMU."""


def to_bytes(identity: str, state: dict[str, Any]) -> bytes:
    """``state`` (attribute name -> value) as bytes for the FMU ``identity``."""
    return MAGIC + identity.encode() + b"\n" + json.dumps(_encode(state), separators=(",", ":")).encode()


def from_bytes(identity: str, data: bytes) -> dict[str, Any]:
    """The state that `to_bytes` wrote; `StateError` if it is not one of FMU ``identity``."""
    header, _, body = bytes(data).partition(b"\n")
    if not header.startswith(MAGIC):
        raise StateError("the bytes are not a serialised quadcosim FMU state")
    if header[len(MAGIC):].decode("utf-8", "replace") != identity:
        raise StateError(f"the serialised state is of FMU {header[len(MAGIC):].decode('utf-8', 'replace')!r}, "
                         f"not of this one ({identity})")
    try:
        state = _decode(json.loads(body))
    except (ValueError, TypeError, KeyError) as error:  # truncated or corrupt
        raise StateError(f"the serialised state is corrupt: {error}") from None
    if not isinstance(state, dict):
        raise StateError("the serialised state is corrupt: it holds no attributes")
    return state


def _encode(value: Any) -> Any:
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        if value.dtype.name not in _ARRAY_TYPES:
            raise TypeError(f"cannot serialise an array of {value.dtype}")
        return {"$array": value.dtype.name, "shape": list(value.shape), "data": value.ravel().tolist()}
    if isinstance(value, np.random.Generator):
        return {"$generator": value.bit_generator.state}
    if isinstance(value, (list, tuple)):
        return {"$tuple" if isinstance(value, tuple) else "$list": [_encode(v) for v in value]}
    if isinstance(value, dict):
        return {"$dict": {str(k): _encode(v) for k, v in value.items()}}
    if type(value).__name__ in STATE_CLASSES and type(value) is STATE_CLASSES[type(value).__name__]:
        return {"$object": type(value).__name__, "attributes": _encode(vars(value))}
    raise TypeError(f"cannot serialise a {type(value).__name__}")


def _decode(value: Any) -> Any:
    if not isinstance(value, dict):
        if value is None or isinstance(value, (bool, int, float, str)):
            return value
        raise ValueError(f"unexpected {type(value).__name__}")
    if "$array" in value:
        if value["$array"] not in _ARRAY_TYPES:
            raise ValueError(f"arrays of {value['$array']!r} are not state")
        return np.array(value["data"], dtype=value["$array"]).reshape(value["shape"])
    if "$generator" in value:
        generator = np.random.default_rng()
        generator.bit_generator.state = value["$generator"]  # numpy checks it
        return generator
    if "$list" in value:
        return [_decode(v) for v in value["$list"]]
    if "$tuple" in value:
        return tuple(_decode(v) for v in value["$tuple"])
    if "$dict" in value:
        return {k: _decode(v) for k, v in value["$dict"].items()}
    if "$object" in value:
        cls = STATE_CLASSES[value["$object"]]
        instance = cls.__new__(cls)
        attributes = _decode(value["attributes"])
        if not isinstance(attributes, dict):
            raise ValueError("object attributes must be an object")
        vars(instance).update(attributes)
        return instance
    raise ValueError(f"unknown tag in {sorted(value)}")
