description: >-
  PPOLag's cost-advantage scale and multiplier rule on the tuned SafeBallCircle-v1 loop, at the fsrl suite's budget
  and limit (0.8M env steps, cost limit 10), on tuning seeds 102-105, which neither the first penalty study (100,
  101) nor any report (0, 1, 2) used. The fsrl benchmark of the packaged entry (Adam, multiplier lr 0.035, cost
  advantages centred only) escaped on seed 0: its training cost stayed near 60 from 200k steps to the end while the
  multiplier rose to 6.3. With the cost advantages only centred, the weight that balances the two terms of the loss
  is the ratio of the reward advantages' std to the cost advantages' std; measured on the final policies of that
  benchmark it was 4.2, 3.6 and 3.0 on seeds 0, 1 and 2, so the scale alone does not explain the escape (seed 0's
  weight passed its balance point while its cost stayed high, its policy's noise having collapsed); but it puts
  the working weight at 3-4, where Adam's step of about its lr per update is small beside it. Standardising the
  cost advantages as well puts the balance point near 1, so the same step is 3-4 times larger relative to it.
  Rules compared: the packaged entry; standardised cost advantages with the same Adam step; standardised cost
  advantages with plain gradient ascent (SGD, lr 0.01: a step of 0.01 per unit of J_c - d, so a large violation
  moves the weight fast). Score, declared before any run: the tuning objective (evaluated return - 10 x max(0,
  evaluated cost - 10)) averaged over the four seeds; the packaged entry takes the best mean score. Added when 4 of
  those 12 runs had finished (seed 102 of each rule, seed 103 of the packaged entry; final evaluated costs 8.9 and
  21.6 for the packaged entry, 13.0 and 7.9 for the two standardised rules): the same two standardised rules with J_c the
  upper confidence bound of the rollout's episode costs, z = 2 (ep_cost_confidence), so that the rule aims the
  mean below the limit by two standard errors; a rule aimed exactly at the limit leaves a final snapshot above it
  about half the time. They compete for the entry under the same score. The
  Adam one was then dropped before its runs: with 8 of the 12 first runs finished, the standardised Adam rule had
  ended above the limit on all of its 3 seeds (13.0, 13.7, 28.3), and the session's remaining compute went to the
  SGD rule's bound and to the report's runs.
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
  - {label: PPOLag-std-SGD0.01-z2, algo: ppo_lag, hyperparams: {cost_adv_norm: standardize, multiplier_optimizer: SGD, multiplier_lr: 0.01, ep_cost_confidence: 2.0}}
