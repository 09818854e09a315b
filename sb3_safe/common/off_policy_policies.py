"""SB3's SAC and TD3 policies with a cost critic: ``Q_c`` (``n_critics`` heads, twin by default) and its target,
built as the reward critic is (``docs/algorithms/off_policy.rst``, "The cost critic").

The cost critic has its own optimizer (same class, keyword arguments and initial learning rate as the reward
critic's), shares the actor's features extractor exactly when the reward critic does, and its target is
Polyak-averaged with the reward critics' ``tau``. Adam's fused kernels are used for the three optimizers (actor,
reward critic, cost critic) unless ``optimizer_kwargs`` chooses ``fused`` or ``foreach``, as the on-policy cost
policies do: the same update, faster on the CPU for these small networks, which pays for much of the cost critic's
share of a gradient step (``docs/algorithms/off_policy.rst``, "Speed").
"""

from __future__ import annotations

from typing import Any, cast

import torch as th
from stable_baselines3.common.policies import ContinuousCritic
from torch import nn
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.sac.policies import CnnPolicy as SACCnnPolicy
from stable_baselines3.sac.policies import MultiInputPolicy as SACMultiInputPolicy
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import CnnPolicy as TD3CnnPolicy
from stable_baselines3.td3.policies import MultiInputPolicy as TD3MultiInputPolicy
from stable_baselines3.td3.policies import TD3Policy


def fused_adam_kwargs(optimizer_class: type[th.optim.Optimizer], optimizer_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``optimizer_kwargs`` plus ``fused=True`` for Adam/AdamW unless the user chose ``fused`` or ``foreach``."""
    kwargs = dict(optimizer_kwargs)
    if optimizer_class in (th.optim.Adam, th.optim.AdamW) and not {"fused", "foreach"} & kwargs.keys():
        kwargs["fused"] = True
    return kwargs


class CostContinuousCritic(ContinuousCritic):
    """SB3's ``ContinuousCritic`` whose heads output k values, one ``Q_c,i`` per constraint
    (docs/algorithms/constraints.rst): each head's last layer has ``n_costs`` outputs.

    :param n_costs: the number of constraints k; every other argument is ``ContinuousCritic``'s
    """

    def __init__(self, *args: Any, n_costs: int = 1, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.n_costs = n_costs
        for q_net in self.q_networks:
            layers = cast(nn.Sequential, q_net)  # create_mlp's layers: the last is the output layer
            output = cast(nn.Linear, layers[-1])
            layers[-1] = nn.Linear(output.in_features, n_costs)


class CostCriticMixin:
    """Adds ``cost_critic`` and ``cost_critic_target`` to an SB3 actor-critic policy that has ``make_critic``.

    :param n_cost_critics: heads of the cost critic (None: the reward critic's ``n_critics``, twin for SAC and
        TD3). One head is OmniSafe's choice for its off-policy Lagrangians and saves about a third of a TD3 update
        (``docs/algorithms/off_policy.rst``, "The cost critic"); every other argument is SB3's policy's.
    :param n_costs: the number of constraints k, each cost head's outputs (1; the algorithm sets it from its
        ``cost_limit``)
    """

    cost_critic: ContinuousCritic
    cost_critic_target: ContinuousCritic
    optimizer_class: type[th.optim.Optimizer]
    optimizer_kwargs: dict[str, Any]
    critic_kwargs: dict[str, Any]

    def __init__(self, *args: Any, n_cost_critics: int | None = None, n_costs: int = 1, **kwargs: Any) -> None:
        if n_cost_critics is not None and (
            not isinstance(n_cost_critics, int) or isinstance(n_cost_critics, bool) or n_cost_critics < 1
        ):
            raise ValueError(
                f"n_cost_critics must be a positive integer (the cost critic's heads) or None for the reward "
                f"critic's n_critics, got {n_cost_critics!r}."
            )
        self.n_cost_critics = n_cost_critics  # read by _build, which SB3's __init__ calls
        self.n_costs = n_costs
        super().__init__(*args, **kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data: dict[str, Any] = super()._get_constructor_parameters()  # type: ignore[misc]
        data["n_cost_critics"] = self.n_cost_critics
        if self.n_costs != 1:  # a one-constraint policy saves what it always saved
            data["n_costs"] = self.n_costs
        return data

    def make_cost_critic(self, features_extractor: Any = None) -> ContinuousCritic:
        """A cost critic built as SB3's ``make_critic`` builds the reward critic, with ``n_cost_critics`` heads
        (of k outputs each with k constraints: :class:`CostContinuousCritic`)."""
        if self.n_cost_critics is None and self.n_costs == 1:
            return self.make_critic(features_extractor=features_extractor)  # type: ignore[attr-defined]
        requested = self.critic_kwargs
        heads = {} if self.n_cost_critics is None else {"n_critics": self.n_cost_critics}
        self.critic_kwargs = {**requested, **heads}
        try:
            if self.n_costs == 1:
                return self.make_critic(features_extractor=features_extractor)  # type: ignore[attr-defined]
            kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)  # type: ignore[attr-defined]
            return CostContinuousCritic(**kwargs, n_costs=self.n_costs).to(self.device)  # type: ignore[attr-defined]
        finally:
            self.critic_kwargs = requested

    def _build(self, lr_schedule: Schedule) -> None:
        # fused Adam for the optimizers built here; optimizer_kwargs keeps what the user asked for (saved with the model)
        requested = self.optimizer_kwargs
        self.optimizer_kwargs = fused_adam_kwargs(self.optimizer_class, requested)
        try:
            self._build_with_cost_critic(lr_schedule)
        finally:
            self.optimizer_kwargs = requested

    def _build_with_cost_critic(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)  # type: ignore[misc]
        if self.share_features_extractor:  # type: ignore[attr-defined]
            self.cost_critic = self.make_cost_critic(features_extractor=self.actor.features_extractor)  # type: ignore[attr-defined]
            parameters = [p for name, p in self.cost_critic.named_parameters() if "features_extractor" not in name]
        else:
            self.cost_critic = self.make_cost_critic(features_extractor=None)
            parameters = list(self.cost_critic.parameters())
        self.cost_critic_target = self.make_cost_critic(features_extractor=None)
        self.cost_critic_target.load_state_dict(self.cost_critic.state_dict())
        self.cost_critic.optimizer = self.optimizer_class(parameters, lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]
        self.cost_critic_target.set_training_mode(False)

    def set_training_mode(self, mode: bool) -> None:
        """SB3's, and the cost critic too (its target stays in eval mode, as the reward critic's)."""
        super().set_training_mode(mode)  # type: ignore[misc]
        self.cost_critic.set_training_mode(mode)


class CostSACPolicy(CostCriticMixin, SACPolicy):
    """SB3's ``SACPolicy`` (MlpPolicy) with a cost critic."""


class CostSACCnnPolicy(CostCriticMixin, SACCnnPolicy):
    """SB3's SAC ``CnnPolicy`` with a cost critic."""


class CostSACMultiInputPolicy(CostCriticMixin, SACMultiInputPolicy):
    """SB3's SAC ``MultiInputPolicy`` (Dict observations, HER) with a cost critic."""


class CostTD3Policy(CostCriticMixin, TD3Policy):
    """SB3's ``TD3Policy`` (MlpPolicy, also DDPG's) with a cost critic."""


class CostTD3CnnPolicy(CostCriticMixin, TD3CnnPolicy):
    """SB3's TD3 ``CnnPolicy`` with a cost critic."""


class CostTD3MultiInputPolicy(CostCriticMixin, TD3MultiInputPolicy):
    """SB3's TD3 ``MultiInputPolicy`` (Dict observations, HER) with a cost critic."""
