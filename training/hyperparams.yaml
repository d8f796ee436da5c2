# Hyperparameters of the learned policies, keyed by policy (read with yaml.safe_load by
# swarmzoo.training.runs.load_hyperparams). Sections:
#   algo             ppo | maskable_ppo
#   total_timesteps  default --timesteps (agent steps for the controller, decisions for reassign)
#   checkpoint_every save a checkpoint into the run directory every N (total) steps
#   n_envs           controller: env copies (rows = copies x drones); reassign: parallel envs
#   env              keyword arguments of the training env (see its module docstring)
#   ppo              keyword arguments of the SB3 algorithm
#   policy_kwargs    network; plain JSON values only (the checkpoint loader refuses pickles)
#   bc               optional imitation warm start before PPO (the trainer's `pretrain` kwargs;
#                    swarmzoo-train --bc-samples N sets bc.samples, 0 skips it)

controller:
  algo: masked_ppo
  # No PPO: the imitation warm start (behaviour cloning + DAgger, the `bc` section) is the
  # controller. PPO after it made teammate and pole avoidance worse (1M steps: 27/30 at 16 drones
  # in explore_20x30, 3M: 7/10) and landing near clustered homes too (17/20 vs 20/20 on the
  # development seeds of find_target_20x20_clustered); total_timesteps 0 skips it.
  total_timesteps: 0
  checkpoint_every: 250000
  n_envs: 6
  env:
    scenarios: [find_target_9x10, find_target_20x20, explore_20x30, explore_20x30, random, random]
    # Swarm size drawn per episode (sizes a scenario cannot hold are left out of its draw;
    # rows = copies x 16, an episode with fewer drones leaves the rest inactive) and the
    # take-off layout (edge: one row, 1.25 m apart with 16 drones as in explore_swarm_64).
    n_agents: [2, 16]
    takeoff_layouts: [edge, clustered]
    episode_steps: 500
    collision_mode: crash
    end_on_crash: true
    random_obstacle_density: [1.0, 7.0]
    # Goal mix (the rest: anywhere free) and reward weights (ControllerEnv's docstring).
    # Teammate traffic: goals 1-3 m beyond a teammate (crossing) and drones holding their spot
    # after an arrival (as the AMP's scan does). Goals within min_goal_dist_m are re-drawn.
    # (lane_goal_prob 0.2 with mate_proximity -0.3 collided more often in explore_swarm_64.)
    home_goal_prob: 0.25
    near_goal_prob: 0.25
    mate_goal_prob: 0.2
    mate_goal_m: [1.0, 3.0]
    lane_goal_prob: 0.0
    hold_prob: 0.3
    min_goal_dist_m: 0.5
    rewards:
      progress: 1.0
      arrival: 3.0
      time: -0.005
      altitude: -0.05
      heading: 0.005
      proximity: -0.1
      mate_proximity: -0.1
      cross_track: -0.2
      collision: -10.0
      crash: -5.0
  ppo:
    n_steps: 256
    batch_size: 4096
    n_epochs: 5
    learning_rate: 0.0001
    gamma: 0.99
    gae_lambda: 0.95
    clip_range: 0.1
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
  policy_kwargs:
    # pi 256x256: the 64x64 actor could not fit the follower's braking near poles (lidar
    # range 0.3-0.55 m: a few hundredths of the normalised feature) closely enough.
    net_arch: {pi: [256, 256], vf: [64, 64]}
  bc:
    samples: 150000
    epochs: 30
    noise: 0.3
    lr: 0.001
    batch_size: 1024
    log_std: -1.6
    near_mate_weight: 3.0
    # The labelling expert: the AMP's PathFollower, braking away from lidar hits from 0.75 m
    # (the AMP's own: 0.55 m, r + 0.25) - with that one the scripted GMP/AMP itself collided
    # (1 of 30 explore_20x30 16-drone episodes, development seeds), this one did not (0/60,
    # same mission time), and a cloned controller needs the margin more than its teacher.
    # k_pos 2.5 (the AMP's: 1.5): the last metre to a goal at 2.5 x the distance left instead
    # of 1.5 x, so a drone meets the AMP's arrival test (within 0.2 m, slower than 0.3 m/s)
    # sooner. Flying GMP missions itself, this follower was 0.2-1.8 s faster than the AMP's on
    # development seeds, without a collision at 16 drones; the clone of the k_pos 1.5 expert
    # was 0.1-0.8 s slower than gmp_paper on the leaderboard.
    expert: {safety_m: 0.75, k_pos: 2.5}
    # DAgger (swarmzoo.training.dagger): `rounds` times, fly the current policy, label every
    # state it visits with the expert, add them to the data set and refit on all of it.
    # `samples` states per round from the controller env with `env` merged in (crowds of
    # 8-16 drones, edge and clustered take-offs, parallel lanes), `mission_samples` from whole
    # gmp_learned_controller missions (training seeds) cycling over `missions`: 16 drones leaving
    # an edge row, explore_swarm_64's density, clustered homes - where the BC controller
    # collided with poles while a teammate squeezed it.
    dagger:
      rounds: 6
      samples: 25000
      epochs: 10
      noise: 0.1
      weight: 1.0
      env:
        scenarios: [explore_20x30, find_target_20x20, explore_20x30, random]
        n_agents: [8, 16]
        takeoff_layouts: [edge, clustered]
        lane_goal_prob: 0.2
        episode_steps: 300
      mission_samples: 50000
      mission_noise: 0.05
      mission_max_steps: 1500
      missions:
        - {scenario: explore_20x30, n_agents: 16}
        - {scenario: explore_swarm_64, max_steps: 300}
        - {scenario: explore_20x30, n_agents: 10}
        - {scenario: find_target_20x20_clustered}
        - {scenario: explore_20x30, n_agents: 16}
        - {scenario: find_target_20x20, n_agents: 8}

reassign:
  algo: maskable_ppo
  total_timesteps: 50000
  checkpoint_every: 5000
  n_envs: 2
  env:
    scenarios: [find_target_20x20_random_target, explore_20x30_failure]
    time_scale_s: 10.0
  ppo:
    n_steps: 256
    batch_size: 128
    n_epochs: 8
    learning_rate: 0.0001
    gamma: 1.0
    gae_lambda: 0.95
    clip_range: 0.1
    ent_coef: 0.001
    vf_coef: 0.5
    max_grad_norm: 0.5
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [64, 64]}
  bc:
    samples: 6000
    epochs: 40
    epsilon: 0.2
    lr: 0.001
    batch_size: 256

# learned_reassign's scorer (swarmzoo.training.reassign_cem): the teacher's score plus a linear
# correction per mission kind, searched by the cross-entropy method. Each generation flies
# `population` candidates (the first: the current mean) and the teacher on the same `seeds`
# fresh training seeds, and refits the mean and spread to the `elite` fastest. A failed episode
# counts `penalty_s`. sigma: the initial spread of the weights (sigma_threshold: of the Explore
# scan threshold); workers: episode processes (the result does not depend on it).
reassign_cem:
  algo: cem
  cem:
    missions: {explore: explore_20x30_failure, find_target: find_target_20x20_random_target}
    generations: 8
    population: 10
    elite: 3
    seeds: 16
    sigma: 1.0
    sigma_threshold: 0.05
    sigma_min: 0.05
    penalty_s: 300.0
    workers: 2

# The end-to-end MAPPO policy (swarmzoo.training.mappo): one section per mission, both loaded by
# `mappo_e2e`. n_envs = worlds of the batched core (rows = worlds x drones); total_timesteps and
# checkpoint_every count agent steps (rows); env: scenario, scenario overrides (a shorter step
# limit than evaluation's, so more episodes start per minute of training) and the env's reward
# weights (swarmzoo.envs.config.RewardWeights).
mappo_explore:
  algo: mappo
  total_timesteps: 11993088  # 244 rollouts of 64 x 6 x 128
  checkpoint_every: 2000000
  n_envs: 64
  env:
    scenario: explore_20x30
    overrides: {max_steps: 3000}
    rewards: {coverage: 10.0, success: 10.0, landed_home: 1.0, collision: -1.0, crash: -5.0, time: -0.01}
  ppo:
    n_steps: 128
    batch_size: 4096
    n_epochs: 5
    learning_rate: 0.0003
    gamma: 0.995
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
  policy_kwargs:
    net_arch: {pi: [128, 128], vf: [256, 256]}
    log_std_init: -0.5

mappo_find_target:
  algo: mappo
  total_timesteps: 9994240  # 305 rollouts of 64 x 4 x 128
  checkpoint_every: 2000000
  n_envs: 64
  env:
    scenario: find_target_20x20_random_target
    overrides: {max_steps: 1500}
    rewards: {coverage: 10.0, detection: 10.0, success: 10.0, landed_home: 1.0, collision: -1.0, crash: -5.0, time: -0.01}
  ppo:
    n_steps: 128
    batch_size: 4096
    n_epochs: 5
    learning_rate: 0.0003
    gamma: 0.995
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
  policy_kwargs:
    net_arch: {pi: [128, 128], vf: [256, 256]}
    log_std_init: -0.5
