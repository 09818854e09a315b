# rl-zoo3 hyperparameters of SAC (Stable-Baselines3), the unconstrained off-policy baseline on sb3-safe's goal tasks,
# with SB3's HerReplayBuffer (relabelled goals through the env's compute_reward; the cost is ignored).
# Used by `sb3-safe train --algo sac --env <id>` for these ids (other ids keep rl-zoo3's own sac.yml) and suite robotics.
# Sources: set by hand, NOT tuned (no search ran): SB3's SAC defaults with HER's 'future' strategy and 4 sampled
# goals as in rl-zoo3's HER configs, 4 envs (one gradient step per 4 env steps, for speed on CPU), [64, 64]
# networks (3.3x faster per step than [256, 256] here); shown by suite robotics
# (benchmarks/results/learning/robotics).

# --- toy tasks (tests, docs): SB3's SAC defaults on a small network, set by hand
SafeToySpeed-v0: &toy
  n_timesteps: 20000.0
  policy: 'MlpPolicy'
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[32, 32])"

SafeToySpeedDict-v0:
  <<: *toy
  policy: 'MultiInputPolicy'

# --- gymnasium-robotics maze (extra robotics)
SafePointMaze_UMazeDense-v0: &maze
  n_timesteps: 100000.0
  policy: 'MultiInputPolicy'
  n_envs: 4
  learning_starts: 1500  # HER samples only finished episodes: more than one 300-step episode per env
  batch_size: 256
  learning_rate: 3.0e-4
  gamma: 0.99
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(n_sampled_goal=4, goal_selection_strategy='future')"
  policy_kwargs: "dict(net_arch=[64, 64])"

SafePointMaze_UMaze-v0:
  <<: *maze
