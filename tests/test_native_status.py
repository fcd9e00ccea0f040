"""A compiled fast path that was not built is said, not hidden (the extensions are optional)."""

from __future__ import annotations

import io
import tomllib
from pathlib import Path

import cosim.native_status as ns

ROOT = Path(__file__).resolve().parents[1]


def test_the_list_of_fast_paths_is_pyprojects() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    built = tuple(m["name"] for m in project["tool"]["setuptools"]["ext-modules"])
    assert built == ns.EXT_MODULES, ("a C extension added to (or removed from) pyproject.toml "
                                     "must be listed in cosim.native_status.EXT_MODULES")


def test_every_fast_path_is_built_here() -> None:
    assert ns.missing() == []
    buf = io.StringIO()
    assert ns.warn_if_missing(buf) == [] and buf.getvalue() == ""


def test_a_missing_fast_path_is_said_once(monkeypatch) -> None:
    monkeypatch.setattr(ns, "EXT_MODULES", (*ns.EXT_MODULES, "cosim._native.not_there"))
    monkeypatch.setattr(ns, "_warned", False)
    first, second = io.StringIO(), io.StringIO()
    assert ns.warn_if_missing(first) == ["cosim._native.not_there"]
    assert "cosim._native.not_there were not built" in first.getvalue()
    assert "reinstall" in first.getvalue()
    ns.warn_if_missing(second)
    assert second.getvalue() == ""  # once per process


def test_the_simulating_commands_say_it(monkeypatch, capsys) -> None:
    from cosim.cli import main

    monkeypatch.setattr(ns, "EXT_MODULES", ("cosim._native.not_there",))
    monkeypatch.setattr(ns, "_warned", False)
    assert main(["run", "--speed", "-1", "--out", "x.csv"]) == 2  # refused, but said first
    err = capsys.readouterr().err
    assert "not_there were not built" in err and "--speed" in err
