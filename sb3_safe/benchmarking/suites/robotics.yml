description: >-
  Cost tasks on gymnasium-robotics (docs/tasks/robotics.rst): SafePointMaze_UMazeDense-v0, whose every episode's
  shortest path crosses a hazard disc on the inner wall's tip while a safe path round it exists. Unconstrained
  PPO (UnconstrainedPPO, the same loop as the safe ones) and SB3's SAC with a HerReplayBuffer against PPOLag,
  P2BPO and SACLag with the same HerReplayBuffer, MultiInputPolicy, cost limit 10 per 300-step episode; the table adds the success rate (info["is_success"]
  at the episode's end: the ball within 0.45 m of the goal). The entries are the packaged zoo ones, set by hand
  and untuned (zoo_configs/<algo>.yml). SAC and SACLag run 100 000 steps, the PPO loop 300 000.
envs: [SafePointMaze_UMazeDense-v0]
seeds: 3
n_timesteps: 300000
eval_episodes: 20
reference: PPO
source: zoo
cost_limit: 10.0
configs:
  - {label: PPO, algo: unconstrained_ppo}
  - {label: SAC-HER, algo: sac, n_timesteps: 100000}
  - {label: PPOLag, algo: ppo_lag}
  - {label: P2BPO, algo: p2bpo}
  - {label: SACLag-HER, algo: sac_lag, n_timesteps: 100000}
