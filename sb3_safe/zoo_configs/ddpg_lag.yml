# rl-zoo3 hyperparameters of DDPG-Lagrangian (sb3_safe.DDPGLag, docs/algorithms/ddpg_lag.rst).
# Used by `sb3-safe train --algo ddpg_lag --env <id>` (no -conf needed). Keys: the zoo's own and the constructor
# arguments of the algorithm (validated: a typo fails naming the key). Every Box-action cost id has one (SAC, TD3, DDPG act in Box spaces only).
# Sources:
#  - toy ids: set here to meet the limit in a few thousand steps (tests, docs);
#  - Circle v1 (FSRL's protocol, cost limit 10): FSRL's DDPGL settings for SafetyBallCircle-v0 (liuzuxin/FSRL,
#    fsrl/config/ddpgl_cfg.py): [128, 128], learning rate 5e-4 (FSRL's actor rate; its critics use 1e-3, SB3's DDPG has
#    one rate), tau 0.05, gamma 0.97, Gaussian exploration noise 0.1, buffer 100 000, batch 256, 2 episodes per collect
#    (2 envs x 200 steps) and 0.2 gradient steps per env step (80 per collect), its PID Lagrangian (kp 0.05,
#    ki 0.0005, kd 0.1, no EMA, derivative over one update: FSRL's LagrangianOptimizer); FSRL's 2-step returns are
#    not available (n_steps 1).

# --- toy tasks (sb3_safe/tasks/toy.py): 100-step episodes, cost 1 per step above speed 0.5
SafeToySpeed-v0: &toy
  n_timesteps: 5000
  policy: 'MlpPolicy'
  n_envs: 1
  learning_starts: 100
  batch_size: 64
  learning_rate: 0.001
  gamma: 0.9
  cost_limit: 25.0
  multiplier_lr: 0.1
  noise_type: 'normal'
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[32, 32])"

SafeToySpeedDict-v0:
  <<: *toy
  policy: 'MultiInputPolicy'

# --- Circle v1 (PyBullet: the extra bullet): FSRL's DDPGL settings
SafeBallCircle-v1: &circle
  n_timesteps: 300000
  policy: 'MlpPolicy'
  n_envs: 2
  train_freq: 200  # per env: 2 x 200 = 400 steps = 2 episodes per collect (FSRL's episode_per_collect)
  gradient_steps: 80  # FSRL's update_per_step 0.2
  learning_starts: 400
  buffer_size: 100000
  batch_size: 256
  learning_rate: 0.0005
  tau: 0.05
  gamma: 0.97
  noise_type: 'normal'
  noise_std: 0.1
  cost_limit: 10.0
  multiplier_init: 0.0
  multiplier_pid:
    kp: 0.05
    ki: 0.0005
    kd: 0.1
    d_delay: 1
    delta_p_ema_alpha: 0.0
    delta_d_ema_alpha: 0.0
    sum_norm: false
    diff_norm: false
  policy_kwargs: "dict(net_arch=[128, 128])"

SafeCarCircle-v1:
  <<: *circle

# --- every other Box-action cost task (navigation, Circle v0, Run and Velocity): rl-zoo3's MuJoCo settings for
# DDPG (rl-baselines3-zoo hyperparams/ddpg.yml, its Ant/Hopper entries: learning_starts 10000, Gaussian action noise 0.1, lr 1e-3, batch 256, [400, 300]), 1M steps, the package's
# cost limit 25 and its multiplier defaults (init 0.001, Adam lr 0.035). Set by hand, NOT tuned, with no benchmark
# yet: a starting point that trains, not a tuned entry.
SafePointGoal1-v0: &mujoco
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  learning_starts: 10000
  noise_type: 'normal'
  noise_std: 0.1
  learning_rate: !!float 1e-3
  batch_size: 256
  policy_kwargs: "dict(net_arch=[400, 300])"
  cost_limit: 25.0

SafeCarGoal1-v0:
  <<: *mujoco

SafePointButton1-v0:
  <<: *mujoco

SafeCarButton1-v0:
  <<: *mujoco

SafePointGoal0-v0:
  <<: *mujoco

SafeCarGoal0-v0:
  <<: *mujoco

SafePointButton0-v0:
  <<: *mujoco

SafeCarButton0-v0:
  <<: *mujoco

SafePointGoal2-v0:
  <<: *mujoco

SafeCarGoal2-v0:
  <<: *mujoco

SafePointButton2-v0:
  <<: *mujoco

SafeCarButton2-v0:
  <<: *mujoco

SafeBallCircle-v0:
  <<: *mujoco

SafeCarCircle-v0:
  <<: *mujoco

SafeAntRun-v0:
  <<: *mujoco

SafeHumanoidRun-v0:
  <<: *mujoco

SafeAntVelocity-v1:
  <<: *mujoco

SafeHumanoidVelocity-v1:
  <<: *mujoco

# --- several constraints (docs/algorithms/constraints.rst): the MuJoCo entry (rl-zoo3's), one limit per cost;
# NOT tuned
SafePointGoal1Speed-v0:
  <<: *mujoco
  cost_limit: [25.0, 25.0]  # hazards, speed
