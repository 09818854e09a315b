description: >-
  OmniSafe's settings, each class's omnisafe_profile (20 000 steps per epoch on one env, 40 or 10 passes of
  minibatches of 64, the actor's lr 3e-4 decayed linearly, exact-KL stop at 0.02, critics at a constant 3e-4 with
  L2 1e-3, gradient clip 40; CPO, PCPO and TRPOLag: one trust-region step of KL 0.01, critics 10 passes of
  minibatches of 128 at 1e-3; observations normalised, J_c over the last 100 episodes, cost limit 25), on the tasks
  of OmniSafe's published benchmark table, SafePointGoal1 and the Safety-Gymnasium velocity task of Ant; PPO is the
  unconstrained reference on the same loop (UnconstrainedPPO).
envs: [SafePointGoal1-v0, SafeAntVelocity-v1]
seeds: 3
n_timesteps: 10000000  # OmniSafe: 500 epochs x 20 000 steps
eval_episodes: 10
reference: PPO
source: defaults
profile: omnisafe  # X.omnisafe_profile of every class (the class defaults until 0.2.0)
defaults:
  policy: 'MlpPolicy'
  n_envs: 1
  normalize: "dict(norm_obs=True, norm_reward=False)"
configs:
  - {label: PPO, algo: unconstrained_ppo}
  - {label: PPOLag, algo: ppo_lag}
  - {label: CPPOPID, algo: cppo_pid}
  - {label: IPO, algo: ipo}
  - {label: P3O, algo: p3o}
  - {label: P2BPO, algo: p2bpo}
  - {label: CPO, algo: cpo}
  - {label: PCPO, algo: pcpo}
  - {label: FOCOPS, algo: focops}
  - {label: TRPOLag, algo: trpo_lag}
