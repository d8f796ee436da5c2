# explore_20x30 over a lossy network: 30 % of the messages between the parties are dropped and
# each is delayed 0.2 s (the env's channel applies it; brief.comms describes it).
id: explore_20x30_lossy
mission: explore
zone: [20.0, 30.0]
n_agents: 6
n_obstacles: 12
takeoff_layout: edge
n_mission_points: 36
max_steps: 6000
comms_latency_s: 0.2
comms_loss_prob: 0.3
