"""The penalty state of the safe algorithms, as ``nn.Module`` so it is saved with the model.

An algorithm's *penalty state* is everything its penalty rule changes during training: a Lagrange multiplier
λ (PPOLag) or χ (P2BPO) with its optimizer, the PID controller's terms (CPPOPID), and for every algorithm the
last valid episode-cost estimate ``J_c``. SB3's ``load()`` rebuilds objects in ``_setup_model()`` and then
restores only state dicts, so these live here as parameters or registered buffers (saved as
``penalty_state.pth``; a multiplier's optimizer as ``penalty_state.optimizer.pth``). See
``docs/algorithms/common.rst``, "The penalty state".
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np
import torch as th
from torch import nn

#: an episode-cost estimate, or the limits: a float for one constraint, an array of k floats for k
CostValue = float | np.ndarray


class PenaltyState(nn.Module):
    """Base class: remembers the last valid episode-cost estimate ``J_c``.

    Penalty methods (IPO, P3O, P2BPO) use the last valid ``J_c`` when an iteration has none
    (``docs/algorithms/common.rst``, "The episode-cost estimate J_c"); it is a buffer so it survives save/load.

    :param n_costs: the number of constraints k: with k > 1 ``last_jc`` holds k estimates
    """

    #: a torch optimizer when the state is trained by gradient steps, else None
    optimizer: th.optim.Optimizer | None = None
    last_jc: th.Tensor
    has_jc: th.Tensor

    def __init__(self, n_costs: int = 1) -> None:
        super().__init__()
        self.n_costs = n_costs
        shape = () if n_costs == 1 else (n_costs,)
        self.register_buffer("last_jc", th.zeros(shape, dtype=th.float64))
        self.register_buffer("has_jc", th.tensor(False))

    def record_jc(self, jc: CostValue) -> None:
        """Store ``jc`` as the last valid estimate (k estimates with k constraints)."""
        if self.n_costs == 1:
            self.last_jc.fill_(float(jc))
        else:
            self.last_jc.copy_(th.as_tensor(np.asarray(jc, dtype=np.float64)))
        self.has_jc.fill_(True)

    @property
    def last(self) -> CostValue:
        """The last valid ``J_c``: a float, or an array of k."""
        return float(self.last_jc) if self.n_costs == 1 else self.last_jc.cpu().numpy().copy()

    @property
    def value(self) -> float:
        """The coefficient the actor loss uses (λ, χ, ...); 0 for a state without one. With k constraints,
        :attr:`values` holds the k coefficients."""
        return 0.0

    @property
    def values(self) -> np.ndarray:
        """The k coefficients (one per constraint) as float64; ``[value]`` for one constraint."""
        return np.full(self.n_costs, self.value, dtype=np.float64)

    @property
    def first(self) -> float:
        """:attr:`value`, or with k constraints the first of :attr:`values` (what a one-number view such as an
        algorithm's ``lagrange_multiplier`` shows)."""
        return self.value if self.n_costs == 1 else float(self.values[0])

    def update(self, jc: CostValue, cost_limit: CostValue) -> dict[str, float]:
        """Advance the state with this iteration's ``J_c``; returns values to log. No state: nothing."""
        return {}


class LagrangeMultiplier(PenaltyState):
    """A non-negative multiplier trained by gradient ascent on ``λ·(J_c − d)`` (PPO-Lag; P2BPO's χ).

    One optimizer step on the loss ``−λ̃·(J_c − d)``, then ``λ̃ ← clamp(λ̃, 0, λ_max)``; the value used
    is ``max(λ̃, 0)``. With Adam, each step moves λ by about ``lr`` whatever the size of the violation
    (the first step is exactly ±lr); with SGD the step is ``lr·(J_c − d)``.

    :param init: initial value of λ̃
    :param lr: learning rate of the multiplier's optimizer
    :param optimizer: ``"Adam"`` (OmniSafe, SafePO) or ``"SGD"``
    :param upper_bound: λ_max (None: unbounded)
    :param n_costs: the number of constraints k: with k > 1, one multiplier per constraint, each stepped on its own
        ``λ_i·(J_c,i − d_i)`` (Adam and SGD act element by element, so this is k independent multipliers)
    """

    def __init__(
        self,
        init: float = 0.001,
        lr: float = 0.035,
        optimizer: str = "Adam",
        upper_bound: float | None = None,
        n_costs: int = 1,
    ):
        super().__init__(n_costs)
        if init < 0:
            raise ValueError(f"The initial multiplier must be >= 0, got {init}.")
        if lr <= 0:
            raise ValueError(f"The multiplier learning rate must be > 0, got {lr}.")
        optimizers = {"adam": th.optim.Adam, "sgd": th.optim.SGD}
        if optimizer.lower() not in optimizers:
            raise ValueError(f"Unknown multiplier optimizer {optimizer!r}: use 'Adam' or 'SGD'.")
        self.upper_bound = upper_bound
        raw = th.tensor(float(init), dtype=th.float64)
        self.raw = nn.Parameter(raw if n_costs == 1 else raw.repeat(n_costs))
        self.optimizer = optimizers[optimizer.lower()]([self.raw], lr=lr)

    @property
    def value(self) -> float:
        if self.n_costs != 1:
            raise ValueError(f"This multiplier has {self.n_costs} values, one per constraint: read .values.")
        return max(float(self.raw.item()), 0.0)

    @property
    def values(self) -> np.ndarray:
        return np.maximum(self.raw.detach().cpu().numpy().astype(np.float64).reshape(-1), 0.0)

    def update(self, jc: CostValue, cost_limit: CostValue) -> dict[str, float]:
        assert self.optimizer is not None
        self.optimizer.zero_grad()
        if self.n_costs == 1:
            loss = -self.raw * (float(jc) - float(cost_limit))
        else:
            gap = th.as_tensor(np.asarray(jc, dtype=np.float64) - np.asarray(cost_limit, dtype=np.float64))
            loss = -(self.raw * gap).sum()
        loss.backward()
        self.optimizer.step()
        with th.no_grad():
            self.raw.clamp_(min=0.0, max=self.upper_bound)
        return {"multiplier_loss": float(loss.item())}


class PIDLagrangeMultiplier(PenaltyState):
    """PID Lagrangian multiplier (Stooke et al. 2020), in OmniSafe's formulation (``docs/algorithms/cppo_pid.rst``).

    Per update with ``e = J_c − d``: ``I ← max(0, I + k_i·e)``; ``P = EMA_{α_p}(e)``;
    ``C = EMA_{α_d}(J_c)``; ``D = max(0, C − C_{delay updates ago})`` (the history is seeded with 0,
    as the reference is); ``λ = max(0, k_p·P + I + k_d·D)``, capped at ``multiplier_max`` unless a norm
    mode is on; with ``diff_norm`` both ``I`` and ``λ`` are clamped to [0, 1].
    The history of ``C`` is a fixed-size tensor ring buffer so it is saved with the model.
    """

    integral: th.Tensor
    p_ema: th.Tensor
    c_ema: th.Tensor
    multiplier: th.Tensor
    history: th.Tensor
    history_len: th.Tensor

    def __init__(
        self,
        kp: float = 0.1,
        ki: float = 0.01,
        kd: float = 0.01,
        d_delay: int = 10,
        delta_p_ema_alpha: float = 0.95,
        delta_d_ema_alpha: float = 0.95,
        init: float = 0.001,
        multiplier_max: float = 100.0,
        sum_norm: bool = True,
        diff_norm: bool = False,
    ):
        super().__init__()
        if d_delay < 1:
            raise ValueError(f"pid_d_delay must be >= 1, got {d_delay}.")
        if sum_norm and diff_norm:
            raise ValueError("Choose at most one of sum_norm and diff_norm.")
        self.kp, self.ki, self.kd = kp, ki, kd
        self.d_delay = d_delay
        self.alpha_p, self.alpha_d = delta_p_ema_alpha, delta_d_ema_alpha
        self.multiplier_max = multiplier_max
        self.sum_norm, self.diff_norm = sum_norm, diff_norm
        self.register_buffer("integral", th.tensor(float(init), dtype=th.float64))
        self.register_buffer("p_ema", th.tensor(0.0, dtype=th.float64))
        self.register_buffer("c_ema", th.tensor(0.0, dtype=th.float64))
        self.register_buffer("multiplier", th.tensor(0.0, dtype=th.float64))
        # deque(maxlen=d_delay) seeded with [0.0]: values in order oldest -> newest, `history_len` valid
        self.register_buffer("history", th.zeros(d_delay, dtype=th.float64))
        self.register_buffer("history_len", th.tensor(1, dtype=th.int64))

    @property
    def value(self) -> float:
        return float(self.multiplier.item())

    def update(self, jc: CostValue, cost_limit: CostValue) -> dict[str, float]:
        jc = float(jc)  # one constraint (PerConstraintPenalty holds one controller per constraint)
        error = jc - float(cost_limit)
        integral = max(0.0, float(self.integral) + self.ki * error)
        if self.diff_norm:
            integral = min(integral, 1.0)
        p_ema = self.alpha_p * float(self.p_ema) + (1.0 - self.alpha_p) * error
        c_ema = self.alpha_d * float(self.c_ema) + (1.0 - self.alpha_d) * jc
        derivative = max(0.0, c_ema - float(self.history[0]))
        multiplier = max(0.0, self.kp * p_ema + integral + self.kd * derivative)
        if self.diff_norm:
            multiplier = min(1.0, multiplier)
        if not (self.sum_norm or self.diff_norm):
            multiplier = min(multiplier, self.multiplier_max)
        # append c_ema to the bounded history (drop the oldest when full)
        n = int(self.history_len)
        if n < self.d_delay:
            self.history[n] = c_ema
            self.history_len.fill_(n + 1)
        else:
            self.history.copy_(th.roll(self.history, -1))
            self.history[-1] = c_ema
        self.integral.fill_(integral)
        self.p_ema.fill_(p_ema)
        self.c_ema.fill_(c_ema)
        self.multiplier.fill_(multiplier)
        return {"pid_p": self.kp * p_ema, "pid_i": integral, "pid_d": self.kd * derivative, "cost_ema": c_ema}


class PerConstraintPenalty(PenaltyState):
    """k penalty states of a rule without an optimizer, one per constraint (CPPOPID's k PID controllers,
    ``docs/algorithms/constraints.rst``): ``update`` steps state i with ``J_c,i`` and ``d_i`` and logs what it
    returns with the suffix ``_i``.

    :param states: one state per constraint, each for one constraint and without an optimizer
    """

    def __init__(self, states: Sequence[PenaltyState]):
        if len(states) < 2:
            raise ValueError("PerConstraintPenalty holds the states of two or more constraints.")
        if any(state.optimizer is not None or state.n_costs != 1 for state in states):
            raise ValueError("PerConstraintPenalty holds one-constraint states without an optimizer.")
        super().__init__(len(states))
        self.states = nn.ModuleList(states)

    @property
    def value(self) -> float:
        raise ValueError(f"This penalty has {self.n_costs} values, one per constraint: read .values.")

    @property
    def values(self) -> np.ndarray:
        return np.asarray([cast(PenaltyState, state).value for state in self.states], dtype=np.float64)

    def update(self, jc: CostValue, cost_limit: CostValue) -> dict[str, float]:
        jcs, limits = np.asarray(jc, dtype=np.float64), np.asarray(cost_limit, dtype=np.float64)
        logs: dict[str, float] = {}
        for index, module in enumerate(self.states):
            state = cast(PenaltyState, module)
            for key, value in state.update(float(jcs[index]), float(limits[index])).items():
                logs[f"{key}_{index}"] = value
        return logs
