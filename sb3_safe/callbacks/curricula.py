"""Episode-limit curricula as SB3 callbacks (static and dynamic), for any on-policy algorithm.

The callbacks only change the step limit of :class:`~sb3_safe.marathon.step_limit.MutableStepLimit` through
``VecEnv.env_method("set_step_limit", ...)``; rollouts keep SB3's fixed size ``n_steps * n_envs`` ("fixed-steps
mode", see ``docs/marathon.rst``), or hold N episodes with the exact episode batches of ``EpisodeBatchTRPO`` & co.
(:mod:`sb3_safe.marathon.episode_batches`), whose N the curricula set too. They work unchanged with SB3 PPO/A2C,
sb3-contrib TRPO and the sb3-safe algorithms, which all collect rollouts through ``collect_rollouts``.

Build the training env with ``make_vec_env(lambda: make_marathon_env(env_id, limit), n_envs=...)`` (or a
registered ``Marathon...`` id) so that ``Monitor`` sits outside the limit wrapper.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_safe.marathon.limit_schedules import LimitSchedule, StaticSchedule, _BaseSchedule

ReachedLiteral = Literal["length", "sb3_truncated"]


class LimitCurriculumBase(BaseCallback):
    """Plumbing shared by the curricula: push limits to the envs, read ``info["step_limit"]``, log, save state.

    :param schedule: the schedule to follow
    :param reached: how "the episode reached the limit" is read: ``"length"`` (default; the episode ran ``L``
        steps, also when it fell on step ``L`` as in the reference code) or ``"sb3_truncated"``
        (``info["TimeLimit.truncated"]``, which misses a fall on step ``L``)
    :param verbose: 0 silent, 1 print limit changes
    """

    def __init__(self, schedule: _BaseSchedule, reached: ReachedLiteral = "length", verbose: int = 0) -> None:
        super().__init__(verbose=verbose)
        if reached not in ("length", "sb3_truncated"):
            raise ValueError(f"reached must be 'length' or 'sb3_truncated', got {reached!r}")
        self.schedule = schedule
        self.reached = reached
        #: ``(num_timesteps, state index)`` at training start and after every change
        self.history: list[tuple[int, int]] = []
        #: finished training episodes seen (all of them, whatever their limit)
        self.n_episodes_total = 0

    # -- helpers ---------------------------------------------------------------------------------------------------
    @property
    def step_limit(self) -> int:
        """The limit the schedule currently asks for."""
        return self.schedule.step_limit

    def _push_limit(self) -> None:
        """Set the schedule's limit in every sub-env (``when="now"``: the running episodes get it too).

        With exact episode batches (``EpisodeBatchMixin``) the schedule's N also becomes the model's
        ``episodes_per_batch``.
        """
        self.training_env.env_method("set_step_limit", self.schedule.step_limit, when="now")
        if hasattr(self.model, "episodes_per_batch"):
            self.model.episodes_per_batch = self.schedule.n_episodes
        self.history.append((int(self.model.num_timesteps), self.schedule.index))
        if self.verbose >= 1:
            print(
                f"{type(self).__name__}: state {self.schedule.index} {self.schedule.state} "
                f"(step limit {self.schedule.step_limit}) at {self.model.num_timesteps} timesteps"
            )

    def _check_env(self) -> None:
        """Fail early, with a useful message, if the training env has no MutableStepLimit.

        The spec asks for ``has_attr("set_step_limit")``; the read-only ``step_limit`` property is checked instead
        because ``SubprocVecEnv.get_attr`` of a bound method pickles the whole env back to the main process.
        """
        if not self.training_env.has_attr("step_limit"):
            raise ValueError(
                f"{type(self).__name__} needs every training env to contain "
                "sb3_safe.marathon.step_limit.MutableStepLimit (no `step_limit` attribute found). Build the env with "
                "make_vec_env(lambda: make_marathon_env(env_id, limit)) or a registered Marathon... id."
            )
        reports = self.training_env.env_method("wrapping_report")
        if any(r["time_limit_below"] for r in reports):
            raise ValueError(
                "a gymnasium TimeLimit lies below MutableStepLimit: it would end episodes at its own fixed limit. "
                "Build the env with make_marathon_env (gym.make(..., max_episode_steps=-1))."
            )
        if any(r["monitor_below"] for r in reports):
            warnings.warn(
                "Monitor lies below MutableStepLimit (make_vec_env(wrapper_class=...) puts wrappers outside Monitor): "
                "episodes cut by the limit are not reported by Monitor. Use make_vec_env(lambda: make_marathon_env(...))."
            )

    #: warn when the rollout size differs from the schedule's N*L (decisions over N episodes depend on it)
    _warn_rollout_size = True

    def _check_rollout_size(self) -> None:
        """Warn when a rollout (``n_steps * n_envs``) is not the ``N * L`` budget of the schedule."""
        n_steps = getattr(self.model, "n_steps", None)
        if n_steps is None:
            raise TypeError(f"{type(self).__name__} supports on-policy algorithms (with n_steps); got {type(self.model)}")
        if hasattr(self.model, "episodes_per_batch"):
            # exact episode batches: n_steps is the buffer capacity, which must hold N episodes of L steps
            capacity = int(n_steps) * self.training_env.num_envs
            largest = max(n * limit for n, limit in self.schedule.states)
            if capacity < largest:
                warnings.warn(
                    f"buffer capacity n_steps = {capacity} is below the schedule's largest N*L = {largest}: batches of "
                    "long episodes will be cut at capacity and hold fewer than N episodes."
                )
            return
        if not self._warn_rollout_size:
            return
        rollout = int(n_steps) * self.training_env.num_envs
        budgets = sorted({n * limit for n, limit in self.schedule.states})
        if len(budgets) > 1:
            warnings.warn(
                f"N*L is not constant across the schedule's states ({budgets}); in fixed-steps mode every rollout has "
                f"{rollout} steps, so the maximum steps per batch of the reference schedule is not kept."
            )
        elif rollout != budgets[0]:
            warnings.warn(
                f"rollout size n_steps*n_envs = {rollout} differs from the schedule's N*L = {budgets[0]}: a decision may "
                "span several rollouts, or judge fewer episodes than one rollout holds."
            )

    def _episode_reached(self, info: dict[str, Any]) -> tuple[int | None, bool]:
        """Return ``(limit of the episode, reached flag)`` from the final ``info`` of an episode."""
        step_info = info.get("step_limit")
        if step_info is None:
            raise RuntimeError(
                "an episode ended without info['step_limit']: MutableStepLimit is missing or not the limit that ended "
                "it (a gymnasium TimeLimit below it?). Build the env with make_marathon_env."
            )
        if self.reached == "length":
            flag = bool(step_info["limit_reached"])
        else:
            flag = bool(info.get("TimeLimit.truncated", False))
        return step_info["limit"], flag

    def _finished_infos(self) -> list[dict[str, Any]]:
        """Infos of the episodes that ended at this step."""
        dones = self.locals["dones"]
        infos = self.locals["infos"]
        return [infos[i] for i in np.flatnonzero(dones)]

    def _resolve_total_timesteps(self, total_timesteps: int | None) -> int:
        """``total_timesteps`` given at construction, else the value ``learn`` was called with."""
        if total_timesteps is not None:
            return int(total_timesteps)
        value = self.locals.get("total_timesteps") if self.locals else None
        if value is None:
            raise ValueError(f"{type(self).__name__}: pass total_timesteps (learn() did not expose it)")
        return int(value)

    def _log(self) -> None:
        self.logger.record("curriculum/state", self.schedule.index)
        self.logger.record("curriculum/step_limit", self.schedule.step_limit)
        self.logger.record("curriculum/batch_episodes", self.schedule.n_episodes)

    # -- SB3 hooks -------------------------------------------------------------------------------------------------
    def _on_training_start(self) -> None:
        self._check_env()
        self._check_rollout_size()
        # also re-pushes a restored state after load_state_dict (resume)
        self._push_limit()

    # -- state -----------------------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """JSON-serialisable state (schedule, history, counters) for checkpoint sidecars and resuming."""
        return {
            "type": type(self).__name__,
            "schedule": self.schedule.state_dict(),
            "step_limit": self.schedule.step_limit,
            "reached": self.reached,
            "history": [list(h) for h in self.history],
            "n_episodes_total": self.n_episodes_total,
        }

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` output; the limit is pushed to the envs at the next training start."""
        if state_dict.get("type") != type(self).__name__:
            raise ValueError(f"state_dict of {state_dict.get('type')!r} cannot be loaded into {type(self).__name__}")
        self.schedule.load_state_dict(state_dict["schedule"])
        self.history = [(int(t), int(s)) for t, s in state_dict.get("history", [])]
        self.n_episodes_total = int(state_dict.get("n_episodes_total", 0))


class DynamicLimitCurriculum(LimitCurriculumBase):
    """Grow the step limit when enough training episodes reach it (the paper's dynamic curriculum, §2.2 and Table 2).

    ``decision="batch"`` (default): finished episodes whose limit equals the current ``L`` are accumulated
    (episodes begun under an older limit and still reporting it are ignored); at every rollout end, if at least
    ``N`` are pending the last ``N`` are judged by the schedule and the accumulator is cleared, otherwise they carry
    over to the next rollout. The batch just collected is still used for the update under the old limit; a new
    limit applies from the next rollout (``when="now"``: the running episodes continue under it).

    ``decision="rollout_fraction"``: at every rollout end the rule is applied to the fraction over all episodes
    kept since the last decision, provided there are at least ``min_episodes`` (SPPO-style 2048-step rollouts);
    fewer carry over.

    :param schedule: a :class:`LimitSchedule`, a list of ``(N, L)`` states, or None for the reference TRPO schedule
    :param threshold: used when ``schedule`` is not a :class:`LimitSchedule` (``"paper_code"`` or ``"two_thirds"``)
    :param decision: ``"batch"`` or ``"rollout_fraction"``
    :param reached: ``"length"`` or ``"sb3_truncated"`` (see :class:`LimitCurriculumBase`)
    :param min_episodes: minimum episodes for a ``"rollout_fraction"`` decision
    :param verbose: 0 silent, 1 print limit changes
    """

    def __init__(
        self,
        schedule: LimitSchedule | Sequence[Sequence[int]] | None = None,
        threshold: str = "paper_code",
        decision: Literal["batch", "rollout_fraction"] = "batch",
        reached: ReachedLiteral = "length",
        min_episodes: int = 1,
        verbose: int = 0,
    ) -> None:
        if schedule is None:
            schedule = LimitSchedule(threshold=threshold)
        elif not isinstance(schedule, LimitSchedule):
            schedule = LimitSchedule(schedule, threshold=threshold)
        if decision not in ("batch", "rollout_fraction"):
            raise ValueError(f"decision must be 'batch' or 'rollout_fraction', got {decision!r}")
        if min_episodes < 1:
            raise ValueError(f"min_episodes must be >= 1, got {min_episodes}")
        super().__init__(schedule, reached=reached, verbose=verbose)
        self.schedule: LimitSchedule
        self.decision = decision
        self.min_episodes = int(min_episodes)
        #: reached flags of the kept episodes not yet judged
        self.pending: list[bool] = []
        self.last_reached_fraction = float("nan")

    def _on_step(self) -> bool:
        current = self.schedule.step_limit
        for info in self._finished_infos():
            self.n_episodes_total += 1
            limit, flag = self._episode_reached(info)
            if limit == current:
                self.pending.append(flag)
        return True

    def _on_rollout_end(self) -> None:
        judged: list[bool] | None = None
        advanced = False
        if self.decision == "batch":
            n_episodes = self.schedule.n_episodes
            if len(self.pending) >= n_episodes:
                judged = self.pending[-n_episodes:]
                self.pending = []
                advanced = self.schedule.decide(judged)
        elif len(self.pending) >= self.min_episodes:
            judged = self.pending
            self.pending = []
            advanced = self.schedule.decide_fraction(judged)
        if judged is not None:
            self.last_reached_fraction = float(np.mean(judged))
        if advanced:
            self._push_limit()
        self._log()
        self.logger.record("curriculum/reached_fraction", self.last_reached_fraction)
        self.logger.record("curriculum/pending_episodes", len(self.pending))

    def state_dict(self) -> dict[str, Any]:
        """See :meth:`LimitCurriculumBase.state_dict`; adds the pending episodes and decision settings."""
        return {
            **super().state_dict(),
            "pending": [bool(p) for p in self.pending],
            "decision": self.decision,
            "last_reached_fraction": self.last_reached_fraction,
        }

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """See :meth:`LimitCurriculumBase.load_state_dict`."""
        super().load_state_dict(state_dict)
        self.pending = [bool(p) for p in state_dict.get("pending", [])]
        self.last_reached_fraction = float(state_dict.get("last_reached_fraction", float("nan")))


class StaticLimitCurriculum(LimitCurriculumBase):
    """Switch the step limit once, e.g. from 1000 to 2000 at half of training (the paper's static curriculum, §2.2).

    :param schedule: a :class:`StaticSchedule` (default ``(20, 1000) -> (10, 2000)``); only ``L`` matters in
        fixed-steps mode, ``N`` is kept for the record
    :param switch_at: ``"timesteps"`` (default): switch at the first rollout end with
        ``num_timesteps >= switch_fraction * total_timesteps``; ``"episodes"``: when at least ``switch_episodes``
        training episodes have finished (the reference code's rule)
    :param switch_fraction: fraction of ``total_timesteps`` for ``switch_at="timesteps"``
    :param switch_episodes: episode count ``S`` for ``switch_at="episodes"``
    :param total_timesteps: the run's budget ``T``; default: the ``total_timesteps`` given to ``learn``
    :param reached: see :class:`LimitCurriculumBase` (recorded, not used for the switch)
    :param verbose: 0 silent, 1 print the switch
    """

    def __init__(
        self,
        schedule: StaticSchedule | None = None,
        switch_at: Literal["timesteps", "episodes"] = "timesteps",
        switch_fraction: float = 0.5,
        switch_episodes: int | None = None,
        total_timesteps: int | None = None,
        reached: ReachedLiteral = "length",
        verbose: int = 0,
    ) -> None:
        if switch_at not in ("timesteps", "episodes"):
            raise ValueError(f"switch_at must be 'timesteps' or 'episodes', got {switch_at!r}")
        if switch_at == "episodes" and (switch_episodes is None or switch_episodes < 0):
            raise ValueError("switch_at='episodes' needs switch_episodes >= 0")
        if not 0.0 <= switch_fraction <= 1.0:
            raise ValueError(f"switch_fraction must be in [0, 1], got {switch_fraction}")
        if total_timesteps is not None and total_timesteps < 1:
            raise ValueError(f"total_timesteps must be >= 1, got {total_timesteps}")
        super().__init__(schedule if schedule is not None else StaticSchedule(), reached=reached, verbose=verbose)
        # the switch does not depend on N episodes, so a rollout size other than N*L needs no warning
        self._warn_rollout_size = False
        self.schedule: StaticSchedule
        self.switch_at = switch_at
        self.switch_fraction = float(switch_fraction)
        self.switch_episodes = switch_episodes
        self._total_timesteps_arg = total_timesteps
        self.total_timesteps: int | None = total_timesteps

    def _on_training_start(self) -> None:
        if self.switch_at == "timesteps":
            # given at construction, else learn()'s (which includes earlier steps when reset_num_timesteps=False)
            self.total_timesteps = self._resolve_total_timesteps(self._total_timesteps_arg)
        super()._on_training_start()

    def _on_step(self) -> bool:
        for info in self._finished_infos():
            self.n_episodes_total += 1
            # reading the flag also checks that the limit wrapper is in place
            self._episode_reached(info)
        return True

    def _switch_due(self) -> bool:
        if self.switch_at == "timesteps":
            assert self.total_timesteps is not None
            return self.model.num_timesteps >= self.switch_fraction * self.total_timesteps
        assert self.switch_episodes is not None
        return self.n_episodes_total >= self.switch_episodes

    def _on_rollout_end(self) -> None:
        if not self.schedule.switched and self._switch_due() and self.schedule.switch():
            self._push_limit()
        self._log()

    def state_dict(self) -> dict[str, Any]:
        """See :meth:`LimitCurriculumBase.state_dict`; adds the switch settings."""
        return {**super().state_dict(), "switch_at": self.switch_at, "total_timesteps": self.total_timesteps}


class ResetAtRolloutStart(BaseCallback):
    """Reset every training env at the start of each rollout (the reference SPPO code's behaviour).

    The reference SPPO starts every 2048-step rollout on fresh episodes, so its episodes never exceed one rollout;
    SB3 keeps episodes running across rollouts. This callback restores the reference behaviour. The episodes it cuts
    end without ``done``, so ``Monitor`` reports nothing for them and the curricula never judge them.

    It writes SB3's private ``model._last_obs`` and ``model._last_episode_starts`` (checked with SB3 2.9): pin the
    SB3 version when relying on it.
    """

    def _on_training_start(self) -> None:
        for name in ("_last_obs", "_last_episode_starts"):
            if not hasattr(self.model, name):
                raise TypeError(f"ResetAtRolloutStart needs an on-policy SB3 algorithm with `{name}`; got {type(self.model)}")

    def _on_rollout_start(self) -> None:
        self.model._last_obs = self.training_env.reset()  # type: ignore[assignment]
        self.model._last_episode_starts = np.ones((self.training_env.num_envs,), dtype=bool)

    def _on_step(self) -> bool:
        return True
