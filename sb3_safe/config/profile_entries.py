"""The algorithms' named profiles (``X.omnisafe_profile``, ``X.paper_profile``) as zoo config entries.

A profile is a dict of constructor arguments with Python values (an SB3 ``LinearSchedule``, ``nn.Tanh`` in
``policy_kwargs``); a zoo entry or a benchmark suite writes the same settings as YAML values (``lin_3e-4``,
``"dict(..., activation_fn=nn.Tanh)"``). :func:`profile_hyperparams` converts one into the other, so that
``profile: omnisafe`` in a suite runs exactly ``X("MlpPolicy", env, **X.omnisafe_profile)``.
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.utils import LinearSchedule
from torch import nn

from sb3_safe.config.algos import get_algo
from sb3_safe.config.errors import ConfigError

#: the profile names a suite or a user may ask for (the class attribute is ``<name>_profile``)
PROFILE_NAMES = ("omnisafe", "paper")


def _expression(value: Any) -> str:
    """``value`` as the Python expression the zoo evaluates in ``policy_kwargs`` strings."""
    if isinstance(value, dict):
        return "dict(" + ", ".join(f"{key}={_expression(item)}" for key, item in value.items()) + ")"
    if isinstance(value, (list, tuple)):
        items = ", ".join(_expression(item) for item in value)
        return f"[{items}]" if isinstance(value, list) else f"({items}{',' if len(value) == 1 else ''})"
    if isinstance(value, type):
        name = value.__name__
        if getattr(nn, name, None) is value:
            return f"nn.{name}"
        raise ConfigError(f"cannot write the class {value!r} as a zoo value (only torch.nn classes: nn.Tanh, ...).")
    return repr(value)


def to_zoo_value(key: str, value: Any) -> Any:
    """One profile value as the YAML value of a zoo entry (``lin_<start>[_<end>]``, a ``dict(...)`` string)."""
    if isinstance(value, LinearSchedule):
        if value.end_fraction != 1.0:
            raise ConfigError(f"{key}: a LinearSchedule that ends before the end of training has no zoo form.")
        return f"lin_{value.start:g}" if value.end == 0 else f"lin_{value.start:g}_{value.end:g}"
    if key == "policy_kwargs":
        return _expression(value)
    if callable(value):
        raise ConfigError(f"{key}: the schedule {value!r} has no zoo form (write lin_<start>[_<end>] or a number).")
    return value


def class_profile(algo: str, profile: str) -> dict[str, Any]:
    """The ``<profile>_profile`` dict of the algorithm ``algo`` (zoo name), as Python values.

    :raises ConfigError: naming the profiles the class has when it has no such profile
    """
    cls = get_algo(algo)
    found = getattr(cls, f"{profile}_profile", None)
    if profile not in PROFILE_NAMES or not isinstance(found, dict):
        have = [name for name in PROFILE_NAMES if isinstance(getattr(cls, f"{name}_profile", None), dict)]
        raise ConfigError(
            f"{cls.__name__} ({algo}) has no profile {profile!r}; it has: {', '.join(have) or 'none'} (the profiles are "
            f"the class attributes {', '.join(f'{n}_profile' for n in PROFILE_NAMES)})."
        )
    return dict(found)


def profile_hyperparams(algo: str, profile: str) -> dict[str, Any]:
    """The ``<profile>_profile`` of ``algo`` as zoo entry keys (YAML values), e.g. for a benchmark suite."""
    return {key: to_zoo_value(key, value) for key, value in class_profile(algo, profile).items()}
