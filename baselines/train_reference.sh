#!/usr/bin/env bash
# The reference runs shipped in the package under auv_gym/agents (issue 6). Each line is one run;
# `auv-gym train` writes run.json (command, config, wall time, CPU) beside the model.
set -euo pipefail
cd "$(dirname "$0")/.."
# The -v0 and -v1 agents were trained with config version 1 (then auv_gym/configs/ppo.toml and
# sac.toml, now ppo_v1.toml and sac_v1.toml); the -v3 agents with version 2 (ppo.toml, sac.toml).
PPO1=auv_gym/configs/ppo_v1.toml
SAC1=auv_gym/configs/sac_v1.toml
for seed in 0 1 2; do
  auv-gym train --algo ppo --config $PPO1 --timesteps 2000000 --seed "$seed" --out "auv_gym/agents/ppo_seed$seed" --no-progress
done
auv-gym train --algo sac --config $SAC1 --timesteps 400000 --seed 0 --out auv_gym/agents/sac_seed0 --no-progress
# issue 7: PPO under domain randomisation (auv_gym/RandomTrackingDR-v0)
auv-gym train --algo ppo --config $PPO1 --env auv_gym/RandomTrackingDR-v0 --timesteps 2000000 --seed 0 --out auv_gym/agents/ppo_dr_seed0 --no-progress
# issue 6, task version 1 (the -v1 ids: extended observation, body heading term)
for seed in 0 1 2; do
  auv-gym train --algo ppo --config $PPO1 --env auv_gym/RandomTracking-v1 --timesteps 2000000 --seed "$seed" --out "auv_gym/agents/ppo_v1_seed$seed" --no-progress
done
auv-gym train --algo sac --config $SAC1 --env auv_gym/RandomTracking-v1 --timesteps 400000 --seed 0 --out auv_gym/agents/sac_v1_seed0 --no-progress
auv-gym train --algo ppo --config $PPO1 --env auv_gym/RandomTrackingDR-v1 --timesteps 2000000 --seed 0 --out auv_gym/agents/ppo_dr_v1_seed0 --no-progress
# issue 17, task version 3 (the -v3 ids: integral observation, fine tracking term), config version 2
for seed in 0 1 2; do
  auv-gym train --algo ppo --env auv_gym/RandomTracking-v3 --timesteps 2000000 --seed "$seed" --out "auv_gym/agents/ppo_v3_seed$seed" --no-progress
done
auv-gym train --algo ppo --env auv_gym/RandomTrackingDR-v3 --timesteps 2000000 --seed 0 --out auv_gym/agents/ppo_dr_v3_seed0 --no-progress
auv-gym train --algo sac --env auv_gym/RandomTracking-v3 --timesteps 1000000 --seed 0 --out auv_gym/agents/sac_v3_seed0 --no-progress
# issue 17, second round: ppo_fast.toml on a wider training family, 5 M steps
for seed in 0 1 2; do
  auv-gym train --algo ppo --config auv_gym/configs/ppo_wide.toml --timesteps 5000000 --seed "$seed" --out "auv_gym/agents/ppo_wide_v3_seed$seed" --no-progress
done
# issue 17, third round: ppo_wide.toml with one training episode in four on a random circle
for seed in 0 1 2; do
  auv-gym train --algo ppo --config auv_gym/configs/ppo_circles.toml --timesteps 5000000 --seed "$seed" --out "auv_gym/agents/ppo_circles_v3_seed$seed" --no-progress
done
# issue 17, fourth round: ppo_circles.toml with starts up to 90 degrees off course from 5 M
# steps on (a [[curriculum]] stage), 10 M steps; the first 5 M steps are ppo_circles_v3's
for seed in 0 1 2; do
  auv-gym train --algo ppo --config auv_gym/configs/ppo_curriculum.toml --timesteps 10000000 --seed "$seed" --out "auv_gym/agents/ppo_curriculum_v3_seed$seed" --no-progress
done
# issue 17, fourth round: SAC with one training episode in four on a random circle
auv-gym train --algo sac --config auv_gym/configs/sac_circles.toml --timesteps 1000000 --seed 0 --out auv_gym/agents/sac_circles_v3_seed0 --no-progress
