description: >-
  The off-policy Lagrangians in FSRL's protocol at FSRL's first checkpoint (docs/algorithms/off_policy.rst):
  SACLag and TD3Lag on SafeBallCircle-v1 and SafeCarCircle-v1 (Bullet-Safety-Gym 1.4.0's SafetyBallCircle-v0 and
  SafetyCarCircle-v0, step for step), cost limit 10, 300 000 env steps, FSRL's SACL and DDPGL settings
  (zoo_configs/sac_lag.yml, td3_lag.yml: 2 envs, 2 episodes per collect, 0.2 gradient steps per env step, batch
  256, [128, 128], its PID Lagrangian). FSRL has no TD3-Lagrangian: TD3Lag (DDPGL's settings on TD3's loop) is put
  beside FSRL's DDPGL. FSRL plots the training episodes' return and cost; the table gives those (the last 100
  training episodes) beside our stochastic evaluation, and FSRL's figure with its source.
envs: [SafeBallCircle-v1, SafeCarCircle-v1]
seeds: 3
n_timesteps: 300000
eval_episodes: 20
reference: null
source: zoo
hyperparams: {cost_limit: 10.0}
peers:
  name: FSRL
  what: >-
    the training-episode return at 300k env steps, read off FSRL's published learning curves (approximate);
    TD3Lag's figure is FSRL's DDPGL (FSRL has no TD3-Lagrangian)
  figures:
    SafeBallCircle-v1:
      source: >-
        liuzuxin/FSRL, docs/_static/images/bullet/SafetyBallCircle-v0-reward.png and -cost.png (bullet-safety-gym
        1.4.0), SACL and DDPGL read at 300k env steps, cost limit 10; settings fsrl/config/sacl_cfg.py and
        ddpgl_cfg.py
      values: {SACLag: 640, TD3Lag: 720}
    SafeCarCircle-v1:
      source: >-
        liuzuxin/FSRL, docs/_static/images/bullet/SafetyCarCircle-v0-reward.png and -cost.png (bullet-safety-gym
        1.4.0), SACL and DDPGL read at 300k env steps, cost limit 10; settings fsrl/config/sacl_cfg.py and
        ddpgl_cfg.py
      values: {SACLag: 330, TD3Lag: 340}
configs:
  - {label: SACLag, algo: sac_lag}
  - {label: TD3Lag, algo: td3_lag}
