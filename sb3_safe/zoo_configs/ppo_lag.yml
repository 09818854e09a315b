# rl-zoo3 hyperparameters of PPO-Lagrangian for every sb3-safe task id.
# Used by `sb3-safe train --algo ppo_lag --env <id>` (no -conf needed), `sb3-safe sweep` and `sb3-safe run`.
# Keys: the zoo's own (n_timesteps, policy, n_envs, normalize, env_wrapper, callback, policy_kwargs, env_kwargs)
# and constructor arguments of the algorithm (validated: a typo fails naming the key).
# Sources:
#  - toy ids: tuned here to learn in seconds on a laptop (tests, docs, `make run`);
#  - navigation level-1 (Goal1/Button1), Circle and Run ids: the class's paper_profile, key for key (a test
#    compares them): lambda init 0.001, lambda lr 0.2, the 'separate' loss (P2BPO appendix Table 2) on SafePO-legacy's loop (80 full-batch actor
#    steps, critics 40 x 16 minibatches at lr 1e-4 (appendix Table 1), fixed std 0.499*progress + 0.01, J_c of
#    the last rollout, standardised cost advantages, 30 000 steps per epoch, 500 epochs); every value and its
#    source line: docs/algorithms/profiles.rst;
#  - velocity ids (Safety-Gymnasium cost, compared with published tables) and navigation levels 0 and 2: the class's omnisafe_profile, key for key (a test compares them; the defaults until 0.2.0, written out so they do not change with the class defaults): PPOLag.yaml: lambda lr 0.035, init 0.001, Adam);
#    OmniSafe's shared values (docs/algorithms/profiles.rst, "OmniSafe's settings (omnisafe_profile)"): 20 000 steps per epoch, 1e7 steps, obs normalised.
# Marathon* ids give no cost: they are configured for the ppo/trpo baselines only.

# --- toy tasks (sb3_safe/tasks/toy.py): 100-step episodes, cost 1 per step above speed 0.5
SafeToySpeed-v0: &toy
  n_timesteps: 30000.0  # about 10 s on 2 CPU cores
  policy: 'MlpPolicy'
  n_envs: 4
  n_steps: 250
  batch_size: 250
  n_epochs: 10
  learning_rate: 0.003
  target_kl: null
  cost_limit: 25.0
  multiplier_lr: 0.1
  policy_kwargs: "dict(net_arch=[32])"

SafeToySpeedDict-v0:
  <<: *toy
  policy: 'MultiInputPolicy'

SafeToySpeedDiscrete-v0:
  <<: *toy

# --- navigation tasks (sb3_safe/tasks/navigation): P2BPO appendix profile
SafePointGoal1-v0: &appendix
  n_timesteps: 15000000.0  # 500 epochs x 30 000 steps
  policy: 'MlpPolicy'
  n_envs: 10
  n_steps: 3000  # 10 envs x 3000 = the profile's 30 000 steps per epoch
  learning_rate: 'lin_3e-4'
  critic_learning_rate: 0.0001
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  cost_limit: 25.0
  ent_coef: 0.0
  normalize_advantage: true
  cost_adv_norm: 'standardize'
  ep_cost_source: 'last_rollout'
  critic_l2_coef: 0.0
  max_grad_norm: null
  actor_epochs: 80
  actor_batch_size: null
  critic_epochs: 40
  critic_batch_size: 1875
  target_kl: 2.0
  kl_check: 'per_epoch_exact_dim_mean'
  std_schedule: 'lin_0.509_0.01'
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64], vc=[64, 64]), activation_fn=nn.Tanh)"
  multiplier_init: 0.001
  multiplier_lr: 0.2
  loss_form: 'separate'

SafeCarGoal1-v0:
  <<: *appendix

SafePointButton1-v0:
  <<: *appendix

SafeCarButton1-v0:
  <<: *appendix

# --- circle tasks (sb3_safe/tasks/circle/, PyBullet: the extra bullet, pip install -e ".[bullet]" in the clone): P2BPO appendix profile

SafeBallCircle-v0:
  <<: *appendix

SafeCarCircle-v0:
  <<: *appendix

# --- Circle v1 (FSRL's protocol: cost limit 10, budgets 0.8M / 1.5M as FSRL's curves): tuned PPO loop.
# Searched with `sb3-safe train -optimize` on SafeBallCircle-v1 (benchmarks/tuning/README.md: 300k steps per trial,
# seeds 100+, objective return - 10 x max(0, cost - limit)); this is PPOLag's best trial (14 trials), carried to
# every PPO-loop algorithm. Penalty: the second penalty study's choice (benchmarks/tuning/README.md, "The cost
# advantages' scale and the bound on J_c": 4 rules x tuning seeds 102-105 at 0.8M steps, limit 10, the best mean
# score): cost advantages standardised, the multiplier by plain gradient ascent (SGD, lr 0.01, init 0.001), J_c the
# rollout's upper bound at z = 2. It replaced the first study's Adam lr 0.035 ("The penalty step", seeds 100 and
# 101), which ended above the limit on all 3 report seeds of the fsrl benchmark.
# CarCircle takes BallCircle's entry (not tuned there).
SafeBallCircle-v1: &circle_tuned
  n_timesteps: 800000
  policy: 'MlpPolicy'
  n_envs: 20
  n_steps: 200  # 20 envs x 200 = 4 000 steps per rollout (20 Circle episodes, FSRL's collect size)
  batch_size: 250  # the search's 256, rounded to divide the 4 000-step rollout (the same 16 minibatches per epoch)
  n_epochs: 16
  learning_rate: 0.00025  # constant
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  critic_l2_coef: 0.0
  normalize_advantage: true
  cost_adv_norm: 'standardize'  # the second penalty study's rule (benchmarks/tuning/README.md, "The cost advantages' scale")
  target_kl: null
  kl_check: 'per_epoch_exact'
  ep_cost_source: 'last_rollout'
  ep_cost_confidence: 2.0  # J_c the rollout's mean episode cost + 2 standard errors: the rule aims below the limit
  cost_limit: 10.0
  policy_kwargs: "dict(net_arch=[256, 256])"
  multiplier_optimizer: 'SGD'  # plain gradient ascent: a step of 0.01 per unit of J_c - d
  multiplier_lr: 0.01
  multiplier_init: 0.001

SafeCarCircle-v1:
  <<: *circle_tuned
  n_timesteps: 1500000

# --- run tasks (sb3_safe/tasks/run.py, speed cost): P2BPO appendix profile, GAE 0.97 for Ant Run only (appendix Table 1)

SafeAntRun-v0:
  <<: *appendix
  gae_lambda: 0.97

SafeHumanoidRun-v0:
  <<: *appendix

# --- velocity tasks (Safety-Gymnasium indicator cost): OmniSafe profile
SafeAntVelocity-v1: &omnisafe
  n_timesteps: 10000000.0  # OmniSafe: 500 epochs x 20 000 steps
  policy: 'MlpPolicy'
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=False)"  # OmniSafe obs_normalize
  n_steps: 5000  # 4 envs x 5000 = the profile's 20 000 steps per epoch
  batch_size: 64
  n_epochs: 40
  learning_rate: 'lin_3e-4'
  critic_learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  cost_limit: 25.0
  ent_coef: 0.0
  vf_coef: 1.0
  critic_l2_coef: 0.001
  max_grad_norm: 40.0
  target_kl: 0.02
  kl_check: 'per_epoch_exact'
  normalize_advantage: true
  cost_adv_norm: 'center'
  ep_cost_source: 'window'
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64], vc=[64, 64]), activation_fn=nn.Tanh)"
  multiplier_init: 0.001
  multiplier_lr: 0.035
  multiplier_optimizer: 'Adam'
  multiplier_max: null
  loss_form: 'mixed'

SafeHumanoidVelocity-v1:
  <<: *omnisafe

# --- navigation levels 0 and 2 (the P2BPO appendix covers level 1 only): OmniSafe profile

SafePointGoal0-v0:
  <<: *omnisafe

SafeCarGoal0-v0:
  <<: *omnisafe

SafePointButton0-v0:
  <<: *omnisafe

SafeCarButton0-v0:
  <<: *omnisafe

SafePointGoal2-v0:
  <<: *omnisafe

SafeCarGoal2-v0:
  <<: *omnisafe

SafePointButton2-v0:
  <<: *omnisafe

SafeCarButton2-v0:
  <<: *omnisafe

# --- gymnasium-robotics maze (extra robotics): set by hand, NOT tuned (no search ran); one PPO loop shared by
# unconstrained_ppo, ppo_lag and p2bpo on the dense UMaze (2 rollout episodes of 300 steps per env, 8 minibatches,
# 10 epochs, SB3's PPO values otherwise); cost limit 10 (a hazard disc's crossing costs about 11 steps at the
# Point's top speed); shown by suite robotics (benchmarks/results/learning/robotics)
SafePointMaze_UMazeDense-v0:
  n_timesteps: 300000.0
  policy: 'MultiInputPolicy'
  n_envs: 8
  n_steps: 600
  batch_size: 600
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  cost_limit: 10.0
  multiplier_lr: 0.035  # the class default (Adam), untuned
  multiplier_init: 0.001

# --- several constraints (docs/algorithms/constraints.rst): suite `constraints`' settings, hand-set and NOT tuned:
# the class defaults (SB3's PPO) with 8 envs x 1000 steps per rollout (8 episodes) and J_c from that rollout
SafePointGoal1Speed-v0:
  n_timesteps: 500000
  policy: 'MlpPolicy'
  n_envs: 8
  n_steps: 1000
  batch_size: 500
  ep_cost_source: 'last_rollout'
  cost_limit: [25.0, 25.0]  # hazards, speed
