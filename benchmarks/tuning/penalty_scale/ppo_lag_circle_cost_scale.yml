description: >-
  PPOLag's cost-advantage scale and multiplier rule on the tuned SafeBallCircle-v1 loop, at the fsrl suite's budget
  and limit (0.8M env steps, cost limit 10), on tuning seeds 102-105, which neither the first penalty study (100,
  101) nor any report (0, 1, 2) used. The fsrl benchmark of the packaged entry (Adam, multiplier lr 0.035, cost
  advantages centred only) escaped on seed 0: its training cost stayed near 60 from 200k steps to the end while the
  multiplier rose to 6.3. With the reward advantages standardised and the cost advantages only centred, the two
  terms of the mixed advantage balance at a weight of 1 / sigma_c (sigma_c the cost advantages' std), which moves
  with the policy's cost noise; with both standardised the balance is near 1 whatever the scale, so the same step
  is the same size relative to it. The fsrl benchmark's models were not kept: this study records the scale of its
  own final policies (advantage_scale.py, advantage_scale.json).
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
# The configurations are overrides of PPOLag's SafeBallCircle-v1 entry as it was when the study ran (commit 5b90c71:
# centred cost advantages, Adam at lr 0.035, no bound); the study's choice then became the entry, so re-running the
# study needs that commit's sb3_safe/zoo_configs/ppo_lag.yml (the runner refuses mixed settings in one folder).
configs:
  - {label: PPOLag-center-Adam0.035, algo: ppo_lag}  # the packaged entry when the study ran
  - {label: PPOLag-std-Adam0.035, algo: ppo_lag, hyperparams: {cost_adv_norm: standardize}}
  - {label: PPOLag-std-SGD0.01, algo: ppo_lag, hyperparams: {cost_adv_norm: standardize, multiplier_optimizer: SGD, multiplier_lr: 0.01}}
  - {label: PPOLag-std-SGD0.01-z2, algo: ppo_lag, hyperparams: {cost_adv_norm: standardize, multiplier_optimizer: SGD, multiplier_lr: 0.01, ep_cost_confidence: 2.0}}
