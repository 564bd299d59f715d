"""A run's state as data: an object graph written to one ``.npz`` file and read back, with no
code run on reading (not a pickle: a state folder is the user's, and a pickle from it could run
anything).

What is written: ``None``, booleans, numbers, strings, bytes, paths, tuples, lists, dicts, sets,
deques, numpy arrays and scalars, ROS messages (their fields: read back
as :class:`RosMessage`), and instances of harstream's own classes (their ``__dict__``
and slots, or what their ``__getstate__`` gives; read back through ``__setstate__`` when they
have one, else set on an instance made without calling ``__init__``). Objects met twice are
written once and come back shared. What cannot be data (a model session, an open file, the
sink) is named in ``externals``: written as a reference, and given again, live, on reading.

    >>> import numpy as np
    >>> from collections import deque
    >>> shared = np.arange(3.0)
    >>> doc = {"a": [shared, shared], 1: deque([(2, "x")], maxlen=4), "live": print}
    >>> back = loads(dumps(doc, {"out": print}), {"out": print})
    >>> back["a"][0] is back["a"][1], back[1], back["live"] is print
    (True, deque([(2, 'x')], maxlen=4), True)
"""

from __future__ import annotations

import dataclasses
import enum
import importlib
import io
import json
import zipfile
from collections import deque
from pathlib import Path, PurePath
from typing import Any

import numpy as np

from harstream.errors import ParameterError

_SCALARS = (type(None), bool, int, float, str)
_ALLOWED_MODULES = ("harstream.",)
INLINE = 16  # arrays of at most this many numbers are written in the tree


class CheckpointError(ParameterError):
    """A state file that is not one, or an object that cannot be written as data."""


class _Writer:
    def __init__(self, externals: dict[str, Any]) -> None:
        self.external_ids = {id(v): k for k, v in externals.items()}
        self.memo: dict[int, int] = {}
        self.keep: list[Any] = []  # the objects memoised, alive while their ids are used
        self.arrays: list[np.ndarray] = []

    def enc(self, obj: Any, where: str) -> Any:
        if type(obj) in _SCALARS:
            if type(obj) is float and not np.isfinite(obj):
                return {"f": repr(obj)}
            return obj
        name = self.external_ids.get(id(obj))
        if name is not None:
            return {"ext": name}
        ref = self.memo.get(id(obj))
        if ref is not None:
            return {"ref": ref}
        if isinstance(obj, np.dtype) or (isinstance(obj, type) and issubclass(obj, np.generic)):
            descr = np.lib.format.dtype_to_descr(np.dtype(obj))
            return {"dtype": descr, "type": isinstance(obj, type)}
        if isinstance(obj, np.generic):
            return {**self._array(np.asarray(obj)), "scalar": True}
        if isinstance(obj, (bytes, PurePath, enum.Enum, tuple, frozenset)):
            return self._immutable(obj, where)
        k = len(self.memo)
        self.memo[id(obj)] = k
        self.keep.append(obj)
        if isinstance(obj, np.ndarray):
            return {"id": k, **self._array(obj)}
        if type(obj) is list:
            return {"id": k, "list": [self.enc(v, f"{where}[{i}]") for i, v in enumerate(obj)]}
        if type(obj) is deque:
            items = [self.enc(v, f"{where}[{i}]") for i, v in enumerate(obj)]
            return {"id": k, "deque": items, "maxlen": obj.maxlen}
        if type(obj) is set:
            return {"id": k, "set": [self.enc(v, f"{where}{{}}") for v in obj]}
        if type(obj) is dict:
            pairs = [[self.enc(a, where), self.enc(b, f"{where}[{a!r}]")] for a, b in obj.items()]
            return {"id": k, "dict": pairs}
        if type(obj).__module__.startswith("rosbags.") and dataclasses.is_dataclass(obj):
            fields = [
                [f.name, self.enc(getattr(obj, f.name), f"{where}.{f.name}")]
                for f in dataclasses.fields(obj)
            ]
            return {"id": k, "msg": type(obj).__name__, "fields": fields}
        return self._instance(obj, k, where)

    def _immutable(self, obj: Any, where: str) -> Any:
        if isinstance(obj, bytes):
            return {"bytes": self._stored(np.frombuffer(obj, np.uint8))}
        if isinstance(obj, PurePath):
            return {"path": str(obj)}
        if isinstance(obj, enum.Enum):
            return {"enum": self._class(type(obj), where), "name": obj.name}
        if isinstance(obj, frozenset):
            return {"frozenset": [self.enc(v, f"{where}{{}}") for v in obj]}
        items = [self.enc(v, f"{where}[{i}]") for i, v in enumerate(obj)]
        if type(obj) is tuple:
            return {"tuple": items}
        return {"namedtuple": self._class(type(obj), where), "items": items}

    def _instance(self, obj: Any, k: int, where: str) -> Any:
        cls = self._class(type(obj), where)
        state = obj.__getstate__()
        if state is None:  # an instance with an empty __dict__
            state = {}
        if isinstance(state, tuple):  # (dict or None, slots) from the default with __slots__
            merged = dict(state[0] or {})
            merged.update(state[1] or {})
            state = merged
        if not isinstance(state, dict):
            raise CheckpointError(f"{where}: {cls} gives a state that is not a dict")
        fields = [[name, self.enc(v, f"{where}.{name}")] for name, v in state.items()]
        return {"id": k, "obj": cls, "fields": fields}

    def _class(self, cls: type, where: str) -> str:
        if not cls.__module__.startswith(_ALLOWED_MODULES):
            raise CheckpointError(
                f"{where}: a {cls.__module__}.{cls.__qualname__} cannot be written as data"
            )
        return f"{cls.__module__}:{cls.__qualname__}"

    def _array(self, a: np.ndarray) -> dict[str, Any]:
        """A small plain array in the tree itself (a file entry each would make thousands:
        the TF history is hundreds of 3-vectors), a larger one as an entry of the file."""
        if a.size <= INLINE and a.dtype.kind in "biuf" and a.dtype.names is None:
            descr = np.lib.format.dtype_to_descr(a.dtype)
            return {"inline": a.ravel().tolist(), "dtype": descr, "shape": list(a.shape)}
        return {"np": self._stored(a)}

    def _stored(self, a: np.ndarray) -> int:
        if a.dtype.hasobject:
            raise CheckpointError("an array of Python objects cannot be written as data")
        self.arrays.append(a)
        return len(self.arrays) - 1


class _Reader:
    def __init__(self, tree: Any, arrays: Any, externals: dict[str, Any]) -> None:
        self.arrays, self.externals = arrays, externals
        self.memo: dict[int, Any] = {}

    def dec(self, node: Any) -> Any:
        if not isinstance(node, dict):
            return node
        if "f" in node:
            return float(node["f"])
        if "ext" in node:
            if node["ext"] not in self.externals:
                raise CheckpointError(f"the state needs {node['ext']!r}, which was not given")
            return self.externals[node["ext"]]
        if "ref" in node:
            return self.memo[node["ref"]]
        if "np" in node or "inline" in node:
            if "inline" in node:
                dt = np.lib.format.descr_to_dtype(node["dtype"])
                a = np.array(node["inline"], dt).reshape(node["shape"])
            else:
                a = self.arrays[f"a{node['np']}"]
            if node.get("scalar"):
                return a[()]
            return self._keep(node, np.array(a))
        if "dtype" in node:
            descr = node["dtype"]
            dt = np.lib.format.descr_to_dtype(
                descr if isinstance(descr, str) else [tuple(f) for f in descr]  # type: ignore[arg-type]
            )
            return dt.type if node["type"] else dt
        if "bytes" in node:
            return self.arrays[f"a{node['bytes']}"].tobytes()
        if "path" in node:
            return Path(node["path"])
        if "enum" in node:
            return getattr(_find(node["enum"]), node["name"])
        if "tuple" in node:
            return tuple(self.dec(v) for v in node["tuple"])
        if "namedtuple" in node:
            return _find(node["namedtuple"])(*(self.dec(v) for v in node["items"]))
        if "frozenset" in node:
            return frozenset(self.dec(v) for v in node["frozenset"])
        if "list" in node:
            out: list[Any] = self._keep(node, [])
            out.extend(self.dec(v) for v in node["list"])
            return out
        if "deque" in node:
            dq: deque[Any] = self._keep(node, deque(maxlen=node["maxlen"]))
            dq.extend(self.dec(v) for v in node["deque"])
            return dq
        if "set" in node:
            s: set[Any] = self._keep(node, set())
            s.update(self.dec(v) for v in node["set"])
            return s
        if "dict" in node:
            d: dict[Any, Any] = self._keep(node, {})
            for a, b in node["dict"]:
                d[self.dec(a)] = self.dec(b)
            return d
        if "msg" in node:
            msg = self._keep(node, RosMessage())
            for name, v in node["fields"]:
                setattr(msg, name, self.dec(v))
            return msg
        if "obj" in node:
            cls = _find(node["obj"])
            obj = self._keep(node, cls.__new__(cls))
            state = {name: self.dec(v) for name, v in node["fields"]}
            if hasattr(cls, "__setstate__"):
                obj.__setstate__(state)
            else:
                for name, v in state.items():
                    object.__setattr__(obj, name, v)
            return obj
        raise CheckpointError(f"not a harstream state: an unknown node {sorted(node)}")

    def _keep(self, node: dict[str, Any], obj: Any) -> Any:
        self.memo[node["id"]] = obj
        return obj


class RosMessage:
    """A ROS message read back from a state: its fields as attributes (what reads a message
    looks at its fields, not its class)."""

    def __repr__(self) -> str:
        return f"RosMessage({', '.join(sorted(vars(self)))})"


def _find(name: str) -> Any:
    """A harstream class by ``module:qualname`` (nothing outside harstream is looked up)."""
    module, _, qual = name.partition(":")
    if not module.startswith(_ALLOWED_MODULES):
        raise CheckpointError(f"not a harstream state: it names {name}")
    try:
        obj: Any = importlib.import_module(module)
        for part in qual.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as err:
        raise CheckpointError(f"not a state of this harstream: it names {name}") from err
    if not isinstance(obj, type):
        raise CheckpointError(f"not a harstream state: {name} is not a class")
    return obj


def dumps(obj: Any, externals: dict[str, Any] | None = None) -> bytes:
    """``obj`` as the bytes of an ``.npz`` file (see the module)."""
    w = _Writer(externals or {})
    tree = w.enc(obj, "state")
    buf = io.BytesIO()
    text = np.frombuffer(json.dumps(tree).encode(), np.uint8)
    arrays: dict[str, Any] = {f"a{i}": a for i, a in enumerate(w.arrays)}
    np.savez(buf, tree=text, **arrays)
    return buf.getvalue()


def loads(data: bytes, externals: dict[str, Any] | None = None) -> Any:
    """What :func:`dumps` wrote, with the externals given again."""
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        tree = json.loads(arrays.pop("tree").tobytes())
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        raise CheckpointError(f"not a harstream state ({err})") from err
    return _Reader(tree, arrays, externals or {}).dec(tree)
