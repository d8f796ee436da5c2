"""swarmzoo.eval: evaluation runner, metrics, statistics, lower bounds, leaderboard, plots, rerun, bench."""
