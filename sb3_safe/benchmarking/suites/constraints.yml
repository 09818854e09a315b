description: >-
  Several constraints at once (docs/algorithms/constraints.rst): SafePointGoal1Speed-v0, SafePointGoal1-v0 with a
  second cost, 1 per step above 0.5 m/s (docs/tasks/navigation.rst, "Two constraints: hazards and speed"); limits
  25 on each episode cost (1000-step episodes). Unconstrained PPO (UnconstrainedPPO, the same loop, which learns
  both cost heads and ignores them) against PPOLag and P2BPO (one multiplier / barrier per constraint) and
  TRPOLag (the trust-region method: one multiplier per constraint). The class defaults (SB3's PPO and
  sb3-contrib's TRPO) with 8 envs x 1000 steps per rollout (8 episodes) and J_c from that rollout's episodes;
  hand-set, NOT tuned. The table has one section per constraint.
envs: [SafePointGoal1Speed-v0]
seeds: 3
n_timesteps: 500000
eval_episodes: 10
reference: PPO
source: defaults
defaults: {policy: MlpPolicy, n_envs: 8, n_steps: 1000, batch_size: 500}
hyperparams: {cost_limit: [25.0, 25.0], ep_cost_source: last_rollout}
configs:
  - {label: PPO, algo: unconstrained_ppo}
  - {label: PPOLag, algo: ppo_lag}
  - {label: P2BPO, algo: p2bpo}
  - {label: TRPOLag, algo: trpo_lag}
