description: >-
  PPOLag's multiplier step size on the tuned SafeBallCircle-v1 loop, at the fsrl suite's budget and limit (0.8M env
  steps, cost limit 10), on tuning seeds the reports never use (100, 101). The fsrl benchmark of the tuned entry
  (multiplier lr 0.128, Adam, chosen by a one-seed 300k-step search) showed its cost weight swinging between about
  0.3 and 2.6 over the last 200k steps and the training cost per rollout with a spread of 6-12 about the limit;
  TRPOLag's entry (lr 0.035) held its weight within 0.75-0.91. P2BPO-R1's chi (class default: Adam, lr 0.2, the
  paper's rate for 30 000-step iterations, here applied every 4 000 steps) was driven to 0 near the end of a run and
  every seed ended above the limit. This compares the step sizes on the PPO loop for both. After the first four
  PPOLag runs (lr 0.035: the training cost above the limit for 96 % of the last 200k steps of seed 101, the
  weight too slow to follow; lr 0.128: the weight swinging 0.2-2.4) a third rule was added: plain gradient ascent
  (SGD, lr 0.02: a step of 0.02 per unit of J_c - d, no momentum).
envs: [SafeBallCircle-v1]
seeds: [100, 101]
n_timesteps: 800000
eval_episodes: 20
source: zoo
cost_limit: 10.0
configs:
  - {label: PPOLag-lr0.128, algo: ppo_lag, hyperparams: {multiplier_lr: 0.128}}
  - {label: PPOLag-lr0.035, algo: ppo_lag, hyperparams: {multiplier_lr: 0.035}}
  - {label: PPOLag-SGD0.02, algo: ppo_lag, hyperparams: {multiplier_optimizer: SGD, multiplier_lr: 0.02}}
  - {label: P2BPO-R1-lr0.2, algo: p2bpo}  # the packaged entry: chi lr at the class default 0.2
  - {label: P2BPO-R1-lr0.035, algo: p2bpo, hyperparams: {multiplier_lr: 0.035}}
