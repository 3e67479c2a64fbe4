"""Pickling of the scraping envs: rebuilt from their constructor arguments, ``spec`` kept."""

from __future__ import annotations

from typing import Any

from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import EzPickle

__all__ = ["EzPickleWithSpec"]


class EzPickleWithSpec(EzPickle):
    """:class:`gymnasium.utils.EzPickle` that also keeps the env's registration ``spec``.

    Unpickling (and :func:`copy.deepcopy`) rebuilds the env from its constructor
    arguments, so the MuJoCo state is not copied: reset the copy before stepping it.
    ``gym.make`` sets ``spec`` after construction, which plain ``EzPickle`` would drop.
    """

    spec: EnvSpec | None

    def __getstate__(self) -> dict[str, Any]:
        """Constructor arguments and ``spec``."""
        return {**super().__getstate__(), "spec": getattr(self, "spec", None)}

    def __setstate__(self, d: dict[str, Any]) -> None:
        """Rebuild from the constructor arguments, then restore ``spec``."""
        super().__setstate__(d)
        self.spec = d.get("spec")
