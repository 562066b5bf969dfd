"""Atomic output files (inversim.io): whole or absent, with ordinary permissions."""

from __future__ import annotations

import os
import stat

import pandas as pd
import pytest

from inversim.io import atomic_path, atomic_write, write_json, write_table, write_text


def test_written_files_get_the_umask_permissions(tmp_path):
    # results are read by colleagues on a shared machine: not private (mkstemp's 0600)
    old = os.umask(0o022)
    try:
        paths = [write_text(tmp_path / "a.txt", "x"), write_json(tmp_path / "a.json", {"a": 1}),
                 write_table(pd.DataFrame({"t": [0.0, 1.0]}), tmp_path / "a.csv"),
                 atomic_write(tmp_path / "b.bin", lambda p: p.write_bytes(b"1"))]
    finally:
        os.umask(old)
    for p in paths:
        assert stat.S_IMODE(os.stat(p).st_mode) == 0o644, p


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "summary.json"
    target.write_text("old")

    def half_then_fail(tmp):
        tmp.write_text("half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(target, half_then_fail)
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["summary.json"]
    # two writers of one file in one process never share a temporary name
    with atomic_path(target) as a, atomic_path(target) as b:
        assert a != b and a.parent == b.parent == tmp_path
        a.write_text("a")
        b.write_text("b")
    assert target.read_text() == "a"  # the outer one replaced it last
    assert os.listdir(tmp_path) == ["summary.json"]
