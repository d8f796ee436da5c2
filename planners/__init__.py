"""swarmzoo.planners: the paper's Global and Agent Mission Planners, allocation, routing, paths,
and the message codec and radio through which they talk over the env's channel. Sees the env only
through the MissionBrief, the observation layouts and the channel's packet format."""
