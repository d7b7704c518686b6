#!/usr/bin/env bash
# The committed robustness study (issue 7): baselines/results/robustness/<factor>/.
# Policies: the two controllers (nominal model); PPO trained nominal and under domain
# randomisation, on task version 0 (ppo_seed1, the best v0 seed; ppo_dr_seed0) and 1
# (ppo_v1_seed0, the best v1 seed; ppo_dr_v1_seed0) and 3 (ppo_v3_seed0, the best v3 seed by its
# last validation score; ppo_dr_v3_seed0), the best seed by validation of each later v3 config (ppo_wide,
# ppo_circles, ppo_curriculum); SAC v1, v3 and v3 with circles. 8 episodes per point, evaluation seeds
# 50 000+. A few minutes in all on the 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."
P=(--policy nftsm --policy ntsmc
   --policy ppo_seed1 --policy ppo_dr_seed0
   --policy ppo_v1_seed0 --policy ppo_dr_v1_seed0
   --policy ppo_v3_seed0 --policy ppo_dr_v3_seed0
   --policy ppo_wide_v3_seed0 --policy ppo_circles_v3_seed0 --policy ppo_curriculum_v3_seed0
   --policy sac_v1_seed0 --policy sac_v3_seed0 --policy sac_circles_v3_seed0)
R=baselines/results/robustness
auv-gym robustness --no-progress --factor disturbance=0:3:13 "${P[@]}" --out $R/disturbance
auv-gym robustness --no-progress --factor damping_scale=0.5:1.5:11 "${P[@]}" --out $R/damping
auv-gym robustness --no-progress --factor mass_scale=0.7:1.3:7 "${P[@]}" --out $R/mass
auv-gym robustness --no-progress --factor current_speed=0:0.4:9 "${P[@]}" --out $R/current
auv-gym robustness --no-progress --factor noise_scale=0:4:9 "${P[@]}" --out $R/noise
auv-gym robustness --no-progress --factor delay_steps=0,1,2,3,4,6 "${P[@]}" --out $R/delay
