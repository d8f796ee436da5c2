"""swarmzoo.planners: the paper's Global and Agent Mission Planners, allocation, routing, paths and
the GMP <-> AMP comms channel. Sees the env only through the MissionBrief and the ObsLayout."""
