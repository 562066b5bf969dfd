"""Close matches for a name that was not found: one function for every "unknown name"
message (parameters and their symbols, metrics, sections), so that they all suggest alike."""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping

__all__ = ["suggest_names"]


def suggest_names(key: str, candidates: Iterable[str], n: int = 3,
                  aliases: Mapping[str, str] | None = None) -> list[str]:
    """Up to ``n`` of ``candidates`` that look like the unknown ``key``, best first.

    Case-insensitive :func:`difflib.get_close_matches` (typos: ``chain_sped``, ``bodymass``,
    ``v_G``), then candidates containing ``key`` (``stiffness`` -> ``toe_stiffness``) if
    that found fewer than ``n``.  ``aliases`` (alias -> candidate, e.g. the paper's symbols)
    are matched too, each suggesting its candidate.  Meant for every "unknown name" message
    (parameters and their symbols, metrics...), so that they all suggest alike.

    >>> suggest_names("chain_sped", ["chain_speed", "e_x", "track_semi_axis_x"])
    ['chain_speed']
    >>> suggest_names("V_G", ["v_g", "e_x"])
    ['v_g']
    >>> suggest_names("ex", ["track_semi_axis_x", "chain_speed"],
    ...               aliases={"e_x": "track_semi_axis_x"})
    ['track_semi_axis_x']
    """
    candidates = list(candidates)
    aliases = dict(aliases or {})
    if not aliases:
        return _close(key, candidates, n)
    out: list[str] = []
    for hit in _close(key, [*candidates, *aliases], 2 * n):
        name = hit if hit in candidates else aliases[hit]
        if name not in out:
            out.append(name)
    return out[:n]


def _close(key: str, candidates: list[str], n: int) -> list[str]:
    lower: dict[str, str] = {}
    for c in candidates:
        lower.setdefault(c.lower(), c)
    k = key.lower()
    hits = difflib.get_close_matches(k, list(lower), n=n, cutoff=0.6)
    if k:
        hits += [c for c in lower if k in c and c not in hits]
    return [lower[h] for h in hits[:n]]
