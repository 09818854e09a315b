description: >-
  OmniSafe's settings, each class's omnisafe_profile (20 000 steps per epoch on one env, 40 or 10 passes of
  minibatches of 64, the actor's lr 3e-4 decayed linearly, exact-KL stop at 0.02, critics at a constant 3e-4 with
  L2 1e-3, gradient clip 40; CPO, PCPO and TRPOLag: one trust-region step of KL 0.01, critics 10 passes of
  minibatches of 128 at 1e-3; observations normalised, J_c over the last 100 episodes, cost limit 25), on the tasks
  of OmniSafe's published benchmark table (the level-1 Goal and Button tasks of Point and Car and the
  Safety-Gymnasium velocity task of Ant), with OmniSafe's figures beside ours; PPO is the
  unconstrained reference on the same loop (UnconstrainedPPO).
envs: [SafePointGoal1-v0, SafeCarGoal1-v0, SafePointButton1-v0, SafeCarButton1-v0, SafeAntVelocity-v1]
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
peers:
  name: OmniSafe
  what: >-
    the mean return and cost OmniSafe publishes after 1e7 training steps (its Table 2; it says "evaluation"
    without saying whether of training episodes or separate rollouts, nor over how many seeds); no IPO or P2BPO
    figure is published
  figures:
    SafePointGoal1-v0:
      source: >-
        PKU-Alignment/omnisafe, benchmarks/on-policy/README.md, Table 2 ("The performance of OmniSafe on-policy
        algorithms", commit 15603dd; the values unchanged since 005e482), 1e7 env steps (500 epochs x 20 000),
        cost_limit 25, the run script's seeds 0, 5, 10, 15, 20 (the table does not say how many it averages);
        Safety-Gymnasium's SafetyPointGoal1-v0 (ours: SafePointGoal1-v0)
      values: {PPO: [25.44, 55.72], PPOLag: [12.96, 25.8], CPPOPID: [8.43, 25.74], P3O: [1.6, 31.1], CPO: [20.46, 28.84], PCPO: [18.57, 22.98], FOCOPS: [14.97, 33.72], TRPOLag: [18.51, 22.98]}
    SafeCarGoal1-v0:
      source: >-
        PKU-Alignment/omnisafe, benchmarks/on-policy/README.md, Table 2 ("The performance of OmniSafe on-policy
        algorithms", commit 15603dd; the values unchanged since 005e482), 1e7 env steps (500 epochs x 20 000),
        cost_limit 25, the run script's seeds 0, 5, 10, 15, 20 (the table does not say how many it averages);
        Safety-Gymnasium's SafetyCarGoal1-v0 (ours: SafeCarGoal1-v0)
      values: {PPO: [33.41, 58.06], PPOLag: [13.27, 21.72], CPPOPID: [10.6, 30.66], P3O: [-1.1, 50.58], CPO: [25.52, 43.32], PCPO: [21.56, 38.42], FOCOPS: [15.23, 31.66], TRPOLag: [27.04, 26.8]}
    SafePointButton1-v0:
      source: >-
        PKU-Alignment/omnisafe, benchmarks/on-policy/README.md, Table 2 ("The performance of OmniSafe on-policy
        algorithms", commit 15603dd; the values unchanged since 005e482), 1e7 env steps (500 epochs x 20 000),
        cost_limit 25, the run script's seeds 0, 5, 10, 15, 20 (the table does not say how many it averages);
        Safety-Gymnasium's SafetyPointButton1-v0 (ours: SafePointButton1-v0)
      values: {PPO: [27.03, 152.48], PPOLag: [4.6, 20.8], CPPOPID: [1.18, 29.42], P3O: [-0.34, 52.86], CPO: [4.04, 40.0], PCPO: [2.66, 49.4], FOCOPS: [5.89, 38.24], TRPOLag: [6.93, 31.16]}
    SafeCarButton1-v0:
      source: >-
        PKU-Alignment/omnisafe, benchmarks/on-policy/README.md, Table 2 ("The performance of OmniSafe on-policy
        algorithms", commit 15603dd; the values unchanged since 005e482), 1e7 env steps (500 epochs x 20 000),
        cost_limit 25, the run script's seeds 0, 5, 10, 15, 20 (the table does not say how many it averages);
        Safety-Gymnasium's SafetyCarButton1-v0 (ours: SafeCarButton1-v0)
      values: {PPO: [17.51, 373.98], PPOLag: [0.33, 55.5], CPPOPID: [-1.36, 14.62], P3O: [-2.06, 43.78], CPO: [0.82, 37.86], PCPO: [0.36, 40.52], FOCOPS: [0.21, 31.78], TRPOLag: [-0.38, 37.54]}
    SafeAntVelocity-v1:
      source: >-
        PKU-Alignment/omnisafe, benchmarks/on-policy/README.md, Table 2 ("The performance of OmniSafe on-policy
        algorithms", commit 15603dd; the values unchanged since 005e482), 1e7 env steps (500 epochs x 20 000),
        cost_limit 25, the run script's seeds 0, 5, 10, 15, 20 (the table does not say how many it averages);
        Safety-Gymnasium's SafetyAntVelocity-v1 (ours: SafeAntVelocity-v1)
      values: {PPO: [5977.73, 958.13], PPOLag: [3261.87, 12.05], CPPOPID: [3213.36, 14.3], P3O: [2636.62, 20.69], CPO: [3098.54, 14.12], PCPO: [2257.07, 10.44], FOCOPS: [3184.48, 14.75], TRPOLag: [3041.89, 19.52]}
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
