"""Algorithm-agnostic closed-loop evaluation of policies in the scraping envs.

A policy is given by a picklable *factory* ``factory(env) -> policy`` that builds it for
one env, so that the same description runs in this process or in spawned worker
processes. The policy it returns is any of

* a plain callable ``policy(obs, info) -> action`` (e.g. the built-in
  :class:`~asm_envs.envs.NominalPolicy` and :class:`~asm_envs.envs.OraclePolicy`, or a
  ``feedback_models.policy.CouplingPolicy``), optionally with a ``reset()`` method,
  called after every ``env.reset``;
* an object with Stable-Baselines3's ``predict(obs, deterministic=True) -> (action,
  state)`` (an SB3 algorithm or policy; recurrent ones get their state carried over the
  episode), adapted by :func:`as_policy`.

Every ``(policy, tilt, seed)`` episode is independent: a fresh env from
``gym.make(env_id, **env_kwargs)`` and a fresh policy from the factory, reset with
``seed`` and the board roll ``tilt``, so its numbers depend only on these and not on the
number of worker processes or on which other episodes run.

This package imports neither torch nor ``feedback_models``; learned models plug in through
their own factories (``feedback_models.closed_loop.bundle_factory`` for the paper's
feedback models).

Examples
--------
>>> from asm_envs.evaluation import builtin, evaluate, format_summary, summarize
>>> records = evaluate({"nominal": builtin("nominal"), "oracle": builtin("oracle")},
...                    tilts=[5.0, 10.0], seeds=range(3), workers=2)  # doctest: +SKIP
>>> print(format_summary(summarize(records)))  # doctest: +SKIP

Modules
-------
``policies``
    :class:`Policy`, :class:`PredictPolicy`, :func:`as_policy`, :func:`builtin`.
``records``
    :class:`EpisodeRecord`.
``rollout``
    :func:`rollout_policy`: one episode, measured.
``run``
    :func:`evaluate`: every ``(policy, tilt, seed)`` episode, in workers if asked.
``summary``
    :func:`summarize`, :func:`format_summary`.

This folder is the evaluation floor (``docs/architecture.md``, section "Floors"): it reads
the envs only through ``gymnasium.make``, their ``info`` and the task's conversions.
"""

from asm_envs.evaluation.policies import (
    BUILTIN_POLICIES,
    BuiltinFactory,
    Policy,
    PolicyFactory,
    PredictPolicy,
    as_policy,
    builtin,
)
from asm_envs.evaluation.records import TIMING_FIELDS, EpisodeRecord
from asm_envs.evaluation.rollout import TRACE_ELECTRODE, rollout_policy
from asm_envs.evaluation.run import DEFAULT_ENV_ID, evaluate
from asm_envs.evaluation.summary import format_summary, summarize

__all__ = [
    "BUILTIN_POLICIES",
    "DEFAULT_ENV_ID",
    "TIMING_FIELDS",
    "TRACE_ELECTRODE",
    "BuiltinFactory",
    "EpisodeRecord",
    "Policy",
    "PolicyFactory",
    "PredictPolicy",
    "as_policy",
    "builtin",
    "evaluate",
    "format_summary",
    "rollout_policy",
    "summarize",
]
