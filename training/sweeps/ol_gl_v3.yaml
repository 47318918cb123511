# The OL/GL emergence study, version three: is the paper's OL > GL rule what efficient learners find?
#
#   oculomotor sweep training/sweeps/ol_gl_v3.yaml --num-cpus 2 --max-concurrent 2 --commit --resume
#   oculomotor study training/sweeps/ol_gl_v3.yaml --out docs/ol_gl_study_v3 --qp
#
# Why a third study. The second (ol_gl_v2.yaml, the 0.3 plant) answered "no", but every one of its 35
# agents sat at the effort of a policy that commands 0.5 in every strand (150-164 per episode against
# the QP's 24-29) and never silenced its antagonist: under action_mode "symmetric" a Gaussian policy
# centred at 0 commands 0.5 everywhere, and the env's reward (w_effort 0.1) prefers the agents' faster,
# co-contracting saccades to the QP's (the QP returns 15-38 less than every agent on their own reward:
# docs/effort_diagnosis/report.md). Its "no" describes PPO near its starting point. Under
# action_mode "rectified" (innervation max(x, 0)) the same PPO starts silent and settled at 17-21 per
# episode in 300k steps (the QP's 18-30) without an effort weight of its own. This study asks the
# question of such learners.
#
# Design, stated before any trial (2026-12-22). The 0.4 plant (the packaged default), horizontal
# saccades (Saccade-v0), w_torsion 0, w_pulley 0, no motor noise, from scratch (no imitation of the QP,
# whose OL >= GL + 0.05 constraint would be put in, not found), the current recipe
# (training/configs/ppo.yml, sac.yml: action_mode rectified, 256 x 256 networks), 16 batched envs, two
# trials at a time. Seeds from 100 (fresh: the second study used 0-9). One factor per cell against
# ppo_baseline:
#   ppo_baseline      PPO, w_effort 0.1 (the env's default)                      8 seeds 100-107
#   sac_baseline      SAC, w_effort 0.1                                          5 seeds 100-104
#   ppo_effort_0p03   PPO, w_effort 0.03                                         3 seeds 100-102
#   ppo_effort_0p3    PPO, w_effort 0.3                                          3 seeds 100-102
#   ppo_effort_1      PPO, w_effort 1.0                                          3 seeds 100-102
# The effort-weight scan is four levels (0.03, 0.1, 0.3, 1) with the baseline. (Amendment A below adds
# ppo_effort_3 and sac_effort_3, moves the primary tests to ppo_effort_3 and stops the 0.1 cells early.)
#
# Convergence rule instead of a fixed budget (trainer.plateau, training/callbacks.py plateau_reached):
# an evaluation every 50k steps (20 episodes, the trainer's seeds); a trial ends at the first one where
# the last 4 (150k steps) all succeed at >= 0.9, their effort's range is within 5% of its mean and each
# rectus's fixation OL - GL lies within a range 0.02 wide, not before 300k steps; else at its cap, 1.5M
# steps (PPO) or 1M (SAC, which makes one gradient step per 16 env steps). meta.json says which.
#
# Eligibility, stated before any trial: an agent counts if its final policy, over the study's evaluation
# (50 episodes, seeds 100000-100049), has success >= 0.9, mean endpoint error <= 0.5 deg, mean effort
# <= 1.5 x the constrained QP's on the same episodes and env, and its antagonist silenced (peak
# innervation < 0.05) in >= 50% of its saccades above 10 deg (in humans it is silent for saccades
# above 10 deg: Scott & Collins 1973). The others are reported with the reason, not counted.
#
# Measures (oculomotor_env/analysis/study/inputs.py evaluate_trial, the second study's plus): absolute OL
# and GL innervation of each rectus by gaze and by phase; the paper's rule per fixation (the share of
# post-saccadic fixation samples with the gaze in a rectus's field of action, 5-30 deg, in which that
# contracting rectus has OL >= GL + 0.05); OL - GL by phase and gaze; antagonist use; the main sequence
# binned by amplitude (5 deg bins); the APH slopes; effort; endpoint error.
#
# Primary tests (four, Holm's correction over them, family-wise alpha 0.05), on ppo_baseline's counted
# agents, each agent one observation, two-sided one-sample t-tests against 0 (scipy.stats):
#   P1, P2  the paper's rule: the contracting rectus's mean OL - GL in fixation in its field of action
#           (LR over +5..+30 deg, MR over -5..-30 deg), for LR and MR. "Emerges" means significantly
#           above 0 after Holm and at least the paper's margin 0.05 in the mean.
#   P3, P4  the second study's exploratory finding, confirmed or not on fresh seeds: OL - GL in the field
#           of action minus OL - GL on the OFF side (same gaze ranges mirrored), for LR and MR (the
#           second study found it below 0: OL < GL in the field, OL > GL on the OFF side).
# Secondary, reported with 95% t intervals and no claim: the same four in sac_baseline; across the effort
# scan (ppo_effort_*, ppo_baseline), the least-squares slope of each agent's P1/P2 measure on
# log10(w_effort); every measure above per cell, the QP (constrained and unconstrained) beside.
#
# Budget: at most 10 h of this machine for all training. Estimate: 17 PPO trials at ~1M steps (the cap
# 1.5M) and 5 SAC at 1M, about 5 h with two trials at a time. Trials are committed to the store as they
# finish (--commit) and a later session resumes from the store (--resume).
#
# Changes after the first run (each with its reason):
# 1. 2026-12-22, amendment A, committed before any trial of the cells it adds. Read before it: only the
#    eligibility measures of the 12 finished trials (success, endpoint, effort, antagonist silenced); no
#    OL or GL measure of any trial was read. Finding: none of the 12 is eligible. Every one is accurate
#    (success 1.00, endpoint 0.05-0.27 deg) and within 1.5 x the QP's effort, but the antagonist is silenced
#    in 0.00-0.36 of saccades above 10 deg at w_effort 0.03-0.3 and 0.42-0.48 at 1.0, against >= 0.5.
#    So the primary cell (ppo_baseline, w_effort 0.1) would have no counted agent and the primary tests no
#    observation. The shipped agents' recipe, w_effort 3 (agents/pretrained/saccade and saccade_sac,
#    trained before this study and meeting every eligibility bound: silenced 0.58 and 0.66), is the
#    efficient baseline this study needs. Changes:
#    - new cells ppo_effort_3 (PPO, w_effort 3.0, 8 seeds 100-107) and sac_effort_3 (SAC, w_effort 3.0,
#      5 seeds 100-104);
#    - the primary tests (the same four, the same Holm correction and alpha) move to ppo_effort_3; the
#      SAC secondary tests to sac_effort_3; the effort scan gains the level 3;
#    - to stay within the 10 h budget the w_effort 0.1 cells stop at the trials already finished
#      (ppo_baseline 100-103, sac_baseline 100-101): they stay in the report as the effort scan's 0.1 level,
#      counted or not by the same rule. The scan's other levels keep their 3 seeds.
#    Eligibility, tolerances, measures and the convergence rule are unchanged.
name: ol_gl_v3
description: "OL/GL emergence study v3: efficient PPO and SAC learners on the 0.4 plant (7 cells, 28 runs; amendment A added the w_effort 3 cells)"
algo: ppo
timesteps: 1500000
hyperparams: ../configs/ppo.yml
trainer:
  n_envs: 16
  vec: batched
  eval_freq: 50000
  eval_episodes: 20
  checkpoint_freq: 50000
  plateau: {window: 4, effort_rel: 0.05, omg_abs: 0.02, min_success: 0.9, min_timesteps: 300000}
resources: {cpu: 1}
store: ../../docs/ol_gl_study_v3/trials
seeds: [100, 101, 102]
env_kwargs: {task: saccade, w_torsion: 0.0, w_pulley: 0.0}
cells:
  ppo_baseline: {seeds: [100, 101, 102, 103]}
  sac_baseline: {algo: sac, hyperparams: ../configs/sac.yml, timesteps: 1000000, seeds: [100, 101]}
  ppo_effort_0p03: {env_kwargs: {w_effort: 0.03}}
  ppo_effort_0p3: {env_kwargs: {w_effort: 0.3}}
  ppo_effort_1: {env_kwargs: {w_effort: 1.0}}
  ppo_effort_3: {seeds: [100, 101, 102, 103, 104, 105, 106, 107], env_kwargs: {w_effort: 3.0}}
  sac_effort_3: {algo: sac, hyperparams: ../configs/sac.yml, timesteps: 1000000, seeds: [100, 101, 102, 103, 104], env_kwargs: {w_effort: 3.0}}
evaluation: {episodes: 50, seed: 100000}
study:
  title: "The OL/GL emergence study v3: efficient learners on the 0.4 plant"
  success_min: 0.9
  alpha: 0.05
  power: 0.8
  eligibility: {endpoint_max_deg: 0.5, effort_max_qp_ratio: 1.5, antagonist_silenced_min: 0.5}
  primary:
    cell: ppo_effort_3
    tests: [rule_LR, rule_MR, field_minus_off_LR, field_minus_off_MR]
    correction: holm
  effort_scan: [ppo_effort_0p03, ppo_baseline, ppo_effort_0p3, ppo_effort_1, ppo_effort_3]
  contrasts:
    - [sac_effort_3, ppo_effort_3]
    - [sac_baseline, ppo_baseline]
    - [ppo_effort_0p03, ppo_effort_3]
    - [ppo_baseline, ppo_effort_3]
    - [ppo_effort_0p3, ppo_effort_3]
    - [ppo_effort_1, ppo_effort_3]
