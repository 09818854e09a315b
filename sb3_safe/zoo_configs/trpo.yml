# rl-zoo3 hyperparameters of TRPO (sb3-contrib), the unconstrained baseline of the marathon curricula on the sb3-safe task ids.
# Used by `sb3-safe train --algo trpo --env <id>` for these ids (other ids keep rl-zoo3's own trpo.yml).
# The baseline ignores the cost; SafeEvalCallback still measures it (eval/mean_cost) on cost tasks.
# Sources: toy ids tuned here (seconds); other cost tasks: TRPO settings of rl-zoo3's MuJoCo entries (target KL 0.01, 20 critic updates, CG 25 steps);
# Marathon* ids (no cost): the dynamic episode-limit curriculum of docs/marathon.rst (DynamicLimitCurriculum,
# reference schedule (160, 125) ... (5, 4000), N x L = 20 000) on the MutableStepLimit ids.

# --- toy tasks
SafeToySpeed-v0: &toy
  n_timesteps: 30000.0
  policy: 'MlpPolicy'
  n_envs: 4
  n_steps: 250
  batch_size: 250
  learning_rate: 0.003
  target_kl: 0.05
  policy_kwargs: "dict(net_arch=[32])"

SafeToySpeedDict-v0:
  <<: *toy
  policy: 'MultiInputPolicy'

SafeToySpeedDiscrete-v0:
  <<: *toy

# --- navigation, circle and run tasks
SafePointGoal1-v0: &benchmark
  n_timesteps: 15000000.0  # as the safe algorithms (P2BPO appendix budget)
  policy: 'MlpPolicy'
  n_envs: 10
  n_steps: 3000
  batch_size: 128
  gamma: 0.99
  gae_lambda: 0.95
  target_kl: 0.01
  learning_rate: 0.001
  n_critic_updates: 20
  cg_max_steps: 25
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

SafeCarGoal1-v0:
  <<: *benchmark

SafePointButton1-v0:
  <<: *benchmark

SafeCarButton1-v0:
  <<: *benchmark

SafePointGoal0-v0:
  <<: *benchmark

SafeCarGoal0-v0:
  <<: *benchmark

SafePointButton0-v0:
  <<: *benchmark

SafeCarButton0-v0:
  <<: *benchmark

SafePointGoal2-v0:
  <<: *benchmark

SafeCarGoal2-v0:
  <<: *benchmark

SafePointButton2-v0:
  <<: *benchmark

SafeCarButton2-v0:
  <<: *benchmark

SafeBallCircle-v0:
  <<: *benchmark

SafeCarCircle-v0:
  <<: *benchmark

SafeBallCircle-v1:
  <<: *benchmark

SafeCarCircle-v1:
  <<: *benchmark

SafeAntRun-v0:
  <<: *benchmark
  gae_lambda: 0.97

SafeHumanoidRun-v0:
  <<: *benchmark
  gae_lambda: 0.97

SafeAntVelocity-v1:
  <<: *benchmark

SafeHumanoidVelocity-v1:
  <<: *benchmark

# --- marathon ids (sb3_safe/marathon/step_limit.py): episode-limit curriculum
MarathonHopper-v4: &marathon
  n_timesteps: 10000000.0  # choose the budget of your study
  policy: 'MlpPolicy'
  n_envs: 8
  n_steps: 2500  # 8 x 2500 = 20 000 steps per update = N x L of every state of the schedule (docs/marathon.rst)
  batch_size: 128
  gamma: 0.99
  gae_lambda: 0.95
  target_kl: 0.01
  learning_rate: 0.001
  n_critic_updates: 20
  cg_max_steps: 25
  normalize: "dict(norm_obs=True, norm_reward=False)"
  callback:
    - sb3_safe.callbacks.DynamicLimitCurriculum
    # 20 checkpoints evenly over the run, into the run's folder logs/<algo>/<env>_<n>/: `sb3-safe select` picks one
    - sb3_safe.callbacks.EvenCheckpointCallback

MarathonHopper-v5:
  <<: *marathon

MarathonWalker2d-v4:
  <<: *marathon

MarathonWalker2d-v5:
  <<: *marathon

MarathonHalfCheetah-v4:
  <<: *marathon

MarathonHalfCheetah-v5:
  <<: *marathon

MarathonAnt-v4:
  <<: *marathon

MarathonAnt-v5:
  <<: *marathon

MarathonHumanoid-v4:
  <<: *marathon

MarathonHumanoid-v5:
  <<: *marathon
