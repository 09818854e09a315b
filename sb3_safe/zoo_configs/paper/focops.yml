# The P2BPO paper's setting of focops on the paper's tasks (Dey, Dasgupta & Dey, AAAI 2024, appendix
# Tables 1-2): the class's paper_profile, key for key (a test compares them), on SafePO-legacy's loop;
# every value and its source: docs/algorithms/profiles.rst. Selected with `sb3-safe train --config-set paper`,
# the grid key `config_set: paper`, and by the benchmark suite `paper` (source: paper). The default config set
# (../<algo>.yml) holds the tuned entries of these tasks.

# --- navigation tasks (sb3_safe/tasks/navigation): P2BPO appendix profile
SafePointGoal1-v0: &appendix
  n_timesteps: 15000000.0  # 500 epochs x 30 000 steps
  policy: 'MlpPolicy'
  n_envs: 10
  n_steps: 3000  # 10 envs x 3000 = the profile's 30 000 steps per epoch
  normalize: "dict(norm_obs=True, norm_reward=False)"  # SafePO-legacy's focops.py normalises observations
  learning_rate: 'lin_3e-4'
  critic_learning_rate: 0.0001
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  cost_limit: 25.0
  ent_coef: 0.01
  normalize_advantage: true
  cost_adv_norm: 'standardize'
  ep_cost_source: 'last_rollout'
  critic_l2_coef: 0.0
  max_grad_norm: 0.5
  actor_epochs: 80
  actor_batch_size: null
  critic_epochs: 40
  critic_batch_size: 1875
  target_kl: 0.02
  kl_check: 'per_epoch_exact_dim_mean'
  kl_direction: 'reverse'
  std_schedule: 'lin_0.509_0.01'
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64], vc=[64, 64]), activation_fn=nn.Tanh)"
  multiplier_init: 0.001
  multiplier_lr: 0.2
  multiplier_optimizer: 'SGD'
  multiplier_max: 2.0
  temperature: 1.5
  eta: 0.02
  normalize_loss: false
  ep_cost_discounted: true  # nu's J_c: the discounted episode cost (SafePO-legacy's use_discount_cost_update_lag)

SafeCarGoal1-v0:
  <<: *appendix

SafePointButton1-v0:
  <<: *appendix

SafeCarButton1-v0:
  <<: *appendix

# --- circle tasks (sb3_safe/tasks/circle, PyBullet: pip install 'sb3-safe[bullet]'): P2BPO appendix profile

SafeBallCircle-v0:
  <<: *appendix

SafeCarCircle-v0:
  <<: *appendix

SafeBallCircle-v1:
  <<: *appendix

SafeCarCircle-v1:
  <<: *appendix

# --- run tasks (sb3_safe/tasks/run.py, speed cost): P2BPO appendix profile, GAE 0.97 for Ant Run only (appendix Table 1)

SafeAntRun-v0:
  <<: *appendix
  gae_lambda: 0.97

SafeHumanoidRun-v0:
  <<: *appendix
