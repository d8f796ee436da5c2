# BenchMARL's conf/model/layers/mlp.yaml (1.5.2), unchanged; read with its config class's
# get_from_yaml(path) by swarmzoo.integrations.benchmarl_train.

name: mlp

num_cells: [256, 256]
layer_class: torch.nn.Linear

activation_class: torch.nn.Tanh
activation_kwargs: null

norm_class: null
norm_kwargs: null

num_feature_dims: 1
