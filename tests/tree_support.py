"""Shared by the model-file and program-file tests: nested dicts / lists equal, floats to a relative tolerance."""
from __future__ import annotations

import pytest


def assert_close_tree(a, b, rel=1e-12, abs_tol=1e-300):
    """``a`` equals ``b``: dict keys, strings, ints and lengths exactly, floats to ``rel`` (and ``abs_tol``)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            assert_close_tree(a[k], b[k], rel, abs_tol)
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_close_tree(x, y, rel, abs_tol)
    elif isinstance(a, float) or isinstance(b, float):
        assert a == pytest.approx(b, rel=rel, abs=abs_tol), (a, b)
    else:
        assert a == b
