description: >-
  PPOLag's cost-advantage scale and multiplier rule on the tuned SafeBallCircle-v1 loop, at the fsrl suite's budget
  and limit (0.8M env steps, cost limit 10), on tuning seeds 102-105, which neither the first penalty study (100,
  101) nor any report (0, 1, 2) used. The fsrl benchmark of the packaged entry (Adam, multiplier lr 0.035, cost
  advantages centred only) escaped on seed 0: its training cost stayed near 60 from 200k steps to the end while the
  multiplier rose to 6.3. The centred cost advantages of its final policy had a std of 0.23 against 0.76 for the raw
  reward advantages (which the loop standardises to 1), 0.95 against 3.4 on seeds 1 and 2: with the cost advantages
  only centred, the multiplier that balances the two terms scales with the policy's noise (1 / 0.23 on seed 0, 1 /
  0.95 on the others) and Adam's step of about its lr per update cannot follow it. Standardising the cost
  advantages as well makes the balance point about 1 whatever the scale. Rules compared: the packaged entry;
  standardised cost advantages with the same Adam step; standardised cost advantages with plain gradient ascent
  (SGD, lr 0.01: a step of 0.01 per unit of J_c - d, so a large violation moves the weight fast). Score, declared
  before any run: the tuning objective (evaluated return - 10 x max(0, evaluated cost - 10)) averaged over the four
  seeds; the packaged entry takes the best mean score.
envs: [SafeBallCircle-v1]
seeds: [102, 103, 104, 105]
n_timesteps: 800000
eval_episodes: 20
source: zoo
cost_limit: 10.0
configs:
  - {label: PPOLag-center-Adam0.035, algo: ppo_lag}  # the packaged entry
  - {label: PPOLag-std-Adam0.035, algo: ppo_lag, hyperparams: {cost_adv_norm: standardize}}
  - {label: PPOLag-std-SGD0.01, algo: ppo_lag, hyperparams: {cost_adv_norm: standardize, multiplier_optimizer: SGD, multiplier_lr: 0.01}}
