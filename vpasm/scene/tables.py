"""TOML tables read against declared keys, one clear message per mistake.

A table's keys are declared once, as a `Spec` of `Key`s (name, converter, doc, and a default
or a "missing" text); everything else follows from the declaration: which keys are known (an
unknown one is a mistake, with a "did you mean"), what each value must be, what an absent one
is. A converter takes the table, the key and the raw value and returns the checked value, or
fails naming the key: ``scene.toml: [light].direction: expected 3 numbers, got 2``.

Nothing here knows what a scene is; `vpasm.scene.files` declares the scene's tables.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Final, NoReturn

from ..asm.errors import InputError

__all__ = [
    "ABSENT",
    "BOOLEAN",
    "COLOR",
    "STRING",
    "Convert",
    "Key",
    "SceneError",
    "Spec",
    "Table",
    "choice",
    "describe",
    "integer",
    "is_number",
    "number",
    "numbers",
    "table",
    "tables",
    "vec3",
]


class SceneError(InputError):
    """A mistake in a scene file; ``key`` is the key it is about (``[light].direction``)."""

    def __init__(self, message: str, key: str = "") -> None:
        self.key = key
        super().__init__(message)


#: A converter: (the table, the key, its raw value) -> the checked value.
Convert = Callable[["Table", str, Any], Any]


class _Absent:
    def __repr__(self) -> str:
        return "<absent>"


#: A key without a default: absent means "not given" (the reader's dataclass default applies).
ABSENT: Final = _Absent()


@dataclass(frozen=True)
class Key:
    """One key of a table: its ``name``, the ``convert``-er its value goes through, what it is
    (``doc``), and either its ``default`` or, when it must be given, ``missing`` (what to say
    when it is not)."""

    name: str
    convert: Convert
    doc: str
    default: Any = ABSENT
    missing: str = ""


@dataclass(frozen=True)
class Spec:
    """A table's keys, in the order messages and documentation list them."""

    keys: tuple[Key, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(k.name for k in self.keys)

    def __getitem__(self, name: str) -> Key:
        for k in self.keys:
            if k.name == name:
                return k
        raise KeyError(name)


def is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def describe(v: object) -> str:
    """A raw TOML value as a message names it."""
    if isinstance(v, bool):
        return f"a boolean ({str(v).lower()})"
    if isinstance(v, str):
        return f"a string ({v!r})"
    if isinstance(v, dict):
        return "a table"
    if isinstance(v, list):
        return f"a list of {len(v)}"
    return f"{type(v).__name__} {v!r}"


class Table:
    """One TOML table: ``where`` is how messages name it (``[camera]``, ``[[objects]][2]``,
    empty for the file's top level). With a `Spec`, a key it does not declare is refused at
    once; without one (free-form tables such as [constants]) its reader checks each key."""

    def __init__(self, file: str, data: object, where: str, spec: Spec | None) -> None:
        self.file = file
        self.where = where
        if not isinstance(data, dict):
            raise SceneError(f"{file}: {where or 'scene'}: expected a table, got "
                             f"{describe(data)}", where)
        self.data: dict[str, Any] = data
        if spec is not None:
            known = spec.names
            for k in data:
                if k not in known:
                    close = difflib.get_close_matches(k, known, n=1)
                    hint = f" (did you mean {close[0]!r}?)" if close else ""
                    self.fail(k, f"unknown key{hint}; expected one of {', '.join(known)}")

    def key(self, k: str) -> str:
        return f"{self.where}.{k}" if self.where else k

    def fail(self, k: str | None, message: str) -> NoReturn:
        key = self.key(k) if k else self.where
        raise SceneError(f"{self.file}: {key}: {message}", key)

    def has(self, k: str) -> bool:
        return k in self.data

    def get(self, key: Key) -> Any:
        """``key``'s checked value, its default, or `ABSENT`."""
        if key.name in self.data:
            return key.convert(self, key.name, self.data[key.name])
        if key.missing:
            self.fail(key.name, f"missing: {key.missing}")
        return key.default

    def read(self, keys: Iterable[Key]) -> dict[str, Any]:
        """The checked values of ``keys`` that are given or have a default, by name."""
        out = {}
        for key in keys:
            value = self.get(key)
            if value is not ABSENT:
                out[key.name] = value
        return out


# --------------------------------------------------------------------------------------------
# converters
# --------------------------------------------------------------------------------------------


def number(lo: float | None = None, hi: float | None = None, above: float | None = None
           ) -> Convert:
    """A finite number in [lo, hi] (either bound optional), and > ``above`` if given."""

    def convert(t: Table, k: str, v: Any) -> float:
        if not is_number(v):
            t.fail(k, f"expected a number, got {describe(v)}")
        v = float(v)
        if not math.isfinite(v):
            t.fail(k, f"expected a finite number, got {v}")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            span = (f"{lo:g} to {hi:g}" if lo is not None and hi is not None else
                    f">= {lo:g}" if lo is not None else f"<= {hi:g}")
            t.fail(k, f"expected a number {span}, got {v:g}")
        if above is not None and v <= above:
            t.fail(k, f"expected a number > {above:g}, got {v:g}")
        return v

    return convert


def integer(lo: int, hi: int) -> Convert:
    """An integer from ``lo`` to ``hi``."""

    def convert(t: Table, k: str, v: Any) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            t.fail(k, f"expected an integer, got {describe(v)}")
        if not lo <= v <= hi:
            t.fail(k, f"expected an integer from {lo} to {hi}, got {v}")
        return int(v)

    return convert


def _boolean(t: Table, k: str, v: Any) -> bool:
    if not isinstance(v, bool):
        t.fail(k, f"expected true or false, got {describe(v)}")
    return v


def _string(t: Table, k: str, v: Any) -> str:
    if not isinstance(v, str) or not v.strip():
        t.fail(k, f"expected a non-empty string, got {describe(v)}")
    return v


#: true or false.
BOOLEAN: Final[Convert] = _boolean
#: A non-empty string.
STRING: Final[Convert] = _string


def choice(*choices: str) -> Convert:
    """One of ``choices`` (strings)."""

    def convert(t: Table, k: str, v: Any) -> str:
        if not isinstance(v, str):
            t.fail(k, f"expected one of {', '.join(choices)}, got {describe(v)}")
        if v not in choices:
            t.fail(k, f"unknown value {v!r}; expected one of {', '.join(choices)}")
        return v

    return convert


def numbers(*counts: int) -> Convert:
    """A list of finite numbers, as many as one of ``counts`` (a lone number where 1 is one
    of them)."""
    contiguous = len(counts) > 2 and counts == tuple(range(counts[0], counts[-1] + 1))
    want = f"{counts[0]} to {counts[-1]}" if contiguous else " or ".join(map(str, counts))

    def convert(t: Table, k: str, v: Any) -> tuple[float, ...]:
        if is_number(v) and 1 in counts:
            v = [v]
        if not isinstance(v, list):
            t.fail(k, f"expected {want} numbers, got {describe(v)}")
        if len(v) not in counts:
            t.fail(k, f"expected {want} numbers, got {len(v)}")
        for i, x in enumerate(v):
            if not is_number(x) or not math.isfinite(float(x)):
                t.fail(k, f"expected {want} numbers; element {i + 1} is {describe(x)}")
        return tuple(float(x) for x in v)

    return convert


def vec3(nonzero: bool = False) -> Convert:
    """Three numbers; with ``nonzero`` a direction (not the zero vector)."""
    three = numbers(3)

    def convert(t: Table, k: str, v: Any) -> tuple[float, float, float]:
        x, y, z = three(t, k, v)
        if nonzero and not (x or y or z):
            t.fail(k, "expected a direction, got the zero vector")
        return (x, y, z)

    return convert


def _color(t: Table, k: str, v: Any) -> tuple[float, float, float, float]:
    if is_number(v):
        g = number()(t, k, v)
        return (g, g, g, 1.0)
    c = numbers(3, 4)(t, k, v)
    return (c[0], c[1], c[2], c[3] if len(c) == 4 else 1.0)


#: A colour: one number (grey), RGB (alpha 1) or RGBA.
COLOR: Final[Convert] = _color


def _where(t: Table, k: str, double: bool) -> str:
    """How a sub-table is named: ``[k]`` / ``[[k]]`` at the top, ``parent.k`` inside another."""
    if t.where:
        return t.key(k)
    return f"[[{k}]]" if double else f"[{k}]"


def table(spec: Spec | None) -> Convert:
    """A sub-table, opened against ``spec`` (its keys checked; None: free-form)."""

    def convert(t: Table, k: str, v: Any) -> Table:
        if not isinstance(v, dict):
            t.fail(k, f"expected a table, got {describe(v)}")
        return Table(t.file, v, _where(t, k, False), spec)

    return convert


def tables(spec: Spec) -> Convert:
    """An array of tables ``[[k]]`` (one table is taken as one entry), each against ``spec``;
    entry i is named ``[[k]][i]`` (from 1)."""

    def convert(t: Table, k: str, v: Any) -> list[Table]:
        if isinstance(v, dict):
            v = [v]
        if not isinstance(v, list) or not all(isinstance(e, dict) for e in v):
            t.fail(k, f"expected [[{k}]] tables, got {describe(v)}")
        return [Table(t.file, e, f"{_where(t, k, True)}[{i + 1}]", spec)
                for i, e in enumerate(v)]

    return convert
