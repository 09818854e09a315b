"""Actor-critic policies with a second value head for the cost (the cost critic ``V_c``).

The cost head is built inside the policy (not as a separate module) so that one ``policy.pth``,
one optimizer, ``policy.save``/``load``, ``predict`` and ``EvalCallback`` keep working unchanged.
``forward`` and ``evaluate_actions`` keep SB3's return arity (so plain SB3 ``PPO`` can train with
these policies); the cost-aware versions are new ``*_with_cost`` methods.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution, Distribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import (
    CombinedExtractor,
    NatureCNN,
)
from stable_baselines3.common.type_aliases import PyTorchObs
from torch import nn

from sb3_safe.common.checkpoint import CHECKPOINT_KEY, foreign_load_message

#: The keys a ``net_arch`` dict may have: actor (``pi``), reward critic (``vf``), cost critic (``vc``).
NET_ARCH_KEYS = frozenset({"pi", "vf", "vc"})

#: Names of the optimizer's param groups (see ``docs/algorithms/common.rst``, "Optimizers and learning rates").
ACTOR_GROUP, REWARD_CRITIC_GROUP, COST_CRITIC_GROUP = "actor", "reward_critic", "cost_critic"


def validate_net_arch(net_arch: Any) -> None:
    """Reject ``net_arch`` dict keys other than ``pi``, ``vf``, ``vc``.

    SB3's ``MlpExtractor`` reads only ``pi`` and ``vf`` with ``.get(key, [])``, so a typo such as
    ``"vcf"`` would silently build a network without hidden layers.
    """
    if isinstance(net_arch, list) and len(net_arch) > 0 and isinstance(net_arch[0], dict):
        net_arch = net_arch[0]
    if isinstance(net_arch, dict):
        unknown = sorted(set(net_arch) - NET_ARCH_KEYS)
        if unknown:
            raise ValueError(
                f"Unknown net_arch key(s) {unknown}: a cost policy's net_arch dict may only have the keys "
                f"'pi' (actor), 'vf' (reward critic) and 'vc' (cost critic), "
                f"e.g. net_arch=dict(pi=[64, 64], vf=[64, 64], vc=[64, 64])."
            )
        for key, layers in net_arch.items():
            if not isinstance(layers, (list, tuple)) or not all(isinstance(n, (int, np.integer)) and n > 0 for n in layers):
                raise ValueError(f"net_arch[{key!r}] must be a list of positive layer sizes, got {layers!r}.")


class CostActorCriticPolicy(ActorCriticPolicy):
    """Actor-critic policy (as SB3's ``ActorCriticPolicy``) with a cost value head.

    Two defaults differ from SB3's, to equal what OmniSafe and SafePO run: ``ortho_init=False`` (PyTorch's
    default ``nn.Linear`` initialisation, which is what their ``kaiming_uniform`` mode does) and Adam with its
    own ``eps=1e-8`` (SB3's policies set 1e-5); pass ``ortho_init=True`` or ``optimizer_kwargs`` to change them.

    The cost MLP is given by ``net_arch["vc"]`` (a copy of ``vf`` when absent; the shared list when
    ``net_arch`` is a list). It reads the features of the value-function extractor, so no third
    features extractor is created. The constructor takes ``ActorCriticPolicy``'s arguments, and the keyword
    ``n_costs``: the number of constraints k, the cost head's outputs (1 by default; the algorithm sets it from
    its ``cost_limit``, ``docs/algorithms/constraints.rst``).

    The optimizer has three named param groups, ``actor``, ``reward_critic`` and ``cost_critic``, so the
    algorithm can give the critics their own learning rate and clip each group's gradient separately
    while SB3 still saves a single ``policy.optimizer``. A features extractor shared between actor and
    critics belongs to the actor group.
    """

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Space, *args: Any, **kwargs: Any) -> None:
        if CHECKPOINT_KEY in kwargs:  # a saved sb3-safe model loaded by another class (SB3's PPO.load, ...)
            raise ValueError(foreign_load_message(kwargs[CHECKPOINT_KEY]))
        n_costs = kwargs.pop("n_costs", 1)
        if not isinstance(n_costs, int) or isinstance(n_costs, bool) or n_costs < 1:
            raise ValueError(f"n_costs must be a positive integer (the number of constraints), got {n_costs!r}.")
        #: k, the cost value head's outputs (set before SB3's __init__, which calls _build)
        self.n_costs = n_costs
        # Validate before ActorCriticPolicy stores it; ``net_arch`` may be positional (3rd after lr_schedule).
        net_arch = kwargs.get("net_arch", args[1] if len(args) > 1 else None)
        validate_net_arch(net_arch)
        # The safe-RL references' defaults, where SB3's differ: PyTorch's own layer initialisation (OmniSafe's
        # "kaiming_uniform" and SafePO's init are nn.Linear's default) and Adam's own eps 1e-8 (SB3 sets 1e-5).
        if len(args) <= 3:  # (lr_schedule, net_arch, activation_fn) may be positional, ortho_init comes next
            kwargs.setdefault("ortho_init", False)
        if len(args) <= 14 and kwargs.get("optimizer_kwargs") is None:  # optimizer_kwargs is the 15th positional
            kwargs["optimizer_kwargs"] = {}
        super().__init__(observation_space, action_space, *args, **kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        if self.n_costs != 1:  # a one-constraint policy saves what it always saved
            data["n_costs"] = self.n_costs
        return data

    @property
    def cost_net_arch(self) -> list[int]:
        """Hidden layer sizes of the cost critic."""
        if isinstance(self.net_arch, dict):
            return list(self.net_arch.get("vc", self.net_arch.get("vf", [])))
        return list(self.net_arch)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        layers: list[nn.Module] = []
        last_dim = self.features_dim
        for size in self.cost_net_arch:
            layers += [nn.Linear(last_dim, size), self.activation_fn()]
            last_dim = size
        self.cost_mlp = nn.Sequential(*layers)
        self.cost_value_net = nn.Linear(last_dim, self.n_costs)
        if self.ortho_init:
            self.cost_mlp.apply(lambda module: self.init_weights(module, gain=np.sqrt(2)))
            self.init_weights(self.cost_value_net, gain=1.0)
        # super()._build created the optimizer before the cost head existed: re-create it with param groups.
        self.optimizer = self.optimizer_class(self.param_groups(lr_schedule(1)), lr=lr_schedule(1), **self._optimizer_kwargs())  # type: ignore[call-arg]

    def _optimizer_kwargs(self) -> dict[str, Any]:
        """``optimizer_kwargs``, plus ``fused=True`` for Adam/AdamW unless the user chose ``fused`` or ``foreach``.

        The fused kernels do the same update about three times faster on the CPU for these small networks,
        which pays for most of the cost head's share of an update. (Not stored in ``optimizer_kwargs``, so a
        saved policy records only what the user asked for.)
        """
        kwargs = dict(self.optimizer_kwargs)
        if self.optimizer_class in (th.optim.Adam, th.optim.AdamW) and not {"fused", "foreach"} & kwargs.keys():
            kwargs["fused"] = True
        return kwargs

    def param_groups(self, lr: float) -> list[dict[str, Any]]:
        """The parameters split into the actor, reward-critic and cost-critic groups."""
        reward_modules: list[nn.Module] = [self.mlp_extractor.value_net, self.value_net]
        if not self.share_features_extractor:
            reward_modules.append(self.vf_features_extractor)
        cost_modules: list[nn.Module] = [self.cost_mlp, self.cost_value_net]
        reward_ids = {id(p) for m in reward_modules for p in m.parameters()}
        cost_ids = {id(p) for m in cost_modules for p in m.parameters()}
        groups: dict[str, list[nn.Parameter]] = {ACTOR_GROUP: [], REWARD_CRITIC_GROUP: [], COST_CRITIC_GROUP: []}
        for param in self.parameters():
            if not param.requires_grad:  # a fixed std (freeze_log_std) is not trained
                continue
            if id(param) in cost_ids:
                groups[COST_CRITIC_GROUP].append(param)
            elif id(param) in reward_ids:
                groups[REWARD_CRITIC_GROUP].append(param)
            else:
                groups[ACTOR_GROUP].append(param)
        return [{"params": params, "lr": lr, "name": name} for name, params in groups.items()]

    def critic_parameters(self) -> list[nn.Parameter]:
        """All parameters of both critics, weights and biases (for the critic L2 penalty).

        OmniSafe's ``critic_norm_coef`` penalty sums ``param.pow(2)`` over every parameter of the critic, biases
        included; so does this one.
        """
        modules = [self.mlp_extractor.value_net, self.value_net, self.cost_mlp, self.cost_value_net]
        return [p for m in modules for p in m.parameters()]

    def freeze_log_std(self, std: float) -> None:
        """Make the Gaussian's state-independent std a fixed value that the optimizer does not train.

        ``log_std`` stays a parameter (so it is saved and loaded with the policy) but no longer requires a
        gradient, and the optimizer is re-created without it; the algorithm then sets it once per rollout
        with :meth:`set_std` (SafePO-legacy's annealed exploration noise, see ``docs/algorithms/common.rst``).

        :param std: the std to start from
        """
        if not isinstance(self.action_dist, DiagGaussianDistribution) or not isinstance(
            getattr(self, "log_std", None), nn.Parameter
        ):
            raise ValueError(
                f"A fixed std (std_schedule) needs a diagonal Gaussian policy on a Box action space without gSDE; this "
                f"policy's action distribution is {type(self.action_dist).__name__}. Remove std_schedule, or use a Box "
                "action space with use_sde=False."
            )
        self.log_std.requires_grad_(False)
        self.set_std(std)
        lrs = {group.get("name"): group["lr"] for group in self.optimizer.param_groups}
        groups = self.param_groups(lrs.get(ACTOR_GROUP, next(iter(lrs.values()))))
        for group in groups:
            group["lr"] = lrs.get(group["name"], group["lr"])
        self.optimizer = self.optimizer_class(groups, lr=groups[0]["lr"], **self._optimizer_kwargs())  # type: ignore[call-arg]

    def set_std(self, std: float) -> None:
        """Set every action dimension's std to ``std`` (> 0), without recording a gradient."""
        if not std > 0 or not np.isfinite(std):
            raise ValueError(f"The policy std must be a finite number > 0, got {std!r}.")
        with th.no_grad():
            self.log_std.fill_(float(np.log(std)))

    # ------------------------------------------------------------------------------------------
    # Cost-aware versions of SB3's methods (the SB3 ones are unchanged)
    # ------------------------------------------------------------------------------------------
    def _latents(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """One features pass: actor latent, reward-critic latent, cost-critic latent."""
        features = self.extract_features(obs)
        if self.share_features_extractor:
            latent_pi, latent_vf = self.mlp_extractor(features)
            vf_features = features
        else:
            pi_features, vf_features = features
            latent_pi = self.mlp_extractor.forward_actor(pi_features)
            latent_vf = self.mlp_extractor.forward_critic(vf_features)
        return latent_pi, latent_vf, self.cost_mlp(vf_features)

    def forward_with_cost(
        self, obs: PyTorchObs, deterministic: bool = False
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor, th.Tensor]:
        """Like ``forward`` but also returns the cost value: ``(actions, values, cost_values, log_prob)``."""
        latent_pi, latent_vf, latent_vc = self._latents(obs)
        distribution = self._get_action_dist_from_latent(latent_pi)
        actions = distribution.get_actions(deterministic=deterministic)
        log_prob = distribution.log_prob(actions)
        actions = actions.reshape((-1, *self.action_space.shape))  # type: ignore[misc]
        return actions, self.value_net(latent_vf), self.cost_value_net(latent_vc), log_prob

    def distribution_and_values_with_cost(self, obs: PyTorchObs) -> tuple[Distribution, th.Tensor, th.Tensor]:
        """One features pass: the action distribution, the reward values and the cost values (the joint update's
        forward)."""
        latent_pi, latent_vf, latent_vc = self._latents(obs)
        return self._get_action_dist_from_latent(latent_pi), self.value_net(latent_vf), self.cost_value_net(latent_vc)

    def evaluate_actions_with_cost(
        self, obs: PyTorchObs, actions: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor, th.Tensor | None]:
        """Like ``evaluate_actions`` plus the cost value: ``(values, cost_values, log_prob, entropy)``."""
        distribution, values, cost_values = self.distribution_and_values_with_cost(obs)
        return values, cost_values, distribution.log_prob(actions), distribution.entropy()

    def predict_cost_values(self, obs: PyTorchObs) -> th.Tensor:
        """Cost value ``V_c(s)``, shape ``(n, k)`` (``(n, 1)`` for one constraint)."""
        features = super(ActorCriticPolicy, self).extract_features(obs, self.vf_features_extractor)
        return self.cost_value_net(self.cost_mlp(features))

    def predict_values_with_cost(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor]:
        """Reward and cost values from one features pass: ``(values, cost_values)``."""
        features = super(ActorCriticPolicy, self).extract_features(obs, self.vf_features_extractor)
        latent_vf = self.mlp_extractor.forward_critic(features)
        return self.value_net(latent_vf), self.cost_value_net(self.cost_mlp(features))


class CostActorCriticCnnPolicy(CostActorCriticPolicy):
    """``CostActorCriticPolicy`` with SB3's ``NatureCNN`` features extractor by default (image observations)."""

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Space, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("features_extractor_class", NatureCNN)
        super().__init__(observation_space, action_space, *args, **kwargs)


class CostMultiInputActorCriticPolicy(CostActorCriticPolicy):
    """``CostActorCriticPolicy`` for ``Dict`` observation spaces (SB3's ``CombinedExtractor`` by default)."""

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Space, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("features_extractor_class", CombinedExtractor)
        super().__init__(observation_space, action_space, *args, **kwargs)
