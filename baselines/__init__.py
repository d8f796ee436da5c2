"""swarmzoo.baselines: policies that act in the env (scripted and learned) and their registry."""
