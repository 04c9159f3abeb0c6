"""docs/api.md describes every public method and property of the API's classes."""

from __future__ import annotations

import inspect

import pytest

from teleor import api
from tests.conftest import ROOT

DOC = (ROOT / "docs" / "api.md").read_text()


@pytest.mark.parametrize("cls", [api.Agent, api.RealTimeAgent, api.Action, api.Command],
                         ids=lambda c: c.__name__)
def test_every_public_member_is_described(cls: type) -> None:
    members = [n for n, _ in inspect.getmembers(cls) if not n.startswith("_")]
    members += [n for n in getattr(cls, "__slots__", ()) if not n.startswith("_")]
    for base in cls.__mro__:
        members += [n for n in getattr(base, "__slots__", ()) if not n.startswith("_")]
    assert members
    missing = [n for n in set(members) if f"`{n}" not in DOC]
    assert not missing, missing


def test_every_name_the_package_exports_is_described() -> None:
    import teleor
    for name in teleor.__all__:
        if name not in ("__version__", "Program", "SimClock", "WallClock"):
            assert f"teleor.{name}" in DOC, name
