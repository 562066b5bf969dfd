"""Close matches for a name that was not found: one function for every "unknown name"
message (parameters and their symbols, metrics, sections), so that they all suggest alike."""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["suggest_names"]


def suggest_names(key: str, candidates: Iterable[str], n: int = 3) -> list[str]:
    """Up to ``n`` of ``candidates`` that look like the unknown ``key``, best first.

    Case-insensitive :func:`difflib.get_close_matches` (typos: ``chain_sped``, ``bodymass``,
    ``v_G``), then candidates containing ``key`` (``stiffness`` -> ``toe_stiffness``) if
    that found fewer than ``n``.  Meant for every "unknown name" message (parameters and
    their symbols, metrics...), so that they all suggest alike.

    >>> suggest_names("chain_sped", ["chain_speed", "e_x", "track_semi_axis_x"])
    ['chain_speed']
    >>> suggest_names("V_G", ["v_g", "e_x"])
    ['v_g']
    """
    lower: dict[str, str] = {}
    for c in candidates:
        lower.setdefault(c.lower(), c)
    k = key.lower()
    hits = difflib.get_close_matches(k, list(lower), n=n, cutoff=0.6)
    if k:
        hits += [c for c in lower if k in c and c not in hits]
    return [lower[h] for h in hits[:n]]
