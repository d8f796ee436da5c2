"""swarmzoo.training: stable-baselines3 training of the learned controller and reassignment policy.

* `swarmzoo.training.vec_adapter`: `ParallelVecEnv`, a parameter-shared SB3 ``VecEnv`` over
  copies of a PettingZoo parallel env (agent death: padding and masking).
* `swarmzoo.training.controller_env`: the goal-conditioned flight task (``swarmzoo-train
  controller``; its reward in `swarmzoo.training.controller_rewards`), with the imitation warm
  start from the scripted path follower (`swarmzoo.training.controller_bc`,
  `swarmzoo.training.dagger`).
* `swarmzoo.training.reassign_env`: the one-decision-per-step reassignment task
  (``swarmzoo-train reassign``, MaskablePPO), with its teacher warm start;
  `swarmzoo.training.reassign_cem`: the scorer's cross-entropy search (``reassign_cem``).
* `swarmzoo.training.mappo`, `swarmzoo.training.batched_vec`: MAPPO on the batched vector env.
* `swarmzoo.training.team_episode`: episodes of a registry `Team`, each party on its own
  observation (the evaluation runner's loop, for the trainers).
* `swarmzoo.training.runs`, `swarmzoo.training.cli`: run directories, hyperparameters
  (``hyperparams.yaml``), TensorBoard/CSV logs, checkpoints, resume.
* `swarmzoo.training.checkpoints`: save, validate and load checkpoints without unpickling.
* `swarmzoo.training.throughput_bench`: SB3 training throughput through both adapters
  (``swarmzoo-train-bench``).

The shipped checkpoints live in ``baselines/checkpoints/`` with a JSON of the exact command.
"""
