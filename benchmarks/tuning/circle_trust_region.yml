# The starting point of the trust-region search on the Circle family (benchmarks/tuning/README.md): FSRL's collection
# settings (20 envs, 20 episodes of 200 steps per collect, [128, 128], critic lr 5e-4, 20 critic passes; FSRL's TRPOL
# fsrl/config/trpol_cfg.py), one trust-region step per rollout (FSRL repeats its step 4 times per collect at KL 0.001;
# here the KL bound is sampled), cost limit 10.
SafeBallCircle-v1: &circle
  n_timesteps: 300000
  policy: 'MlpPolicy'
  n_envs: 20
  n_steps: 200
  batch_size: 250
  n_critic_updates: 20
  learning_rate: 0.0005
  gamma: 0.99
  gae_lambda: 0.95
  target_kl: 0.01
  max_grad_norm: 0.5
  normalize_advantage: true
  cost_adv_norm: 'center'
  ep_cost_source: 'last_rollout'
  cost_limit: 10.0
  policy_kwargs: "dict(net_arch=[128, 128])"
SafeCarCircle-v1:
  <<: *circle
