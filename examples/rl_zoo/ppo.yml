# RL Zoo (rl_zoo3) hyperparameters for PPO on the PhyPlan tasks; docs/rl_libraries.md explains them.
#
#   python -m rl_zoo3.train --algo ppo --env phyplan/Launch-v0 --gym-packages phyplan_envs \
#       -conf examples/rl_zoo/ppo.yml --eval-freq -1 --seed 0
#
# One timestep is one real MuJoCo trial; 1000 is the fit budget of the paper's learning baselines.
phyplan/Launch-v0: &phyplan
  # PPO needs a Box action space: HybridBox turns Dict(tools, controls) into one Box(-1, 1);
  # FlattenObservation turns the Dict observation into the flat Box that MlpPolicy takes.
  env_wrapper:
    - phyplan_envs.wrappers.HybridBox
    - gymnasium.wrappers.FlattenObservation
  policy: MlpPolicy
  # Record the benchmark's figures of each episode (context) in the Monitor CSV beside the model.
  # A string: RL Zoo evaluates it, and Monitor needs a tuple (a YAML list raises a TypeError).
  monitor_kwargs: "dict(info_keywords=('regret', 'success'))"
  n_timesteps: 1000
  n_envs: 1
  # SB3's 2048-step rollout would overrun the budget; these are the ppo baseline's (docs/baselines.md).
  n_steps: 100
  batch_size: 50
  n_epochs: 10
  # Observations range over very different scales (last_reward can reach -200); rewards are left as they are.
  normalize: {norm_obs: true, norm_reward: false}

phyplan/Slide-v0: *phyplan
phyplan/Bounce-v0: *phyplan
phyplan/Bridge-v0: *phyplan
phyplan/Ricochet-v1: *phyplan
