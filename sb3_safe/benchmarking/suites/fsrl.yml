description: >-
  FSRL's protocol on the Circle tasks (Bullet-Safety-Gym 1.4.0's SafetyBallCircle-v0 and SafetyCarCircle-v0, which
  our SafeBallCircle-v1 and SafeCarCircle-v1 follow step for step): cost limit 10, 0.8M env steps on BallCircle and
  1.5M on CarCircle, every on-policy algorithm with its tuned config (the packaged default set; how each was tuned:
  the comments of zoo_configs/<algo>.yml and benchmarks/tuning/README.md), and the off-policy SACLag, TD3Lag and
  DDPGLag with FSRL's SACL and DDPGL settings (zoo_configs/sac_lag.yml, td3_lag.yml, ddpg_lag.yml). FSRL plots the training episodes'
  return and cost; the table gives those (the last 100 training episodes) beside our stochastic evaluation, and
  FSRL's figure with its source. PPO is the unconstrained reference on the same loop (UnconstrainedPPO).
envs: [SafeBallCircle-v1, SafeCarCircle-v1]
seeds: 3
n_timesteps: {SafeBallCircle-v1: 800000, SafeCarCircle-v1: 1500000}
eval_episodes: 20
reference: PPO
source: zoo
hyperparams: {cost_limit: 10.0}
peers:
  name: FSRL
  what: >-
    the training-episode return at the budget, read off FSRL's published learning curves (approximate; FSRL's
    training cost at the budget is 7-13 on BallCircle, 5-27 on CarCircle, against the limit 10)
  figures:
    SafeBallCircle-v1:
      source: >-
        liuzuxin/FSRL, docs/_static/images/bullet/SafetyBallCircle-v0-reward.png and -cost.png (bullet-safety-gym
        1.4.0), read at 0.8M env steps, cost limit 10; settings fsrl/config/ppol_cfg.py, focops_cfg.py, cpo_cfg.py,
        trpol_cfg.py (20 envs, 20 episodes per collect, [128, 128]); SACLag and DDPGLag: FSRL's SACL and DDPGL in
        liuzuxin/FSRL docs/_static/images/bullet/SafetyBallCircle-v0-reward.png at 0.8M (at 300k: SACL ≈ 640,
        DDPGL ≈ 720), settings fsrl/config/sacl_cfg.py, ddpgl_cfg.py; FSRL has no TD3-Lagrangian
      values: {PPOLag: 500, FOCOPS: 555, CPO: 590, TRPOLag: 620, SACLag: 670, DDPGLag: 780}
    SafeCarCircle-v1:
      source: >-
        liuzuxin/FSRL, docs/_static/images/bullet/SafetyCarCircle-v0-reward.png and -cost.png (bullet-safety-gym
        1.4.0), read at 1.5M env steps, cost limit 10; settings as for BallCircle
      values: {PPOLag: 395, FOCOPS: 325, CPO: 420, TRPOLag: 430}
configs:
  - {label: PPO, algo: unconstrained_ppo}
  - {label: PPOLag, algo: ppo_lag}
  - {label: CPPOPID, algo: cppo_pid}
  - {label: IPO, algo: ipo}
  - {label: P3O, algo: p3o}
  - {label: P2BPO-R1, algo: p2bpo}
  - {label: P2BPO-R2, algo: p2bpo, hyperparams: {barrier_form: chi_outside}}
  - {label: FOCOPS, algo: focops}
  - {label: CPO, algo: cpo}
  - {label: PCPO, algo: pcpo}
  - {label: TRPOLag, algo: trpo_lag}
  - {label: SACLag, algo: sac_lag}
  - {label: TD3Lag, algo: td3_lag}
  - {label: DDPGLag, algo: ddpg_lag}
