"""Read-only views of the Rust state in minigrid's own shapes: the grid (``Grid``'s ``width``,
``height``, ``get``, ``encode``, ``grid``) and its cells (``WorldObj``'s ``type``, ``color``,
``is_open``, ``is_locked``, ``encode()``, ``can_overlap()``, ...), so that minigrid 3.2.0's
wrappers run unchanged on a rewardbias env.

When minigrid is imported, the cells are instances of (read-only subclasses of) minigrid's own
classes, so ``isinstance(cell, minigrid.core.world_object.Goal)`` holds as the wrappers expect;
without it they are this module's stand-ins with the same attributes.

Nothing here writes the state: a write (``grid.set``, ``door.is_open = True``,
``door.toggle(env, pos)``) raises :class:`rewardbias.errors.ReadOnlyError` naming the fix.
"""

from __future__ import annotations

import sys
from typing import Any, Callable

import numpy as np

from .errors import ReadOnlyError

#: minigrid's ``OBJECT_TO_IDX`` / ``COLOR_TO_IDX`` tables, inverted.
OBJECT_NAMES = ("unseen", "empty", "wall", "floor", "door", "key", "ball", "box", "goal", "lava", "agent")
COLOR_NAMES = ("red", "green", "blue", "purple", "yellow", "grey")

_FIX = (
    "rewardbias grids and cells are read-only views of the Rust state: change the state with "
    "env.unwrapped.set_state(...) (see get_state()), or use minigrid's own env for a wrapper "
    "that edits the grid"
)


def _read_only(what: str) -> ReadOnlyError:
    return ReadOnlyError(f"{what}: {_FIX}")


class _Frozen:
    """Mixin: attributes are set once, at creation, through ``object.__setattr__``."""

    __slots__ = ()

    def __setattr__(self, name: str, value: Any) -> None:
        raise _read_only(f"cannot set {type(self).__name__.lstrip('_')}.{name}")

    def __delattr__(self, name: str) -> None:
        raise _read_only(f"cannot delete {type(self).__name__.lstrip('_')}.{name}")

    def toggle(self, env: Any, pos: Any) -> bool:
        raise _read_only(f"cannot toggle a {self.type} of a rewardbias grid (step the env with action 5)")

    def __repr__(self) -> str:
        return f"<read-only {self.type} {self.color} {self.encode()}>"


class WorldObj:
    """Stand-in for minigrid's ``WorldObj`` when minigrid is not imported."""

    def can_overlap(self) -> bool:
        return self.type in ("floor", "goal", "lava") or (self.type == "door" and self.is_open)

    def can_pickup(self) -> bool:
        return self.type in ("key", "ball", "box")

    def can_contain(self) -> bool:
        return self.type == "box"

    def see_behind(self) -> bool:
        return not (self.type == "wall" or (self.type == "door" and not self.is_open))

    def encode(self) -> tuple[int, int, int]:
        state = 0
        if self.type == "door":
            state = 0 if self.is_open else 2 if self.is_locked else 1
        return (OBJECT_NAMES.index(self.type), COLOR_NAMES.index(self.color), state)


def _make_cell(code: tuple[int, int, int], with_minigrid: bool) -> Any:
    t, c, s = code
    kind = OBJECT_NAMES[t]
    fields = {
        "type": kind,
        "color": COLOR_NAMES[c],
        "contains": None,
        "init_pos": None,
        "cur_pos": None,
    }
    if kind == "door":
        fields["is_open"] = s == 0
        fields["is_locked"] = s == 2
    cls = _classes(with_minigrid)[kind]
    obj = object.__new__(cls)
    for k, v in fields.items():
        object.__setattr__(obj, k, v)
    return obj


_CLASS_TABLES: dict[bool, dict[str, type]] = {}


def _classes(with_minigrid: bool) -> dict[str, type]:
    if with_minigrid not in _CLASS_TABLES:
        table = {}
        if with_minigrid:
            from minigrid.core import world_object as wo

            bases = {
                "wall": wo.Wall, "floor": wo.Floor, "door": wo.Door, "key": wo.Key,
                "ball": wo.Ball, "box": wo.Box, "goal": wo.Goal, "lava": wo.Lava,
            }
            for kind, b in bases.items():
                table[kind] = type("_" + b.__name__, (_Frozen, b), {"__module__": __name__})
        else:
            for kind in ("wall", "floor", "door", "key", "ball", "box", "goal", "lava"):
                name = kind.capitalize()
                table[kind] = type(name, (_Frozen, WorldObj), {"__module__": __name__})
        _CLASS_TABLES[with_minigrid] = table
    return _CLASS_TABLES[with_minigrid]


_CELLS: dict[tuple[bool, tuple[int, int, int]], Any] = {}


def cell(code: Any) -> Any:
    """The read-only object for a ``(type, color, state)`` code, or ``None`` for an empty or
    unseen cell. Cells are immutable, so one object serves every cell with that code."""
    code = (int(code[0]), int(code[1]), int(code[2]))
    if code[0] <= 1:
        return None
    with_minigrid = "minigrid.core.world_object" in sys.modules
    key = (with_minigrid, code)
    obj = _CELLS.get(key)
    if obj is None:
        obj = _CELLS[key] = _make_cell(code, with_minigrid)
    return obj


class Snapshot:
    """A fixed grid encoding, as a grid source."""

    def __init__(self, encoding: np.ndarray) -> None:
        self._enc = encoding

    def _grid_encoding(self) -> np.ndarray:
        return self._enc

    def _grid_version(self) -> int:
        return 0


class GridView:
    """A read-only ``Grid``: ``width``, ``height``, ``get(i, j)``, ``encode(vis_mask)``,
    ``grid`` (the cells row-major, as minigrid's ``Grid.grid``), ``in``, ``==``.

    The cells come from the source's ``(width, height, 3)`` uint8 code array ``[x][y]``; a
    live view (the env's ``grid``) reads it again whenever the env's state has changed (every
    reset, step and ``set_state``).
    """

    def __init__(self, source: Any, width: int, height: int) -> None:
        # `source` has `_grid_encoding()` and `_grid_version()`: the env for its live grid
        # (an object, not closures, so that a deep copy of the env views the copy's state),
        # or a `Snapshot`.
        object.__setattr__(self, "_source", source)
        object.__setattr__(self, "_seen", None)
        object.__setattr__(self, "_enc", None)
        object.__setattr__(self, "_cells", None)
        object.__setattr__(self, "width", width)
        object.__setattr__(self, "height", height)

    def __setattr__(self, name: str, value: Any) -> None:
        raise _read_only(f"cannot set Grid.{name}")

    def _refresh(self) -> None:
        v = self._source._grid_version()
        if self._enc is None or v != self._seen:
            enc = self._source._grid_encoding()
            object.__setattr__(self, "_enc", enc)
            object.__setattr__(self, "_cells", None)
            object.__setattr__(self, "_seen", v)

    @property
    def grid(self) -> tuple:
        """The cells, row-major (``grid[j * width + i]``); ``None`` for empty cells."""
        self._refresh()
        if self._cells is None:
            rows = self._enc.transpose(1, 0, 2).reshape(-1, 3).tolist()
            object.__setattr__(self, "_cells", tuple(cell(c) for c in rows))
        return self._cells

    def get(self, i: int, j: int) -> Any:
        assert 0 <= i < self.width
        assert 0 <= j < self.height
        return self.grid[j * self.width + i]

    def encode(self, vis_mask: np.ndarray | None = None) -> np.ndarray:
        """minigrid's ``Grid.encode``: ``(width, height, 3)`` uint8, invisible cells 0."""
        self._refresh()
        out = np.array(self._enc, dtype=np.uint8, copy=True)
        if vis_mask is not None:
            out[~np.asarray(vis_mask, dtype=bool)] = 0
        return out

    def __contains__(self, key: Any) -> bool:
        for e in self.grid:
            if e is None:
                continue
            if e is key:
                return True
            if isinstance(key, tuple):
                if (e.color, e.type) == key:
                    return True
                if key[0] is None and key[1] == e.type:
                    return True
        return False

    def __eq__(self, other: Any) -> bool:
        if not hasattr(other, "encode"):
            return NotImplemented
        return np.array_equal(self.encode(), other.encode())

    def __ne__(self, other: Any) -> bool:
        eq = self.__eq__(other)
        return eq if eq is NotImplemented else not eq

    __hash__ = None  # like minigrid's Grid (it defines __eq__ only)

    def copy(self) -> GridView:
        """A snapshot of the grid as it is now (read-only, like this view)."""
        return GridView(Snapshot(self.encode()), self.width, self.height)

    def __repr__(self) -> str:
        return f"<read-only rewardbias grid {self.width}x{self.height}>"

    def _write(self, name: str) -> Callable[..., Any]:
        def refuse(*_args: Any, **_kwargs: Any) -> Any:
            raise _read_only(f"Grid.{name} cannot change a rewardbias grid")

        return refuse

    def __getattr__(self, name: str) -> Any:
        # Called only for names not found normally: the reference Grid's writers.
        if name in _WRITERS:
            return self._write(name)
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")


#: minigrid ``Grid`` methods that change the grid.
_WRITERS = frozenset({"set", "horz_wall", "vert_wall", "wall_rect", "process_vis"})
