# BenchMARL's conf/algorithm/mappo.yaml (1.5.2), unchanged; read with its config class's
# get_from_yaml(path) by swarmzoo.integrations.benchmarl_train.
defaults:
  - mappo_config
  - _self_



share_param_critic: True
clip_epsilon: 0.2
entropy_coef: 0.0
critic_coef: 1.0
loss_critic_type: "l2"
lmbda: 0.9
scale_mapping: "biased_softplus_1.0"
use_tanh_normal: True
minibatch_advantage: False
