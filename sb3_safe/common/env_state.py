"""The state of a training VecEnv, saved in a resume checkpoint and restored when a run resumes.

A run resumes bit for bit only if its envs continue exactly where they were: the simulator's state, the env's
random streams, the episode counters of its wrappers (``TimeLimit``, ``Monitor``, the step limit of the
curricula) and the VecEnv wrappers' statistics (``VecNormalize``). This module captures all of that from a
``DummyVecEnv`` and its wrappers and writes it back (``docs/tools/runs.rst``, "Resuming a run"):

* **VecEnv wrappers** (``VecNormalize``, ``VecFrameStack``, ...) and gymnasium **wrappers**: their instance
  attributes, copied as they are (the env they wrap, spaces, callables and file handles excepted; ``Monitor``
  keeps its open file). A wrapper whose attributes cannot be pickled makes the envs *not savable*.
* **The base env** (``env.unwrapped``): through its own ``get_resume_state()`` / ``set_resume_state(state)``
  methods, since a simulator's state is not in its attributes; sb3-safe's toy, navigation (MuJoCo) and Circle
  (PyBullet) tasks have them. Gymnasium's MuJoCo envs (``MujocoEnv``: Hopper, Ant, ... and the Run tasks built on
  them), whose whole state is MuJoCo's, are saved as a copy of their ``MjData`` (integration state, warm start and
  the derived quantities the next step reads) and their random stream. Any other base env is not savable.

When the envs are not savable, a resumed run resets them (the episodes running at the checkpoint are dropped)
and is equal to an uninterrupted one in distribution, not bit for bit; the VecEnv wrappers' statistics are
restored either way.
"""

from __future__ import annotations

import pickle
import sys
import types
from dataclasses import dataclass
from functools import partial
from typing import Any

import gymnasium as gym
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper

#: the methods through which a base env saves and restores its state (a picklable object)
STATE_METHODS = ("get_resume_state", "set_resume_state")
#: attributes of every gymnasium wrapper that are no state (the wrapped env, spaces, the spec)
_WRAPPER_FIXED = frozenset({"env", "_action_space", "_observation_space", "_metadata", "_cached_spec", "_saved_kwargs"})
#: attributes of every VecEnv wrapper that are no state
_VEC_WRAPPER_FIXED = frozenset(
    {"venv", "class_attributes", "observation_space", "action_space", "num_envs", "metadata", "render_mode"}
)
#: attributes that must stay as they are, per class name (an open file, a lock)
_KEEP = {"Monitor": frozenset({"results_writer"}), "VecMonitor": frozenset({"results_writer"})}


class EnvStateError(ValueError):
    """The state of an env cannot be saved or does not fit the env it is restored into."""


@dataclass
class EnvState:
    """What :func:`capture_env_state` saw: the VecEnv wrappers' states, and the sub-envs' (None: not savable)."""

    vec_wrappers: list[tuple[str, dict[str, Any]]]
    seeds: list[Any]
    envs: list[list[tuple[str, Any]]] | None
    #: why the sub-envs are not savable ("" when they are)
    why_not: str = ""


#: attribute values that are no state: the envs a wrapper points to, spaces, functions and classes
_NOT_STATE = (
    gym.Env,
    gym.spaces.Space,
    VecEnv,
    type,
    types.FunctionType,
    types.MethodType,
    types.BuiltinFunctionType,
    partial,
)


def _is_state(value: Any) -> bool:
    """Whether an attribute value is state to save (not an env, a space, a function or a class)."""
    return not isinstance(value, _NOT_STATE)


def _attributes(obj: Any, fixed: frozenset[str]) -> dict[str, Any]:
    keep = set().union(*(_KEEP.get(klass.__name__, frozenset()) for klass in type(obj).__mro__))
    return {k: v for k, v in vars(obj).items() if k not in fixed and k not in keep and _is_state(v)}


def _picklable(name: str, state: Any) -> str:
    """ "" when ``state`` pickles, else why not."""
    try:
        pickle.dumps(state)
    except Exception as error:  # any pickling error means: this part cannot be saved
        return f"{name} holds state that cannot be pickled ({type(error).__name__}: {error})"
    return ""


def _env_chain(env: gym.Env) -> list[gym.Env]:
    chain = [env]
    while isinstance(chain[-1], gym.Wrapper):
        chain.append(chain[-1].env)
    return chain


def _has_state_methods(env: gym.Env) -> bool:
    return all(callable(getattr(type(env), name, None)) for name in STATE_METHODS)


def _mujoco_env(env: gym.Env) -> bool:
    """Whether ``env`` is one of gymnasium's MuJoCo envs (without importing MuJoCo when it is not loaded)."""
    module = sys.modules.get("gymnasium.envs.mujoco.mujoco_env")
    return module is not None and isinstance(env, module.MujocoEnv)


def _mujoco_state(env: Any) -> dict[str, Any]:
    """The whole ``MjData`` (a copy), not only ``mj_getState``'s integration state: after ``mj_step`` the derived
    quantities (body positions, ...) are those of the state *before* the last integration, and the env reads them
    (Ant's ``x_velocity`` starts from ``data.body(...).xpos``); recomputing them with ``mj_forward`` would change
    the next reward in its last digits."""
    import mujoco

    data = mujoco.MjData(env.model)
    mujoco.mj_copyData(data, env.model, env.data)
    rng = None if env._np_random is None else env._np_random.bit_generator.state
    return {"mjdata": data, "np_random": rng, "np_random_seed": env._np_random_seed}


def _set_mujoco_state(env: Any, state: dict[str, Any]) -> None:
    import mujoco

    mujoco.mj_copyData(env.data, env.model, state["mjdata"])
    if state["np_random"] is not None:
        env.np_random.bit_generator.state = state["np_random"]
    env._np_random_seed = state["np_random_seed"]


def _capture_env(env: gym.Env) -> tuple[list[tuple[str, Any]] | None, str]:
    """The states of one sub-env's layers, outermost first, or None and why not."""
    states: list[tuple[str, Any]] = []
    for layer in _env_chain(env):
        name = type(layer).__name__
        if isinstance(layer, gym.Wrapper):
            state: Any = _attributes(layer, _WRAPPER_FIXED)
        elif _has_state_methods(layer):
            state = layer.get_resume_state()  # type: ignore[attr-defined]
        elif _mujoco_env(layer):
            state = _mujoco_state(layer)
        else:
            return None, f"the env {name} has no get_resume_state()/set_resume_state() methods"
        why = _picklable(name, state)
        if why:
            return None, why
        states.append((name, state))
    return states, ""


def capture_env_state(venv: VecEnv) -> EnvState:
    """The state of ``venv``: its VecEnv wrappers' attributes and, for a ``DummyVecEnv``, every sub-env's layers.

    The result is a picklable snapshot (the caller pickles it at once; nothing in it is shared with the env).
    """
    vec_wrappers = []
    current: VecEnv = venv
    while isinstance(current, VecEnvWrapper):
        state = _attributes(current, _VEC_WRAPPER_FIXED)
        why = _picklable(type(current).__name__, state)
        if why:
            raise EnvStateError(f"cannot save the training env's {why}.")
        vec_wrappers.append((type(current).__name__, state))
        current = current.venv
    seeds = [list(getattr(current, "_seeds", [])), list(getattr(current, "_options", []))]
    if not isinstance(current, DummyVecEnv):
        return EnvState(
            vec_wrappers, seeds, None, f"the sub-envs run in {type(current).__name__} (only DummyVecEnv's are read)"
        )
    envs = []
    for env in current.envs:
        states, why = _capture_env(env)
        if states is None:
            return EnvState(vec_wrappers, seeds, None, why)
        envs.append(states)
    return EnvState(vec_wrappers, seeds, envs)


def restore_vec_wrappers(venv: VecEnv, state: EnvState) -> None:
    """Write the VecEnv wrappers' states (``VecNormalize`` statistics, ...) back into ``venv``.

    :raises EnvStateError: when the wrappers are not the ones the state was taken from
    """
    current: VecEnv = venv
    for name, attributes in state.vec_wrappers:
        if not isinstance(current, VecEnvWrapper) or type(current).__name__ != name:
            raise EnvStateError(f"the training env has {type(current).__name__} where the checkpoint has {name}.")
        vars(current).update(attributes)
        current = current.venv


def restore_env_state(venv: VecEnv, state: EnvState) -> None:
    """Write the sub-envs' states back (:func:`restore_vec_wrappers` first); ``state.envs`` must not be None.

    :raises EnvStateError: when the envs are not built like the ones the state was taken from
    """
    assert state.envs is not None
    restore_vec_wrappers(venv, state)
    inner = venv.unwrapped
    if not isinstance(inner, DummyVecEnv) or len(inner.envs) != len(state.envs):
        raise EnvStateError(f"the training env is not a DummyVecEnv of {len(state.envs)} envs like the checkpoint's.")
    if len(state.seeds) == 2:
        inner._seeds, inner._options = list(state.seeds[0]), list(state.seeds[1])
    for env, layers in zip(inner.envs, state.envs, strict=True):
        chain = _env_chain(env)
        names = [type(layer).__name__ for layer in chain]
        if names != [name for name, _ in layers]:
            raise EnvStateError(f"the env's wrappers {names} differ from the checkpoint's {[n for n, _ in layers]}.")
        for layer, (_, layer_state) in zip(chain, layers, strict=True):
            if isinstance(layer, gym.Wrapper):
                vars(layer).update(layer_state)
            elif _has_state_methods(layer):
                layer.set_resume_state(layer_state)  # type: ignore[attr-defined]
            else:
                _set_mujoco_state(layer, layer_state)
