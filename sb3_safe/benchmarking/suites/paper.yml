description: >-
  The P2BPO paper's comparison (Dey, Dasgupta & Dey, AAAI 2024, appendix Tables 1-2): P2BPO in both readings
  (R1, the default, and R2, chi outside the softplus) against its baselines (PPO-Lag, CPPO-PID, IPO, P3O, CPO,
  PCPO, FOCOPS), every algorithm with its
  paper_profile (the appendix's values on SafePO-legacy's loop; the packaged zoo entries of these tasks are that
  profile key for key), cost limit 25, on the paper's four task families; PPO is the unconstrained reference on
  the same loop (UnconstrainedPPO).
envs: [SafeBallCircle-v1, SafeCarCircle-v1, SafeAntRun-v0, SafePointGoal1-v0, SafePointButton1-v0, SafeCarGoal1-v0, SafeCarButton1-v0]
seeds: 3
n_timesteps: 15000000  # the paper: 500 epochs x 30 000 steps
eval_episodes: 10
reference: PPO
source: paper  # the packaged paper config set (zoo_configs/paper/)
configs:
  - {label: PPO, algo: unconstrained_ppo}
  - {label: PPOLag, algo: ppo_lag}
  - {label: CPPOPID, algo: cppo_pid}
  - {label: IPO, algo: ipo}
  - {label: P3O, algo: p3o}
  - {label: P2BPO-R1, algo: p2bpo}
  - {label: P2BPO-R2, algo: p2bpo, hyperparams: {barrier_form: chi_outside}}
  - {label: CPO, algo: cpo}
  - {label: PCPO, algo: pcpo}
  - {label: FOCOPS, algo: focops}
