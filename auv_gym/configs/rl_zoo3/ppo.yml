# RL Baselines3 Zoo hyperparameters for auv-gym (the same PPO settings as `auv-gym train --algo ppo`):
#   python -m rl_zoo3.train --algo ppo --env auv_gym/RandomTracking-v1 --gym-packages auv_gym \
#       --conf-file "$(python -c "from importlib.resources import files; print(files('auv_gym') / 'configs/rl_zoo3/ppo.yml')")"
# gamma 0.99 at dt = 0.05 s is 5 s of look-ahead; 16 envs x 256 steps = 4096 transitions per update.
auv_gym/RandomTracking-v1: &auv_ppo
  n_envs: 16
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0}"
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-1.0)"

auv_gym/RandomTrackingDR-v1:
  <<: *auv_ppo

auv_gym/Tracking-v1:
  <<: *auv_ppo

# task version 3 (the ids `auv-gym train --algo ppo` trains on from config version 2)
auv_gym/RandomTracking-v3:
  <<: *auv_ppo

auv_gym/RandomTrackingDR-v3:
  <<: *auv_ppo

auv_gym/Tracking-v3:
  <<: *auv_ppo

# task version 4: the `dr` preset on counter-based random streams
auv_gym/RandomTrackingDR-v4:
  <<: *auv_ppo

# task version 5: version 4 with the randomisation's normals in single precision
auv_gym/RandomTrackingDR-v5:
  <<: *auv_ppo
