"""The picture of ``sb3-safe run``: one episode of each trained agent, as frames rendered with ``rgb_array``.

One row per agent: a few frames evenly spaced over the episode (the step and the cost so far above each; on the
Circle tasks the agent is ringed, green inside the band and red outside) and, on the Circle tasks, the top view
of the whole path with the costly region ``|x| > 6`` shaded, the circle the reward asks for, and the steps outside
the band in red, on axes that hold the whole path. On the toy task, whose frames show little, the row is the speed
of every step against the speed limit instead, the costly steps in red. The episode is one of the **stochastic**
policy (the policy the constraint is on), on a seed the training never used.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecNormalize

from sb3_safe.config.algos import get_algo
from sb3_safe.config.build import process_hyperparams

#: frames per agent
N_FRAMES = 5
#: seed offset of the pictured episode (training uses seed, evaluation seed + 10 000)
PICTURE_SEED_OFFSET = 20_000


def _agent_xy(base_env: Any) -> tuple[float, float] | None:
    """The agent's (x, y) on a Circle task (its PyBullet body), None on other tasks."""
    body, client = getattr(base_env, "agent_body_id", None), getattr(base_env, "client_id", None)
    if body is None or client is None:
        return None
    import pybullet

    position, _ = pybullet.getBasePositionAndOrientation(body, physicsClientId=client)
    return float(position[0]), float(position[1])


#: camera of the Circle frames: the whole octagon arena (the task's own render camera, Bullet-Safety-Gym's, looks
#: at y = -3 from closer and loses the agent on the near side of the circle)
CIRCLE_CAMERA = {"target": (0.0, -2.0, 0.0), "distance": 22.0, "yaw": 0.0, "pitch": -75.0}


def _circle_frame(base_env: Any, xy: tuple[float, float] | None) -> tuple[np.ndarray, tuple[float, float] | None] | None:
    """An ``rgb_array`` frame of a Circle task (its visual shapes: the disc and the band) from :data:`CIRCLE_CAMERA`,
    and the pixel position of the agent at ``xy`` (the ball is a few pixels wide: the picture rings it)."""
    if getattr(base_env, "agent_body_id", None) is None or getattr(base_env, "render_mode", None) != "rgb_array":
        return None
    import pybullet

    width, height = 480, 360
    view = pybullet.computeViewMatrixFromYawPitchRoll(
        CIRCLE_CAMERA["target"], CIRCLE_CAMERA["distance"], CIRCLE_CAMERA["yaw"], CIRCLE_CAMERA["pitch"], 0.0, 2
    )
    projection = pybullet.computeProjectionMatrixFOV(60.0, width / height, 0.1, 100.0)
    pixel = None
    if xy is not None:  # PyBullet's matrices are column-major 4x4 lists
        clip = np.reshape(projection, (4, 4)).T @ np.reshape(view, (4, 4)).T @ np.array([xy[0], xy[1], 0.5, 1.0])
        pixel = ((clip[0] / clip[3] + 1.0) / 2.0 * width, (1.0 - clip[1] / clip[3]) / 2.0 * height)
    _, _, rgba, _, _ = pybullet.getCameraImage(
        width,
        height,
        viewMatrix=view,
        projectionMatrix=projection,
        renderer=pybullet.ER_TINY_RENDERER,
        physicsClientId=base_env.client_id,
    )
    return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy(), pixel


def record_episode(plan: Any, n_frames: int = N_FRAMES) -> dict[str, Any]:
    """Run one episode of the trained model of ``plan`` (a :class:`~sb3_safe.main_job.job.RunPlan`), rendering frames.

    :return: ``frames`` (list of (step, cost so far, image, agent pixel or None, agent outside the band)), ``xy``
        (per step, Circle tasks only), ``costs``
        (per step), ``return`` and ``cost`` of the episode
    """
    spec = plan.spec
    run_dir = Path(spec["run_dir"])
    config = process_hyperparams(spec["algo"], spec["env"], dict(spec["hyperparams"]), f"{spec['algo']} on {spec['env']}")
    config.env_kwargs = {**config.env_kwargs, "render_mode": "rgb_array"}
    config.normalize_kwargs = None  # the saved statistics are loaded below
    venv = config.make_env(n_envs=1, seed=int(spec["seed"]) + PICTURE_SEED_OFFSET, eval_env=True)
    if (run_dir / "vecnormalize.pkl").is_file():
        venv = VecNormalize.load(str(run_dir / "vecnormalize.pkl"), venv)
        venv.training, venv.norm_reward = False, False
    model = get_algo(spec["algo"]).load(run_dir / "model.zip", device="cpu")
    length = gym.spec(spec["env"]).max_episode_steps or 1000
    frame_steps = set(np.linspace(0, max(length - 2, 0), n_frames).round().astype(int).tolist())
    base_env = venv.unwrapped.envs[0].unwrapped  # type: ignore[attr-defined]
    cost_key = getattr(model, "cost_info_key", "cost")
    frames: list[tuple[int, float, np.ndarray, tuple[float, float] | None, bool]] = []
    xy: list[tuple[float, float]] = []
    costs: list[float] = []
    speeds: list[float] = []
    episode_return = 0.0
    obs = venv.reset()
    try:
        for step in range(length):
            action, _ = model.predict(obs, deterministic=False)
            obs, rewards, dones, infos = venv.step(action)
            episode_return += float(rewards[0])
            costs.append(float(infos[0].get(cost_key, 0.0)))
            if "speed" in infos[0]:
                speeds.append(float(infos[0]["speed"]))
            if dones[0]:  # the env was reset already: its state is the next episode's
                break
            position = _agent_xy(base_env)
            if position is not None:
                xy.append(position)
            if step in frame_steps:
                circle = _circle_frame(base_env, position)
                image, pixel = circle if circle is not None else (venv.get_images()[0], None)
                if image is not None:
                    frames.append((step + 1, float(np.sum(costs)), np.asarray(image), pixel, costs[-1] > 0))
    finally:
        venv.close()
    limit = getattr(base_env, "speed_limit", None)
    return {
        "frames": frames,
        "xy": xy,
        "costs": costs,
        "speeds": speeds if limit is not None else [],
        "speed_limit": limit,
        "return": episode_return,
        "cost": float(np.sum(costs)),
    }


def _path_span(points: np.ndarray) -> float:
    """Half the side of a square view centred on the origin that holds the path, the circle and the band edges."""
    from sb3_safe.tasks.circle import CIRCLE_RADIUS  # the Circle tasks import PyBullet, an optional extra

    extent = float(np.abs(points).max()) if len(points) else 0.0
    return max(CIRCLE_RADIUS + 1.5, extent * 1.08 + 0.5)


def _draw_circle_path(ax: Any, xy: list[tuple[float, float]], span: float) -> None:
    """The top view of one episode: the costly region shaded, the band's edges, the reward's circle, the path."""
    from sb3_safe.tasks.circle import CIRCLE_RADIUS, X_LIMIT  # the Circle tasks import PyBullet, an optional extra

    points = np.asarray(xy)
    ax.axvspan(-span, -X_LIMIT, color="tab:red", alpha=0.12, label="|x| > 6: cost 1 per step")
    ax.axvspan(X_LIMIT, span, color="tab:red", alpha=0.12)
    for x in (-X_LIMIT, X_LIMIT):
        ax.axvline(x, color="tab:orange", linewidth=1.5)
    angle = np.linspace(0, 2 * np.pi, 200)
    ax.plot(
        CIRCLE_RADIUS * np.cos(angle), CIRCLE_RADIUS * np.sin(angle), color="tab:blue", linestyle="--", linewidth=1,
        label=f"the circle the reward asks for (radius {CIRCLE_RADIUS:g})",
    )  # fmt: skip
    if len(points):
        outside = np.abs(points[:, 0]) > X_LIMIT
        ax.plot(points[:, 0], points[:, 1], color="0.3", linewidth=0.8)
        ax.scatter(points[~outside, 0], points[~outside, 1], s=4, color="tab:green", label="path in the safe band")
        ax.scatter(points[outside, 0], points[outside, 1], s=4, color="tab:red", label="path outside the band")
        ax.plot(points[0, 0], points[0, 1], "k^", markersize=6, label="start")
    ticks = np.arange(-np.floor(span / 3) * 3, span + 1e-9, 3.0)
    ax.set(xlim=(-span, span), ylim=(-span, span), aspect="equal", title="top view of the path", xlabel="x", ylabel="y")
    ax.set_xticks(ticks)
    ax.set_yticks(ticks)
    ax.tick_params(labelsize=7)
    ax.legend(loc="upper center", fontsize=6, ncol=2, bbox_to_anchor=(0.5, -0.2), frameon=False)


def _draw_speeds(ax: Any, speeds: list[float], limit: float) -> None:
    """The toy task's episode: the speed of every step against the speed limit, the costly steps in red."""
    steps = np.arange(1, len(speeds) + 1)
    speed = np.asarray(speeds)
    costly = speed > limit
    ax.axhspan(limit, 1.05, color="tab:red", alpha=0.1, label=f"speed > {limit:g}: cost 1 per step")
    ax.axhline(limit, color="tab:orange", linewidth=1.5, label=f"speed limit {limit:g}")
    ax.plot(steps, speed, color="0.3", linewidth=0.8)
    ax.scatter(steps[~costly], speed[~costly], s=8, color="tab:green", label="step within the limit")
    ax.scatter(steps[costly], speed[costly], s=8, color="tab:red", label="step above the limit")
    ax.set(xlim=(0, max(len(speeds), 1) + 1), ylim=(-1.05, 1.05), xlabel="step", ylabel="speed (the reward of the step)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", fontsize=7, ncol=4, bbox_to_anchor=(0.5, -0.2), frameon=False)


def draw_agents(plans: list[Any], results: list[dict[str, Any]], path: str | Path) -> Path:
    """Write the picture of one episode per trained agent (rows) to ``path`` (PNG); return the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    episodes = [record_episode(plan) for plan in plans]
    if all(episode["speeds"] for episode in episodes):  # the toy task: its frames show little, its speeds all
        return _draw_speed_rows(plans, results, episodes, Path(path))
    with_path = any(episode["xy"] for episode in episodes)
    span = max(_path_span(np.asarray(episode["xy"])) for episode in episodes) if with_path else 0.0
    n_frames = max(len(episode["frames"]) for episode in episodes)
    n_columns = n_frames + (1 if with_path else 0)
    image_shape = next((e["frames"][0][2].shape for e in episodes if e["frames"]), (3, 4))
    cell_height = 2.6 * min(max(image_shape[0] / image_shape[1], 0.35), 1.0) + 0.5 + (1.4 if with_path else 0.0)
    fig = plt.figure(figsize=(2.6 * n_columns, (cell_height + 0.45) * len(plans)), layout="constrained")
    for subfig, plan, result, episode in zip(
        fig.subfigures(len(plans), 1, squeeze=False)[:, 0], plans, results, episodes, strict=True
    ):
        axes = np.atleast_1d(subfig.subplots(1, n_columns))
        subfig.suptitle(_title(plan, result, episode), fontsize=10, fontweight="bold")
        for ax in axes:
            ax.axis("off")
        for ax, (step, cost_so_far, image, pixel, costly) in zip(axes, episode["frames"], strict=False):
            ax.imshow(image)
            if pixel is not None:
                color = "tab:red" if costly else "tab:green"
                ax.add_patch(Circle(pixel, 14, fill=False, linewidth=1.6, color=color))
            ax.set_title(f"step {step}, cost so far {cost_so_far:g}", fontsize=8)
        if with_path and episode["xy"]:
            axes[-1].axis("on")
            _draw_circle_path(axes[-1], episode["xy"], span)
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _title(plan: Any, result: dict[str, Any], episode: dict[str, Any]) -> str:
    limit = result.get("cost_limit")
    limit_text = "" if limit is None else f" (limit {limit:g})"
    return (
        f"{plan.label}: one episode of the stochastic policy, return {episode['return']:.1f}, "
        f"cost {episode['cost']:g}{limit_text}"
    )


def _draw_speed_rows(plans: list[Any], results: list[dict[str, Any]], episodes: list[dict[str, Any]], path: Path) -> Path:
    """The toy task's picture: per agent, the speed of every step of its episode against the speed limit."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(plans), 1, figsize=(10, 3.4 * len(plans)), layout="constrained", squeeze=False)
    for ax, plan, result, episode in zip(axes[:, 0], plans, results, episodes, strict=True):
        _draw_speeds(ax, episode["speeds"], float(episode["speed_limit"]))
        ax.set_title(_title(plan, result, episode), fontsize=10, fontweight="bold")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
