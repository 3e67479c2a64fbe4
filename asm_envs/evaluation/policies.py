"""The policies :func:`~asm_envs.evaluation.rollout_policy` runs, and their factories.

A policy is ``policy(obs, info) -> action`` (:class:`Policy`), built for one env by a
picklable factory ``factory(env) -> policy`` (:data:`PolicyFactory`), so that the same
description runs in this process or in a worker. :func:`as_policy` adapts an object with
Stable-Baselines3's ``predict``; :func:`builtin` makes the factory of a reference policy.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

__all__ = ["BUILTIN_POLICIES", "BuiltinFactory", "Policy", "PolicyFactory", "PredictPolicy",
           "as_policy", "builtin"]

#: Names :func:`builtin` accepts (the reference policies of :mod:`asm_envs.envs.policies`).
BUILTIN_POLICIES = ("nominal", "oracle")


class Policy(Protocol):
    """What :func:`rollout_policy` runs: ``policy(obs, info) -> action``."""

    def __call__(self, obs: Any, info: dict) -> Any: ...


#: ``factory(env) -> policy``: builds a policy (any kind :func:`as_policy` accepts) for env.
PolicyFactory = Callable[[Any], Any]


class PredictPolicy:
    """A Stable-Baselines3-style ``predict`` object as a ``policy(obs, info)`` callable.

    Parameters
    ----------
    model : object
        Anything with ``predict(observation, deterministic=True) -> (action, state)``.
        If ``predict`` takes ``state`` and ``episode_start`` (SB3 and sb3-contrib
        algorithms do), the returned state is passed back on the next step and
        ``episode_start`` is True on the first step after :meth:`reset`, so recurrent
        policies work too.
    deterministic : bool, default True
        Passed to ``predict``.
    """

    def __init__(self, model: Any, *, deterministic: bool = True) -> None:
        if not callable(getattr(model, "predict", None)):
            raise TypeError(f"model={model!r} has no callable predict(obs, deterministic=...)")
        self.model = model
        self.deterministic = bool(deterministic)
        try:
            params: Mapping[str, inspect.Parameter] = inspect.signature(model.predict).parameters
        except (TypeError, ValueError):  # builtins or C extensions without a signature
            params = {}
        self._stateful = "state" in params and "episode_start" in params
        self.reset()

    def reset(self) -> None:
        """Forget the recurrent state (a new episode starts)."""
        self._state: Any = None
        self._start = True

    def __call__(self, obs: Any, info: dict | None = None) -> Any:
        """The model's action for ``obs`` (``info`` is unused)."""
        if self._stateful:
            action, self._state = self.model.predict(
                obs, state=self._state, episode_start=np.array([self._start]),
                deterministic=self.deterministic)
        else:
            action, _ = self.model.predict(obs, deterministic=self.deterministic)
        self._start = False
        return action

    def __repr__(self) -> str:
        return f"PredictPolicy({self.model!r})"


def as_policy(obj: Any) -> Policy:
    """Normalise a policy object to a ``policy(obs, info) -> action`` callable.

    Parameters
    ----------
    obj : object
        An object with a callable ``predict`` (Stable-Baselines3's ``predict(obs,
        deterministic=True) -> (action, state)``; checked first, since SB3 policies are
        also callable torch modules) is wrapped in :class:`PredictPolicy`; any other
        callable (e.g. ``CouplingPolicy``, ``NominalPolicy``, a function) is returned
        unchanged and must take ``(obs, info)``.

    Returns
    -------
    Policy

    Raises
    ------
    TypeError
        If ``obj`` is neither.
    """
    if isinstance(obj, PredictPolicy):
        return obj
    if callable(getattr(obj, "predict", None)):
        return PredictPolicy(obj)
    if callable(obj):
        return obj
    raise TypeError(f"policy={obj!r} is not supported; allowed: a callable policy(obs, info) "
                    "-> action or an object with predict(obs, deterministic=True) -> "
                    "(action, state)")


@dataclass(frozen=True)
class BuiltinFactory:
    """Picklable factory of a reference policy of :func:`asm_envs.envs.make_policy`.

    Attributes
    ----------
    name : {"nominal", "oracle"}
    kwargs : dict
        Keyword arguments of the policy (e.g. the oracle's ``kp``, ``ki``, ``ramp_s``).
    """

    name: str
    kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.name not in BUILTIN_POLICIES:
            raise ValueError(f"name={self.name!r} is not a built-in policy; allowed: "
                             f"{BUILTIN_POLICIES}")

    def __call__(self, env: Any) -> Policy:
        """The policy for ``env``."""
        from asm_envs.envs.policies import make_policy

        return make_policy(self.name, env, **self.kwargs)


def builtin(name: str, **kwargs: Any) -> BuiltinFactory:
    """Factory of the built-in ``"nominal"`` or ``"oracle"`` policy.

    Parameters
    ----------
    name : {"nominal", "oracle"}
        ``"nominal"``: zero coupling (the unadapted skill); ``"oracle"``: the privileged
        roll correction from the true tilt (an upper reference, not deployable).
    **kwargs
        Passed to the policy's constructor (see :class:`~asm_envs.envs.OraclePolicy`).

    Returns
    -------
    BuiltinFactory

    Raises
    ------
    ValueError
        If ``name`` is not a built-in policy.
    """
    return BuiltinFactory(name, dict(kwargs))

