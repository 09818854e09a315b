"""Validation of zoo config entries, with errors that name the bad key and say how to fix it.

rl-zoo3 passes every key it does not know to the algorithm constructor, so a typo (``cost_limt``) only fails
deep inside ``__init__`` with a bare ``TypeError``, and a wrong type (``n_steps: 2k``) may not fail at all.
:func:`validate_hyperparams` checks every key against the zoo's own keys and the constructor signature of the
algorithm, and the value against the annotation; the classes named by ``env_wrapper``, ``callback``,
``policy_kwargs`` and ``normalize`` are checked against their own constructors.
"""

from __future__ import annotations

import collections.abc
import difflib
import importlib
import inspect
import re
import types
import typing
from collections.abc import Callable
from typing import Any, Literal, Union, get_args, get_origin

import torch as th
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize
from torch import nn

from sb3_safe.common.schedules import parse_linear_schedule
from sb3_safe.config.algos import get_algo
from sb3_safe.config.errors import ConfigError

#: keys that rl-zoo3 consumes itself (everything else goes to the algorithm's constructor)
ZOO_KEYS: frozenset[str] = frozenset(
    {
        "n_timesteps",
        "policy",
        "n_envs",
        "normalize",
        "env_wrapper",
        "vec_env_wrapper",
        "frame_stack",
        "callback",
        "policy_kwargs",
        "monitor_kwargs",
        "env_kwargs",
        "replay_buffer_class",
        "replay_buffer_kwargs",
        "noise_type",
        "noise_std",
    }
)
#: the replay buffers a config may name without a module path (``replay_buffer_class: HerReplayBuffer``, as in
#: rl-zoo3's configs); any other is a dotted path to a ReplayBuffer subclass
REPLAY_BUFFERS: dict[str, type[ReplayBuffer]] = {
    cls.__name__: cls for cls in (ReplayBuffer, DictReplayBuffer, HerReplayBuffer)
}
#: constructor arguments that the command line sets; in a config they would be passed twice
CLI_KEYS: frozenset[str] = frozenset({"env", "seed", "verbose", "device", "tensorboard_log", "_init_setup_model"})
#: keys whose value may be a ``"lin_<start>[_<end>]"`` string (``sb3_safe.common.schedules``): the zoo's four plus
#: our critic learning rate, cost-vf clip and fixed-std schedule
SCHEDULE_KEYS: frozenset[str] = frozenset(
    {"learning_rate", "clip_range", "clip_range_vf", "delta_std", "critic_learning_rate", "clip_range_cost_vf", "std_schedule"}
)
#: names visible to the ``eval`` of string-valued ``policy_kwargs``/``normalize``/``monitor_kwargs`` (as in the zoo)
_EVAL_NAMES: dict[str, Any] = {"nn": nn, "th": th, "dict": dict, "list": list, "tuple": tuple, "True": True, "False": False}


def _type_hints(function: Callable[..., Any]) -> dict[str, Any]:
    """The evaluated annotations of ``function``, one by one, so that one unresolvable forward reference
    (SB3's ``GymEnv`` names ``VecEnv`` as a string) does not lose the others."""
    try:
        return typing.get_type_hints(function)
    except Exception:
        pass
    namespace = {**vars(typing), **getattr(function, "__globals__", {})}
    hints = {}
    for name, annotation in getattr(function, "__annotations__", {}).items():
        if not isinstance(annotation, str):
            hints[name] = annotation
            continue
        try:
            hints[name] = eval(annotation, namespace)
        except Exception:  # left unchecked (or checked against the default's type)
            continue
    return hints


def _hint_from_default(param: inspect.Parameter) -> Any:
    """A type to check against when the annotation cannot be read: the default's (None/absent: anything)."""
    default = param.default
    if default is inspect.Parameter.empty or default is None:
        return inspect.Parameter.empty
    if isinstance(default, bool):
        return bool
    if isinstance(default, (int, float)):
        return float if isinstance(default, float) else int
    if isinstance(default, str):
        return str
    return inspect.Parameter.empty


def constructor_parameters(cls: type) -> dict[str, tuple[inspect.Parameter, Any]]:
    """The keywords ``cls(...)`` accepts, each with its parameter and annotation.

    The algorithms list every argument in their own ``__init__`` (SB3 style), so for them this is their own
    signature. A constructor that takes ``**kwargs`` hands them to its parent's (SB3's policies do:
    ``CostActorCriticPolicy`` to ``ActorCriticPolicy``); then the parent's keywords are added, up the MRO.
    """
    params: dict[str, tuple[inspect.Parameter, Any]] = {}
    for klass in cls.__mro__:
        if "__init__" not in vars(klass) or klass is object:
            continue
        init = vars(klass)["__init__"]
        hints = _type_hints(init)
        has_var_kwargs = False
        for name, param in inspect.signature(init).parameters.items():
            if name == "self" or param.kind is inspect.Parameter.VAR_POSITIONAL:
                continue
            if param.kind is inspect.Parameter.VAR_KEYWORD:
                has_var_kwargs = True
                continue
            params.setdefault(name, (param, hints.get(name, _hint_from_default(param))))
        if not has_var_kwargs:
            break
    return params


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def value_matches(value: Any, hint: Any) -> bool:
    """Whether a YAML value fits a constructor annotation (lenient on typing constructs it cannot check)."""
    if hint is Any or hint is inspect.Parameter.empty:
        return True
    origin = get_origin(hint)
    if origin is Union or origin is types.UnionType:
        return any(value_matches(value, arg) for arg in get_args(hint))
    if origin is Literal:
        return any(value == arg and type(value) is type(arg) for arg in get_args(hint))
    if hint is type(None) or hint is None:
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return _is_number(value)
    if hint is str:
        return isinstance(value, str)
    if hint is dict or origin in (dict, collections.abc.Mapping):
        return isinstance(value, dict)
    if hint in (list, tuple) or origin in (list, tuple, collections.abc.Sequence):
        return isinstance(value, (list, tuple))
    if hint is type or origin is type:
        return isinstance(value, (str, type))
    if origin is collections.abc.Callable or hint is collections.abc.Callable:
        return callable(value)
    if isinstance(hint, type):
        return isinstance(value, hint)
    return True


def _describe(hint: Any) -> str:
    if hint is inspect.Parameter.empty:
        return "any value"
    text = str(hint).replace("typing.", "").replace("collections.abc.", "")
    return re.sub(r"<class '([\w.]+)'>", lambda m: m.group(1).rsplit(".", 1)[-1], text)


def _unknown_key_message(key: str, where: str, valid: list[str]) -> str:
    close = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    return f"{where}: unknown key {key!r}.{hint} Valid keys: {', '.join(sorted(set(valid)))}."


def resolve_class(dotted: str, key: str, where: str) -> type:
    if not isinstance(dotted, str) or "." not in dotted:
        raise ConfigError(f"{where}: {key} entry {dotted!r} must be a dotted path such as 'package.module.ClassName'.")
    module_name, _, class_name = dotted.rpartition(".")
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise ConfigError(f"{where}: {key} {dotted!r}: cannot import module {module_name!r} ({error}).") from None
    try:
        return getattr(module, class_name)
    except AttributeError:
        raise ConfigError(f"{where}: {key} {dotted!r}: module {module_name!r} has no {class_name!r}.") from None


def _validate_policy_key(algo_cls: type, value: Any, where: str) -> None:
    if isinstance(value, str) and "." in value:
        resolve_class(value, "policy", where)
    elif _policy_class(algo_cls, value) is None:
        aliases = ", ".join(getattr(algo_cls, "policy_aliases", {}))
        raise ConfigError(f"{where}: policy {value!r} is not one of {aliases} nor a dotted class path.")


def _validate_replay_buffer_key(algo_cls: type, key: str, value: Any, hyperparams: dict[str, Any], where: str) -> None:
    if key not in constructor_parameters(algo_cls):
        raise ConfigError(
            f"{where}: {key} is for off-policy algorithms (SAC, TD3, ...); {algo_cls.__name__} collects rollouts "
            "without a replay buffer: remove the key."
        )
    buffer_cls = replay_buffer_class(hyperparams.get("replay_buffer_class", "ReplayBuffer"), where)
    if key == "replay_buffer_kwargs":
        skip = ("buffer_size", "observation_space", "action_space", "device", "n_envs", "env")
        _check_kwargs_against(buffer_cls, eval_dict(value, key, where), key, where, skip=skip)


def replay_buffer_class(value: Any, where: str) -> type[ReplayBuffer]:
    """The class a config's ``replay_buffer_class`` names: a class, a name of :data:`REPLAY_BUFFERS`
    (``HerReplayBuffer``) or a dotted path to a subclass of SB3's ``ReplayBuffer``."""
    if isinstance(value, str) and value in REPLAY_BUFFERS:
        return REPLAY_BUFFERS[value]
    if isinstance(value, str) and "." not in value:
        raise ConfigError(
            f"{where}: replay_buffer_class {value!r} is not one of {', '.join(REPLAY_BUFFERS)} nor a dotted path "
            "such as 'package.module.ClassName'."
        )
    cls = value if isinstance(value, type) else resolve_class(value, "replay_buffer_class", where)
    if not (isinstance(cls, type) and issubclass(cls, ReplayBuffer)):
        raise ConfigError(f"{where}: replay_buffer_class {value!r} is not a subclass of SB3's ReplayBuffer.")
    return cls


def parse_class_list(value: Any, key: str, where: str) -> list[tuple[type, dict[str, Any]]]:
    """Parse the zoo's ``env_wrapper``/``vec_env_wrapper``/``callback`` syntax: a dotted path, a list of them, or
    one-key dicts ``{path: kwargs}``; checks that each class accepts the given kwargs."""
    if value is None:
        return []
    items = value if isinstance(value, list) else [value]
    parsed = []
    for item in items:
        kwargs: dict[str, Any] = {}
        if isinstance(item, dict):
            if len(item) != 1:
                raise ConfigError(
                    f"{where}: each {key} item must be a path or a one-key dict {{path: {{kwargs}}}}, got {item!r} "
                    "(check the indentation)."
                )
            item, kwargs = next(iter(item.items()))
            kwargs = kwargs or {}
            if not isinstance(kwargs, dict):
                raise ConfigError(f"{where}: the kwargs of {key} {item!r} must be a dict, got {kwargs!r}.")
        cls = item if isinstance(item, type) else resolve_class(item, key, where)
        params = constructor_parameters(cls) if isinstance(cls, type) else {}
        accepts_any = isinstance(cls, type) and any(
            p.kind is inspect.Parameter.VAR_KEYWORD for p in inspect.signature(cls).parameters.values()
        )
        for name, kw_value in kwargs.items():
            if name not in params and not accepts_any:
                valid = [n for n in params if n not in ("env", "venv")]
                raise ConfigError(_unknown_key_message(name, f"{where}: {key} {getattr(cls, '__name__', cls)}", valid))
            if name in params and not value_matches(kw_value, params[name][1]):
                raise ConfigError(
                    f"{where}: {key} {cls.__name__} argument {name!r} must be {_describe(params[name][1])}, "
                    f"got {kw_value!r} ({type(kw_value).__name__})."
                )
        parsed.append((cls, kwargs))
    return parsed


def eval_dict(value: Any, key: str, where: str) -> dict[str, Any]:
    if isinstance(value, dict):
        return dict(value)
    if isinstance(value, str):
        try:
            result = eval(value, {"__builtins__": {}}, dict(_EVAL_NAMES))
        except Exception as error:
            raise ConfigError(f"{where}: {key} {value!r} is not a valid Python dict expression ({error}).") from None
        if isinstance(result, dict):
            return result
    raise ConfigError(f'{where}: {key} must be a dict or a string such as "dict(net_arch=[64, 64])", got {value!r}.')


def _check_kwargs_against(cls: type, kwargs: dict[str, Any], key: str, where: str, skip: tuple[str, ...] = ()) -> None:
    params = constructor_parameters(cls)
    valid = [n for n in params if n not in skip]
    for name, value in kwargs.items():
        if name not in params or name in skip:
            raise ConfigError(_unknown_key_message(name, f"{where}: {key}", valid))
        if not value_matches(value, params[name][1]):
            raise ConfigError(
                f"{where}: {key} entry {name!r} must be {_describe(params[name][1])}, got {value!r} ({type(value).__name__})."
            )


def _policy_class(algo_cls: type, policy: Any) -> type | None:
    if isinstance(policy, type):
        return policy
    aliases = getattr(algo_cls, "policy_aliases", {})
    if policy in aliases:
        return aliases[policy]
    return None


def validate_hyperparams(algo: str, hyperparams: dict[str, Any], where: str) -> None:
    """Check a config entry; raise :class:`ConfigError` naming the first bad key and how to fix it.

    :param algo: the zoo name of the algorithm (``ppo_lag``, ``ppo``, ...)
    :param hyperparams: the entry (after ``-params`` overrides)
    :param where: where the entry comes from, used in the message (e.g. ``"ppo_lag.yml[SafeToySpeed-v0]"``)
    """
    algo_cls = get_algo(algo)
    params = constructor_parameters(algo_cls)
    ctor_keys = [n for n in params if n not in CLI_KEYS and n != "_init_setup_model"]
    if "n_timesteps" not in hyperparams:
        raise ConfigError(
            f"{where}: missing key 'n_timesteps' (rl-zoo3 requires it even with -n); add e.g. n_timesteps: 100000."
        )
    if "policy" not in hyperparams:
        aliases = ", ".join(getattr(algo_cls, "policy_aliases", {})) or "a dotted class path"
        raise ConfigError(f"{where}: missing key 'policy' (the policy class, one of {aliases}); add e.g. policy: 'MlpPolicy'.")
    for key, value in hyperparams.items():
        if not isinstance(key, str):
            raise ConfigError(f"{where}: keys must be strings, got {key!r}.")
        if key in CLI_KEYS:
            raise ConfigError(f"{where}: key {key!r} is set from the command line (--{key.replace('_', '-')}); remove it.")
        if key in ZOO_KEYS:
            _validate_zoo_key(algo_cls, key, value, hyperparams, where)
            continue
        if key not in params:
            raise ConfigError(_unknown_key_message(key, f"{where} ({algo_cls.__name__})", [*ctor_keys, *ZOO_KEYS]))
        hint = params[key][1]
        if key in SCHEDULE_KEYS and isinstance(value, str):
            try:
                parse_linear_schedule(value, f"{where}: {key}")
            except ValueError as error:
                raise ConfigError(str(error)) from None
            continue
        if not value_matches(value, hint):
            raise ConfigError(
                f"{where}: key {key!r} must be {_describe(hint)}, got {value!r} ({type(value).__name__})."
                + (" Write floats in YAML as 3.0e-4 or !!float 3e-4." if isinstance(value, str) else "")
            )


def _validate_noise_or_class_key(key: str, value: Any, where: str) -> None:
    """The off-policy algorithms' action noise (rl-zoo3's ``noise_type`` and ``noise_std``), or a list of classes
    (``env_wrapper``, ``vec_env_wrapper``, ``callback``)."""
    if key not in ("noise_type", "noise_std"):
        parse_class_list(value, key, where)
    elif key == "noise_type":
        if value is not None and (not isinstance(value, str) or value.strip() not in ("normal", "ornstein-uhlenbeck")):
            raise ConfigError(f"{where}: noise_type must be 'normal' or 'ornstein-uhlenbeck', got {value!r}.")
    elif not _is_number(value) or value < 0:
        raise ConfigError(f"{where}: noise_std must be a number >= 0, got {value!r}.")


def _validate_zoo_key(algo_cls: type, key: str, value: Any, hyperparams: dict[str, Any], where: str) -> None:
    if key == "n_timesteps":
        if not _is_number(value) or value <= 0:
            raise ConfigError(f"{where}: n_timesteps must be a positive number (e.g. !!float 1e6), got {value!r}.")
    elif key in ("n_envs", "frame_stack"):
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ConfigError(f"{where}: {key} must be a positive integer, got {value!r}.")
    elif key == "policy":
        _validate_policy_key(algo_cls, value, where)
    elif key == "normalize":
        if not isinstance(value, bool):
            _check_kwargs_against(VecNormalize, eval_dict(value, key, where), "normalize", where, skip=("venv",))
    elif key == "policy_kwargs":
        kwargs = eval_dict(value, key, where)
        policy_cls = _policy_class(algo_cls, hyperparams.get("policy", "MlpPolicy"))
        if policy_cls is not None:
            skip = ("observation_space", "action_space", "lr_schedule", "use_sde")
            _check_kwargs_against(policy_cls, kwargs, "policy_kwargs", where, skip=skip)
    elif key in ("replay_buffer_class", "replay_buffer_kwargs"):
        _validate_replay_buffer_key(algo_cls, key, value, hyperparams, where)
    elif key == "monitor_kwargs":
        eval_dict(value, key, where)
    elif key == "env_kwargs":
        if value is not None and not isinstance(value, dict):
            raise ConfigError(f"{where}: env_kwargs must be a dict, got {value!r}.")
    else:  # env_wrapper, vec_env_wrapper, callback; noise_type, noise_std
        _validate_noise_or_class_key(key, value, where)
