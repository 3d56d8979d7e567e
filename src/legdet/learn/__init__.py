"""Learning: datasets, the paper's classifiers, training, evaluation, model files."""
