# The P2BPO paper's setting of trpo_lag on the paper's tasks (Dey, Dasgupta & Dey, AAAI 2024, appendix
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
  learning_rate: 0.0001  # the critics' rate (appendix Table 1)
  n_critic_updates: 40
  batch_size: 1875
  gamma: 0.99
  gae_lambda: 0.95
  cost_limit: 25.0
  normalize_advantage: true
  cost_adv_norm: 'standardize'
  ep_cost_source: 'last_rollout'
  critic_l2_coef: 0.0
  max_grad_norm: null
  target_kl: 0.01
  kl_dims: 'mean'
  cg_max_steps: 10
  cg_damping: 0.1
  fisher_sub_sampling: 4
  line_search_kl_factor: 1.5
  line_search_shrinking_factor: 0.8
  std_schedule: 'lin_0.509_0.01'
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64], vc=[64, 64]), activation_fn=nn.Tanh)"
  line_search_max_iter: 15
  multiplier_init: 0.001
  multiplier_lr: 0.035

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
