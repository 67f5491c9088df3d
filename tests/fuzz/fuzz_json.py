"""Mutations of JSON documents for the fuzz suite (model files, Parquet headers)."""

from __future__ import annotations

import json
from typing import Any

from fuzz_helpers import deep_list, junk, weird_floats
from hypothesis import strategies as st

#: Values a mutated field may take: junk of every JSON type, NaN/inf (JSON ``NaN``
#: tokens), huge integers, deep nesting, long strings, and numbers of the right kind.
field_values = st.one_of(
    junk,
    weird_floats,
    st.sampled_from([0, -1, 1, 0.0, 1e9, -1e9, 1e-300, "", "left", "drill", "dmp", [], {}]),
    st.sampled_from([5000, 50]).map(lambda k: 10**k),
    st.sampled_from([200, 100_000]).map(deep_list),
    st.just("x" * 10_000),
)


def _paths(d: Any, prefix: tuple[Any, ...] = (), depth: int = 0) -> list[tuple[Any, ...]]:
    """The paths into a JSON document (first items of long lists only)."""
    out = [prefix]
    if depth > 7:
        return out
    if isinstance(d, dict):
        for k, v in d.items():
            out += _paths(v, (*prefix, k), depth + 1)
    elif isinstance(d, list):
        for i, v in enumerate(d[:2]):
            out += _paths(v, (*prefix, i), depth + 1)
        if len(d) > 2:
            out += _paths(d[-1], (*prefix, len(d) - 1), depth + 1)
    return out


def _apply(doc: Any, path: tuple[Any, ...], op: str, value: Any) -> Any:
    """A copy of ``doc`` with the node at ``path`` replaced, deleted or given an extra key."""
    if not path:
        return value if op == "set" else doc
    head, rest = path[0], path[1:]
    if isinstance(doc, dict) and head not in doc:
        return doc  # an earlier mutation took the path away
    if isinstance(doc, list) and not (isinstance(head, int) and head < len(doc)):
        return doc
    if isinstance(doc, dict):
        out = dict(doc)
        if not rest and op == "delete":
            out.pop(head, None)
        elif not rest and op == "extra":
            out[f"{head}_extra"] = value
        else:
            out[head] = _apply(doc[head], rest, op, value)
        return out
    if isinstance(doc, list):
        out_l = list(doc)
        if not rest and op == "delete":
            del out_l[head]
        else:
            out_l[head] = _apply(doc[head], rest, op, value)
        return out_l
    return doc


def _dumps(doc: Any) -> str:
    try:
        return json.dumps(doc, default=lambda o: o.decode("latin-1") if isinstance(o, bytes)
                          else str(o))
    except (RecursionError, ValueError):  # nesting or digits json cannot write: do it by hand
        return "[" * 100_000 + "]" * 100_000


@st.composite
def mutated_json(draw: Any, doc: Any, paths: list[tuple[Any, ...]]) -> str:
    kind = draw(st.sampled_from(["field"] * 6 + ["fields", "bytes", "cut", "raw"]))
    if kind in ("field", "fields"):
        for _ in range(1 if kind == "field" else draw(st.integers(2, 4))):
            path = draw(st.sampled_from(paths))
            op = draw(st.sampled_from(["set", "set", "set", "delete", "extra"]))
            doc = _apply(doc, path, op, draw(field_values))
        return _dumps(doc)
    text = json.dumps(doc)
    if kind == "cut":
        return text[: draw(st.integers(0, len(text)))]
    if kind == "raw":
        return draw(st.sampled_from([
            "", "null", "[]", "{}", "1", '"model"', "[" * 100_000 + "]" * 100_000,
            '{"kind": "model", "schema_version": ' + "9" * 5000 + "}",
            '{"kind": "model", "schema_version": 2, "segments": ' + "[" * 50_000 + "]" * 50_000
            + "}",
        ]))
    data = bytearray(text.encode())
    for _ in range(draw(st.integers(1, 8))):
        i = draw(st.integers(0, len(data) - 1))
        data[i] ^= 1 << draw(st.integers(0, 7))
    return data.decode("utf-8", errors="replace")
