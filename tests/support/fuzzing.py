"""Hypothesis strategies for fuzzing: random values, mutated documents, mutated bytes."""

from __future__ import annotations

import copy
import os
import struct

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from wary.controller.wire import codec

#: Every decoder of a message the wire contract carries.
DECODERS = (
    codec.decode_pose_stamped,
    codec.decode_joint_state,
    codec.decode_operating_state,
    codec.decode_string_stamped,
    codec.decode_detections,
    codec.decode_string,
    codec.decode_path,
)


def fuzz_settings(examples: int) -> settings:
    """``examples`` per test, seeded; ``WARY_FUZZ_EXAMPLES=N`` runs a longer, random campaign instead."""
    long_run = os.environ.get("WARY_FUZZ_EXAMPLES")
    return settings(
        max_examples=int(long_run) if long_run else examples,
        derandomize=not long_run,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
    )

#: Strings that break naive file handling when they end up in a path field.
NASTY_STRINGS = (
    "", ".", "..", "/", "/dev/null", "/etc", "a\x00b", "x" * 300, "../" * 40 + "etc/hostname",
    "~", "con", "*.yaml", "\ud7ff", "é", "\n", "-", "1e999", "nan", "inf", "-0",
)
#: Numbers at the edges.
NASTY_NUMBERS = (0, -1, 1, 2**31, -(2**63), 2**64, 10**400, float("nan"), float("inf"), float("-inf"),
                 1e308, -1e-320, 0.0, True, False)

scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
    | st.sampled_from(NASTY_STRINGS)
    | st.sampled_from(NASTY_NUMBERS)
)

#: YAML-representable values: scalars, lists and string-keyed mappings, a few levels deep.
values = st.recursive(
    scalars,
    lambda children: st.lists(children, max_size=4)
    | st.dictionaries(st.text(max_size=8) | st.sampled_from(NASTY_STRINGS), children, max_size=4),
    max_leaves=10,
)


def _slots(doc, out, parent=None, key=None):
    """Every (container, key) in a nested document; (None, None) stands for the root."""
    out.append((parent, key))
    if isinstance(doc, dict):
        for k, v in doc.items():
            _slots(v, out, doc, k)
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            _slots(v, out, doc, i)
    return out


@st.composite
def mutated_document(draw, base):
    """``base`` (a dict from YAML) with 1-3 random edits: replace, delete, add a key, wrap in a list."""
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        slots = _slots(doc, [])
        parent, key = draw(st.sampled_from(slots))
        op = draw(st.sampled_from(("replace", "delete", "add", "wrap", "numbers")))
        if parent is None:
            if op in ("replace", "wrap"):
                return draw(values) if op == "replace" else [doc]
            if isinstance(doc, dict):
                doc[draw(st.text(max_size=8))] = draw(values)
            continue
        current = parent[key]
        if op == "replace":
            parent[key] = draw(values)
        elif op == "numbers":
            parent[key] = draw(st.sampled_from(NASTY_NUMBERS))
        elif op == "wrap":
            parent[key] = [current]
        elif op == "delete":
            del parent[key]
        elif isinstance(current, dict):
            current[draw(st.text(max_size=8) | st.sampled_from(("kind", "type", "name")))] = draw(values)
        elif isinstance(current, list):
            current.append(draw(values))
        else:
            parent[key] = draw(values)
    return doc


@st.composite
def mutated_bytes(draw, base: bytes):
    """``base`` with 1-4 random byte edits: flip, overwrite a 4-byte word, delete, insert, truncate."""
    data = bytearray(base)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(("flip", "word", "delete", "insert", "truncate")))
        n = len(data)
        if op == "insert" or n == 0:
            i = draw(st.integers(0, n))
            data[i:i] = draw(st.binary(min_size=1, max_size=8))
        elif op == "flip":
            i = draw(st.integers(0, n - 1))
            data[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "word":
            i = draw(st.integers(0, max(n - 4, 0)))
            word = draw(st.sampled_from((0, 1, 0x7FFFFFFF, 0xFFFFFFFF, 0x80000000, 1000, 2**16)))
            data[i:i + 4] = struct.pack("<I", word)
        elif op == "delete":
            i = draw(st.integers(0, n - 1))
            del data[i:i + draw(st.integers(1, 8))]
        else:
            del data[draw(st.integers(0, n)):]
    return bytes(data)
