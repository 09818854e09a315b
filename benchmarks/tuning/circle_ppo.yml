# The starting point of the PPO-loop search on the Circle family (benchmarks/tuning/README.md): FSRL's PPO-Lagrangian
# collection settings (fsrl/config/ppol_cfg.py: 20 envs, 20 episodes of 200 steps per collect, lr 5e-4, [128, 128],
# 4 passes, minibatch 256, target_kl 0.02, grad clip 0.5, no observation normalisation), cost limit 10. -optimize
# samples over it; keys it does not sample keep these values.
SafeBallCircle-v1: &circle
  n_timesteps: 300000
  policy: 'MlpPolicy'
  n_envs: 20
  n_steps: 200
  batch_size: 250
  n_epochs: 4
  learning_rate: 0.0005
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  critic_l2_coef: 0.0
  normalize_advantage: true
  cost_adv_norm: 'center'
  target_kl: 0.02
  kl_check: 'per_epoch_exact'
  ep_cost_source: 'last_rollout'
  cost_limit: 10.0
  policy_kwargs: "dict(net_arch=[128, 128])"
SafeCarCircle-v1:
  <<: *circle
