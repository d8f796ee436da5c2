"""swarmzoo.training: stable-baselines3 training of the learned controller and reassignment policy."""
