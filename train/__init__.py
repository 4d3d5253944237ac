"""Training and fixture code of deeptam-edge: the PyTorch twins of the DeepTAM networks (deeptam_nets), their
training data and trainers, fake quantization, and the golden-fixture generators.

Every entry point runs as a module from the repository root, e.g.
  /usr/bin/python3 -m train.train_tracking --level 1 ...
docs/training.md describes the whole procedure; the tests are in train/tests.
"""
