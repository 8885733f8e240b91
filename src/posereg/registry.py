"""Named plug-ins of one kind (architectures, import formats, baselines, sources), each with its metadata.

Every kind registers the same way (timm's ``@register_model``): a :class:`Registry` per kind, and on
each plug-in ``@REGISTRY.register("name", key=value, ...)``, whose keywords are the metadata the rest of
the pipeline reads (an architecture's family and whether it predicts depth, a baseline's figure
style), so no other module keeps a parallel list. Entries keep the order they were registered in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, Iterator, Mapping

from posereg.errors import PoseregError


@dataclass(frozen=True)
class Entry:
    """One registered plug-in: its ``name``, the registered ``obj`` and its metadata, read as attributes
    (``entry.family``) or from ``entry.meta``."""

    name: str
    obj: Any
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __getattr__(self, key: str) -> Any:
        meta = self.__dict__.get("meta", {})
        if key in meta:
            return meta[key]
        raise AttributeError(f"{self.name!r} has no {key!r}")


class Registry:
    """The plug-ins of one ``kind`` (the word error messages use, e.g. ``"architecture"``).

    ``load``, if given, is called once before the first lookup: it imports the modules whose
    ``register`` decorators fill the registry (the model families, imported on demand).
    """

    def __init__(self, kind: str, load: Callable[[], None] | None = None):
        self.kind = kind
        self._entries: dict[str, Entry] = {}
        self._load = load

    def register(self, name: str | None = None, **meta) -> Callable[[Any], Any]:
        """Decorator: register the decorated object as ``name`` (default: its ``__name__``) with ``meta``;
        the object itself is returned unchanged."""

        def add(obj: Any) -> Any:
            self.add(name or obj.__name__, obj, **meta)
            return obj

        return add

    def add(self, name: str, obj: Any = None, **meta) -> Entry:
        """Register ``obj`` (None for an entry that is metadata only) as ``name``; a name registers once."""
        if name in self._entries:
            raise ValueError(f"{self.kind} {name!r} registered twice")
        entry = Entry(name, obj, MappingProxyType(dict(meta)))
        self._entries[name] = entry
        return entry

    def _loaded(self) -> dict[str, Entry]:
        if self._load is not None:
            load, self._load = self._load, None
            load()
        return self._entries

    def entry(self, name: str, param: str | None = None) -> Entry:
        """The entry ``name``; an unknown name is a :class:`PoseregError` naming ``param`` (the params key
        or option that gave it) and the choices."""
        entries = self._loaded()
        if name not in entries:
            where = f"{param}: " if param else ""
            raise PoseregError(f"{where}unknown {self.kind} {name!r}; expected one of {', '.join(entries)}")
        return entries[name]

    def get(self, name: str, param: str | None = None) -> Any:
        """The registered object of ``name`` (:meth:`entry` for the errors)."""
        return self.entry(name, param).obj

    def names(self) -> list[str]:
        """Every registered name, in registration order."""
        return list(self._loaded())

    def entries(self) -> list[Entry]:
        return list(self._loaded().values())

    def __contains__(self, name: object) -> bool:
        return name in self._loaded()

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self._loaded())
