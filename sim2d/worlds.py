"""The worlds ``teleor run --world`` knows, each with its vocabularies (profiles).

Each world is a module of its own (``sim2d.two_arm``, ``sim2d.one_arm``,
``sim2d.bottles``); this module only lists them.  The run loop (``sim2d.interface``), the
sensor (``sim2d.percepts``) and the pictures (``sim2d.render``) are shared.
"""

from __future__ import annotations

from typing import Any

from sim2d.profiles import Profile


def profiles(world: str) -> dict[str, Profile]:
    """The profiles of the world named ``world``."""
    if world == "two-arm":
        from sim2d import two_arm
        return two_arm.PROFILES
    if world == "one-arm":
        from sim2d import one_arm
        return one_arm.PROFILES
    if world == "bottles":
        from sim2d import bottles
        return bottles.PROFILES
    if world == "bottles2":                 # two robots: percepts and actions carry an id
        from sim2d import bottles
        return bottles.PROFILES2
    raise ValueError(f"unknown world {world!r}")


def default_profile(world: str) -> str:
    if world == "two-arm":
        from sim2d import two_arm
        return two_arm.DEFAULT_PROFILE
    if world == "one-arm":
        from sim2d import one_arm
        return one_arm.DEFAULT_PROFILE
    from sim2d import bottles
    return bottles.DEFAULT_PROFILE


def profile_of(world: Any, name: str | None) -> Profile:
    """The profile ``name`` (None: the default) of a world object, or ValueError."""
    kind = str(world.kind)
    table = profiles(kind)
    name = name or default_profile(kind)
    if name not in table:
        raise ValueError(f"the {kind} world has no profile {name!r} "
                         f"(profiles: {', '.join(table)})")
    return table[name]
